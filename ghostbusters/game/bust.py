"""Bust mode, the lecture's Ghostbusters HMM: no Pacman; probe cells for colours, then bust.

The rules, written once, for a batch of games (one game being the batch of one): the ghosts
start anywhere (the uniform prior) and move by their model once per time step; a probe is
one time step, then one reading per living ghost taken at the probed cell (cost
:data:`READING_COST`); a bust on a ghost's cell catches it (all caught: won), a bust on an
empty cell costs :data:`WRONG_BUST_COST`; ``wait()`` lets a time step pass for free.

- :class:`Busts` -- the state of ``B`` bust games as arrays and the steps over any of their
  rows (:meth:`Busts.time_step`, :meth:`Busts.read`, :meth:`Busts.bust`), each returning the
  step's :class:`~ghostbusters.evidence.BustTurns` (games that diverge -- one probes, another
  busts or is over -- are different rows). The engine of :class:`BustGame` and of the many
  games per call of ``compare --bust`` (:mod:`ghostbusters.game.bust_batch`).
- :class:`BustGame` -- one game: the batch of one, with its inference module.

Every step is fed to the inference module as :class:`~ghostbusters.evidence.Evidence`: a time
step is :meth:`~ghostbusters.evidence.Evidence.passage` (nothing is ruled out: there is no
Pacman), a probe is :meth:`~ghostbusters.evidence.Evidence.probe` (the ghost may sit on the
probed cell -- that is what a red reading says) and a bust is
:meth:`~ghostbusters.evidence.Evidence.busted`: the busted ghosts are captured and no ghost
still alive is on that cell, so a miss is evidence too. Any registered module works here.

How a step is drawn
-------------------
Game ``b`` draws from its own world stream (:func:`~ghostbusters.game.rules.streams`): the
ghosts' starts (``integers``), then per time step one uniform per living ghost in ghost order
for its move, and per probe one per living ghost for its reading, made a move or a reading by
the model's own draw (``GhostModel.sample_with``, ``Sensor.sample_with``), the numbers
straight from each game's generator (:class:`~ghostbusters.game.draws.GameUniforms`).
"""

from __future__ import annotations

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import NO_READING, BustTurns, Evidence
from ghostbusters.game.draws import GameUniforms
from ghostbusters.game.planners import model_groups
from ghostbusters.game.rules import streams
from ghostbusters.inference.base import InferenceModule
from ghostbusters.world import World

READING_COST = 1
WRONG_BUST_COST = 10
#: How many recent probes are kept for display.
SHOWN_PROBES = 6


