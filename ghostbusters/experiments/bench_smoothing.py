"""Benchmarks of whole-game inference: smoothing and Viterbi of a 1,000-turn game on bigHunt.

- :func:`long_game` -- a seeded game of any length with one ghost that is never captured
  (Pacman wanders, never onto the ghost; a ghost move onto Pacman is redrawn), so the
  evidence is possible under the model and the whole game is one uncaptured ghost.
- Two benchmarks registered with :mod:`ghostbusters.experiments.bench`.
"""

from __future__ import annotations

import numpy as np

from ghostbusters.analysis.smoothing import forward_backward, viterbi
from ghostbusters.board import Board, load_layout
from ghostbusters.evidence import Evidence, hunt_sequence
from ghostbusters.experiments.bench import benchmark, time_call
from ghostbusters.models.ghosts import GhostModel, make_ghost_model
from ghostbusters.models.sensors import Sensor, make_sensor

TURNS = 1000


def long_game(
    board: Board, model: GhostModel, sensor: Sensor, turns: int, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pacman (T,), readings (T,), ghost cells (T,)) of a game whose ghost is never caught."""
    rng = np.random.default_rng(seed)
    pacman = np.empty(turns, dtype=np.int64)
    ghost = np.empty(turns, dtype=np.int64)
    p, g = board.pacman_start, board.ghost_starts[0]
    for t in range(turns):
        if t:
            moves = [c for c in board.neighbours[p].tolist() if c >= 0 and c != g]
            p = moves[int(rng.integers(len(moves)))] if moves else p
            nxt = p
            for _ in range(100):  # redraw a move onto Pacman (rare)
                nxt = int(model.sample(board, np.array([g]), rng, p)[0])
                if nxt != p:
                    break
            g = nxt if nxt != p else g
        pacman[t], ghost[t] = p, g
    readings = np.array([int(sensor.sample(board, np.array([c]), int(q), rng)[0])
                         for q, c in zip(pacman.tolist(), ghost.tolist())])
    return pacman, readings, ghost


def _setup() -> tuple[GhostModel, list[Evidence]]:
    board = load_layout("bigHunt")
    model, sensor = make_ghost_model("clockwise"), make_sensor("sonar")
    pacman, readings, _ = long_game(board, model, sensor, TURNS, seed=0)
    return model, hunt_sequence(board, sensor, pacman, readings)


@benchmark(f"smoothing, {TURNS:,}-turn game, 1 ghost, bigHunt", "ms", 50)
def _bench_smoothing(quick: bool) -> float:
    model, evidences = _setup()
    return 1000 * time_call(lambda: forward_backward(model, evidences),
                            0.5 if quick else 2.0, rounds=3 if quick else 5)


@benchmark(f"Viterbi, {TURNS:,}-turn game, 1 ghost, bigHunt", "ms", 50)
def _bench_viterbi(quick: bool) -> float:
    model, evidences = _setup()
    return 1000 * time_call(lambda: viterbi(model, evidences),
                            0.5 if quick else 2.0, rounds=3 if quick else 5)
