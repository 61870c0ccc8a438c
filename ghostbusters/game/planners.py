"""Hunters that plan in belief space: they weigh every cell a ghost may be on, and where it goes.

The map of this module
----------------------
- :func:`pursuit_costs` -- ``(G, 5)``: for each ghost and each of Pacman's five moves, the
  expected number of moves to catch it, averaged over its belief through the solved pursuit
  game (:mod:`ghostbusters.game.pursuit`). This is QMDP: the value of a move as if the ghost's
  cell were revealed right after it.
- :func:`lookahead_costs` -- ``(G, 5)``: the expected maze distance from each move's cell to
  the ghost, under its belief pushed ``horizon`` steps ahead through the ghost's motion model
  (:meth:`~ghostbusters.models.ghosts.Transition.elapse`); works on boards of any size.
- :func:`information_gain` -- ``(G, 5)``: what the next reading on each move's cell is
  expected to tell about each ghost (mutual information, nats).
- :func:`predict`, :func:`tour_costs` -- beliefs pushed ahead, and the cost of catching every
  ghost in the best order (used by ``tour=1``).
- :class:`PlannerAgent` (``planner``, the default planner) and :class:`LookaheadAgent`
  (``lookahead``).

Both planners read the ghosts' motion from the same model objects the game samples from
(``GhostModel.table(board)``), the sensor's own table, and distances from the board; neither
has dynamics of its own. A turn costs a few matrix products of the five candidate cells' rows
with the ``(G, n)`` beliefs (0.3 ms on bigHunt).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from typing import cast

import numpy as np

from ghostbusters.board import Board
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
    """(G, 5) ``1 + sum_x b_g(x) after_move[cells[m], x]`` (rows of captured ghosts: 0)."""
    costs = np.zeros((beliefs.shape[0], cells.size))
    for table, rows in tables:
        costs[rows] = 1.0 + beliefs[rows] @ table.after_move[cells].T
    return costs


def lookahead_costs(board: Board, tables: Sequence[tuple[Transition, np.ndarray]],
                    cells: np.ndarray, beliefs: np.ndarray, horizon: int) -> np.ndarray:
    """(G, 5) expected maze distance from ``cells[m]`` to each ghost ``horizon`` steps ahead."""
    ahead = np.array(beliefs, dtype=np.float64)
    for table, rows in tables:
        for _ in range(horizon):
            ahead[rows] = table.elapse(ahead[rows])
    maze = board.maze_rows(cells).astype(np.float64)  # (5, n), -1 across regions
    maze[maze < 0] = UNREACHABLE
    costs: np.ndarray = ahead @ maze.T
    return costs


def predict(tables: Sequence[tuple[Transition, np.ndarray]], beliefs: np.ndarray,
            horizon: int) -> np.ndarray:
    """(horizon + 1, G, n): each ghost's belief pushed ``0..horizon`` steps by its model."""
    out = np.empty((horizon + 1, *beliefs.shape))
    out[0] = beliefs
    for t in range(1, horizon + 1):
        for table, rows in tables:
            out[t, rows] = table.elapse(out[t - 1, rows])
    return out


def tour_costs(first: np.ndarray, living: np.ndarray, predicted: np.ndarray,
               values: Sequence[np.ndarray]) -> np.ndarray:
    """(G,) the expected moves to catch every living ghost when ghost ``g`` is caught first
    (``inf`` for captured ghosts), over the best order of the others.

    ``first`` (G,) is the expected cost of catching each ghost first. Each order of the living
    ghosts (every order up to :data:`ORDERS_LIMIT` ghosts; beyond, a nearest-next chain from
    each first ghost) goes on leg by leg: after ``t`` moves Pacman stands on the likeliest
    cell of the ghost he has just caught, by ``predicted[t]`` (the beliefs pushed ``t``
    steps, :func:`predict`), and the next ghost costs its expected pursuit value
    ``values[g]`` from there under its predicted belief.
    """
    alive = [int(g) for g in np.flatnonzero(living)]
    last = predicted.shape[0] - 1
    best = np.full(first.shape[0], np.inf)

    def leg(g: int, t: float, frm: int) -> float:
        step = min(int(round(t)), last)
        return float(predicted[step, g] @ values[g][frm])

    def where(g: int, t: float) -> int:
        return int(np.argmax(predicted[min(int(round(t)), last), g]))

    if len(alive) <= ORDERS_LIMIT:
        orders: Iterable[Sequence[int]] = itertools.permutations(alive)
    else:
        orders = ([g] for g in alive)
    for order in orders:
        total, caught = float(first[order[0]]), order[0]
        rest = [g for g in alive if g not in order]
        for g in order[1:]:
            here = where(caught, total)
            total += leg(g, total, here)
            caught = g
        while rest:  # past the enumerated prefix: the nearest next ghost
            here = where(caught, total)
            costs = [leg(g, total, here) for g in rest]
            pick = int(np.argmin(costs))
            total += costs[pick]
            caught = rest.pop(pick)
        best[order[0]] = min(best[order[0]], total)
    return best