class Busts:
    """``B`` bust games: their state as arrays, and the rules over any of their rows.

    Attributes (row ``b`` is game ``b``)
    ----------
    ghosts : (B, G) each ghost's true cell, ``-1`` once busted. Never shown to the player.
    turn, score, readings_taken, wrong_busts : (B,) the time steps, the score, the probes
        and the missed busts so far.
    readings : (B, G) the latest readings, :data:`~ghostbusters.evidence.NO_READING` for a
        ghost never read or busted.
    """

    def __init__(self, world: World, size: int = 1) -> None:
        b, g = int(size), world.num_ghosts
        self.world, self.board, self.sensor, self.size = world, world.board, world.sensor, b
        self.uniforms = GameUniforms(b)
        self._groups = [(m, rows, m.uses_context) for m, rows in model_groups(world.ghost_models)]
        self.ghosts = np.full((b, g), -1, dtype=np.int64)
        self.turn = np.zeros(b, dtype=np.int64)
        self.score = np.zeros(b, dtype=np.int64)
        self.readings_taken = np.zeros(b, dtype=np.int64)
        self.wrong_busts = np.zeros(b, dtype=np.int64)
        self.readings = np.full((b, g), NO_READING, dtype=np.int64)

    @property
    def won(self) -> np.ndarray:
        """(B,) every ghost busted."""
        won: np.ndarray = np.asarray((self.ghosts < 0).all(axis=1))
        return won

    def start(self, rows: np.ndarray, generators: list[np.random.Generator]) -> None:
        """New games in ``rows``, each drawing from its generator (its world stream): the
        ghosts' starts, uniform over the cells. (Their first time step is the caller's, after
        its inference has started: :meth:`time_step`.)"""
        g = self.ghosts.shape[1]
        for b, rng in zip(rows.tolist(), generators):
            self.ghosts[b] = rng.integers(self.board.n, size=g)
            self.uniforms.restart(b, rng)
        for counter in (self.turn, self.score, self.readings_taken, self.wrong_busts):
            counter[rows] = 0
        self.readings[rows] = NO_READING

    def _captured(self, rows: np.ndarray) -> np.ndarray:
        captured: np.ndarray = self.ghosts[rows] < 0
        return captured

    def time_step(self, rows: np.ndarray) -> BustTurns:
        """One time step of the games ``rows``: every living ghost moves by its model, given
        where every ghost was."""
        before = self.ghosts[rows]
        alive = before >= 0
        u = np.zeros(before.shape)
        for i, (b, count) in enumerate(zip(rows.tolist(), alive.sum(axis=1).tolist())):
            if count:  # the game's living ghosts' numbers, in ghost order
                u[i, alive[i]] = self.uniforms.next(b, count)
        after = before.copy()
        for model, cols, context in self._groups:
            live = alive[:, cols]
            if not context:  # the model's draw of each living ghost, every game at once
                moved = after[:, cols]
                moved[live] = model.sample_with(self.board, before[:, cols][live], u[:, cols][live])
                after[:, cols] = moved
                continue
            for i in np.flatnonzero(live.any(axis=1)).tolist():  # each ghost sees the others
                ghosts = cols[live[i]]
                others = np.stack([np.delete(before[i], k) for k in ghosts.tolist()])
                after[i, ghosts] = model.sample_with(self.board, before[i, ghosts], u[i, ghosts],
                                                     None, others)
        self.ghosts[rows] = after
        self.turn[rows] += 1
        return BustTurns(self.board, self.sensor, self.turn[rows], ~alive)

    def read(self, rows: np.ndarray, cells: np.ndarray) -> BustTurns:
        """The probes' readings of the games ``rows`` at ``cells`` (after their time step): one
        per living ghost; each costs a point."""
        ghosts = self.ghosts[rows]
        alive = ghosts >= 0
        readings = np.full(ghosts.shape, NO_READING, dtype=np.int64)
        for i, (b, cell) in enumerate(zip(rows.tolist(), cells.tolist())):
            living = alive[i]
            count = int(np.count_nonzero(living))
            readings[i, living] = self.sensor.sample_with(self.board, ghosts[i, living], cell,
                                                          self.uniforms.next(b, count))
        self.readings[rows] = readings
        self.score[rows] -= READING_COST
        self.readings_taken[rows] += 1
        return BustTurns(self.board, self.sensor, self.turn[rows], ~alive, readings,
                         sensed_at=cells)

    def bust(self, rows: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, BustTurns]:
        """Bust ``cells`` in the games ``rows``: the ghosts there are caught, a miss costs
        :data:`WRONG_BUST_COST`. Returns which games hit, and the step's evidence."""
        ghosts = self.ghosts[rows]
        hit = ghosts == cells[:, None]
        ghosts[hit] = -1
        self.ghosts[rows] = ghosts
        readings = self.readings[rows]
        readings[hit] = NO_READING
        self.readings[rows] = readings
        caught = hit.any(axis=1)
        missed = rows[~caught]
        self.score[missed] -= WRONG_BUST_COST
        self.wrong_busts[missed] += 1
        return caught, BustTurns(self.board, self.sensor, self.turn[rows], ghosts < 0,
                                 busted_at=cells)


_ONE = np.zeros(1, dtype=np.int64)  # the one game's row


class BustGame:
    """One game of bust mode (see the module docstring): the batch of one, with its module.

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
        self.busts = Busts(world, 1)
        self.busts.start(_ONE, [rng.world])
        self.ghosts: np.ndarray = self.busts.ghosts[0]  # the batch's row (its array is never replaced)
        self.readings: tuple[int | None, ...] = tuple(None for _ in self.ghost_models)
        self.probes: list[tuple[int, tuple[int | None, ...]]] = []
        self.evidence: Evidence | None = None
        inference.initialize(world, rng.inference)
        self._time_step()

    turn = property(lambda self: self.busts.turn.item(0))
    score = property(lambda self: self.busts.score.item(0))
    readings_taken = property(lambda self: self.busts.readings_taken.item(0))
    wrong_busts = property(lambda self: self.busts.wrong_busts.item(0))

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
        self.evidence = self.busts.time_step(_ONE).game(0)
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
        self.evidence = self.busts.read(_ONE, np.array([cell])).game(0)
        self.readings = tuple(self.evidence.reading_list())
        self.inference.observe(self.evidence)
        self.probes = (self.probes + [(cell, self.readings)])[-SHOWN_PROBES:]
        return self.readings

    def bust(self, cell: int) -> bool:
        """Bust ``cell``: True if a ghost was there (caught), else it costs the miss."""
        cell = self._check(cell)
        was = self.ghosts.copy()
        caught, turns = self.busts.bust(_ONE, np.array([cell]))
        if caught[0]:
            hit = was == cell
            self.readings = tuple(None if h else r for h, r in zip(hit.tolist(), self.readings))
        self.evidence = turns.game(0)
        self.inference.observe(self.evidence)
        return bool(caught[0])
