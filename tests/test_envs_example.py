"""The example trains (a few steps) and reports both mean scores."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("gymnasium")

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "train_belief_policy.py"


def test_example_trains_and_compares_with_greedy(capsys):
    spec = importlib.util.spec_from_file_location("train_belief_policy", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--iterations", "2", "--batch", "8", "--eval-games", "3",
                        "--max-moves", "40"]) == 0
    out = capsys.readouterr().out
    assert out.count("iteration") == 2
    assert "learned policy  mean score" in out and "greedy hunter   mean score" in out
