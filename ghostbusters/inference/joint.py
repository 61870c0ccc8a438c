"""The joint particle filter (the lecture's DBN particle filter): one particle = every ghost.

The map of this module
----------------------
- :data:`CAPTURED` -- the captured state of a ghost in a particle (``-1``).
- :class:`JointParticleFilter` -- the ``joint`` module: ``particles`` is ``(N, G)``, one
  complete assignment of the ghosts' cells per row, with log weights ``(N,)``.

One turn, exactly as the game plays it
--------------------------------------
Elapse: in every particle, a ghost on Pacman's new cell is captured by his move (and leaves
the others' context); every other ghost draws its move from ``model.move_probs`` given the
whole previous particle (so ``dispersing`` ghosts see each other), all particles at once; a
ghost that lands on Pacman is captured. Observe: a particle's weight is multiplied by the
product over ghosts of ``P(reading | its cell)``, where a ``None`` reading (captured) has
likelihood 1 for the captured state and 0 otherwise, and a number has likelihood 0 for it.
Once a ghost's reading is ``None`` it stays pinned to the captured state in every particle.

When every particle has weight 0 because of a capture no particle foresaw, the capture is
pinned anyway (counted in ``stats()["pins"]``); when the readings themselves are impossible
the particles are drawn afresh from the uniform prior and ``resets`` counts it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ghostbusters.board import Board
from ghostbusters.inference.base import InferenceModule, Observation
from ghostbusters.inference.particle import (
    INITS,
    MoveTable,
    check_choice,
    check_ess,
    check_particles,
    coordinates,
    even_cells,
    likelihood_table,
    move_table,
    random_cells,
    sample_successors,
)
from ghostbusters.inference.resampling import (
    DEFAULT_SCHEME,
    effective_sample_size,
    get_scheme,
    normalise_log_weights,
)
from ghostbusters.models.ghosts import GhostModel, sample_moves
from ghostbusters.models.sensors import Sensor

CAPTURED = -1


class JointParticleFilter(InferenceModule):
    """Particles over the ghosts' joint state, ``(N, G)`` cells (``-1`` = captured).

    Parameters
    ----------
    particles : N, the number of joint particles (default 1,000: one particle now has to
        cover every ghost at once, and 300 lose track of four ghosts now and then).
    resampling : ``systematic`` (default), ``stratified``, ``multinomial`` or ``residual``.
    ess : resample only when the effective sample size falls below ``ess * N``; ``None``
        resamples after every reading.
    init : ``uniform`` (each ghost's column spread evenly over the cells, the columns shuffled
        independently) or ``random`` (independent uniform draws).
    """

    name = "joint"
    positional = "particles"

    def __init__(self, particles: int = 1000, resampling: str = DEFAULT_SCHEME,
                 ess: float | None = None, init: str = "uniform") -> None:
        self.num_particles = check_particles(particles)
        self.scheme_name = str(resampling)
        self.scheme = get_scheme(self.scheme_name)
        self.ess = check_ess(ess)
        self.init = check_choice("init", init, INITS)
        self.resamples = 0
        self.pins = 0

    def initialize(self, board: Board, ghost_models: Sequence[GhostModel], sensor: Sensor,
                   rng: np.random.Generator) -> None:
        super().initialize(board, ghost_models, sensor, rng)
        self.captured = np.zeros(len(ghost_models), dtype=bool)
        self.particles = self._prior(np.arange(len(ghost_models)), None)
        self.log_weights = np.zeros(self.num_particles)
        self.resamples = 0
        self.pins = 0
        self._tables: list[MoveTable] = [move_table(board, m) for m in ghost_models]
        self._beliefs: np.ndarray | None = None

    def _prior(self, ghosts: np.ndarray, avoid: int | None) -> np.ndarray:
        """(N, len(ghosts)) cells from the uniform prior (leaving out ``avoid``)."""
        n, m = self.board.n, self.num_particles
        if self.init == "random":
            return random_cells(n, (m, ghosts.size), self.rng, avoid)
        # Each column in its own random order: an order periodic in the cells would defeat
        # systematic resampling, and equal orders would tie the ghosts together.
        return np.stack([even_cells(n, m, self.rng, avoid) for _ in range(ghosts.size)],
                        axis=1).reshape(m, ghosts.size)

    # -- steps ---------------------------------------------------------------------------
    def _pin(self, observation: Observation) -> None:
        self.captured |= observation.captured
        self.particles[:, self.captured] = CAPTURED

    def elapse(self, observation: Observation) -> None:
        self._beliefs = None
        pacman = observation.pacman
        before = self.particles
        before[:, self.captured] = CAPTURED
        # A ghost on Pacman's new cell is caught by his move: it neither moves nor is seen.
        before = np.where(before == pacman, CAPTURED, before)
        after = before.copy()
        g_all = self.num_ghosts
        for g in np.flatnonzero(~self.captured).tolist():
            rows = np.flatnonzero(before[:, g] >= 0)
            if rows.size == 0:
                continue
            model = self.ghost_models[g]
            cells = before[rows, g]
            if model.uses_context:
                others = before[rows][:, [k for k in range(g_all) if k != g]]
                moves = sample_moves(model.move_probs(self.board, cells, pacman, others),
                                     self.rng)
                nxt = self.board.neighbours[cells, moves]
                after[rows, g] = np.where(nxt >= 0, nxt, cells)
            else:
                after[rows, g] = sample_successors(self._tables[g], cells, self.rng)
        after[after == pacman] = CAPTURED  # landed on Pacman
        self.particles = after

    def _likelihood(self, observation: Observation, ghosts: np.ndarray) -> np.ndarray:
        """(N,) the product over ``ghosts`` of each particle's likelihood of its reading."""
        table = likelihood_table(self.board, self.sensor)
        x, y = coordinates(self.board)
        px, py = self.board.xy[observation.pacman]
        out = np.ones(self.num_particles)
        for g in ghosts.tolist():
            cells = self.particles[:, g]
            reading = observation.readings[g]
            if reading is None:
                out *= cells == CAPTURED
                continue
            r = reading if 0 <= reading < table.shape[0] - 1 else table.shape[0] - 1
            safe = np.maximum(cells, 0)
            d = np.abs(x[safe] - px) + np.abs(y[safe] - py)
            like = table[r][d]
            like[cells < 0] = 0.0  # a living ghost is not in the captured state
            out *= like
        return out

    def observe(self, observation: Observation) -> None:
        self._beliefs = None
        newly = np.flatnonzero(observation.captured & ~self.captured)
        living = np.flatnonzero(~observation.captured)
        like = self._likelihood(observation, living)
        if newly.size:
            caught = self._likelihood(observation, newly)
            if (like * caught).any():
                like = like * caught
            else:
                self.pins += int(newly.size)  # no particle foresaw the capture: pin it
        self._pin(observation)
        with np.errstate(divide="ignore"):
            self.log_weights = self.log_weights + np.log(like)
        weights, _ = normalise_log_weights(self.log_weights)
        if not weights.any():
            self._reset(living, observation.pacman)
            return
        m = self.num_particles
        if self.ess is None or effective_sample_size(weights) < self.ess * m:
            self.particles = self.particles[self.scheme(weights, m, self.rng)]
            self.log_weights = np.zeros(m)
            self.resamples += 1
        else:
            self.log_weights = np.log(weights)  # keep them on a safe scale

    def _reset(self, living: np.ndarray, pacman: int) -> None:
        """Impossible readings: draw every living ghost afresh from the uniform prior."""
        self.particles[:, living] = self._prior(living, pacman)
        self.log_weights = np.zeros(self.num_particles)
        self.resets += 1

    # -- reading -------------------------------------------------------------------------
    @property
    def weights(self) -> np.ndarray:
        """(N,) the particles' normalised weights."""
        return normalise_log_weights(self.log_weights)[0]

    @property
    def beliefs(self) -> np.ndarray:
        """(G, n) each ghost's marginal: the weighted histogram of its column."""
        if self._beliefs is None:
            g, n = self.num_ghosts, self.board.n
            w = self.weights
            cells = self.particles
            keep = cells >= 0
            flat = (cells + (np.arange(g) * n)[None, :])[keep]
            wts = np.broadcast_to(w[:, None], cells.shape)[keep]
            out = np.bincount(flat, weights=wts, minlength=g * n).astype(float).reshape(g, n)
            out[self.captured] = 0.0
            total = out.sum(axis=1, keepdims=True)
            np.divide(out, total, out=out, where=total > 0)
            out.flags.writeable = False
            self._beliefs = out
        return self._beliefs

    def stats(self) -> dict[str, int]:
        out = {"resets": int(self.resets)}
        if self.pins:
            out["pins"] = int(self.pins)
        if self.ess is not None:
            out["resamples"] = int(self.resamples)
        return out
