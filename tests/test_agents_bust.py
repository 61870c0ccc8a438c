"""Bust mode's sensing advisor: its probabilities against brute force, its bust rule and
misses not repeated, determinism, the seeded version of its target, and ``compare --bust``."""

from __future__ import annotations

import itertools
import json
from types import SimpleNamespace

import numpy as np
import pytest

from ghostbusters.board import load_layout
from ghostbusters.cli import main
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.bust import BustGame
from ghostbusters.game.bust_advisor import BustAdvisor, distances, ghost_here, probe_information
from ghostbusters.game.planners import reading_entropy
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import Colour
from ghostbusters.world import World


def _random_beliefs(rng, ghosts, n):
    b = rng.random((ghosts, n)) ** 6
    return b / b.sum(axis=1, keepdims=True)


def test_ghost_here_is_one_minus_no_ghost_anywhere():
    rng = np.random.default_rng(0)
    beliefs = _random_beliefs(rng, 3, 8)
    for c in range(8):
        none = np.prod([1 - beliefs[g, c] for g in range(3)])
        assert ghost_here(beliefs)[c] == pytest.approx(1 - none, abs=1e-15)


def test_probe_information_is_the_mutual_information_summed_over_ghosts():
    board = load_layout("room")
    table = Colour().table(board)
    beliefs = _random_beliefs(np.random.default_rng(1), 2, board.n)
    cells = np.array([0, 17, 35, 69])
    dist = distances(board, cells)
    gain = probe_information(table[dist], reading_entropy(table)[dist].T, beliefs[None])[0]
    for k, c in enumerate(cells):
        total = 0.0
        for g in range(2):  # I(X; R) = sum_x,r P(x) P(r|x) log(P(r|x) / P(r)), by loops
            like = table[board.manhattan(int(c))]
            marginal = beliefs[g] @ like
            for x, r in itertools.product(range(board.n), range(table.shape[1])):
                if beliefs[g, x] > 0 and like[x, r] > 0:
                    total += beliefs[g, x] * like[x, r] * np.log(like[x, r] / marginal[r])
        assert gain[k] == pytest.approx(total, abs=1e-10)


def _fake_game(beliefs, board):
    return SimpleNamespace(board=board, ghost_models=[make_ghost_model("clockwise")] * 2,
                           sensor=Colour(), beliefs=beliefs, turn=1, wrong_busts=0, over=False)


def test_the_advisor_busts_when_sure_and_probes_when_not():
    board = load_layout("room")
    beliefs = np.zeros((2, board.n))
    beliefs[0, [5, 6]] = [0.6, 0.4]
    beliefs[1, 20] = 1.0
    advisor = BustAdvisor("info", bust_at=0.5)
    assert advisor.suggest(_fake_game(beliefs, board)) == ("bust", 20)
    beliefs[1, 20] = 0.3
    beliefs[1, 21] = 0.7
    assert advisor.suggest(_fake_game(beliefs, board)) == ("bust", 21)
    unsure = np.full((2, board.n), 1 / board.n)
    action, cell = advisor.suggest(_fake_game(unsure, board))
    assert action == "probe" and 0 <= cell < board.n


def test_a_missed_bust_is_not_repeated():
    # The game feeds a miss to the module ("no ghost on that cell"), so the advice moves on.
    game = _bust_game(2)
    advisor = BustAdvisor("info", bust_at=0.05)  # bust on the slightest hint
    busted_in_vain = []
    for _ in range(30):
        action, cell = advisor.suggest(game)
        if action == "bust":
            turn, misses = game.turn, game.wrong_busts
            game.bust(cell)
            if game.wrong_busts > misses:
                assert (turn, cell) not in busted_in_vain
                busted_in_vain.append((turn, cell))
        else:
            game.probe(cell)
        if game.over:
            break
    assert busted_in_vain  # the rule was exercised


def test_likely_probes_the_most_likely_cell():
    board = load_layout("room")
    beliefs = np.full((2, board.n), 0.2 / (board.n - 1))
    beliefs[:, 12] = 0.8 * 0.5
    beliefs /= beliefs.sum(axis=1, keepdims=True)
    assert BustAdvisor("likely", bust_at=0.9).suggest(_fake_game(beliefs, board)) == ("probe", 12)


def _bust_game(seed, layout="room"):
    return BustGame(World.from_spec(layout, "clockwise", "colour"), make_inference("exact"), seed)


def test_following_the_advice_busts_every_ghost_deterministically():
    runs = []
    for _ in range(2):
        game = _bust_game(4)
        assert BustAdvisor().play(game)
        runs.append((game.readings_taken, game.wrong_busts, game.score, game.turn))
    assert runs[0] == runs[1] and game.won
    with pytest.raises(GhostbustersError, match="over"):
        BustAdvisor().suggest(game)


def probes_taken(rule: str, seeds) -> np.ndarray:
    """The probes the advisor's ``rule`` takes to bust every ghost, game by game."""
    taken = []
    for seed in seeds:
        game = _bust_game(seed)
        assert BustAdvisor(rule, 0.5).play(game, max_actions=3000)
        taken.append(game.readings_taken)
    return np.array(taken, dtype=float)


def test_the_sensing_advisor_needs_fewer_probes_on_room():
    """Full target: >= 30% fewer probes than probing the most likely cell, 1,000 seeds, room,
    2 clockwise ghosts. Here 30 seeds at the same bust rule (0.5).

    Calibrated on 600 other games (seeds 10,000-10,599, ``tests/calibrate.py
    advisor-info,advisor-likely 600``): probes per game 12.5 (sd 5.8) for ``info`` against
    56.9 (sd 43.8) for ``likely``. Over 200,000 resampled sets of 30 paired games the ratio
    of the means is 0.224 (sd 0.035), its 1e-4 quantile 0.40 and its largest 0.47 (a
    log-normal fit's 1e-4 point 0.39): the bound 0.7 is far beyond them, and an advisor no
    better than ``likely`` (1.0) fails it."""
    ratio = probes_taken("info", range(30)).mean() / probes_taken("likely", range(30)).mean()
    assert ratio <= 0.7


@pytest.mark.parametrize("kwargs,message", [({"probe": "nearest"}, "probe must be"),
                                            ({"bust_at": 0.0}, "bust_at"),
                                            ({"bust_at": float("nan")}, "bust_at")])
def test_bad_advisor_options(kwargs, message):
    with pytest.raises(GhostbustersError, match=message):
        BustAdvisor(**kwargs)


def test_compare_bust_prints_and_writes(capsys, tmp_path):
    argv = ["compare", "--bust", "--layout", "room", "--games", "3", "--bust-at", "0.3", "0.5",
            "--quiet", "--out", str(tmp_path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "bust mode on room" in out and "probes saved vs likely" in out
    data = json.loads((tmp_path / "bust.json").read_text())
    assert [(r["probe"], r["bust_at"]) for r in data["rows"]] == [
        ("info", 0.3), ("likely", 0.3), ("info", 0.5), ("likely", 0.5)]
    assert (tmp_path / "bust.csv").exists()
    assert main(argv) == 2 and "--force" in capsys.readouterr().err
