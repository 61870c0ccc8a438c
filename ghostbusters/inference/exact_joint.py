"""Exact filtering over the ghosts' joint state: the ground truth for the joint particle filter.

The map of this module
----------------------
- :data:`MAX_STATES` -- the largest joint state space accepted: 2,000,000 states (``n^G``).
- :func:`joint_move_probs` -- ``P(move_g | joint state)`` for every joint state of the living
  ghosts, from each model's ``move_probs`` (context included), built once per board.
- :class:`ExactJointInference` -- the ``exact-joint`` module: a belief over ``n^L`` joint
  states of the ``L`` living ghosts; ``beliefs`` are the per-ghost marginals ``(G, n)``.

One step, as the game plays it
------------------------------
Ghosts move independently *given the previous joint state*, so the joint transition is a sum
over the ``5^L`` move combinations of products of per-ghost move probabilities; each term is
scattered to its successor state with ``np.bincount`` (the predecessor form is a scatter
here, as successors of distinct states collide). A ghost on Pacman's new cell is captured by
his move (it stays, and leaves the others' context: those states' probabilities are computed
afresh); a ghost that lands on Pacman is captured. Each ghost's successor coordinate has one
extra value, "captured now"; the turn's readings then select it for the ghosts whose reading
became ``None`` and exclude it for the others, and the captured ghosts' axes are dropped.
Impossible evidence resets to uniform over the states with no ghost on Pacman's cell, counted
in ``resets``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from ghostbusters.board import Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.inference.base import InferenceModule, Observation
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.models.sensors import Sensor

#: The largest number of joint states (``n^G``) that ``exact-joint`` accepts.
MAX_STATES = 2_000_000
_CHUNK = 1 << 17


def _context(coords: np.ndarray, living: Sequence[int], g: int, num_ghosts: int) -> np.ndarray:
    """(m, G - 1) the other ghosts' cells for ghost ``g``, ``-1`` for captured ones."""
    others = np.full((coords.shape[0], num_ghosts - 1), -1, dtype=np.int64)
    for j, k in enumerate(living):
        if k != g:
            others[:, k if k < g else k - 1] = coords[:, j]
    return others


def joint_move_probs(board: Board, models: Sequence[GhostModel], living: Sequence[int],
                     pacman: int | None = None) -> np.ndarray:
    """(n^L, L, 5) ``P(move | joint state)`` for each living ghost, for every joint state.

    States are C-ordered over the living ghosts' cells. Cached per board (keyed by the
    models and the living set) for the context-dependent case; ``pacman`` is passed to the
    models but, as in the game, only the ghosts' own cells set the context.
    """
    n, big_l = board.n, len(living)
    key = ("exact-joint-moves", tuple(m.spec() for m in models), tuple(living))
    if key in board._cache:
        return board._cache[key]
    size = n**big_l
    out = np.empty((size, big_l, 5))
    for start in range(0, size, _CHUNK):
        idx = np.arange(start, min(size, start + _CHUNK))
        coords = np.stack(np.unravel_index(idx, (n,) * big_l), axis=1)
        for j, g in enumerate(living):
            out[idx, j] = _move_probs(board, models, living, g, coords, j, pacman)
    out.flags.writeable = False
    board._cache[key] = out
    return out


def _move_probs(board: Board, models: Sequence[GhostModel], living: Sequence[int], g: int,
                coords: np.ndarray, j: int, pacman: int | None) -> np.ndarray:
    model = models[g]
    cells = coords[:, j]
    if not model.uses_context:
        return model.table(board).probs[cells]
    return model.move_probs(board, cells, pacman, _context(coords, living, g, len(models)))


