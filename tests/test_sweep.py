"""``ghostbusters sweep``: the same tables whatever the executor, resumable, refusals in one line."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ghostbusters import allocator
from ghostbusters.cli import main
from ghostbusters.commands.sweep import play_cell
from ghostbusters.experiments.sweep import run_sweep, wilson
from ghostbusters.experiments.sweep_grid import load_sweep, spec_key

ROOT = Path(__file__).resolve().parent.parent

#: 2 maps x 2 modules x 3 blocks of seeds: 12 cells of 4 games.
SMALL = """\
games = 4
seeds = { start = 7, count = 3 }

[axes]
layout = ["oneHunt", "smallHunt"]
inference = ["exact", { module = "particle", particles = [50] }]
num_ghosts = 1
max_moves = 60
"""


def write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def sweep(path: Path, out: Path, *more: str) -> int:
    return main(["sweep", str(path), "--out", str(out), "--quiet", *more])


def cell_rows(out: Path) -> dict[str, list[dict[str, str]]]:
    """Every cell file's rows without the timings, by file name."""
    rows = {}
    for path in sorted((out / "cells").iterdir()):
        with path.open(newline="") as f:
            rows[path.name] = [{k: v for k, v in r.items() if k not in ("seconds", "cell_cpu")}
                               for r in csv.DictReader(f)]
    return rows


def test_cells_and_summary_are_the_same_with_two_workers(tmp_path, capsys):
    path = write(tmp_path, SMALL)
    assert sweep(path, tmp_path / "one") == 0
    assert sweep(path, tmp_path / "two", "--workers", "2", "--force-workers") == 0
    one, two = cell_rows(tmp_path / "one"), cell_rows(tmp_path / "two")
    assert len(one) == 12 and all(len(rows) == 4 for rows in one.values())
    assert one == two
    summary = (tmp_path / "one" / "summary.csv").read_text()
    assert summary == (tmp_path / "two" / "summary.csv").read_text()
    assert summary.count("\n") == 13
    # Each file is named by its cell's key, the SHA-256 of the cell's spec.
    grid = load_sweep(path)
    assert sorted(f"{c.key}.csv" for c in grid.cells()) == sorted(one)
    first = grid.cells()[0]
    assert first.key == spec_key(first.spec) and list(first.seeds) == [7, 8, 9, 10]
    assert [r["seed"] for r in one[f"{first.key}.csv"]] == ["7", "8", "9", "10"]
    assert (tmp_path / "one" / "failures.csv").read_text().count("\n") == 1  # a header alone


def test_a_cell_plays_what_run_plays(tmp_path, capsys):
    path = write(tmp_path, SMALL)
    assert sweep(path, tmp_path / "out") == 0
    cell = next(c for c in load_sweep(path).cells()
                if c.spec["layout"] == "smallHunt" and c.spec["inference"] == "exact"
                and c.spec["first_seed"] == 11)
    rows = cell_rows(tmp_path / "out")[f"{cell.key}.csv"]
    capsys.readouterr()
    assert main(["run", "-l", "smallHunt", "-k", "1", "--max-moves", "60", "-i", "exact",
                 "--seed", "11", "-n", "4"]) == 0
    games = [line.split() for line in capsys.readouterr().out.splitlines()
             if line.startswith("game ")]
    assert [(g[3], g[4], g[6], g[8]) for g in games] == [
        (r["seed"], "won" if r["won"] == "True" else "lost", r["score"], r["moves"])
        for r in rows]


def test_resume_plays_only_the_missing_cell(tmp_path, capsys):
    path, out = write(tmp_path, SMALL), tmp_path / "out"
    assert sweep(path, out) == 0
    summary = (out / "summary.csv").read_text()
    files = sorted((out / "cells").iterdir())
    # A second link to each file keeps its inode alive, so a rewritten file cannot reuse it.
    (tmp_path / "links").mkdir()
    for p in files:
        os.link(p, tmp_path / "links" / p.name)
    files[3].unlink()
    capsys.readouterr()
    assert sweep(path, out, "--resume") == 0
    assert "played 1, kept 11, failed 0" in capsys.readouterr().out
    after = sorted((out / "cells").iterdir())
    assert [p.name for p in after] == [p.name for p in files]
    assert [p.name for p in after if not os.path.samefile(p, tmp_path / "links" / p.name)] == [
        files[3].name]
    assert (out / "summary.csv").read_text() == summary


