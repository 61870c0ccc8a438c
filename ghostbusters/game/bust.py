"""Bust mode, the lecture's Ghostbusters HMM: no Pacman; probe cells for colours, then bust.

- :class:`BustGame` -- the rules: the ghosts start anywhere (the uniform prior) and move by
  their model once per time step; a probe is one time step, then one reading per living ghost
  taken at the probed cell (cost :data:`READING_COST`); a bust on a ghost's cell catches it
  (all caught: won), a bust on an empty cell costs :data:`WRONG_BUST_COST`; ``wait()`` lets a
  time step pass for free.

Every step is fed to the inference module as :class:`~ghostbusters.evidence.Evidence`: a time
step is :meth:`~ghostbusters.evidence.Evidence.passage` (nothing is ruled out: there is no
Pacman), a probe is :meth:`~ghostbusters.evidence.Evidence.probe` (the ghost may sit on the
probed cell -- that is what a red reading says) and a bust is
:meth:`~ghostbusters.evidence.Evidence.busted`: the busted ghosts are captured and no ghost
still alive is on that cell, so a miss is evidence too. Any registered module works here.
"""

from __future__ import annotations

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.game.rules import streams
from ghostbusters.inference.base import InferenceModule
from ghostbusters.world import World

READING_COST = 1
WRONG_BUST_COST = 10
#: How many recent probes are kept for display.
SHOWN_PROBES = 6


class BustGame:
    """The rules of bust mode (see the module docstring).

    Parameters
    ----------
    world : the world (its sensor should be the colour sensor, as in the lecture).
    inference : an uninitialised module; it tracks the ghosts from the evidence.
    seed : the game's seed (ghost moves and readings; the module gets its own stream).
    """

    def __init__(self, world: World, inference: InferenceModule, seed: int | None = 0) -> None:
        self.world = world
        self.board = world.board
        self.ghost_models = world.ghost_models
        self.sensor = world.sensor
        self.inference = inference
        self.seed = seed
        rng = streams(seed)
        self.rng = rng.world
        self.ghosts = self.rng.integers(self.board.n, size=world.num_ghosts)
        self.turn = 0
        self.score = 0
        self.readings_taken = 0
        self.wrong_busts = 0
        self.readings: tuple[int | None, ...] = tuple(None for _ in self.ghost_models)
        self.probes: list[tuple[int, tuple[int | None, ...]]] = []
        self.evidence: Evidence | None = None
        inference.initialize(world, rng.inference)
        self._time_step()

    @property
    def busted(self) -> np.ndarray:
        return self.ghosts < 0

    @property
    def won(self) -> bool:
        return bool(self.busted.all())

    @property
    def over(self) -> bool:
        return self.won

    @property
    def beliefs(self) -> np.ndarray:
        """(G, n) the module's beliefs; zero rows for busted ghosts."""
        return np.asarray(self.inference.beliefs, dtype=np.float64)

    def _time_step(self) -> None:
        before = self.ghosts.copy()
        for g, model in enumerate(self.ghost_models):  # a handful of ghosts, not cells
            if before[g] < 0:
                continue
            others = np.delete(before, g)[None, :] if model.uses_context else None
            self.ghosts[g] = model.sample(self.board, before[[g]], self.rng, None, others)[0]
        self.turn += 1
        self.evidence = Evidence.passage(self.board, self.sensor, self.turn, self.busted)
        self.inference.elapse(self.evidence)

    def _check(self, cell: int) -> int:
        if self.over:
            raise GhostbustersError("the game is over")
        if not 0 <= cell < self.board.n:
            raise GhostbustersError(f"{cell} is not a cell of {self.board.name}")
        return int(cell)

    def wait(self) -> None:
        """Let one time step pass without a reading (free)."""
        self._check(0)
        self._time_step()

    def probe(self, cell: int) -> tuple[int | None, ...]:
        """One time step, then a reading per living ghost at ``cell``; costs a point."""
        cell = self._check(cell)
        self._time_step()
        living = self.ghosts >= 0
        readings = np.full(len(self.ghosts), -1, dtype=np.int64)
        readings[living] = self.sensor.sample(self.board, self.ghosts[living], cell, self.rng)
        self.evidence = Evidence.probe(self.board, self.sensor, self.turn, cell, readings,
                                       self.busted)
        self.readings = tuple(self.evidence.reading_list())
        self.inference.observe(self.evidence)
        self.score -= READING_COST
        self.readings_taken += 1
        self.probes = (self.probes + [(cell, self.readings)])[-SHOWN_PROBES:]
        return self.readings

    def bust(self, cell: int) -> bool:
        """Bust ``cell``: True if a ghost was there (caught), else it costs the miss."""
        cell = self._check(cell)
        hit = self.ghosts == cell
        if hit.any():
            self.ghosts[hit] = -1
            self.readings = tuple(None if h else r for h, r in zip(hit.tolist(), self.readings))
        else:
            self.score -= WRONG_BUST_COST
            self.wrong_busts += 1
        self.evidence = Evidence.busted(self.board, self.sensor, self.turn, cell, self.busted)
        self.inference.observe(self.evidence)
        return bool(hit.any())