class ExactJointInference(InferenceModule):
    """The forward algorithm over the product of the living ghosts' cells.

    Exact for every ghost model, context-dependent ones (``dispersing``) included, as long as
    the context is the other ghosts' cells (a model that also reads Pacman's cell would need
    its table rebuilt for every cell of his). Refuses
    (:class:`GhostbustersError`) boards where ``n^G`` exceeds :data:`MAX_STATES` (2,000,000).
    """

    name = "exact-joint"

    def initialize(self, board: Board, ghost_models: Sequence[GhostModel], sensor: Sensor,
                   rng: np.random.Generator) -> None:
        states = board.n ** len(ghost_models)
        if states > MAX_STATES:
            raise GhostbustersError(
                f"exact-joint: {board.n} cells ^ {len(ghost_models)} ghosts = {states:,} joint "
                f"states, more than the limit of {MAX_STATES:,}; use a smaller board, fewer "
                "ghosts (--num-ghosts) or the joint particle filter (--inference joint)"
            )
        super().initialize(board, ghost_models, sensor, rng)
        self.living = list(range(len(ghost_models)))
        self.joint = np.full(states, 1.0 / states)
        self._beliefs: np.ndarray | None = None

    # -- steps ---------------------------------------------------------------------------
    def _shape(self) -> tuple[int, ...]:
        return (self.board.n,) * len(self.living)

    def _uniform(self, pacman: int) -> None:
        """Uniform over the joint states with no living ghost on Pacman's cell (a reset)."""
        one = np.ones(self.board.n)
        if self.board.n > 1:
            one[pacman] = 0.0
        joint = np.ones(())
        for _ in self.living:
            joint = np.multiply.outer(joint, one)
        self.joint = (joint / joint.sum()).ravel()
        self.resets += 1

    def _normalise(self, pacman: int) -> None:
        total = self.joint.sum()
        if total > 0:
            self.joint /= total
        else:
            self._uniform(pacman)

    def elapse(self, observation: Observation) -> None:
        self._beliefs = None
        living = self.living
        if not living:
            return
        board, n, c = self.board, self.board.n, observation.pacman
        big_l = len(living)
        support = np.flatnonzero(self.joint > 0)
        mass = self.joint[support]
        coords = np.stack(np.unravel_index(support, self._shape()), axis=1)  # (k, L)
        probs = joint_move_probs(board, self.ghost_models, living)[support].copy()  # (k, L, 5)
        at_pacman = coords == c
        hit = np.flatnonzero(at_pacman.any(axis=1))
        if hit.size:
            # Caught by Pacman's move: such ghosts stay (and are then "captured now"), and
            # the others' context no longer holds them.
            ctx = coords[hit].copy()
            ctx_living = list(living)
            for j, g in enumerate(living):
                model = self.ghost_models[g]
                if model.uses_context:
                    others = _context(ctx, ctx_living, g, self.num_ghosts)
                    for jj, gg in enumerate(living):
                        if gg != g:
                            col = gg if gg < g else gg - 1
                            others[at_pacman[hit, jj], col] = -1
                    probs[hit, j] = model.move_probs(board, ctx[:, j], c, others)
            stay = np.zeros(5)
            stay[0] = 1.0
            probs[at_pacman] = stay
        # Successor coordinate per ghost and move, in 0..n where n means "captured now".
        succ = np.where(board.neighbours[coords] >= 0, board.neighbours[coords],
                        coords[..., None])  # (k, L, 5)
        succ = np.where((succ == c) | at_pacman[..., None], n, succ)
        strides = (n + 1) ** np.arange(big_l - 1, -1, -1)
        out = np.zeros((n + 1) ** big_l)
        # All but the last ghost's moves in a loop; the last ghost's five at once.
        for head in itertools.product(range(5), repeat=big_l - 1):
            w = mass.copy()
            dest = np.zeros(support.size, dtype=np.int64)
            for j, k in enumerate(head):
                w *= probs[:, j, k]
                dest += succ[:, j, k] * strides[j]
            w_last = w[:, None] * probs[:, -1, :]
            dest_last = dest[:, None] + succ[:, -1, :] * strides[-1]
            keep = w_last > 0
            out += np.bincount(dest_last[keep], weights=w_last[keep], minlength=out.size)
        # The readings say which ghosts were captured this turn and which were not.
        caught = observation.captured
        pick = tuple(n if caught[g] else slice(0, n) for g in living)
        self.joint = np.ascontiguousarray(out.reshape((n + 1,) * big_l)[pick]).ravel()
        self.living = [g for g in living if not caught[g]]
        if self.living:
            self._normalise(c)
        else:
            self.joint = np.ones(1)

    def observe(self, observation: Observation) -> None:
        self._beliefs = None
        if not self.living:
            return
        shape = self._shape()
        joint = self.joint.reshape(shape)
        # A capture not seen through elapse (no move in between): sum that ghost out.
        gone = [j for j, g in enumerate(self.living) if observation.readings[g] is None]
        if gone:
            joint = joint.sum(axis=tuple(gone))
            self.living = [g for g in self.living if observation.readings[g] is not None]
            if not self.living:
                self.joint = np.ones(1)
                return
        for j, g in enumerate(self.living):
            like = self.sensor.likelihood(self.board, observation.readings[g], observation.pacman)
            view = [1] * len(self.living)
            view[j] = self.board.n
            joint = joint * like.reshape(view)
        self.joint = np.ascontiguousarray(joint).ravel()
        self._normalise(observation.pacman)

    # -- reading -------------------------------------------------------------------------
    @property
    def beliefs(self) -> np.ndarray:
        """(G, n) the per-ghost marginals of the joint belief (zero rows once captured)."""
        if self._beliefs is None:
            out = np.zeros((self.num_ghosts, self.board.n))
            if self.living:
                joint = self.joint.reshape(self._shape())
                axes = tuple(range(len(self.living)))
                for j, g in enumerate(self.living):
                    out[g] = joint.sum(axis=tuple(a for a in axes if a != j))
            out.flags.writeable = False
            self._beliefs = out
        return self._beliefs

    @property
    def joint_belief(self) -> np.ndarray:
        """The joint belief over the living ghosts, shape ``(n,) * L`` (C order)."""
        return self.joint.reshape(self._shape())
