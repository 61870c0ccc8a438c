"""The worked plug-in examples in ``examples/plugins/``: each one file, loaded by path through
the command line, playing a short game (or passing ``ghostbusters check``, or writing a
snapshot, or grading), its parameters reaching the output."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ghostbusters.cli import main

PLUGINS = Path(__file__).resolve().parents[1] / "examples" / "plugins"
RUN = ["run", "--games", "2", "--max-moves", "60"]


def _run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    assert (code, err) == (0, ""), err
    return out


def test_every_example_is_tested_here():
    assert sorted(p.name for p in PLUGINS.glob("*.py")) == sorted(
        ["dense_filter.py", "entropy_view.py", "near_far_sensor.py", "ruled_out_bug.py",
         "sticky_ghost.py", "surest_agent.py"])
    assert sorted(p.name for p in PLUGINS.glob("*.toml")) == ["ruled_out_question.toml"]


def test_a_ghost_model_plugin_plays_and_is_recorded_with_its_parameter(capsys, tmp_path):
    record = tmp_path / "game.json"
    out = _run([*RUN[:1], "--ghosts", f"{PLUGINS}/sticky_ghost.py:Sticky:q=0.9", "--record",
                str(record), "--max-moves", "60"], capsys)
    assert "4 sticky:q=0.9 ghost(s)" in out
    data = json.loads(record.read_text())
    assert data["ghosts"][0] == {"model": "sticky", "params": {"q": 0.9}}


def test_a_sensor_plugin_plays(capsys):
    out = _run([*RUN, "--sensor", f"{PLUGINS}/near_far_sensor.py:NearFar:radius=2,miss=0.2"],
               capsys)
    assert "nearfar:radius=2,miss=0.2" in out and "games          2" in out


def test_an_inference_plugin_keeps_the_contract_and_plays(capsys):
    spec = f"{PLUGINS}/dense_filter.py:DenseForward"
    out = _run(["check", spec], capsys)
    assert out.startswith(f"{spec}: the contract holds")
    out = _run([*RUN, "--inference", spec], capsys)
    assert f"greedy + {spec}" in out


def test_an_agent_plugin_plays(capsys):
    spec = f"{PLUGINS}/surest_agent.py:SurestAgent"
    out = _run([*RUN, "--agent", spec], capsys)
    assert f"{spec} + exact" in out and "games          2" in out


@pytest.mark.parametrize("command", ["play", "snapshot"])
def test_a_view_plugin_plays_off_screen_and_writes_a_snapshot(capsys, tmp_path, command):
    view = ["--view", f"{PLUGINS}/entropy_view.py:EntropyWindow", "--max-moves", "20"]
    if command == "snapshot":
        out = _run(["snapshot", *view, "--turn", "3", str(tmp_path / "frame.png")], capsys)
        assert "wrote" in out and (tmp_path / "frame.png").stat().st_size > 0
    else:  # no display here: --record plays the game off-screen through the view
        out = _run(["play", *view, "--agent", "greedy", "--record", str(tmp_path / "frames")],
                   capsys)
        assert "no display: playing off-screen" in out
        assert len(list((tmp_path / "frames").glob("*.png"))) >= 2


def test_the_view_draws_its_own_note():
    import importlib.util

    from ghostbusters.display.window import PlaySetup
    from ghostbusters.world import World

    spec = importlib.util.spec_from_file_location("entropy_view_test",
                                                  PLUGINS / "entropy_view.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    window = module.EntropyWindow(PlaySetup(world=World.from_spec(), agent="greedy"))
    note = window.frames()[0].note
    beliefs = window.match.pane_beliefs()[0]
    bits = [-(b[b > 0] * np.log2(b[b > 0])).sum() for b in beliefs]
    assert 0 < min(bits) and note == "greedy 8/s  H " + " ".join(f"{h:.1f}" for h in bits)


def test_a_grader_question_is_one_file_and_catches_its_planted_bug(capsys):
    """The question (ruled_out_question.toml) is found with --add-cases; a correct solution
    gets its points, the planted bug it names (next to it) loses them."""
    from ghostbusters.grading.cases import load_questions, planted_bug_paths

    question = load_questions(more=(PLUGINS,))["q10"]
    [bug] = planted_bug_paths(question)
    solution = Path(__file__).parent / "grading_fixtures" / "independent_solution.py"
    grade = ["--add-cases", str(PLUGINS), "--questions", "q10"]
    assert main(["grade", str(solution), *grade, "--quiet"]) == 0
    assert "q10  Exact inference: cells Pacman rules out: 2/2" in capsys.readouterr().out
    assert main(["grade", str(bug), *grade]) == 1
    out = capsys.readouterr().out
    assert "q10  Exact inference: cells Pacman rules out: 0/2" in out
    assert out.count("FAIL  q10.") == 2 and "after observe, ghost 1: L2 distance" in out
    assert f"--questions q10 --verbose --add-cases {PLUGINS}" in out
