"""Game records: round trip, exact replay, `run --record`, `replay` output and bad records."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from ghostbusters import Hunter, World, load_layout, make_agent, make_ghost_model, make_sensor
from ghostbusters.analysis.replay import replay
from ghostbusters.cli import main
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.loop import Listener, play_game
from ghostbusters.game.record import (
    Recorder,
    read_record,
    record_from_dict,
    record_path,
    record_to_dict,
    write_record,
)
from ghostbusters.inference.exact import ExactInference


class LiveBeliefs(Listener):
    def __init__(self) -> None:
        self.rows: list[np.ndarray] = []

    def on_turn(self, event) -> None:
        self.rows.append(np.array(event.beliefs))


def record_game(seed=0, layout="smallHunt", ghosts=("clockwise",) * 4, sensor="sonar",
                inference=None, max_moves=60, agent="greedy"):
    board = load_layout(layout)
    specs = {s: make_ghost_model(s) for s in ghosts}
    models = [specs[s] for s in ghosts]
    rec, live = Recorder(seed=seed), LiveBeliefs()
    world = World(board, tuple(models), make_sensor(sensor), max_moves)
    play_game(world, Hunter(inference or ExactInference(), make_agent(agent)),
              seed=seed, listeners=[rec, live])
    return rec.record, np.stack(live.rows)


@pytest.fixture(scope="module")
def game_file(tmp_path_factory):
    record, _ = record_game(seed=4)
    path = tmp_path_factory.mktemp("rec") / "game.json"
    write_record(record, path)
    return path


def test_round_trip(tmp_path):
    record, _ = record_game(seed=2, ghosts=("clockwise:p=0.9", "random", "random"),
                            sensor="colour")
    path = tmp_path / "g.json"
    write_record(record, path)
    back = read_record(path)
    assert back.board.text == record.board.text and back.board.n == record.board.n
    assert [m.spec() for m in back.ghost_models] == [m.spec() for m in record.ghost_models]
    assert back.ghost_models[1] is back.ghost_models[2]  # equal specs share one model
    assert back.sensor.spec() == record.sensor.spec() == "colour:width=2"
    assert back.seed == 2 and back.max_moves == 60
    np.testing.assert_array_equal(back.pacman, record.pacman)
    np.testing.assert_array_equal(back.readings, record.readings)
    np.testing.assert_array_equal(back.truth, record.truth)
    assert back.result == record.result and back.result["moves"] == record.turns - 1
    assert record_to_dict(back) == record_to_dict(record)
    data = json.loads(path.read_text())
    assert "truth" in data and "ghosts" not in data["turns"]  # the true cells are kept apart


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_replay_with_exact_reproduces_the_game_beliefs_exactly(seed, tmp_path):
    record, live = record_game(seed=seed)
    write_record(record, tmp_path / "g.json")
    again = replay(read_record(tmp_path / "g.json"), "exact")
    assert again.beliefs.shape == live.shape
    assert np.array_equal(again.beliefs, live)


def test_replay_of_a_seeded_particle_filter_reproduces_it_too():
    try:
        from ghostbusters.inference.spec import make_inference

        module = make_inference("particle:200")
    except GhostbustersError:
        pytest.skip("no particle filter in this tree")
    record, live = record_game(seed=3, inference=module)
    assert np.array_equal(replay(record, "particle:200").beliefs, live)


def test_record_path_inserts_the_seed():
    assert record_path("out/game.json", 17).as_posix() == "out/game-17.json"


def test_run_record_writes_valid_files(tmp_path, capsys):
    one = tmp_path / "one.json"
    assert main(["run", "-l", "oneHunt", "--seed", "5", "--record", str(one)]) == 0
    record = read_record(one)
    assert record.seed == 5 and record.board.name == "oneHunt"
    assert record.meta == {"agent": "greedy", "inference": "exact"}
    many = tmp_path / "many.json"
    assert main(["run", "-l", "smallHunt", "-n", "2", "--seed", "3", "--record", str(many)]) == 0
    assert read_record(tmp_path / "many-3.json").seed == 3
    assert read_record(tmp_path / "many-4.json").seed == 4
    assert not many.exists()


def test_replay_command_writes_beliefs_smoothing_and_viterbi(game_file, tmp_path, capsys):
    beliefs, out = tmp_path / "b.json", tmp_path / "o.json"
    rc = main(["replay", str(game_file), "--inference", "exact", "--beliefs", str(beliefs),
               "--smooth", "--viterbi", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0
    assert "smoothed (forward-backward)" in text and "Viterbi path" in text
    record = read_record(game_file)
    b = json.loads(beliefs.read_text())
    arr = np.array(b["beliefs"])
    assert arr.shape == (record.turns, record.num_ghosts, record.board.n)
    np.testing.assert_array_equal(arr, replay(record, "exact").beliefs)
    o = json.loads(out.read_text())
    assert np.array(o["smoothed"]).shape == arr.shape
    assert np.array(o["viterbi"]["paths"]).shape == (record.num_ghosts, record.turns)
    assert o["scores"]["smoothed"]["mean_p"] > o["scores"]["filtered"]["mean_p"]


def _bad(tmp_path, data=None, text=None):
    path = tmp_path / "bad.json"
    path.write_text(text if text is not None else json.dumps(data))
    return path


def _good_dict(game_file):
    return json.loads(game_file.read_text())


BAD_EDITS = {
    "wrong version": (lambda d: d.update(version=2), "unsupported version 2"),
    "not a record": (lambda d: d.update(format="something"), "'format'"),
    "missing key": (lambda d: d.pop("turns"), "missing key 'turns'"),
    "missing nested key": (lambda d: d["layout"].pop("text"), "missing key 'layout.text'"),
    "readings count": (lambda d: d["turns"]["readings"].pop(), "rows for"),
    "readings per ghost": (lambda d: d["turns"]["readings"][1].pop(), "entries for 4 ghosts"),
    "cell out of range": (lambda d: d["turns"]["pacman"].__setitem__(2, 9999), "not a cell"),
    "negative cell": (lambda d: d["turns"]["pacman"].__setitem__(0, -1), "not a cell"),
    "truth out of range": (lambda d: d["truth"]["ghosts"][1].__setitem__(0, 500), "not a cell"),
    "reading out of range": (lambda d: d["turns"]["readings"][0].__setitem__(0, 10**6),
                             "not a sonar reading"),
    "huge reading": (lambda d: d["turns"]["readings"][0].__setitem__(0, 10**30),
                     "not a sonar reading"),
    "huge cell": (lambda d: d["turns"]["pacman"].__setitem__(0, 10**30), "not a cell"),
    "huge true cell": (lambda d: d["truth"]["ghosts"][0].__setitem__(0, -(10**30)), "not a cell"),
    "sensor width inf": (lambda d: d["sensor"].update(params={"width": 1e400}),
                         "finite number"),
    "wrong type": (lambda d: d.update(seed="zero"), "'seed' must be"),
    "bool as number": (lambda d: d["turns"]["pacman"].__setitem__(0, True), "whole numbers"),
    "teleporting pacman": (lambda d: d["turns"]["pacman"].__setitem__(1, 0), "cannot move"),
    "unknown model": (lambda d: d["ghosts"][0].update(model="zigzag"), "unknown ghost model"),
    "layout cells": (lambda d: d["layout"].update(cells=3), "layout.cells"),
    "top level list": (lambda d: d.clear(), "'format'"),
}


@pytest.mark.parametrize("case", sorted(BAD_EDITS))
def test_bad_records_exit_2_with_one_line(case, game_file, tmp_path, capsys):
    data = _good_dict(game_file)
    edit, expect = BAD_EDITS[case]
    edit(data)
    rc = main(["replay", str(_bad(tmp_path, data))])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("ghostbusters: error: ")
    assert expect in err


def test_readings_after_capture_and_truth_mismatch_are_rejected(tmp_path):
    record, _ = record_game(seed=0)
    data = record_to_dict(record)
    g = int(np.flatnonzero(record.readings[-1] < 0)[0])
    t = int(np.flatnonzero(record.readings[:, g] < 0)[0])
    data["turns"]["readings"][-1][g] = 3
    data["truth"]["ghosts"][-1][g] = 0
    with pytest.raises(GhostbustersError, match="after its capture"):
        record_from_dict(data)
    data = record_to_dict(record)
    data["truth"]["ghosts"][t][g] = 0
    with pytest.raises(GhostbustersError, match="disagree"):
        record_from_dict(data)


@pytest.mark.parametrize(("text", "expect"), [
    (None, "truncated"),
    ("this is not json", "not a JSON game record"),
    ("", "empty"),
    ("[1, 2, 3]", "top level must be a JSON object"),
])
def test_unreadable_files_exit_2(text, expect, game_file, tmp_path, capsys):
    if text is None:
        full = game_file.read_text()
        text = full[: len(full) // 2]
    rc = main(["replay", str(_bad(tmp_path, text=text))])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and expect in err


def test_missing_file_and_exit_code_from_the_real_command(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "ghostbusters", "replay",
                           str(tmp_path / "nope.json")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "cannot read the record" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_partial_record_can_be_saved_and_read(tmp_path):
    from ghostbusters.game.loop import GameSession

    board = load_layout("oneHunt")
    rec = Recorder(seed=9)
    session = GameSession(World(board, (make_ghost_model("random"),), make_sensor("sonar")),
                          Hunter(ExactInference(), make_agent("stop")), seed=9,
                          listeners=[rec])
    session.start()
    session.advance()
    rec.save(tmp_path / "p.json")
    back = read_record(tmp_path / "p.json")
    assert back.turns == 2 and back.result is None and back.seed == 9
