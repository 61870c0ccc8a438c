"""Hunters that plan in belief space: they weigh every cell a ghost may be on, and where it goes.

The map of this module
----------------------
- :func:`pursuit_costs` -- ``(..., G, 5)``: for each ghost and each of Pacman's five moves,
  the expected number of moves to catch it, averaged over its belief through the solved
  pursuit game (:mod:`ghostbusters.game.pursuit`). This is QMDP: the value of a move as if
  the ghost's cell were revealed right after it.
- :func:`lookahead_costs` -- ``(..., G, 5)``: the expected maze distance from each move's cell
  to the ghost, under its belief pushed ``horizon`` steps ahead through the ghost's motion
  model (:meth:`~ghostbusters.models.ghosts.Transition.elapse`); works on boards of any size.
- :func:`information_gain` -- ``(..., G, 5)``: what the next reading on each move's cell is
  expected to tell about each ghost (mutual information, nats).
- :func:`predict`, :func:`tour_costs` -- beliefs pushed ahead, and the cost of catching every
  ghost in the best order (used by ``tour=1``); :func:`point_predictions` and
  :class:`PointPredictions` -- the pushes of point masses (the clairvoyant's beliefs), a table
  built once per board and model.
- :class:`PlannerAgent` (``planner``, the default planner) and :class:`LookaheadAgent`
  (``lookahead``).

Both planners read the ghosts' motion from the same model objects the game samples from
(``GhostModel.table(board)``), the sensor's own table, and distances from the board; neither
has dynamics of its own. A turn costs a few matrix products of the five candidate cells' rows
with the ``(G, n)`` beliefs (0.3 ms on bigHunt).

One game or a batch
-------------------
Every function takes one game or a batch of them on leading axes, and the agents move a batch
at once (:meth:`PlannerAgent.plan_batch`; one game is its batch of one). A game's numbers do
not depend on the batch: numpy's ``matmul`` hands BLAS a stack one game's matrix product at a
time, with that game's shapes and strides (``(G, n) @ (n, 5)`` as for one game); the pushes
are row by row; a sum over ghosts runs in ghost order, as one game's does; and a tour's legs
are one dot product a game (``vecdot``, the kernel of a one-game ``@``). The tests play each
game alone and in batches, move for move.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from ghostbusters.board import MANHATTAN_TABLE_CELLS, Board
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import Evidence
from ghostbusters.game.agents import Agent
from ghostbusters.game.pursuit import PURSUIT_LIMIT, UNREACHABLE, Pursuit, candidate_cells, pursuit
from ghostbusters.models.ghosts import GhostModel, Transition
from ghostbusters.world import World

#: How far ahead the beliefs are pushed to cost the later legs of a tour (moves).
PREDICTION_HORIZON = 48
#: Up to this many living ghosts, every order of catching them is costed.
ORDERS_LIMIT = 4
#: The most memory a table of point masses' predictions (:func:`point_predictions`) takes:
#: bigHunt's is 38 MB.
POINT_TABLE_BYTES = 64 * 1024 * 1024
#: The weight of the other ghosts' costs when two moves are equally good for the target.
TIE_BREAK = 1e-6


def model_groups(ghost_models: Sequence[GhostModel]) -> list[tuple[GhostModel, np.ndarray]]:
    """The ghosts grouped by model object: ``(model, ghost indices)`` (usually one group)."""
    groups: dict[int, tuple[GhostModel, list[int]]] = {}
    for g, model in enumerate(ghost_models):
        groups.setdefault(id(model), (model, []))[1].append(g)
    return [(m, np.array(rows)) for m, rows in groups.values()]


def pursuit_costs(tables: Sequence[tuple[Pursuit, np.ndarray]], cells: np.ndarray,
                  beliefs: np.ndarray) -> np.ndarray:
    """(..., G, 5) ``1 + sum_x b_g(x) after_move[cells[..., m], x]`` for one game (``cells``
    (5,), ``beliefs`` (G, n)) or a batch (leading axes); rows of captured ghosts: 1.

    Each game's product is the one-game ``(G', n) @ (n, 5)`` of its own rows: numpy's matmul
    hands a stack to BLAS one matrix at a time, with the same shapes and strides, so a game's
    numbers do not depend on the batch."""
    if len(tables) == 1:  # every ghost moves by one model: no rows to pick
        one: np.ndarray = 1.0 + np.ascontiguousarray(beliefs) @ tables[0][0].after_move[
            cells].swapaxes(-1, -2)
        return one
    costs = np.zeros((*beliefs.shape[:-1], cells.shape[-1]))
    for table, rows in tables:
        costs[..., rows, :] = 1.0 + beliefs[..., rows, :] @ table.after_move[cells].swapaxes(
            -1, -2)
    return costs


def lookahead_costs(board: Board, tables: Sequence[tuple[Transition, np.ndarray]],
                    cells: np.ndarray, beliefs: np.ndarray, horizon: int) -> np.ndarray:
    """(..., G, 5) expected maze distance from ``cells[..., m]`` to each ghost ``horizon``
    steps ahead, for one game or a batch (as :func:`pursuit_costs`)."""
    ahead = np.array(beliefs, dtype=np.float64)
    for table, rows in tables:
        for _ in range(horizon):
            if len(tables) == 1:  # a step is row by row: the same numbers as by rows
                ahead = table.elapse(ahead)
            else:
                ahead[..., rows, :] = table.elapse(ahead[..., rows, :])
    maze = board.maze_rows(cells.ravel()).reshape(*cells.shape, board.n).astype(np.float64)
    maze[maze < 0] = UNREACHABLE  # -1 across regions
    costs: np.ndarray = ahead @ maze.swapaxes(-1, -2)
    return costs


def predict(tables: Sequence[tuple[Transition, np.ndarray]], beliefs: np.ndarray,
            horizon: int) -> np.ndarray:
    """(horizon + 1, G, ..., n): each ghost's belief (``beliefs`` (G, ..., n)) pushed
    ``0..horizon`` steps by its model."""
    out = np.empty((horizon + 1, *beliefs.shape))
    out[0] = beliefs
    for t in range(1, horizon + 1):
        for table, rows in tables:
            out[t, rows] = table.elapse(out[t - 1, rows])
    return out


def point_predictions(board: Board, model: GhostModel, horizon: int) -> np.ndarray | None:
    """(horizon + 1, n, n): row ``x`` of ``[t]`` is a ghost seen on ``x`` pushed ``t`` steps by
    ``model`` -- :func:`predict` of that point mass, the same numbers (a step is row by row),
    kept in the board's tables; ``None`` when it would take more than
    :data:`POINT_TABLE_BYTES`."""
    n = board.n
    if (horizon + 1) * n * n * 8 > POINT_TABLE_BYTES:
        return None
    return board.tables.get(model.table_key(f"point-predictions-{horizon}"), lambda: predict(
        [(model.table(board), np.arange(n))], np.eye(n), horizon))


class PointPredictions:
    """``predicted[step, games, ghost]`` of point masses on ``cells`` (R, G), read from each
    model's :func:`point_predictions` (``tables``: (table, ghost rows) per model) -- what
    :func:`tour_costs` reads of :func:`predict`'s array, without pushing anything."""

    def __init__(self, tables: Sequence[tuple[np.ndarray, np.ndarray]], cells: np.ndarray) -> None:
        self.tables, self.cells = [t for t, _ in tables], cells
        self.shape = tables[0][0].shape[:1]
        self.owner = np.zeros(cells.shape[1], dtype=np.intp)
        for i, (_, rows) in enumerate(tables):
            self.owner[rows] = i

    def __getitem__(self, key: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
        step, games, ghost = key
        cell = self.cells[games, ghost]
        if len(self.tables) == 1:
            one: np.ndarray = self.tables[0][step, cell]
            return one
        out = np.empty((step.size, self.tables[0].shape[-1]))
        for i, table in enumerate(self.tables):
            mine = self.owner[ghost] == i
            out[mine] = table[step[mine], cell[mine]]
        return out


def tour_costs(first: np.ndarray, living: np.ndarray, predicted: np.ndarray | PointPredictions,
               values: Sequence[np.ndarray]) -> np.ndarray:
    """(R, G) for each of ``R`` games, the expected moves to catch every living ghost when
    ghost ``g`` is caught first (``inf`` for captured ghosts), over the best order of the
    others.

    ``first`` (R, G) is the expected cost of catching each ghost first, ``living`` (R, G)
    which ghosts are left. Each order of a game's living ghosts (every order up to
    :data:`ORDERS_LIMIT` ghosts; beyond, a nearest-next chain from each first ghost) goes on
    leg by leg: after ``t`` moves Pacman stands on the likeliest cell of the ghost he has
    just caught, by ``predicted[t]`` ((T + 1, R, G, n): the beliefs pushed ``t`` steps,
    :func:`predict`, or :class:`PointPredictions` for point masses), and the next ghost costs
    its expected pursuit value ``values[g]`` (n, n) from there under its predicted belief.
    The games go together, as many as have the same number of living ghosts; each leg is the
    one-game sum (one dot product a game).
    """
    count, g_all = first.shape
    last = predicted.shape[0] - 1
    best = np.full((count, g_all), np.inf)
    # The distinct value tables (one per ghost model) and the table of each ghost.
    tables: list[np.ndarray] = []
    owner = np.empty(g_all, dtype=np.intp)
    for g, table in enumerate(values):
        known = next((i for i, t in enumerate(tables) if t is table), None)
        if known is None:
            tables.append(table)
            known = len(tables) - 1
        owner[g] = known

    def at(games: np.ndarray, ghost: np.ndarray, total: np.ndarray) -> np.ndarray:
        """(k, n) the predicted beliefs of ``ghost`` after ``total`` moves (rounded, half to
        even as ``round`` does; the last prediction beyond)."""
        step = np.minimum(np.rint(total), last).astype(np.intp)
        out: np.ndarray = predicted[step, games, ghost]
        return out

    def leg(games: np.ndarray, ghost: np.ndarray, total: np.ndarray,
            here: np.ndarray) -> np.ndarray:
        """(k,) the expected moves to catch ``ghost`` from ``here`` after ``total`` moves."""
        if len(tables) == 1:
            rows = tables[0][here]
        else:
            rows = np.empty((games.size, values[0].shape[1]))
            for i, table in enumerate(tables):
                mine = owner[ghost] == i
                rows[mine] = table[here[mine]]
        cost: np.ndarray = np.vecdot(at(games, ghost, total), rows)
        return cost

    def where(games: np.ndarray, ghost: np.ndarray, total: np.ndarray) -> np.ndarray:
        cell: np.ndarray = np.argmax(at(games, ghost, total), axis=-1)
        return cell

    def settle(games: np.ndarray, lead: np.ndarray, total: np.ndarray) -> None:
        best[games, lead] = np.minimum(best[games, lead], total)

    def orders(games: np.ndarray, alive: np.ndarray, lead: np.ndarray, left: list[int],
               total: np.ndarray, caught: np.ndarray) -> None:
        """Every order of the ghosts ``alive[:, left]`` after those caught so far."""
        if not left:
            settle(games, lead, total)
            return
        here = where(games, caught, total)
        for j in left:
            ghost = alive[:, j]
            orders(games, alive, lead, [i for i in left if i != j],
                   total + leg(games, ghost, total, here), ghost)

    counts = living.sum(axis=1)
    for size in np.unique(counts[counts > 0]).tolist():
        games = np.flatnonzero(counts == size)
        alive = np.nonzero(living[games])[1].reshape(games.size, size)  # ascending, per game
        for j in range(size):
            lead = alive[:, j]
            total = first[games, lead]
            rest = [i for i in range(size) if i != j]
            if size <= ORDERS_LIMIT:
                orders(games, alive, lead, rest, total, lead)
                continue
            left, caught = alive[:, rest], lead  # past the first ghost: the nearest next
            span = np.arange(games.size)
            while left.shape[1]:
                here = where(games, caught, total)
                costs = np.stack([leg(games, left[:, i], total, here)
                                  for i in range(left.shape[1])], axis=1)
                pick = np.argmin(costs, axis=1)  # the first of equals, as a list's argmin
                total = total + costs[span, pick]
                caught = left[span, pick]
                left = left[np.arange(left.shape[1]) != pick[:, None]].reshape(games.size, -1)
            settle(games, lead, total)
    return best


def reading_entropy(sensor_table: np.ndarray) -> np.ndarray:
    """(D + 1,) ``H(reading | d)`` in nats for each distance ``d`` of a sensor table."""
    with np.errstate(divide="ignore", invalid="ignore"):
        entropy: np.ndarray = -np.where(sensor_table > 0, sensor_table * np.log(sensor_table),
                                        0.0).sum(axis=1)
        return entropy


def information_gain(board: Board, sensor_table: np.ndarray, entropy_by_distance: np.ndarray,
                     cells: np.ndarray, beliefs: np.ndarray) -> np.ndarray:
    """(..., G, 5) the mutual information (nats) between ghost ``g``'s cell and the reading
    Pacman gets next turn on ``cells[..., m]``, with the beliefs ``(..., G, n)`` as they will
    be then: ``H(reading) - sum_x b(x) H(reading | d(cells[m], x))``; for one game (``cells``
    (5,)) or a batch (leading axes; each game's products are its own, as in
    :func:`pursuit_costs`)."""
    if board.n <= MANHATTAN_TABLE_CELLS:
        dist = board.manhattan_table()[cells]  # (..., 5, n)
    else:
        dist = np.stack([board.manhattan(int(c)) for c in cells.ravel().tolist()]).reshape(
            *cells.shape, board.n)
    reading = beliefs[..., None, :, :] @ sensor_table[dist]  # (..., 5, G, R): P(reading)
    with np.errstate(divide="ignore", invalid="ignore"):
        h_reading = -np.where(reading > 0, reading * np.log(reading), 0.0).sum(axis=-1)
    gain: np.ndarray = h_reading.swapaxes(-1, -2) - beliefs @ entropy_by_distance[
        dist].swapaxes(-1, -2)
    return gain


#: The slot of a game played alone.
_SLOT_0 = np.zeros(1, dtype=np.intp)
_EVERY_GAME = [slice(None)]
#: The most memory a batch's temporaries take at once: beyond, the games go a chunk at a time.
CHUNK_BYTES = 32 * 1024 * 1024


def _chunks(count: int, game_bytes: int) -> list[slice]:
    """Slices of ``count`` games, each within :data:`CHUNK_BYTES` at ``game_bytes`` a game."""
    if count * game_bytes <= CHUNK_BYTES:
        return _EVERY_GAME
    step = max(1, CHUNK_BYTES // max(game_bytes, 1))
    return [slice(i, i + step) for i in range(0, count, step)]


def _whole(value: float, what: str, low: int, high: int) -> int:
    if not (low <= value <= high and value == int(value)):
        raise GhostbustersError(f"{what} must be a whole number {low}..{high}, got {value:g}")
    return int(value)


class PlannerAgent(Agent):
    """``planner``: QMDP over the pursuit game, plus the value of what the next reading tells.

    For each of Pacman's moves and each living ghost, the expected number of moves to catch
    that ghost, averaging the exact one-ghost pursuit values over the ghost's belief (it leads
    a ghost the way its model moves it: the pursuit game intercepts rather than follows).
    Pacman chases the ghost he can catch soonest. QMDP alone values a move as if the ghost's
    cell were revealed right after it, so it never moves to learn; each move's cost is
    therefore lowered by ``info`` moves per nat of information its next reading is expected
    to give about that ghost (:func:`information_gain`; ``info=5``, measured best of 0.5-50
    on smallHunt and bigHunt on the tuning seeds 0-999, never on the seeds docs/agents.md reports:
    :mod:`ghostbusters.experiments.seeds`). Ties go towards the other ghosts.

    With ``tour=1`` the ghost to chase is the first of the best order of catching them all
    (:func:`tour_costs`): that helps ``clairvoyant`` on bigHunt, whose predictions are sharp,
    but cost a hunter with beliefs ~6 points there (without the information term, 200 games),
    so it is off here. On boards too big for the ``n x n`` pursuit table it plans as
    :class:`LookaheadAgent` does (without the information term).

    It moves a batch of games at once (:meth:`act_batch`, :meth:`plan_batch`), keeping each
    game's tour target by slot; its one-game move is the batch of one.
    """

    name = "planner"
    #: Plan with the pursuit table (False: always by the look-ahead distance).
    uses_pursuit = True
    batch_pairs = (("plan", "plan_batch"),)

    def __init__(self, tour: float = 0, horizon: float = 2, info: float = 5) -> None:
        self.tour = bool(_whole(tour, "planner: tour", 0, 1))
        self.horizon = _whole(horizon, "planner: horizon (of the big-board fallback)", 0, 50)
        if not 0 <= info <= 1000:  # NaN fails too
            raise GhostbustersError(f"planner: info must be a number 0..1000, got {info:g}")
        self.info = float(info)

    def reset(self, world: World, rng: np.random.Generator) -> None:
        super().reset(world, rng)
        board = self.board
        self.ghost_models = world.ghost_models
        self._targets = np.full(1, -1)  # the ghost a tour chases, by slot (-1: none yet)
        self._points: list[tuple[np.ndarray, np.ndarray]] | None = None  # built when read
        groups = model_groups(self.ghost_models)
        self._motion = [(model.table(board), rows) for model, rows in groups]
        self._group_of = np.zeros(len(self.ghost_models), dtype=np.intp)  # each ghost's group
        for i, (_, rows) in enumerate(groups):
            self._group_of[rows] = i
        self._sensor_table = world.sensor.table(board)
        self._entropy = reading_entropy(self._sensor_table)
        self._pursuit: list[tuple[Pursuit, np.ndarray]] = []
        self._values: list[np.ndarray] = []  # each ghost's pursuit values, for tours
        if self.uses_pursuit and board.n <= PURSUIT_LIMIT:
            # Not None: the board is within PURSUIT_LIMIT.
            self._pursuit = [(cast(Pursuit, pursuit(board, model)), rows) for model, rows in groups]
            by_ghost = {g: t.value for t, rows in self._pursuit for g in rows.tolist()}
            self._values = [by_ghost[g] for g in range(len(self.ghost_models))]

    def start_batch(self, world: World, size: int) -> None:
        super().start_batch(world, size)
        self._targets = np.full(size, -1)

    def begin_batch(self, slots: np.ndarray) -> None:
        self._targets[slots] = -1

    def costs(self, cells: np.ndarray, beliefs: np.ndarray) -> np.ndarray:
        """(..., G, 5) the expected moves to catch each ghost after each move to ``cells``
        (..., 5), for beliefs (..., G, n)."""
        if self._pursuit:
            return pursuit_costs(self._pursuit, cells, beliefs)
        return lookahead_costs(self.board, self._motion, cells, beliefs, self.horizon)

    def plan(self, pacman: int, beliefs: np.ndarray) -> int:
        """The move from ``pacman`` for ``beliefs`` (G, n), zero rows for captured ghosts: the
        batch of one of :meth:`plan_batch`."""
        return int(self.plan_batch(np.array([pacman]), beliefs[None], _SLOT_0)[0])

    def plan_batch(self, pacman: np.ndarray, beliefs: np.ndarray, slots: np.ndarray,
                   points: np.ndarray | None = None) -> np.ndarray:
        """(B,) the moves of ``B`` games from Pacman's cells ``pacman`` (B,) for their beliefs
        (B, G, n) (zero rows: captured ghosts; no ghost left: Stop); ``slots`` (B,) are the
        games' slots, whose tour target each reads and keeps. Game ``b``'s move is a function
        of its row and its slot's target alone: every sum is the one-game sum. ``points``
        (B, G): the beliefs are point masses on these cells (-1: captured), whose
        predictions a tour reads from a table (:func:`point_predictions`)."""
        living: np.ndarray = np.asarray(beliefs.any(axis=-1))  # (B, G)
        left = living.any(axis=1)
        if left.all():
            return self._moves(pacman, beliefs, living, slots, points)
        moves = np.zeros(pacman.shape[0], dtype=np.int64)
        playing = np.flatnonzero(left)
        if playing.size:
            moves[playing] = self._moves(pacman[playing], beliefs[playing], living[playing],
                                         slots[playing], None if points is None else points[playing])
        return moves

    def _moves(self, pacman: np.ndarray, beliefs: np.ndarray, living: np.ndarray,
               slots: np.ndarray, points: np.ndarray | None) -> np.ndarray:
        """:meth:`plan_batch` of games with a ghost left."""
        board, games = self.board, np.arange(pacman.shape[0])
        legal = board.neighbours[pacman] >= 0  # (B, 5)
        cells = candidate_cells(board, pacman)
        first = self.costs(cells, beliefs)  # (B, G, 5)
        quickest = np.where(legal[:, None, :] & living[:, :, None], first, np.inf).min(axis=2)
        target = np.argmin(quickest, axis=1)
        if self.tour and self._pursuit:
            touring = np.flatnonzero(living.sum(axis=1) > 1)
            if touring.size:
                target[touring] = self._tour_targets(
                    quickest[touring], living[touring], beliefs[touring], slots[touring],
                    None if points is None else points[touring])
        # Ties go towards the others: the living ghosts' costs summed in ghost order (numpy
        # adds a middle axis's rows in order, as it adds first[living]'s for one game; a
        # captured ghost adds an exact 0; a test holds both).
        others = np.where(living[:, :, None], first, 0.0).sum(axis=1)
        score = first[games, target] + TIE_BREAK * others
        if self.info and self._pursuit:  # small boards: the (5, n, readings) table fits
            score = score - self.info * self._gain(cells, beliefs, target)
        moves: np.ndarray = np.argmin(np.where(legal, score, np.inf), axis=1)
        return moves

    def _tour_targets(self, quickest: np.ndarray, living: np.ndarray, beliefs: np.ndarray,
                      slots: np.ndarray, points: np.ndarray | None) -> np.ndarray:
        """(R,) the ghost to chase first in the best tour of each game (its slot's kept
        target on a tie), kept for the slot."""
        tables = None if points is None else self._point_tables()
        if points is not None and tables is not None:  # the clairvoyant: a table of them
            tours = tour_costs(quickest, living, PointPredictions(tables, points), self._values)
        else:
            tours = np.empty(quickest.shape)
            for part in _chunks(len(tours), (PREDICTION_HORIZON + 1) * beliefs[0].size * 8):
                predicted = predict(self._motion, beliefs[part].swapaxes(0, 1),
                                    PREDICTION_HORIZON)
                tours[part] = tour_costs(quickest[part], living[part],
                                         predicted.swapaxes(1, 2), self._values)
        games = np.arange(len(tours))
        target = np.argmin(tours, axis=1)
        kept = self._targets[slots]
        keep = (kept >= 0) & living[games, kept] & (tours[games, kept] <= tours[games, target])
        chosen: np.ndarray = np.where(keep, kept, target)  # a tie: the ghost being chased
        self._targets[slots] = chosen
        return chosen

    def _point_tables(self) -> list[tuple[np.ndarray, np.ndarray]] | None:
        """Each model's :func:`point_predictions` and its ghosts (None: a table too big)."""
        if self._points is None:
            tables = [(point_predictions(self.board, model, PREDICTION_HORIZON), rows)
                      for model, rows in model_groups(self.ghost_models)]
            self._points = [(t, rows) for t, rows in tables if t is not None]
            if len(self._points) < len(tables):
                self._points = []
        return self._points or None

    def _gain(self, cells: np.ndarray, beliefs: np.ndarray, target: np.ndarray) -> np.ndarray:
        """(B, 5) what the next reading on each move's cell tells about each game's target,
        with its belief pushed to when the reading is taken."""
        ahead = beliefs[np.arange(target.size), target]  # (B, n)
        if len(self._motion) == 1:
            ahead = self._motion[0][0].elapse(ahead)
        else:
            group = self._group_of[target]
            for i, (table, _) in enumerate(self._motion):
                mine = np.flatnonzero(group == i)
                if mine.size:
                    ahead[mine] = table.elapse(ahead[mine])
        gain = np.empty(cells.shape)
        n, readings = self.board.n, int(self._sensor_table.shape[-1])
        for part in _chunks(len(gain), cells[0].size * (n * readings + 2 * n) * 8):
            gain[part] = information_gain(self.board, self._sensor_table, self._entropy,
                                          cells[part], ahead[part, None])[:, 0]
        return gain

    def act(self, evidence: Evidence, beliefs: np.ndarray) -> int:
        # A hunt's evidence: Pacman's cell, an int.
        return self.plan(cast(int, evidence.pacman), np.asarray(beliefs, dtype=np.float64))

    def act_batch(self, pacman: np.ndarray, beliefs: np.ndarray,
                  active: np.ndarray | None = None) -> np.ndarray:
        """(B,) the moves of a batch's games (:meth:`Agent.act_batch`); the slots not
        ``active`` Stop."""
        slots = np.arange(pacman.shape[0]) if active is None else np.flatnonzero(active)
        beliefs = np.asarray(beliefs, dtype=np.float64)
        if slots.size == pacman.shape[0]:
            return self.plan_batch(pacman, beliefs, slots)
        moves = np.zeros(pacman.shape[0], dtype=np.int64)
        moves[slots] = self.plan_batch(pacman[slots], beliefs[slots], slots)
        return moves


class LookaheadAgent(PlannerAgent):
    """``lookahead``: minimise the expected maze distance to the ghost ``horizon`` steps ahead.

    Each living ghost's belief is pushed ``horizon`` steps through its motion model (where it
    will be by the time Pacman gets near), and Pacman makes the move with the lowest expected
    maze distance to the ghost that is closest in that sense.
    """

    name = "lookahead"
    uses_pursuit = False

    def __init__(self, horizon: float = 2) -> None:
        self.tour = False
        self.info = 0.0
        self.horizon = _whole(horizon, "lookahead: horizon", 0, 50)