def test_three_sigkills_at_random_moments_then_resume_give_the_uninterrupted_table(tmp_path,
                                                                                   capsys):
    """Killed three times, each a seeded random number of cells (1 to 4) after the last and a
    random 0-30 ms later (mid-write, mid-play, mid-start), resumed each time: the same bytes."""
    import random

    grid = SMALL.replace("games = 4", "games = 1").replace("count = 3", "count = 6")
    path = write(tmp_path, grid)  # 24 cells
    assert sweep(path, tmp_path / "whole") == 0
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    rng = random.Random(25)
    done = 0
    for kill in range(3):
        more = ["--resume"] if kill else []
        child = subprocess.Popen([sys.executable, "-m", "ghostbusters", "sweep", str(path),
                                  "--out", str(out), "--quiet", *more], env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        target = done + rng.randint(1, 4)
        try:
            deadline = time.monotonic() + 60
            while not (out / "cells").is_dir() or sum(
                    p.suffix == ".csv" for p in (out / "cells").iterdir()) < target:
                assert child.poll() is None and time.monotonic() < deadline
                time.sleep(0.002)
            time.sleep(rng.uniform(0, 0.03))
            child.send_signal(signal.SIGKILL)
        finally:
            child.wait()
        done = sum(p.suffix == ".csv" for p in (out / "cells").iterdir())
        assert target <= done < 24 and not (out / "summary.csv").exists()
    capsys.readouterr()
    assert sweep(path, out, "--resume") == 0
    assert f"played {24 - done}, kept {done}" in capsys.readouterr().out
    assert (out / "summary.csv").read_bytes() == (tmp_path / "whole" / "summary.csv").read_bytes()
    assert cell_rows(out) == cell_rows(tmp_path / "whole")
    assert not [p for p in (out / "cells").iterdir() if p.name.startswith(".")]


def test_a_full_disk_stops_the_sweep_in_one_line_and_resume_finishes_it(tmp_path, capsys,
                                                                        monkeypatch):
    import errno

    path, out = write(tmp_path, SMALL), tmp_path / "out"
    assert sweep(path, tmp_path / "whole") == 0
    real, calls = os.fsync, []

    def fsync(fd):  # the disk fills up at the 12th write (sweep.json and 5 cells are done)
        calls.append(fd)
        if len(calls) >= 12:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    capsys.readouterr()
    assert sweep(path, out) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "is full (no space left on the device)" in err and "--resume goes on from them" in err
    monkeypatch.setattr(os, "fsync", real)
    kept = sorted(p.name for p in (out / "cells").iterdir())
    assert 1 <= len(kept) < 12 and not [n for n in kept if n.startswith(".")]
    assert not (out / "summary.csv").exists()
    assert sweep(path, out, "--resume") == 0
    assert f"played {12 - len(kept)}, kept {len(kept)}" in capsys.readouterr().out
    assert (out / "summary.csv").read_bytes() == (tmp_path / "whole" / "summary.csv").read_bytes()


@pytest.mark.parametrize("text, where, words", [
    ("games = 4\n[axes\nlayout = 'oneHunt'\n", ":2:", "not valid TOML"),
    ("games = 4\ncolour = 1\n[axes]\nlayout = 'oneHunt'\ninference = 'exact'\n", ":2:",
     "unknown key 'colour'"),
    ("games = 0\n[axes]\nlayout = 'oneHunt'\ninference = 'exact'\n", ":1:", "games"),
    ("games = 4\n[axes]\nlayout = 'oneHunt'\ninference = 'exact'\nspeed = 3\n", ":5:",
     "unknown axis 'speed'"),
    ("games = 4\n[axes]\nlayout = []\ninference = 'exact'\n", ":3:", "axis layout is empty"),
    ("games = 4\n[axes]\nlayout = 'noSuchMap'\ninference = 'exact'\n", ":3:", "noSuchMap"),
    ("games = 4\n[axes]\nlayout = 'oneHunt'\ninference = ['exact', 'nonsense:3']\n", ":4:",
     "nonsense"),
    ("games = 4\n[axes]\nlayout = 'oneHunt'\ninference = ['exact', 'exact']\n", ":4:",
     "given twice"),
    ("games = 4\n[axes]\nlayout = 'oneHunt'\n\ninference = [{ module = 'particle', "
     "particles = [0] }]\n", ":5:", "particles must be"),
    ("games = 4\nseeds = 3\n[axes]\nlayout = 'oneHunt'\ninference = 'exact'\n", ":2:",
     "seeds must be a table"),
    ("games = 4\n[axes]\nlayout = 'oneHunt'\ninference = 'exact'\nnum_ghosts = true\n", ":5:",
     "num_ghosts must be a whole number"),
    ("games = 4\n[axes]\nlayout = 'oneHunt'\n", ":2:", "needs inference"),
    # bust mode: an axis of the other mode is refused where it is written
    ("games = 4\n[axes]\nmode = 'bust'\nlayout = 'room'\nagent = 'greedy'\n", ":5:",
     "axis 'agent' is not an axis of bust cells"),
    ("games = 4\n[axes]\nmode = 'bust'\nlayout = 'room'\nmax_moves = 100\n", ":5:",
     "axis 'max_moves' is not an axis of bust cells"),
    ("games = 4\n[axes]\nlayout = 'room'\ninference = 'exact'\nbust_at = 0.5\n", ":5:",
     "axis 'bust_at' is not an axis of hunt cells"),
    ("games = 4\n[axes]\nmode = ['hunt', 'bust']\nlayout = 'room'\ninference = 'exact'\n"
     "probe = 'likely'\n", ":6:", "axis 'probe' is not an axis of hunt cells"),
    ("games = 4\n[axes]\nmode = 'chase'\nlayout = 'room'\n", ":3:", "a mode is one of hunt, bust"),
    ("games = 4\n[axes]\nmode = 'bust'\nlayout = 'room'\nprobe = ['info', 'advice']\n", ":5:",
     "probe must be one of info, likely"),
    ("games = 4\n[axes]\nmode = 'bust'\nlayout = 'room'\nbust_at = [0.5, 1.5]\n", ":5:",
     "bust_at must be in (0, 1]"),
    ("games = 4\n[axes]\nmode = 'bust'\nlayout = 'room'\nbust_at = '0.5'\n", ":5:",
     "bust_at must be a number"),
    ("games = 4\n[axes]\nmode = 'bust'\nlayout = 'room'\nmax_actions = 0\n", ":5:",
     "max_actions must be a whole number"),
    ("games = 4\n[axes]\nmode = 'bust'\nlayout = 'room'\nsensor = 'sonar'\n", ":5:",
     "bust mode reads colours"),
])
def test_a_bad_sweep_file_is_one_line_and_exit_2(tmp_path, capsys, text, where, words):
    path = write(tmp_path, text)
    assert sweep(path, tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"{path}{where}" in err and words in err
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_a_changed_sweep_is_refused_unless_forced(tmp_path, capsys):
    path, out = write(tmp_path, SMALL), tmp_path / "out"
    assert sweep(path, out) == 0
    assert sweep(path, out) == 2  # the same sweep again: --resume or --force
    assert "add --resume to finish it" in capsys.readouterr().err
    write(tmp_path, SMALL.replace("particles = [50]", "particles = [50, 20]"))
    assert sweep(path, out, "--resume") == 2
    err = capsys.readouterr().err
    assert "holds a different sweep; add --force" in err and err.count("\n") == 1
    # Forced and resumed: the 12 cells the two sweeps share are kept, 6 new ones played.
    assert sweep(path, out, "--resume", "--force") == 0
    assert "played 6, kept 12, failed 0" in capsys.readouterr().out
    assert (out / "summary.csv").read_text().count("\n") == 19


def test_failing_cells_are_recorded_and_the_sweep_goes_on(tmp_path, capsys):
    text = """\
games = 3
[axes]
layout = ["oneHunt", "smallHunt"]
inference = ["exact", "particle:5000000"]
num_ghosts = [1, 2]
max_moves = 40
"""
    path, out = write(tmp_path, text), tmp_path / "out"
    assert sweep(path, out, "--memory-budget", "200M") == 1
    printed = capsys.readouterr().out
    assert "played 3, kept 0, failed 5" in printed
    with (out / "failures.csv").open(newline="") as f:
        failures = list(csv.DictReader(f))
    reasons = {(r["layout"], r["num_ghosts"], r["inference"]): r["reason"] for r in failures}
    assert "oneHunt has 1 ghost starts; 2 ghosts is too many" in reasons[("oneHunt", "2", "exact")]
    assert "over --memory-budget 200.0 MiB" in reasons[("smallHunt", "1", "particle:5000000")]
    assert len(reasons) == 5
    with (out / "summary.csv").open(newline="") as f:
        assert [(r["layout"], r["num_ghosts"], r["inference"]) for r in csv.DictReader(f)] == [
            ("oneHunt", "1", "exact"), ("smallHunt", "1", "exact"), ("smallHunt", "2", "exact")]
    # --resume plays the failed cells again (and they fail again, for the same reasons).
    capsys.readouterr()
    assert sweep(path, out, "--resume", "--memory-budget", "200M") == 1
    assert "played 0, kept 3, failed 5" in capsys.readouterr().out


def play_or_die(spec, memory, copies):
    """``play_cell``, except that one cell kills its worker process."""
    if (spec["layout"], spec["inference"], spec["first_seed"]) == ("oneHunt", "exact", 7):
        os._exit(3)
    return play_cell(spec, memory, copies)


def test_a_cell_that_kills_its_worker_is_recorded_and_the_others_are_played(tmp_path, capsys):
    path = write(tmp_path, SMALL)
    assert sweep(path, tmp_path / "whole") == 0
    grid = load_sweep(path)
    result = run_sweep(grid, tmp_path / "out", play_or_die, workers=2)
    # The cells in flight when it died are played again once; only the killer is lost.
    [(cell, reason)] = result.failures
    assert (cell.spec["layout"], cell.spec["inference"], cell.spec["first_seed"]) == (
        "oneHunt", "exact", 7)
    assert "a worker process died" in reason
    whole = (tmp_path / "whole" / "summary.csv").read_text().splitlines()
    assert (tmp_path / "out" / "summary.csv").read_text().splitlines() == [
        line for line in whole if not line.startswith(cell.key)]
    assert cell.key in (tmp_path / "out" / "failures.csv").read_text()


def play_or_kill_worker(spec, memory, copies):
    """``play_cell``, except that one cell kills its Dask worker process."""
    if (spec["layout"], spec["inference"], spec["first_seed"]) == ("smallHunt", "exact", 11):
        os.kill(os.getpid(), signal.SIGKILL)
    return play_cell(spec, memory, copies)


def test_a_lost_dask_worker_is_recorded_and_resume_finishes_the_sweep(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    import dask

    path = write(tmp_path, SMALL)
    assert sweep(path, tmp_path / "whole") == 0
    grid, out = load_sweep(path), tmp_path / "out"
    # No second try of a task whose worker died (Dask's default is 3): the loss reaches the
    # sweep, which records the cells that worker held and goes on with the others.
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                     dashboard_address=None) as cluster:
        result = run_sweep(grid, out, play_or_kill_worker, executor="dask",
                           scheduler=cluster.scheduler_address)
    lost = {c.key: reason for c, reason in result.failures}
    killer = next(c for c in grid.cells() if (c.spec["layout"], c.spec["inference"],
                                              c.spec["first_seed"]) == ("smallHunt", "exact", 11))
    assert killer.key in lost and len(lost) <= 4  # the killer, and what its worker held
    assert all("the cluster lost it" in reason for reason in lost.values())
    assert result.played == 12 - len(lost)
    capsys.readouterr()
    assert sweep(path, out, "--resume") == 0
    assert f"played {len(lost)}, kept {12 - len(lost)}, failed 0" in capsys.readouterr().out
    assert (out / "summary.csv").read_bytes() == (tmp_path / "whole" / "summary.csv").read_bytes()
    assert cell_rows(out) == cell_rows(tmp_path / "whole")


def square_or_kill_worker(x):
    """``x * x``, except that 13 kills its Dask worker process."""
    if x == 13:
        os.kill(os.getpid(), signal.SIGKILL)
    return x * x


def test_dask_tasks_of_several_items_lose_only_the_item_that_kills_its_worker():
    distributed = pytest.importorskip("distributed")
    import dask

    from ghostbusters.experiments.sweep_executors import Lost, run_dask

    # 40 items on 2 workers: tasks of 5 items. The tasks the dead worker held are played
    # again an item a task, so only 13 and what that worker held beside it alone are lost.
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                     dashboard_address=None) as cluster:
        results = list(run_dask(square_or_kill_worker, list(range(40)),
                                scheduler=cluster.scheduler_address))
    keys = [k for k, _ in results]
    assert sorted(keys) == list(range(40))  # every item once
    lost = {k for k, r in results if isinstance(r, Lost)}
    assert 13 in lost and len(lost) <= 3
    assert all(r == k * k for k, r in results if k not in lost)


def test_wilson_interval_exact_values():
    low, high = wilson(0, 10)
    assert low == 0.0 and high == pytest.approx(0.27753, abs=1e-5)
    low, high = wilson(5, 10)
    assert (low, high) == (pytest.approx(0.23659, abs=1e-5), pytest.approx(0.76341, abs=1e-5))
    assert wilson(10, 10) == (pytest.approx(0.72247, abs=1e-5), pytest.approx(1.0))


#: 2 maps x 2 modules x 10 blocks of one seed: 40 cells of one game.
FORTY = SMALL.replace("games = 4", "games = 1").replace("count = 3", "count = 10")


def test_dask_local_cluster_gives_the_local_tables_for_40_cells(tmp_path, capsys):
    pytest.importorskip("distributed")
    path = write(tmp_path, FORTY)
    assert sweep(path, tmp_path / "local") == 0
    assert sweep(path, tmp_path / "dask", "--executor", "dask", "--workers", "2",
                 "--force-workers") == 0
    assert "40 cells of 1 games; played 40" in capsys.readouterr().out
    local = cell_rows(tmp_path / "local")
    assert len(local) == 40 and cell_rows(tmp_path / "dask") == local
    assert ((tmp_path / "dask" / "summary.csv").read_text()
            == (tmp_path / "local" / "summary.csv").read_text())


def test_dask_scheduler_address_gives_the_local_tables(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    path = write(tmp_path, SMALL)
    assert sweep(path, tmp_path / "local") == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert sweep(path, tmp_path / "dask", "--executor", "dask", "--scheduler", address) == 0
    assert f"on {address}" in capsys.readouterr().out
    assert cell_rows(tmp_path / "dask") == cell_rows(tmp_path / "local")
    assert ((tmp_path / "dask" / "summary.csv").read_text()
            == (tmp_path / "local" / "summary.csv").read_text())


def test_parquet_cells_give_the_csv_table(tmp_path, capsys):
    pq = pytest.importorskip("pyarrow.parquet")
    path = write(tmp_path, SMALL)
    assert sweep(path, tmp_path / "csv") == 0
    assert sweep(path, tmp_path / "pq", "--format", "parquet") == 0
    assert ((tmp_path / "pq" / "summary.csv").read_text()
            == (tmp_path / "csv" / "summary.csv").read_text())
    files = sorted((tmp_path / "pq" / "cells").iterdir())
    assert [p.suffix for p in files] == [".parquet"] * 12
    table = pq.read_table(files[0])
    assert table.column_names[:2] == ["cell", "layout"] and table.num_rows == 4
    assert str(table.schema.field("won").type) == "bool"
    capsys.readouterr()
    assert sweep(path, tmp_path / "pq", "--format", "parquet", "--resume") == 0
    assert "played 0, kept 12" in capsys.readouterr().out


def test_scheduler_needs_dask_and_parquet_needs_pyarrow(tmp_path, capsys, monkeypatch):
    path = write(tmp_path, SMALL)
    assert sweep(path, tmp_path / "out", "--scheduler", "tcp://127.0.0.1:1") == 2
    assert "--scheduler needs --executor dask" in capsys.readouterr().err
    for name in ("pyarrow", "pyarrow.parquet", "distributed"):  # as if not installed
        monkeypatch.setitem(sys.modules, name, None)
    assert sweep(path, tmp_path / "out", "--format", "parquet") == 2
    err = capsys.readouterr().err
    assert "--format parquet needs pyarrow: pip install 'ghostbusters[parquet]'" in err
    assert sweep(path, tmp_path / "out", "--executor", "dask") == 2
    err = capsys.readouterr().err
    assert "--executor dask needs Dask: pip install 'ghostbusters[dask]'" in err
    assert err.count("\n") == 1 and not (tmp_path / "out").exists()


@pytest.mark.parametrize("path", sorted((ROOT / "examples" / "sweeps").glob("*.toml")),
                         ids=lambda p: p.name)
def test_the_example_sweeps_load(path):
    grid = load_sweep(path)
    assert len(grid.cells()) == len({c.key for c in grid.cells()}) >= 20


def test_a_cell_key_covers_the_map_text_and_the_version(tmp_path, capsys, monkeypatch):
    lay = tmp_path / "mine.lay"
    lay.write_text((ROOT / "layouts" / "oneHunt.lay").read_text())
    path, out = write(tmp_path, SMALL.replace('"oneHunt"', f'"{lay}"')), tmp_path / "out"
    assert sweep(path, out) == 0
    before = {c.spec["layout"]: c.key for c in load_sweep(path).cells()}
    # The same name, another map: its cells are new cells, and the sweep a different sweep.
    lay.write_text((ROOT / "layouts" / "oneHunt.lay").read_text().replace("%    P   %",
                                                                           "%   P    %"))
    after = {c.spec["layout"]: c.key for c in load_sweep(path).cells()}
    assert after[str(lay)] != before[str(lay)] and after["smallHunt"] == before["smallHunt"]
    capsys.readouterr()
    assert sweep(path, out, "--resume") == 2
    assert "holds a different sweep" in capsys.readouterr().err
    assert sweep(path, out, "--resume", "--force") == 0
    assert "played 6, kept 6, failed 0" in capsys.readouterr().out
    # Another version of the package: every cell is another cell.
    from ghostbusters.experiments import sweep_grid

    monkeypatch.setattr(sweep_grid, "__version__", "99.0")
    assert not {c.key for c in load_sweep(path).cells()} & set(after.values())


def test_a_worker_with_another_map_or_version_refuses_the_cell(tmp_path, capsys):
    from ghostbusters.errors import GhostbustersError

    cell = load_sweep(write(tmp_path, SMALL)).cells()[0]
    assert len(play_cell(cell.spec, None, 1)) == 4
    with pytest.raises(GhostbustersError, match="not the one the sweep was planned with"):
        play_cell({**cell.spec, "map": "0" * 64}, None, 1)
    with pytest.raises(GhostbustersError, match="the sweep 0.0.1: install the same version"):
        play_cell({**cell.spec, "version": "0.0.1"}, None, 1)
    bust = load_sweep(write(tmp_path, "games = 1\n[axes]\nmode = 'bust'\nlayout = 'oneHunt'\n"
                                      "num_ghosts = 1\n", "bust.toml")).cells()[0]
    assert len(play_cell(bust.spec, None, 1)) == 1
    with pytest.raises(GhostbustersError, match="not the one the sweep was planned with"):
        play_cell({**bust.spec, "map": "0" * 64}, None, 1)
    with pytest.raises(GhostbustersError, match="the sweep 0.0.1: install the same version"):
        play_cell({**bust.spec, "version": "0.0.1"}, None, 1)


def test_an_unreachable_scheduler_is_one_line_at_once_and_writes_nothing(tmp_path, capsys):
    pytest.importorskip("distributed")
    path = write(tmp_path, SMALL)
    clock = time.monotonic()
    assert sweep(path, tmp_path / "out", "--executor", "dask", "--scheduler",
                 "tcp://127.0.0.1:1") == 2
    assert time.monotonic() - clock < 5
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "--scheduler tcp://127.0.0.1:1: cannot reach a Dask scheduler there" in err
    assert not (tmp_path / "out").exists()


#: 1 map x 3 modules x 2 agents x 2 blocks: 12 cells of 3 games, for the plots.
PLOTTED = """\
games = 3
seeds = { start = 7, count = 2 }

[axes]
layout = "smallHunt"
inference = ["exact", { module = "particle", particles = [10, 50] }]
agent = ["greedy", "clairvoyant"]
num_ghosts = 1
max_moves = 60
"""


def test_plots_across_the_grid_pool_the_seed_blocks(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    from ghostbusters.experiments.sweep import pooled

    path, out = write(tmp_path, PLOTTED), tmp_path / "out"
    assert sweep(path, out, "--plots", str(tmp_path / "plots")) == 0
    printed = capsys.readouterr().out
    names = ["score_vs_particles.png", "time_vs_particles.png", "agents.png"]
    assert all(f"wrote {tmp_path / 'plots' / n}" in printed for n in names)
    assert all((tmp_path / "plots" / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in names)
    # Each point pools a combination's blocks of seeds: 6 games, the mean of its 2 cells.
    with (out / "summary.csv").open(newline="") as f:
        summary = list(csv.DictReader(f))
    combos = pooled(load_sweep(path), out)
    assert len(combos) == 6 and all(c.scores.size == 6 for c in combos)
    for c in combos:
        cells = [float(r["score_mean"]) for r in summary
                 if (r["inference"], r["agent"]) == (c.axes["inference"], c.axes["agent"])]
        assert c.scores.mean() == pytest.approx(sum(cells) / 2, abs=1e-6)  # 6 decimals
    # Only the plots, from the finished sweep; again into the same folder needs --force.
    assert sweep(path, out, "--resume", "--plots", str(tmp_path / "plots")) == 2
    assert "already exists" in capsys.readouterr().err
    score = (tmp_path / "plots" / names[0]).read_bytes()
    assert sweep(path, out, "--resume", "--force", "--plots", str(tmp_path / "again")) == 0
    assert "played 0, kept 12" in capsys.readouterr().out
    assert (tmp_path / "again" / names[0]).read_bytes() == score  # no dates in the file


def test_plots_of_a_grid_with_nothing_to_plot_are_one_line(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    path = write(tmp_path, SMALL.replace(', { module = "particle", particles = [50] }', ""))
    assert sweep(path, tmp_path / "out", "--plots", str(tmp_path / "plots")) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "varies neither a particle count nor the agent" in err
    assert not (tmp_path / "out").exists()  # said before a game is played


def test_plots_of_a_sweep_of_hunts_and_busts_are_of_its_hunt_cells(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    text = ("games = 2\n[axes]\nmode = ['hunt', 'bust']\nlayout = 'oneHunt'\nnum_ghosts = 1\n"
            "inference = ['exact', { module = 'particle', particles = [10, 50] }]\n")
    path = write(tmp_path, text)
    assert sweep(path, tmp_path / "out", "--plots", str(tmp_path / "plots")) == 0
    printed = capsys.readouterr().out
    assert f"wrote {tmp_path / 'plots' / 'score_vs_particles.png'}" in printed
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == [
        "score_vs_particles.png", "time_vs_particles.png"]


def test_per_cell_cpu_counts_each_process_from_its_first_reading_to_its_last():
    from ghostbusters.errors import GhostbustersError
    from ghostbusters.experiments.bench_sweep import per_cell_cpu

    # Two workers: 2 cells after the first one's first (1.5 s), 1 after the other's (1 s).
    assert per_cell_cpu([[1.0, 1.5, 2.5], [0.0, 1.0]]) == (pytest.approx(2.5 / 3), 3)
    # From the reading after the first two (a client hearing 2 workers' first cells).
    assert per_cell_cpu([[0.0, 0.1, 0.3, 0.6, 1.0]], 2) == (pytest.approx(0.35), 2)
    with pytest.raises(GhostbustersError, match="at least two cells per worker"):
        per_cell_cpu([[1.0], [2.0]])


def test_the_sweep_benchmark_meters_every_process_it_ran(tmp_path):
    from ghostbusters.experiments.bench_sweep import TINY, measure, read_stamps

    here = measure(TINY, 4, False)
    # In process, one process: its clock per cell, from its first cell to its last, is the
    # whole cost (no interpreter start: far less than a second); nothing else to add.
    assert (here.cells, here.games, here.client_cpu) == (4, 4, 0.0)
    assert 0 < here.cpu == here.worker_cpu < 1.0
    pytest.importorskip("distributed")
    dask = measure(TINY, 6, True)
    assert (dask.cells, dask.games) == (6, 6)
    assert dask.worker_cpu > 0 and dask.client_cpu > 0 and dask.cpu < 1.0
    assert 0 < dask.task_cpu < dask.worker_cpu  # the worker's other threads count too
    (tmp_path / "stamps-12.txt").write_text("0.5 0.25\n0.75 0.5\n")
    assert read_stamps(tmp_path) == {12: [(0.5, 0.25), (0.75, 0.5)]}


def cluster_settings(_item):
    """What the worker this runs on was started with: its allocator setting, its profiler and
    its event loop's tick (ms), and the floor its tasks gave glibc's mmap threshold."""
    from distributed import get_worker

    from ghostbusters import allocator

    callbacks = get_worker().periodic_callbacks
    return (os.environ.get("MALLOC_TRIM_THRESHOLD_"), "profile" in callbacks,
            callbacks["tick"].callback_time, allocator._raised)


def test_the_sweeps_local_cluster_is_tuned_and_a_given_cluster_is_not(monkeypatch):
    distributed = pytest.importorskip("distributed")
    import dask

    from ghostbusters.experiments.sweep_executors import run_dask

    # Restored after the test, even once a default cluster below has set it in os.environ.
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "")
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_")
    ours = sorted(result for _, result in run_dask(cluster_settings, [0, 1], workers=2))
    assert ours == [(None, False, 1000, allocator.DEFAULT_FLOOR)] * 2
    assert "MALLOC_TRIM_THRESHOLD_" not in os.environ
    assert dask.config.get("distributed.worker.profile.enabled") is True  # only for our cluster
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        given = [r for _, r in run_dask(cluster_settings, [0], scheduler=cluster.scheduler_address)]
    # Dask's own defaults: a user's cluster is theirs (its allocator's thresholds fixed).
    assert given == [("65536", True, 20, 0)]


def floor_in_worker(_item):
    from ghostbusters import allocator

    return allocator._raised


def test_the_local_pools_workers_give_glibc_its_floor(monkeypatch):
    from ghostbusters.experiments.sweep_executors import run_local

    # A LocalCluster started in this process (the Dask tests above) leaves its nanny's
    # MALLOC_TRIM_THRESHOLD_ in os.environ: workers spawned under it keep glibc's fixed
    # thresholds, and rightly set no floor.
    for name in allocator.FIXING_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.delenv("GLIBC_TUNABLES", raising=False)
    results = [r for _, r in run_local(floor_in_worker, [0, 1, 2], workers=2)]
    assert results == [allocator.DEFAULT_FLOOR] * 3


# -- bust mode ------------------------------------------------------------------------------------

#: The advisor against the baseline at two thresholds on room: 4 cells of 5 games.
BUST = """\
games = 5
seeds = { start = 100000, count = 1 }

[axes]
mode = "bust"
layout = "room"
bust_at = [0.5, 0.7]
probe = ["info", "likely"]
max_actions = 300
"""


def test_a_bust_cell_plays_what_compare_bust_plays(tmp_path, capsys):
    from ghostbusters.experiments.bust_compare import BustPlan, play_bust, run_bust_comparison
    from ghostbusters.experiments.compare import map_chunks
    from ghostbusters.world import World

    path = write(tmp_path, BUST)
    assert sweep(path, tmp_path / "out") == 0
    rows = cell_rows(tmp_path / "out")
    world = World.from_spec("room", "clockwise", "colour")
    seeds = list(range(100000, 100005))
    compared = run_bust_comparison(world, 5, 100000, bust_at=(0.5, 0.7), max_actions=300)
    summary = {(r["bust_at"], r["probe"]): r
               for r in csv.DictReader((tmp_path / "out" / "summary.csv").open(newline=""))}
    assert len(summary) == 4
    for cell in load_sweep(path).cells():
        probe, bust_at = cell.spec["probe"], cell.spec["bust_at"]
        # game for game: compare --bust's own play, in batches of two seeds (the cell: one batch)
        games = [r[0] for r in map_chunks(play_bust, BustPlan(world, ((probe, bust_at),),
                                                               "exact", 300), seeds, batch=2)]
        assert [(r["seed"], r["probes"], r["misses"], r["score"], r["finished"], r["actions"])
                for r in rows[f"{cell.key}.csv"]] == [
            (str(s), str(g.probes), str(g.misses), str(g.score), str(g.finished), str(g.actions))
            for s, g in zip(seeds, games)]
        # and its summary is compare --bust's row
        want = next(r for r in compared.rows if (r.probe, r.bust_at) == (probe, bust_at))
        got = summary[(str(bust_at), probe)]
        assert (float(got["probes_mean"]), float(got["probes_ci95"]), float(got["misses_mean"]),
                float(got["score_mean"]), float(got["finished"])) == (
            round(want.mean_probes, 6), round(want.probes_ci95, 6), round(want.mean_misses, 6),
            round(want.mean_score, 6), round(want.finished, 6))
    out = capsys.readouterr().out
    assert "4 cells of 5 games; played 4" in out and "saved vs likely" in out


def test_a_sweep_of_hunts_and_busts_keeps_the_hunt_cells_and_resumes(tmp_path, capsys):
    text = ("games = 2\n[axes]\nmode = ['hunt', 'bust']\nlayout = 'room'\n"
            "inference = 'exact'\nnum_ghosts = 1\n")
    path = write(tmp_path, text)
    hunt_only = write(tmp_path, text.replace("mode = ['hunt', 'bust']", "mode = 'hunt'"),
                      "hunt.toml")
    both = load_sweep(path).cells()
    assert [c.mode for c in both] == ["hunt", "bust"]
    # a hunt cell is the cell of a sweep of hunts alone: the same spec and key
    assert both[0] == load_sweep(hunt_only).cells()[0] and "mode" not in both[0].spec
    out = tmp_path / "out"
    assert sweep(path, out) == 0
    header = (out / "summary.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["cell", "mode"] and {"win_rate", "probes_mean", "agent", "probe"} <= set(header)
    assert len(header) == len(set(header))
    with (out / "summary.csv").open(newline="") as f:
        hunt, bust = csv.DictReader(f)
    assert (hunt["mode"], hunt["agent"], hunt["probe"], hunt["probes_mean"]) == ("hunt", "greedy", "", "")
    assert (bust["mode"], bust["agent"], bust["probe"], bust["win_rate"]) == ("bust", "", "info", "")
    assert hunt["score_mean"] and bust["score_mean"]
    assert sweep(path, out, "--resume") == 0
    assert "played 0, kept 2, failed 0" in capsys.readouterr().out


def test_dask_local_cluster_gives_the_local_bust_tables(tmp_path, capsys):
    pytest.importorskip("distributed")
    path = write(tmp_path, BUST.replace("count = 1", "count = 2").replace("games = 5", "games = 2"))
    assert sweep(path, tmp_path / "local") == 0
    assert sweep(path, tmp_path / "dask", "--executor", "dask", "--workers", "2",
                 "--force-workers") == 0
    local = cell_rows(tmp_path / "local")
    assert len(local) == 8 and cell_rows(tmp_path / "dask") == local
    assert ((tmp_path / "dask" / "summary.csv").read_text()
            == (tmp_path / "local" / "summary.csv").read_text())


def test_a_failing_bust_cell_is_recorded_and_a_bust_sweep_has_no_plots(tmp_path, capsys):
    # oneHunt has one ghost start: its cell of 2 ghosts fails on its worker, room's is played
    path = write(tmp_path, "games = 2\n[axes]\nmode = 'bust'\nlayout = ['room', 'oneHunt']\n"
                           "num_ghosts = 2\n")
    out = tmp_path / "out"
    assert sweep(path, out) == 1
    with (out / "failures.csv").open(newline="") as f:
        failures = list(csv.DictReader(f))
    assert [(r["mode"], r["layout"], r["probe"]) for r in failures] == [("bust", "oneHunt", "info")]
    assert "ghost start" in failures[0]["reason"]
    assert len((out / "summary.csv").read_text().splitlines()) == 2  # the header and room's cell
    capsys.readouterr()
    pytest.importorskip("matplotlib")
    assert sweep(path, out, "--resume", "--plots", str(tmp_path / "plots")) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[-1].startswith("ghostbusters: error: --plots: the plots are of hunt cells")
    assert "Traceback" not in "".join(err) and not (tmp_path / "plots").exists()


def test_failing_cells_of_a_sweep_of_hunts_and_busts_are_named_by_their_own_axes(tmp_path, capsys):
    path = write(tmp_path, "games = 1\n[axes]\nmode = ['hunt', 'bust']\n"
                           "layout = ['room', 'oneHunt']\ninference = 'exact'\nnum_ghosts = 2\n")
    assert sweep(path, tmp_path / "out") == 1
    failed = [line for line in capsys.readouterr().out.splitlines() if line.startswith("failed:")]
    assert [line.split()[2:4] for line in failed] == [["hunt", "oneHunt"], ["bust", "oneHunt"]]
