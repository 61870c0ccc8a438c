"""The rules of the hunt, written once, for a batch of games: ``B`` games at once, one game
being the batch of one.

Each turn Pacman moves (Stop, North, South, East or West; never into a wall), then every living
ghost moves by its model, all at once, given where every ghost was. A ghost that shares
Pacman's cell after either move is captured: +200 points, and it leaves the board. Each turn
costs 1 point. Pacman wins when every ghost is captured; after ``max_moves`` turns the game
ends. At the start of every turn (and of the game) Pacman gets one reading per ghost from the
sensor (none for a captured ghost); what that tells him is the turn's
:class:`~ghostbusters.evidence.Evidence` (the rules of evidence live there).

- :class:`Hunts` -- the state of ``B`` games as arrays and the one turn function over them
  (:meth:`Hunts.step`): the engine of :class:`Game` (and so of every game played one at a
  time), of the many games per call of ``ghostbusters run``, ``compare`` and ``compare
  --agents``, of ``Hunt-v0`` and of its native vector env.
- :class:`Game` -- one game: the batch of one, with its evidence.
- :func:`streams` -- a game's random streams from one seed, so a game is a function of its
  seed, and the ghosts' moves do not depend on how much randomness an inference module uses.

How a turn is drawn
-------------------
Game ``b`` draws from its own world stream: per turn one uniform per living ghost for its move
(model group by model group, in ghost order), then one per living ghost for its reading. A
uniform becomes a move or a reading through the model's own draw (``GhostModel.sample_with``,
``Sensor.sample_with``: the same draw their ``sample`` makes); a batch of many games may use
instead the back ends made for it once, when the batch is made -- the models' cumulative
tables searched by :class:`~ghostbusters.game.draws.RowSampler`, or the whole turn in one
compiled pass (:func:`ghostbusters.kernels.hunt_step`) -- each held bit for bit to the
models' draw by a test. Where the numbers come from (straight from each generator, or read
ahead into a block) is chosen once too (:mod:`ghostbusters.game.draws`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from ghostbusters import kernels
from ghostbusters.board import MANHATTAN_TABLE_CELLS
from ghostbusters.evidence import NO_READING, Evidence
from ghostbusters.game.draws import GameUniforms, RowSampler, UniformBuffer
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.world import DEFAULT_MAX_MOVES, World

CAPTURE_POINTS = 200
TURN_COST = 1
__all__ = ["CAPTURE_POINTS", "DEFAULT_MAX_MOVES", "TURN_COST", "Game", "Hunts", "Streams", "streams",
           "world_stream"]


@dataclass(frozen=True)
class Streams:
    """The independent random streams of one game, all from its seed."""

    world: np.random.Generator  # ghost moves and sensor readings
    agent: np.random.Generator
    inference: np.random.Generator
    extras: np.random.SeedSequence

    def extra(self, k: int) -> np.random.Generator:
        """Stream ``k`` for an extra module watching the same game (comparisons)."""
        seq = self.extras
        return np.random.default_rng(
            np.random.SeedSequence(seq.entropy, spawn_key=(*seq.spawn_key, k))
        )


def streams(seed: int | None) -> Streams:
    """The streams of a game: one ``SeedSequence`` from ``seed``, spawned per consumer."""
    world, agent, inference, extras = np.random.SeedSequence(seed).spawn(4)
    return Streams(
        world=np.random.default_rng(world),
        agent=np.random.default_rng(agent),
        inference=np.random.default_rng(inference),
        extras=extras,
    )


def world_stream(seed: int) -> np.random.Generator:
    """``streams(seed).world`` without making the game's other streams (a test holds them equal).

    :func:`streams` spawns the seed's ``SeedSequence`` into world, agent, inference and extras;
    child ``k`` is ``SeedSequence(seed, spawn_key=(k,))``.
    """
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0,)))


Uniforms = GameUniforms | UniformBuffer
_EVERY = slice(None)  # how a game's ghosts are indexed when every one is living
#: A row of G captured flags read as one unsigned integer (numpy's True is the byte 1): every
#: ghost captured is 0x01 in every byte. One comparison over the batch, where G column
#: operations on a (B, G) array step through it with a stride.
_ROW_WORDS = {g: (word, word(int("01" * g, 16)))
              for g, word in ((1, np.uint8), (2, np.uint16), (4, np.uint32), (8, np.uint64))}


class Hunts:
    """``B`` games of the hunt: their state as arrays, and the turn rules over them.

    Parameters
    ----------
    world : the world every game is played in.
    size : ``B``, the number of games.
    uniforms : where each game's numbers come from (default: straight from each game's
        generator, :class:`~ghostbusters.game.draws.GameUniforms`). A
        :class:`~ghostbusters.game.draws.UniformBuffer` (many games) also chooses the batch
        back ends: the models' cumulative tables searched for many games at once, and with
        the compiled kernels and one cell-only model the whole turn in one compiled pass.
    no_reading : the reading stored for a captured ghost (the evidence's ``NO_READING``;
        the vector env's observation code).

    Attributes (row ``b`` is game ``b``)
    ----------
    pacman : (B,) Pacman's cell.
    ghosts : (B, G) each ghost's true cell, ``-1`` once captured. Never shown to the agent.
    score, turn : (B,) the score so far and the number of moves made; ``gained`` (B,) the
        score each game made in the last turn.
    readings : (B, G) the latest readings.
    caught_by_pacman, caught_by_ghosts : (B, G) bool, the ghosts captured in the last turn by
        Pacman's move and by the ghosts' own move; ``any_caught`` whether there was any.
    """

    def __init__(self, world: World, size: int = 1, uniforms: Uniforms | None = None,
                 no_reading: int = NO_READING) -> None:
        b, g = int(size), world.num_ghosts
        self.size = b
        self.uniforms: Uniforms = GameUniforms(b) if uniforms is None else uniforms
        self.no_reading = int(no_reading)
        self.board = board = world.board
        self._neighbours = board.neighbours
        self._moves_flat = board.neighbours.reshape(-1)  # cell * 5 + move
        self._starts = np.array(board.ghost_starts[:g], dtype=np.int64)
        self.pacman = np.full(b, board.pacman_start, dtype=np.int64)
        self.ghosts = np.tile(self._starts, (b, 1))
        # The turn and the score as of ``_pending`` turns ago: the numpy turn adds the turns'
        # cost when they are read (one game reads them as numbers: no array op a turn).
        self._score = np.zeros(b, dtype=np.int64)
        self._turn = np.zeros(b, dtype=np.int64)
        self._pending = 0
        self.gained = np.zeros(b, dtype=np.int64)  # the score each game made in the last turn
        self._turn_cost = np.full(b, -TURN_COST, dtype=np.int64)
        self._turn_cost.flags.writeable = False  # ``gained`` of a turn without a capture
        self.readings = np.full((b, g), self.no_reading, dtype=np.int64)
        self.caught_by_pacman = np.zeros((b, g), dtype=bool)
        self.caught_by_ghosts = np.zeros((b, g), dtype=bool)
        self.any_caught = False  # any capture in the last turn
        self._living_groups: list[list[tuple[GhostModel, slice | np.ndarray, np.ndarray]]] | None
        self._living_groups = None
        self._living_ghosts: list[tuple[slice | np.ndarray, int]] = []
        self.use(world)

    @property
    def num_ghosts(self) -> int:
        return int(self.ghosts.shape[1])

    @property
    def turn(self) -> np.ndarray:
        """(B,) the number of moves each game has made."""
        self._settle()
        return self._turn

    @property
    def score(self) -> np.ndarray:
        """(B,) each game's score so far."""
        self._settle()
        return self._score

    def counters(self, b: int) -> tuple[int, int]:
        """Game ``b``'s turn and score as Python numbers (read without an array op)."""
        p = self._pending
        return self._turn.item(b) + p, self._score.item(b) - TURN_COST * p

    def _settle(self) -> None:
        """Add the turns made since the counters were last brought up to date."""
        p = self._pending
        if p:
            self._pending = 0
            self._turn += p
            self._score -= TURN_COST * p

    def use(self, world: World) -> None:
        """Play in ``world`` (the same board and ghosts) from the next turn on: the models,
        the sensor and their tables, and the back ends chosen for them."""
        if world.board is not self.board or world.num_ghosts != self.ghosts.shape[1]:
            raise ValueError("a batch keeps its board and its number of ghosts")
        self.world = world
        self.max_moves = world.max_moves
        groups: dict[int, tuple[GhostModel, list[int]]] = {}
        for k, model in enumerate(world.ghost_models):
            groups.setdefault(id(model), (model, []))[1].append(k)
        # The ghosts' moves are drawn model group by model group: the order of the uniforms.
        self._groups = [(model, np.array(rows)) for model, rows in groups.values()]
        self._draw_order = np.concatenate([rows for _, rows in self._groups])
        self._one_group = len(self._groups) == 1
        self._living_groups = None
        board, sensor = self.board, world.sensor
        self._batched = isinstance(self.uniforms, UniformBuffer)
        self._movers: dict[int, tuple[RowSampler, np.ndarray]] = {}
        self._readers: RowSampler | None = None
        self._compiled: tuple[np.ndarray, ...] | None = None
        if not self._batched:
            return
        # Batch back ends of the models' draws, built once (bit for bit their draws, tested).
        self._xy = board.xy.astype(np.int64)
        self._manhattan = None
        if board.n <= MANHATTAN_TABLE_CELLS:  # the board's own table, read flat
            self._manhattan = board.manhattan_table().reshape(-1)
        self._readers = RowSampler(sensor._cdf(board))
        self._movers = {id(m): (RowSampler(m.table(board).cdf), m.table(board).succ.reshape(-1))
                        for m, _ in self._groups if not m.uses_context}
        model = self._groups[0][0]
        if kernels.ENABLED and self._one_group and not model.uses_context:
            table = model.table(board)
            self._compiled = (np.ascontiguousarray(table.cdf), np.ascontiguousarray(table.succ),
                              self._readers.cdf)

    # -- starting games ----------------------------------------------------------------------

    def start(self, rows: np.ndarray, generators: list[np.random.Generator]) -> None:
        """New games in ``rows``, each drawing from its generator (its world stream); their
        first readings are taken."""
        for b, rng in zip(rows.tolist(), generators):
            self.uniforms.restart(b, rng)
        self.pacman[rows] = self.board.pacman_start
        self.ghosts[rows] = self._starts
        self._settle()
        self._turn[rows] = 0
        self._score[rows] = 0
        self._living_groups = None
        self.caught_by_pacman[rows] = False
        self.caught_by_ghosts[rows] = False
        self._sense(rows)

    # -- the turn ----------------------------------------------------------------------------

    def step(self, moves: np.ndarray | int, legal: bool = False) -> None:
        """One turn of every game with Pacman's ``moves`` (B,) (a move into a wall is Stop;
        ``legal``: the caller has checked that none is)."""
        if self._compiled is not None:
            self._compiled_turn(np.asarray(moves))
            return
        if legal and self.size == 1 and isinstance(moves, int):  # one game's move: numbers
            self.pacman[0] = self._moves_flat.item(self.pacman.item(0) * 5 + moves)
        else:
            target = self._moves_flat.take(self.pacman * 5 + moves)
            self.pacman = target if legal else np.where(target >= 0, target, self.pacman)
        self._pending += 1  # the turn and its cost (``_settle``); captures score at once
        self.gained = self._turn_cost  # read-only: a capture makes a new array
        self.any_caught = False
        # Pacman's cell against each game's row of ghosts (one game: a number, no broadcast).
        at = self.pacman.item(0) if self.size == 1 else self.pacman[:, None]
        self.caught_by_pacman = self._capture(at)
        self._move_ghosts()
        self.caught_by_ghosts = self._capture(at)
        self._sense()

    @property
    def won(self) -> np.ndarray:
        """(B,) every ghost captured."""
        dead = self.ghosts < 0
        read = _ROW_WORDS.get(dead.shape[1])
        if read is not None and dead.flags.c_contiguous:
            won: np.ndarray = dead.view(read[0]).reshape(-1) == read[1]
            return won
        won = dead[:, 0].copy()
        for k in range(1, dead.shape[1]):  # a few ghosts: cheaper than a reduction
            won &= dead[:, k]
        return won

    @property
    def over(self) -> np.ndarray:
        """(B,) won, or out of moves."""
        over: np.ndarray = self.won | (self.turn >= self.max_moves)
        return over

    def _capture(self, pacman: np.ndarray | int) -> np.ndarray:
        """Catch the ghosts on Pacman's cell (``pacman``: (B, 1), or one game's cell); a
        captured ghost, -1, is never hit."""
        hit: np.ndarray = self.ghosts == pacman
        if np.count_nonzero(hit):
            self.ghosts[hit] = -1
            points = CAPTURE_POINTS * hit.sum(axis=1)
            self.gained = self.gained + points
            self._score += points
            self.any_caught = True
            self._living_groups = None
        return hit

    def _move_ghosts(self) -> None:
        before = self.ghosts.copy()
        if not self._batched:
            self._move_game_by_game(before)
            return
        alive = before >= 0
        buffer = self.uniforms
        assert isinstance(buffer, UniformBuffer)  # the batch back ends read ahead
        if self._one_group:
            u = buffer.take(alive)
        else:
            u = np.empty(alive.shape)
            u[:, self._draw_order] = buffer.take(alive[:, self._draw_order])
        for model, rows in self._groups:
            mover = self._movers.get(id(model))
            if mover is None:  # a context-dependent model: its own draw, game by game
                for b in np.flatnonzero(alive[:, rows].any(axis=1)).tolist():
                    living = rows[alive[b, rows]]
                    self.ghosts[b, living] = self._draw_moves(model, before[b], living, living,
                                                              u[b, living], self.pacman.item(b))
                continue
            sampler, succ = mover  # the batch back end: every game at once
            living = alive if self._one_group else alive[:, rows]
            cells = np.maximum(before if self._one_group else before[:, rows], 0)
            moves = sampler.draw(cells, u if self._one_group else u[:, rows])
            self.ghosts[:, rows] = np.where(living, succ[cells * 5 + moves], -1)

    def _move_game_by_game(self, before: np.ndarray) -> None:
        """The models' own draws, a game at a time, numbers straight from its generator."""
        generators = cast(GameUniforms, self.uniforms).generators  # (not the batch's buffer)
        living_groups = self._living_groups or self._living()
        for b, groups in enumerate(living_groups):
            pacman, rng = self.pacman.item(b), generators[b]
            for model, at, living in groups:
                self.ghosts[b, at] = self._draw_moves(model, before[b], at, living,
                                                      rng.random(living.size), pacman)

    def _living(self) -> list[list[tuple[GhostModel, slice | np.ndarray, np.ndarray]]]:
        """Per game, per model group, the living ghosts (kept until the next capture): how to
        index them (a slice when they are every ghost) and their indices."""
        if self._living_groups is None:
            alive = self.ghosts >= 0
            g = self.ghosts.shape[1]

            def at(rows: np.ndarray) -> slice | np.ndarray:
                return _EVERY if rows.size == g else rows

            self._living_groups = [
                [(model, at(rows[alive[b, rows]]), rows[alive[b, rows]])
                 for model, rows in self._groups if alive[b, rows].any()]
                for b in range(self.size)]
            self._living_ghosts = [(at(np.flatnonzero(alive[b])), int(alive[b].sum()))
                                   for b in range(self.size)]
        return self._living_groups

    def _draw_moves(self, model: GhostModel, before: np.ndarray, at: slice | np.ndarray,
                    living: np.ndarray, u: np.ndarray, pacman: int) -> np.ndarray:
        """A game's ``living`` ghosts (indexed by ``at``) of one model moved by its draw, from
        ``before`` (the game's ghosts), with Pacman on ``pacman``."""
        others = None
        if model.uses_context:
            # Each ghost sees where every other ghost was before this move.
            others = np.stack([np.delete(before, k) for k in living])
        return model.sample_with(self.board, before if at is _EVERY else before[at], u, pacman,
                                 others)

    def _sense(self, rows: np.ndarray | None = None) -> None:
        """New readings of the living ghosts of the games ``rows`` (default all), taken on
        Pacman's cell; a captured ghost gets ``no_reading``."""
        ghosts = self.ghosts if rows is None else self.ghosts[rows]
        pacman = self.pacman if rows is None else self.pacman[rows]
        if self._batched:  # the batch back end: every game at once
            alive = ghosts >= 0
            buffer = self.uniforms
            assert isinstance(buffer, UniformBuffer) and self._readers is not None
            u = buffer.take(alive, rows)
            cells = np.maximum(ghosts, 0)
            if self._manhattan is not None:
                dist = self._manhattan[(pacman * self.board.n)[:, None] + cells]
            else:
                dist = np.abs(self._xy[cells] - self._xy[pacman][:, None, :]).sum(axis=-1)
            readings = np.where(alive, self._readers.draw(dist, u), self.no_reading)
        else:  # the sensor's own draw, a game at a time
            generators = cast(GameUniforms, self.uniforms).generators
            sensor = self.world.sensor
            if self._living_groups is None:
                self._living()
            if self.size == 1 and self._living_ghosts[0][0] is _EVERY:  # one game, all living
                self.readings = sensor.sample_with(self.board, ghosts[0], pacman.item(0),
                                                   generators[0].random(int(ghosts.shape[1])))[None]
                return
            readings = np.empty(ghosts.shape, dtype=np.int64)
            games = range(ghosts.shape[0]) if rows is None else rows.tolist()
            for i, b in enumerate(games):
                at, count = self._living_ghosts[b]
                if count < ghosts.shape[1]:
                    readings[i] = self.no_reading
                if count:
                    readings[i, at] = sensor.sample_with(self.board, ghosts[i, at],
                                                         pacman.item(i), generators[b].random(count))
        if rows is None:
            self.readings = readings
        else:
            self.readings[rows] = readings

    def _compiled_turn(self, moves: np.ndarray) -> None:  # moves: (B,), or () for all games
        """The same turn by :func:`kernels.hunt_step` (one cell-only model): one pass per game."""
        buf = self.uniforms
        assert isinstance(buf, UniformBuffer) and self._readers is not None
        assert self._compiled is not None
        buf.ensure(2 * self.num_ghosts)  # the turn reads up to 2 G numbers a game
        move_cdf, succ, sensor_cdf = self._compiled
        if moves.shape != self.pacman.shape or moves.dtype != np.int64:
            moves = np.ascontiguousarray(np.broadcast_to(moves, self.pacman.shape), dtype=np.int64)
        if not self.gained.flags.writeable:  # the kernel writes each game's score change
            self.gained = self.gained.copy()
        self._settle()  # the kernel adds each turn to the counters itself
        caught = kernels.hunt_step(self.pacman, self.ghosts, moves,
                          self._neighbours, buf.buffer, buf.cursor, move_cdf, succ, sensor_cdf,
                          self._readers.lo, self._xy, self.no_reading, self.readings, self._turn,
                          self._score, self.gained, self.caught_by_pacman, self.caught_by_ghosts,
                          CAPTURE_POINTS, TURN_COST)
        self.any_caught = caught > 0


class Game:
    """One game: the batch of one (:class:`Hunts`), with its evidence.

    Attributes
    ----------
    world : the world (board, ghost models, sensor, length).
    pacman : Pacman's cell.
    ghosts : (G,) each ghost's true cell, ``-1`` once captured. Never shown to the agent.
    score, turn : the score so far and the number of moves made.
    evidence : the latest :class:`~ghostbusters.evidence.Evidence` (what Pacman knows now).
    """

    def __init__(self, world: World, rng: np.random.Generator) -> None:
        self.rng = rng
        self.hunts = Hunts(world, 1)
        self.hunts.start(np.zeros(1, dtype=np.int64), [rng])
        self._neighbours = world.board.neighbours
        self._max_moves = world.max_moves
        self._ghosts = self.hunts.ghosts[0]  # the batch's row (its array is never replaced)
        self._nobody = np.zeros(world.num_ghosts, dtype=bool)
        self._nobody.setflags(write=False)  # the evidence's captured mask until a capture
        self._captured = self._nobody
        self._living = world.num_ghosts
        self._read_state()
        self.evidence = self._evidence()

    def _read_state(self) -> None:
        """Pacman's cell, the turn and the score as Python numbers, read once a turn from the
        batch (the callers read them many times)."""
        h = self.hunts
        self.pacman = h.pacman.item(0)
        self.turn, self.score = h.counters(0)

    def change_world(self, world: World) -> None:
        """From the next turn on, play in ``world`` (the same board and ghosts): the ghosts move
        by its models and are read by its sensor (the display's live teaching controls)."""
        try:
            self.hunts.use(world)
        except ValueError:
            raise ValueError("change_world keeps the board and the number of ghosts") from None
        self._max_moves = world.max_moves

    world = property(lambda self: self.hunts.world)
    board = property(lambda self: self.hunts.board)
    ghost_models = property(lambda self: self.hunts.world.ghost_models)
    sensor = property(lambda self: self.hunts.world.sensor)
    max_moves = property(lambda self: self.hunts.max_moves)
    ghosts = property(lambda self: self._ghosts)

    @property
    def num_ghosts(self) -> int:
        return self.hunts.num_ghosts

    @property
    def captured(self) -> np.ndarray:
        captured: np.ndarray = self._ghosts < 0
        return captured

    @property
    def won(self) -> bool:
        return self._living == 0

    @property
    def over(self) -> bool:
        return self._living == 0 or self.turn >= self._max_moves

    def _evidence(self) -> Evidence:
        """The turn's evidence: the batch's readings (a new array every turn) and the captured
        mask, as they are (read-only, never written again: the guard seals a plug-in's copy)."""
        h = self.hunts
        readings = h.readings[0]
        readings.setflags(write=False)
        any_captured = self._captured is not self._nobody
        return Evidence.hunt(self.board, h.world.sensor, self.turn, self.pacman,
                             readings, self._captured, any_captured=any_captured, sealed=False)

    def step(self, move: int) -> list[int]:
        """Play one turn with Pacman's ``move``; returns the ghosts captured in it.

        Raises ``ValueError`` for an illegal move or a game that is over.
        """
        if self.over:
            raise ValueError("the game is over")
        if not (0 <= move < 5 and self._neighbours.item(self.pacman, move) >= 0):
            raise ValueError(f"illegal move {move} from cell {self.pacman}")
        h = self.hunts
        h.step(move, legal=True)  # one game: the move broadcasts over the batch of one
        self._read_state()
        caught: list[int] = []
        if h.any_caught:  # kept between captures: the captured mask the evidence shares
            caught = (np.flatnonzero(h.caught_by_pacman[0]).tolist()
                      + np.flatnonzero(h.caught_by_ghosts[0]).tolist())
            self._captured = h.ghosts[0] < 0
            self._captured.setflags(write=False)
            self._living -= len(caught)
        self.evidence = self._evidence()
        return caught