def reading_entropy(sensor_table: np.ndarray) -> np.ndarray:
    """(D + 1,) ``H(reading | d)`` in nats for each distance ``d`` of a sensor table."""
    with np.errstate(divide="ignore", invalid="ignore"):
        entropy: np.ndarray = -np.where(sensor_table > 0, sensor_table * np.log(sensor_table),
                                        0.0).sum(axis=1)
        return entropy


def information_gain(board: Board, sensor_table: np.ndarray, entropy_by_distance: np.ndarray,
                     cells: np.ndarray, beliefs: np.ndarray) -> np.ndarray:
    """(G, 5) the mutual information (nats) between ghost ``g``'s cell and the reading Pacman
    gets next turn on ``cells[m]``, with the beliefs ``(G, n)`` as they will be then:
    ``H(reading) - sum_x b(x) H(reading | d(cells[m], x))``."""
    dist = np.stack([board.manhattan(int(c)) for c in cells.tolist()])  # (5, n)
    reading = beliefs[None, :, :] @ sensor_table[dist]  # (5, G, R): P(reading)
    with np.errstate(divide="ignore", invalid="ignore"):
        h_reading = -np.where(reading > 0, reading * np.log(reading), 0.0).sum(axis=2)
    gain: np.ndarray = h_reading.T - beliefs @ entropy_by_distance[dist].T
    return gain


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
    on smallHunt and bigHunt on the tuning seeds 0-999, never on the seeds the README reports:
    :mod:`ghostbusters.experiments.seeds`). Ties go towards the other ghosts.

    With ``tour=1`` the ghost to chase is the first of the best order of catching them all
    (:func:`tour_costs`): that helps ``clairvoyant`` on bigHunt, whose predictions are sharp,
    but cost a hunter with beliefs ~6 points there (without the information term, 200 games),
    so it is off here. On boards too big for the ``n x n`` pursuit table it plans as
    :class:`LookaheadAgent` does (without the information term).
    """

    name = "planner"
    #: Plan with the pursuit table (False: always by the look-ahead distance).
    uses_pursuit = True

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
        self._target: int | None = None
        groups = model_groups(self.ghost_models)
        self._motion = [(model.table(board), rows) for model, rows in groups]
        self._sensor_table = world.sensor.table(board)
        self._entropy = reading_entropy(self._sensor_table)
        self._pursuit: list[tuple[Pursuit, np.ndarray]] = []
        self._values: list[np.ndarray] = []  # each ghost's pursuit values, for tours
        if self.uses_pursuit and board.n <= PURSUIT_LIMIT:
            # Not None: the board is within PURSUIT_LIMIT.
            self._pursuit = [(cast(Pursuit, pursuit(board, model)), rows) for model, rows in groups]
            by_ghost = {g: t.value for t, rows in self._pursuit for g in rows.tolist()}
            self._values = [by_ghost[g] for g in range(len(self.ghost_models))]

    def costs(self, pacman: int, beliefs: np.ndarray) -> np.ndarray:
        """(G, 5) the expected moves to catch each ghost after each move."""
        cells = candidate_cells(self.board, pacman)
        if self._pursuit:
            return pursuit_costs(self._pursuit, cells, beliefs)
        return lookahead_costs(self.board, self._motion, cells, beliefs, self.horizon)

    def plan(self, pacman: int, beliefs: np.ndarray) -> int:
        """The move from ``pacman`` for ``beliefs`` (G, n), zero rows for captured ghosts."""
        # numpy's stubs allow a scalar for any(axis=...); it is an array here.
        living = cast(np.ndarray, beliefs.any(axis=1))
        if not living.any():
            return 0
        legal = self.board.neighbours[pacman] >= 0
        first = self.costs(pacman, beliefs)
        quickest = np.where(legal[None, :] & living[:, None], first, np.inf).min(axis=1)
        if self.tour and self._pursuit and living.sum() > 1:
            predicted = predict(self._motion, beliefs, PREDICTION_HORIZON)
            tours = tour_costs(quickest, living, predicted, self._values)
            target = int(np.argmin(tours))
            kept = self._target
            if kept is not None and living[kept] and tours[kept] <= tours[target]:
                target = kept  # a tie goes to the ghost already being chased
            self._target = target
        else:
            target = int(np.argmin(quickest))
        score = first[target] + TIE_BREAK * first[living].sum(axis=0)  # ties: towards the others
        if self.info and self._pursuit:  # small boards: the (5, n, readings) table fits
            cells = candidate_cells(self.board, pacman)
            ahead = predict(self._motion, beliefs, 1)[1, [target]]  # when the reading is taken
            score = score - self.info * information_gain(
                self.board, self._sensor_table, self._entropy, cells, ahead)[0]
        return int(np.argmin(np.where(legal, score, np.inf)))

    def act(self, evidence: Evidence, beliefs: np.ndarray) -> int:
        # A hunt's evidence: Pacman's cell, an int.
        return self.plan(cast(int, evidence.pacman), np.asarray(beliefs, dtype=np.float64))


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
