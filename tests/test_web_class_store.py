"""A class's SQLite file (ghostbusters.web.class_store): names, rows, durability, the CSV."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ghostbusters.errors import GhostbustersError
from ghostbusters.web.class_store import (
    CSV_COLUMNS,
    ClassStore,
    check_class_name,
    class_path,
    export_csv,
)

SETUP = {"mode": "hunt", "layout": "smallHunt", "ghosts": "clockwise", "sensor": "sonar",
         "inference": "exact"}
REPO = Path(__file__).resolve().parent.parent


def _result(score: int, caught: int = 1, missed: int = 0) -> dict:
    return {"score": score, "won": caught == 2, "turns": 10 + score, "caught": caught,
            "missed": missed, "ghosts": 2}


@pytest.mark.parametrize("name", ["", "a/b", "..", ".hidden", "a b", "x" * 65, "é", "a\x00",
                                  "-lead", "c:d", "a\\b"])
def test_a_class_name_is_never_a_path(name):
    with pytest.raises(GhostbustersError, match="a class name is 1 to 64 letters"):
        check_class_name(name)


def test_class_path_is_name_dot_sqlite3_in_the_class_folder(tmp_path):
    assert class_path("cs188-fall_2026", tmp_path) == tmp_path / "cs188-fall_2026.sqlite3"
    assert class_path("x" * 64, "classes") == Path("classes") / ("x" * 64 + ".sqlite3")


def test_games_and_results_round_trip_and_resume(tmp_path):
    path = class_path("cs", tmp_path / "new" / "folder")  # missing folders are made
    with ClassStore(path) as store:
        assert store.latest_game() is None and store.count() == 0
        first = store.add_game(11, {**SETUP, "not a setup key": 1})
        assert (first.number, first.seed, first.setup) == (1, 11, SETUP)
        store.add_result(1, "ann", "s1", _result(5, caught=2))
        second = store.add_game(12, {**SETUP, "mode": "bust"})
        store.add_result(2, "bob", "s2", _result(-3, caught=1, missed=2))
        store.add_result(2, "cy", "s3", {**_result(1), "seed": 13})  # the tab restarted
        with pytest.raises(GhostbustersError, match="no game 3"):
            store.add_result(3, "dee", "s4", _result(1))
    assert oct(path.stat().st_mode & 0o777) == "0o600"
    with ClassStore(path, create=False) as store:
        assert store.latest_game() == second
        rows = store.results()
        assert [r["student"] for r in rows] == ["ann", "bob", "cy"] and store.count() == 3
        assert [r["student"] for r in store.results(game=2)] == ["bob", "cy"]
        assert [(r["class_seed"], r["seed"]) for r in rows] == [(11, 11), (12, 12), (12, 13)]
    assert list(rows[0]) == list(CSV_COLUMNS)
    assert {k: rows[1][k] for k in ("game", "class_seed", "seed", "mode", "score", "won", "caught",
                                    "missed")} == \
        {"game": 2, "class_seed": 12, "seed": 12, "mode": "bust", "score": -3, "won": False,
         "caught": 1, "missed": 2}


def test_export_writes_every_game_atomically_and_never_over_a_file(tmp_path):
    with ClassStore(class_path("cs", tmp_path)) as store:
        store.add_game(3, SETUP)
        for i, name in enumerate(["ann", "=HYPERLINK(\"x\")", "bo,b \"q\""]):
            store.add_result(1, name, f"s{i}", _result(i))
    out = tmp_path / "out.csv"
    assert export_csv("cs", out, tmp_path) == 3
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["student"] for r in rows] == ["ann", "'=HYPERLINK(\"x\")", "bo,b \"q\""]
    assert [r["score"] for r in rows] == ["0", "1", "2"]
    assert rows[0]["seed"] == rows[0]["class_seed"] == "3" and rows[0]["layout"] == "smallHunt"
    before = out.read_bytes()
    with pytest.raises(GhostbustersError, match="already exists; add --force"):
        export_csv("cs", out, tmp_path)
    assert out.read_bytes() == before
    assert export_csv("cs", out, tmp_path, force=True) == 3
    assert sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".csv") == ["out.csv"]


def test_an_empty_class_exports_the_header_and_a_missing_class_is_one_line(tmp_path):
    ClassStore(class_path("empty", tmp_path)).close()
    assert export_csv("empty", tmp_path / "e.csv", tmp_path) == 0
    assert (tmp_path / "e.csv").read_text().splitlines() == [",".join(CSV_COLUMNS)]
    with pytest.raises(GhostbustersError, match="no such class"):
        export_csv("nobody", tmp_path / "n.csv", tmp_path)
    assert not (tmp_path / "nobody.sqlite3").exists() and not (tmp_path / "n.csv").exists()


def test_a_link_a_folder_or_another_file_is_refused(tmp_path):
    victim = tmp_path / "victim"
    victim.write_bytes(b"precious")
    (tmp_path / "link.sqlite3").symlink_to(victim)
    with pytest.raises(GhostbustersError, match="symbolic link"):
        ClassStore(tmp_path / "link.sqlite3")
    (tmp_path / "dir.sqlite3").mkdir()
    with pytest.raises(GhostbustersError, match="not a regular file"):
        ClassStore(tmp_path / "dir.sqlite3")
    (tmp_path / "text.sqlite3").write_text("not a database, just some words\n" * 40)
    with pytest.raises(GhostbustersError, match="not readable as a class file"):
        ClassStore(tmp_path / "text.sqlite3")
    import sqlite3
    other = sqlite3.connect(tmp_path / "other.sqlite3")
    other.execute("CREATE TABLE t (x)")
    other.close()
    with pytest.raises(GhostbustersError, match="not a class file"):
        ClassStore(tmp_path / "other.sqlite3")
    assert victim.read_bytes() == b"precious"


_WRITER = textwrap.dedent("""
    import sys, time
    from ghostbusters.web.class_store import ClassStore
    store = ClassStore(sys.argv[1])
    store.add_game(1, {"mode": "hunt"})
    for i in range(int(sys.argv[2])):
        store.add_result(1, f"s{i}", f"id{i}", {"score": i, "won": False, "turns": i,
                                                "ghosts": 2})
        print(i, flush=True)  # only after the commit returned
    time.sleep(60)
""")


def test_a_sigkill_loses_no_committed_game(tmp_path):
    """The writer is killed at once after its last commit returned: every game is there."""
    path = tmp_path / "k.sqlite3"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(path), "25"], env=env,
                            stdout=subprocess.PIPE, text=True)
    try:
        seen = [proc.stdout.readline() for _ in range(25)]
        assert seen[-1] == "24\n"
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert path.with_name("k.sqlite3-wal").exists()  # not checkpointed: the WAL holds them
    with ClassStore(path, create=False) as store:
        assert [r["score"] for r in store.results()] == list(range(25))
