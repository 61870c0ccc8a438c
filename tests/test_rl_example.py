"""examples/rl/ppo_hunt.py: its --help, and a one-line refusal without Stable-Baselines3 (the
training itself is an example, not CI: no torch in the test extra)."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "examples" / "rl" / "ppo_hunt.py"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)


def test_help_names_the_budget_and_the_observations():
    pytest.importorskip("gymnasium")
    done = run("--help")
    assert done.returncode == 0
    assert "--steps" in done.stdout and "raw,belief,full" in done.stdout


def test_a_bad_observation_is_a_usage_error():
    pytest.importorskip("gymnasium")
    done = run("--observations", "raw,pixels")
    assert done.returncode == 2 and "--observations: a comma list of raw, belief, full" in done.stderr


@pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is not None,
                    reason="Stable-Baselines3 is installed here")
def test_without_stable_baselines3_it_says_what_to_install():
    pytest.importorskip("gymnasium")
    done = run("--steps", "64")
    assert done.returncode == 2
    assert done.stderr == "ppo_hunt.py: needs Stable-Baselines3: pip install torch stable-baselines3\n"
