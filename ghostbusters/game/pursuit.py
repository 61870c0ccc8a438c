"""The one-ghost pursuit game solved exactly: how many moves Pacman needs to catch a ghost he sees.

The map of this module
----------------------
- :class:`Pursuit` -- for a board and a ghost model, ``V[p, x]``: the expected number of moves
  until Pacman on ``p``, playing optimally and seeing the ghost, catches a ghost on ``x`` that
  moves by the model; and ``after_move[q, x]``, the expected moves still to come once Pacman
  has stepped onto ``q`` with the ghost on ``x`` (about to move). Built once per
  ``(board, model)`` and kept in the board's tables.
- :func:`pursuit` -- the cached table, or ``None`` when the board is too big for ``n x n``.
- :func:`candidate_cells` -- the cells Pacman's five moves lead to (a wall: he stays), for
  one game or a batch.

The game is the hunt's rules for one ghost: Pacman moves onto ``q``; the ghost is caught if it
is on ``q``; otherwise it moves by its :class:`~ghostbusters.models.ghosts.Transition` table
and is caught if it lands on ``q``. So, with ``V[x, x] = 0``,

    after_move[q, x] = 0                                   if q == x
                     = sum_k probs[x, k] * V[q, succ[x, k]] otherwise
    V[p, x]          = 1 + min over Pacman's moves of after_move[nbr(p, move), x]

solved by value iteration from ``V = 0`` (each sweep is five gathers of an ``(n, n)`` array;
``V`` rises monotonically to the fixed point). A ghost in another region than Pacman's can
never be reached: those entries are :data:`UNREACHABLE`, a finite number of moves far above
any real one, so that a belief with some mass there still gives finite, comparable costs.
Clairvoyant play against one ghost is exactly ``argmin after_move``, and the belief planners
use ``after_move`` as the value of a move for each possible ghost cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ghostbusters.board import Board
from ghostbusters.models.ghosts import GhostModel
from ghostbusters.tables import freeze

#: The cost, in moves, of a ghost Pacman can never reach (another region of the board).
UNREACHABLE = 1e6
#: Boards up to this many cells get a pursuit table (an ``(n, n)`` float64 array: 8 MB here).
PURSUIT_LIMIT = 1024
#: Value iteration stops when no entry changes by more than this many moves.
TOLERANCE = 1e-6
#: ... or after this many sweeps (a ghost that can dodge forever would never converge).
MAX_SWEEPS = 5000


@dataclass(frozen=True, eq=False)
class Pursuit:
    """The solved pursuit of one ghost model on one board (see the module docstring).

    Attributes
    ----------
    value : (n, n) ``V[p, x]``, expected moves to capture; :data:`UNREACHABLE` across regions.
    after_move : (n, n) expected moves still to come after Pacman stepped onto ``q``.
    sweeps : value-iteration sweeps used; ``converged`` whether the tolerance was met.
    """

    value: np.ndarray
    after_move: np.ndarray
    sweeps: int
    converged: bool


def candidate_cells(board: Board, pacman: int | np.ndarray) -> np.ndarray:
    """(..., 5) the cell each of Pacman's moves leads to from ``pacman`` (a cell, or (B,)
    cells of a batch); a move into a wall leaves him where he is."""
    nbrs = board.neighbours[pacman]
    return np.where(nbrs >= 0, nbrs, np.asarray(pacman)[..., None])


def solve(board: Board, model: GhostModel) -> Pursuit:
    """Value iteration for one ghost moving by ``model`` (its cell-only table) on ``board``."""
    table = model.table(board)
    n = board.n
    reach = board.region[:, None] == board.region[None, :]  # (p, x): Pacman can get there
    moves = np.where(board.neighbours >= 0, board.neighbours, np.arange(n)[:, None])  # (n, 5)
    diagonal = np.arange(n)
    value = np.zeros((n, n))
    after = np.zeros((n, n))
    sweeps, converged = 0, False
    while sweeps < MAX_SWEEPS:
        sweeps += 1
        # after[q, x] = sum_k P(k | x) V[q, succ[x, k]] -- the ghost moves; V[x', x'] = 0.
        after = np.einsum("qxk,xk->qx", value[:, table.succ], table.probs)
        after[diagonal, diagonal] = 0.0  # Pacman stepped onto the ghost
        new = 1.0 + after[moves].min(axis=1)  # (p, 5, x) -> (p, x)
        new[diagonal, diagonal] = 0.0
        new[~reach] = 0.0  # kept finite while iterating; inf at the end
        change = float(np.abs(new - value).max())
        value = new
        if change <= TOLERANCE:
            converged = True
            break
    value[~reach] = UNREACHABLE
    after[~reach] = UNREACHABLE
    return Pursuit(value=freeze(value), after_move=freeze(after), sweeps=sweeps,
                   converged=converged)


def pursuit(board: Board, model: GhostModel) -> Pursuit | None:
    """The :func:`solve`-d pursuit of ``model`` on ``board``, kept in the board's tables;
    ``None`` on boards of more than :data:`PURSUIT_LIMIT` cells."""
    if board.n > PURSUIT_LIMIT:
        return None
    return board.tables.get(model.table_key("pursuit"), lambda: solve(board, model))
