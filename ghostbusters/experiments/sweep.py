"""Sweeps: every cell of a grid (:mod:`~ghostbusters.experiments.sweep_grid`) played, one file
per cell, resumable, and a summary table.

The map of this module
----------------------
- :func:`run_sweep` -- check ``--out`` (:func:`prepare_out`), play the cells not done yet on
  an executor (:mod:`~ghostbusters.experiments.sweep_executors`), write each cell's rows as it
  comes back (:func:`write_cell`), record the failures, and summarise every done cell.
- :func:`run_cell` -- one cell's work, on whatever worker: its games (through the ``play``
  the command line passes in: ``run``'s batched games and memory budget), as rows; a cell
  that fails comes back with its reason instead.
- :func:`cell_done` -- a cell's file is there, whole, and holds this cell's spec and seeds
  (``--resume`` skips it).
- :func:`summarise` -- per cell (:func:`metrics`): games, wins and the win rate with its
  Wilson 95% interval, the mean score with its normal 95% interval, the mean moves; a bust
  cell's share finished (Wilson), mean probes and score (normal 95%) and misses.
- :func:`pooled` -- the games of every combination of the axes, its blocks of seeds pooled
  (what the printed table and the plots show); :func:`pooled_row` its summary.

What ``--out DIR`` holds
------------------------
- ``sweep.json`` -- the sweep's canonical spec and its key: a different sweep in the same
  folder is refused unless ``--force`` (and ``--resume`` keeps the cells the two share, since
  a cell's file is named by its own spec's key).
- ``cells/KEY.csv`` (or ``KEY.parquet``) -- one row per game: :data:`ROW_FIELDS` (a bust
  cell's: :data:`BUST_ROW_FIELDS`, ``compare --bust``'s columns). Each is
  written whole or not at all (:mod:`ghostbusters.files`), so a sweep killed at any moment
  leaves only whole cells, and ``--resume`` redoes exactly the missing ones.
- ``failures.csv`` -- the cells that failed and why (a refusal of the memory budget, a map
  with too few ghost starts, ...); they are played again by ``--resume``.
- ``summary.csv`` -- :func:`summarise` of the done cells, in grid order. It holds no timings,
  so it is the same file whatever the executor, the workers or the interruptions.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ghostbusters import __version__
from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.agent_compare import Z95, mean_ci
from ghostbusters.experiments.sweep_executors import (
    Lost,
    check_scheduler,
    require_dask,
    run_dask,
    run_local,
)
from ghostbusters.experiments.sweep_grid import ALL_AXES, AXES, BUST_AXES, MODE_AXES, Cell, Sweep
from ghostbusters.files import path_kind, read_capped, read_text, write_json, write_with
from ghostbusters.game.bust_batch import BustResult
from ghostbusters.game.loop import GameResult

SWEEP_FILE = "sweep.json"
CELLS = "cells"
SUMMARY_FILE = "summary.csv"
FAILURES_FILE = "failures.csv"
FORMATS = ("csv", "parquet")
#: A cell file's columns.
#: ``seconds`` is the game's wall time in its batch (shared with the games beside it);
#: ``cell_cpu`` the CPU seconds the whole cell took on its worker, the same in each row (the
#: worker process's clock: on a Dask worker, its event loop's work during the cell too).
ROW_FIELDS = ("cell", *AXES, "seed", "won", "score", "moves", "captured", "resets", "seconds",
              "cell_cpu")
#: A summary row's columns.
SUMMARY_FIELDS = ("cell", *AXES, "first_seed", "games", "wins", "win_rate", "win_lo", "win_hi",
                  "score_mean", "score_ci95", "moves_mean")
FAILURE_FIELDS = ("cell", *AXES, "first_seed", "reason")
#: A bust cell file's columns: ``compare --bust``'s per game (probes, missed busts, score,
#: every ghost busted within ``max_actions``, the actions taken), then the timings as above.
BUST_ROW_FIELDS = ("cell", "mode", *BUST_AXES, "seed", "probes", "misses", "score", "finished",
                   "actions", "seconds", "cell_cpu")
#: A bust summary row's columns: the share finished with its Wilson 95% interval, the mean
#: probes and score with their normal 95% intervals (``compare --bust``'s table), the misses.
BUST_SUMMARY_METRICS = ("finished", "finished_lo", "finished_hi", "probes_mean", "probes_ci95",
                        "misses_mean", "score_mean", "score_ci95")
#: A hunt summary row's columns after its cell, axes, first seed and games.
HUNT_SUMMARY_METRICS = SUMMARY_FIELDS[len(AXES) + 3:]
#: The most one cell's file may be (10^7 games of about 150 bytes).
MAX_CELL_BYTES = 2 * 1024**3
#: A temporary file of :func:`ghostbusters.files.write_with` left by a killed sweep.
_LEFT_OVER = re.compile(r"^\.[0-9a-f]{64}\.(csv|parquet)\.[0-9a-f]{12}\.tmp$")
PARQUET_HINT = "pip install 'ghostbusters[parquet]' (pyarrow)"

#: ``play(spec, memory, copies)``: the games of a cell (see :func:`run_cell`): a hunt cell's
#: :class:`GameResult`, a bust cell's :class:`BustResult`, in seed order.
Play = Callable[[dict[str, Any], "int | None", int], Sequence["GameResult | BustResult"]]


def row_fields(cell: Cell) -> tuple[str, ...]:
    """The columns of ``cell``'s file."""
    return ROW_FIELDS if cell.mode == "hunt" else BUST_ROW_FIELDS


def table_fields(modes: Sequence[str], tail: Sequence[str]) -> tuple[str, ...]:
    """The columns of a table of cells of ``modes`` (``summary.csv``, ``failures.csv``): the
    cell, its mode (when a mode is bust), the axes of those modes, then ``tail``. A sweep of
    hunts alone has the columns it had before bust mode."""
    axes = (MODE_AXES[modes[0]] if len(modes) == 1 else
            [a for a in ALL_AXES if a != "mode" and any(a in MODE_AXES[m] for m in modes)])
    return ("cell", *(["mode"] if "bust" in modes else []), *axes, *tail)


def summary_fields(modes: Sequence[str]) -> tuple[str, ...]:
    """The columns of ``summary.csv`` for cells of ``modes`` (the score's once for both)."""
    metrics = dict.fromkeys([*(HUNT_SUMMARY_METRICS if "hunt" in modes else ()),
                             *(BUST_SUMMARY_METRICS if "bust" in modes else ())])
    return table_fields(modes, ("first_seed", "games", *metrics))


@dataclass(frozen=True)
class CellJob:
    """What a worker needs for one cell: ``play``, the cell, the memory budget (``None``: the
    worker's default) and how many cells run at once on its machine (``copies``)."""

    play: Play
    cell: Cell
    memory: int | None
    copies: int


@dataclass(frozen=True)
class CellOutcome:
    """A cell's rows, or why it failed."""

    key: str
    rows: list[dict[str, Any]] | None
    reason: str = ""


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: the summary rows (grid order), the failures, counts."""

    summary: list[dict[str, Any]]
    failures: list[tuple[Cell, str]]
    played: int
    skipped: int
    seconds: float
    cells: int = 0
    games: int = 0


def game_row(cell: Cell, result: GameResult | BustResult, seed: int,
             cell_cpu: float) -> dict[str, Any]:
    """The row of the game of ``seed`` in a cell file (:data:`ROW_FIELDS`, a bust cell's
    :data:`BUST_ROW_FIELDS`)."""
    spec = cell.spec
    if isinstance(result, BustResult):
        return {"cell": cell.key, "mode": cell.mode, **{a: spec[a] for a in BUST_AXES},
                "seed": seed, "probes": result.probes, "misses": result.misses,
                "score": result.score, "finished": result.finished, "actions": result.actions,
                "seconds": result.seconds, "cell_cpu": round(cell_cpu, 6)}
    return {"cell": cell.key, **{a: spec[a] for a in AXES}, "seed": result.seed,
            "won": result.won, "score": result.score, "moves": result.moves,
            "captured": result.captured, "resets": result.stats.get("resets", 0),
            "seconds": result.seconds, "cell_cpu": round(cell_cpu, 6)}


def run_cell(job: CellJob) -> CellOutcome:
    """Play one cell (on a worker): its rows, or its failure and the reason in one line."""
    clock = time.process_time()
    try:
        results = job.play(job.cell.spec, job.memory, job.copies)
    except GhostbustersError as exc:
        return CellOutcome(job.cell.key, None, str(exc))
    except MemoryError:
        return CellOutcome(job.cell.key, None, "out of memory")
    except Exception as exc:  # a plug-in's bug: recorded, and the sweep goes on
        return CellOutcome(job.cell.key, None, f"{type(exc).__name__}: {exc}")
    cpu = time.process_time() - clock
    return CellOutcome(job.cell.key, [game_row(job.cell, r, seed, cpu)
                                      for r, seed in zip(results, job.cell.seeds)])


# -- files ----------------------------------------------------------------------------------------

def cell_path(out: Path, cell: Cell, fmt: str) -> Path:
    return out / CELLS / f"{cell.key}.{fmt}"


def _text(value: Any) -> str:
    """A value as a CSV cell holds it (``None`` as empty), to compare either format's rows."""
    return "" if value is None else str(value)


def _pyarrow() -> Any:
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise GhostbustersError(f"--format parquet needs pyarrow: {PARQUET_HINT}") from None
    return pyarrow


def write_cell(out: Path, cell: Cell, rows: list[dict[str, Any]], fmt: str) -> Path:
    """Write a cell's rows, whole or not at all, as ``cells/KEY.csv`` or ``.parquet`` (an
    earlier file of the same key is replaced: the key is the spec, so the rows are too)."""
    path = cell_path(out, cell, fmt)
    if fmt == "csv":
        data = _csv_text(row_fields(cell), rows).encode("utf-8")
        return write_with(path, lambda f: f.write(data), force=True, make_parents=True,
                          what="--out")
    pa = _pyarrow()
    table = pa.Table.from_pylist(rows)
    return write_with(path, lambda f: pa.parquet.write_table(table, f), force=True,
                      make_parents=True, what="--out")


def read_cell(path: Path, fmt: str) -> list[dict[str, str]]:
    """A cell file's rows, every value as text (as CSV holds it)."""
    if fmt == "csv":
        text = read_capped(path, MAX_CELL_BYTES, what="cell file").decode("utf-8")
        return list(csv.DictReader(io.StringIO(text, newline="")))
    pa = _pyarrow()
    try:
        rows = pa.parquet.read_table(pa.BufferReader(read_capped(path, MAX_CELL_BYTES,
                                                                 what="cell file"))).to_pylist()
    except (pa.ArrowException, OSError) as exc:
        raise GhostbustersError(f"{path}: not a Parquet file ({exc})") from None
    return [{k: _text(v) for k, v in row.items()} for row in rows]


def cell_done(out: Path, cell: Cell, fmt: str) -> bool:
    """``cell``'s file is a regular file whose rows are this cell's, one per seed in order."""
    path = cell_path(out, cell, fmt)
    if os.path.islink(path) or path_kind(path) != "file":
        return False
    try:
        rows = read_cell(path, fmt)
    except (GhostbustersError, UnicodeDecodeError, csv.Error):
        return False
    if [r.get("seed") for r in rows] != [str(s) for s in cell.seeds]:
        return False
    if list(rows[0]) != list(row_fields(cell)):  # another release's columns: played again
        return False
    expected = {"cell": cell.key, **{a: _text(cell.spec[a]) for a in cell.axes}}
    return all(all(r.get(k) == v for k, v in expected.items()) for r in rows)


def _csv_text(fields: Sequence[str], rows: Sequence[dict[str, Any]]) -> str:
    buffer = io.StringIO(newline="")
    # A table of hunt and bust cells leaves the other mode's columns empty.
    writer = csv.DictWriter(buffer, fieldnames=list(fields), restval="", extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def write_failures(out: Path, failures: Sequence[tuple[Cell, str]],
                   modes: Sequence[str] = ("hunt",)) -> None:
    """``failures.csv``: each failed cell, its axes and the reason (a header alone if none)."""
    rows = [{"cell": c.key, "mode": c.mode, **{a: c.spec[a] for a in c.axes},
             "first_seed": c.spec["first_seed"], "reason": reason} for c, reason in failures]
    data = _csv_text(table_fields(modes, FAILURE_FIELDS[len(AXES) + 1:]), rows).encode("utf-8")
    write_with(out / FAILURES_FILE, lambda f: f.write(data), force=True, make_parents=True,
               what="--out")


def _stored_key(out: Path) -> str | None:
    try:
        stored = json.loads(read_text(out / SWEEP_FILE, "sweep record"))
    except (GhostbustersError, ValueError):
        return None
    key = stored.get("key") if isinstance(stored, dict) else None
    return key if isinstance(key, str) else None


def prepare_out(out: Path, sweep: Sweep, fmt: str, resume: bool, force: bool) -> None:
    """Refuse ``--out`` unless it is new, or holds this sweep and ``--resume`` or ``--force``
    is given, or holds another one and ``--force`` is; then record the sweep there."""
    if path_kind(out, "--out") not in (None, "folder"):
        raise GhostbustersError(f"--out {out} exists and is not a folder")
    record = out / SWEEP_FILE
    if path_kind(record, "--out") is not None:
        key = _stored_key(out)
        if key != sweep.key and not force:
            what = "a different sweep" if key else f"an unreadable {SWEEP_FILE}"
            raise GhostbustersError(f"--out {out} holds {what}; add --force to replace it (with "
                                    "--resume the cells they share are kept), or choose another "
                                    "folder")
        if key == sweep.key and not (resume or force):
            raise GhostbustersError(f"--out {out} already holds this sweep; add --resume to "
                                    "finish it, or --force to play it again")
    elif not force:
        earlier = [n for n in (CELLS, SUMMARY_FILE, FAILURES_FILE)
                   if path_kind(out / n, "--out") is not None]
        if earlier:
            raise GhostbustersError(f"--out {out} holds {', '.join(earlier)} but no "
                                    f"{SWEEP_FILE}; add --force to use it, or choose another "
                                    "folder")
    write_json(record, {"key": sweep.key, "source": sweep.source, "format": fmt,
                        "ghostbusters": __version__, "sweep": sweep.spec},
               force=True, make_parents=True, what="--out")


def remove_left_overs(out: Path) -> None:
    """Remove the temporary files of cells a killed sweep was writing (only those names)."""
    folder = out / CELLS
    if path_kind(folder) != "folder" or os.path.islink(folder):
        return
    for entry in os.scandir(folder):
        if _LEFT_OVER.match(entry.name) and not entry.is_dir(follow_symlinks=False):
            try:
                os.unlink(entry.path)
            except OSError:
                pass


# -- summary --------------------------------------------------------------------------------------

def wilson(wins: int, games: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of the share ``wins / games`` (95% by default): unlike the
    normal one, it stays inside [0, 1] and is not empty at 0 or ``games`` wins."""
    p, z2 = wins / games, z * z
    centre = (p + z2 / (2 * games)) / (1 + z2 / games)
    half = z * math.sqrt(p * (1 - p) / games + z2 / (4 * games * games)) / (1 + z2 / games)
    return max(0.0, centre - half), min(1.0, centre + half)


def metrics(mode: str, rows: Sequence[dict[str, str]]) -> dict[str, Any]:
    """The summary of games of ``mode`` (a cell's, or a combination's pooled): a hunt's
    games, wins and win rate (Wilson 95%), mean score (normal 95%) and moves; a bust's share
    finished (Wilson 95%), mean probes and score (normal 95%, as ``compare --bust``) and misses."""
    import numpy as np

    games = len(rows)

    def column(name: str) -> Any:
        return np.array([int(r[name]) for r in rows], dtype=np.float64)

    mean, ci95, _ = mean_ci(column("score"))
    if mode == "bust":
        done = sum(r["finished"] == "True" for r in rows)
        low, high = wilson(done, games)
        probes, probes_ci95, _ = mean_ci(column("probes"))
        return {"games": games, "finished": round(done / games, 6), "finished_lo": round(low, 6),
                "finished_hi": round(high, 6), "probes_mean": round(probes, 6),
                "probes_ci95": round(probes_ci95, 6),
                "misses_mean": round(float(column("misses").mean()), 6),
                "score_mean": round(mean, 6), "score_ci95": round(ci95, 6)}
    wins = sum(r["won"] == "True" for r in rows)
    low, high = wilson(wins, games)
    return {"games": games, "wins": wins, "win_rate": round(wins / games, 6),
            "win_lo": round(low, 6), "win_hi": round(high, 6), "score_mean": round(mean, 6),
            "score_ci95": round(ci95, 6), "moves_mean": round(float(column("moves").mean()), 6)}


def summarise(cell: Cell, rows: Sequence[dict[str, str]]) -> dict[str, Any]:
    """A cell's summary row (:func:`summary_fields`) from its file's rows."""
    return {"cell": cell.key, "mode": cell.mode, **{a: cell.spec[a] for a in cell.axes},
            "first_seed": cell.spec["first_seed"], **metrics(cell.mode, rows)}


@dataclass(frozen=True)
class Pooled:
    """One combination of the axes (``axes``) of a ``mode``, its blocks of seeds pooled:
    ``rows`` its games' rows; per game (a bust game's ``wins``: finished, ``moves``: actions),
    and ``cpu_per_game`` per cell (its CPU seconds over its games)."""

    axes: dict[str, Any]
    scores: Any  # (games,) float64 arrays
    wins: Any
    moves: Any
    cpu_per_game: Any  # (cells,)
    mode: str = "hunt"
    rows: tuple[dict[str, str], ...] = ()


def pooled(sweep: Sweep, out: Path, fmt: str = "csv") -> list[Pooled]:
    """Every combination with at least one done cell, in grid order (a failed cell's
    combination pools the others)."""
    import numpy as np

    groups: dict[tuple[Any, ...], list[list[dict[str, str]]]] = {}
    for cell in sweep.cells():
        path = cell_path(out, cell, fmt)
        if path_kind(path) != "file":
            continue
        key = (cell.mode, *(cell.spec[a] for a in cell.axes))
        groups.setdefault(key, []).append(read_cell(path, fmt))
    out_rows = []
    for (mode, *values), cells in groups.items():
        rows = [r for rows in cells for r in rows]
        won, moves = ("won", "moves") if mode == "hunt" else ("finished", "actions")
        out_rows.append(Pooled(
            dict(zip(MODE_AXES[mode], values)), np.array([float(r["score"]) for r in rows]),
            np.array([r[won] == "True" for r in rows]),
            np.array([float(r[moves]) for r in rows]),
            np.array([float(rows[0]["cell_cpu"]) / len(rows) for rows in cells]),
            mode, tuple(rows)))
    return out_rows


def pooled_row(p: Pooled) -> dict[str, Any]:
    """A pooled combination's summary: :func:`summary_fields` less the cell and first seed."""
    return {"mode": p.mode, **p.axes, **metrics(p.mode, p.rows)}


# -- the sweep ------------------------------------------------------------------------------------

def _outcomes(jobs: list[CellJob], executor: str, workers: int, scheduler: str | None,
              processes: bool) -> Iterator[tuple[int, Any]]:
    if executor == "dask":
        return run_dask(run_cell, jobs, workers, scheduler, processes)
    return run_local(run_cell, jobs, workers)


def run_sweep(sweep: Sweep, out: Path, play: Play, *, executor: str = "local", workers: int = 1,
              scheduler: str | None = None, processes: bool = True, fmt: str = "csv",
              resume: bool = False, force: bool = False, memory: int | None = None,
              on_cell: Callable[[Cell, bool], None] | None = None,
              on_start: Callable[[int, int], None] | None = None) -> SweepResult:
    """Play ``sweep``'s cells into ``out`` and summarise them (see the module docstring).

    ``play`` plays a cell's games (:data:`Play`); ``executor`` ``local`` (``workers``
    processes, here if one) or ``dask`` (at ``scheduler``, or a LocalCluster of ``workers``);
    ``memory`` the memory budget each worker checks a cell against; ``resume`` skips the
    cells already done; ``on_start(todo, done)`` and ``on_cell(cell, ok)`` hear the progress.
    """
    if fmt not in FORMATS:
        raise GhostbustersError(f"--format {fmt!r}: use one of {', '.join(FORMATS)}")
    if fmt == "parquet":
        _pyarrow()
    if executor not in ("local", "dask"):
        raise GhostbustersError(f"--executor {executor!r}: use local or dask")
    if executor == "dask":
        require_dask()  # before anything is written
        if scheduler:
            check_scheduler(scheduler)
    prepare_out(out, sweep, fmt, resume, force)
    if os.path.lexists(out / SUMMARY_FILE):  # an earlier run's: no stale table while this runs
        os.unlink(out / SUMMARY_FILE)
    clock = time.perf_counter()
    cells = sweep.cells()
    if resume:
        remove_left_overs(out)
    done = {c.key for c in cells if resume and cell_done(out, c, fmt)}
    todo = [c for c in cells if c.key not in done]
    if on_start is not None:
        on_start(len(todo), len(done))
    # One cell per worker at once on this machine (a given scheduler's workers: their own).
    copies = 1 if (executor == "dask" and scheduler) or workers <= 1 else workers
    jobs = [CellJob(play, c, memory, copies) for c in todo]
    order = {c.key: k for k, c in enumerate(cells)}
    failures: list[tuple[Cell, str]] = []
    write_failures(out, failures, sweep.modes)
    try:
        for k, outcome in _outcomes(jobs, executor, workers, scheduler, processes) if todo else ():
            cell = todo[k]
            if isinstance(outcome, Lost):
                outcome = CellOutcome(cell.key, None, outcome.reason)
            if outcome.rows is not None:
                write_cell(out, cell, outcome.rows, fmt)
            else:
                failures.append((cell, outcome.reason))
                failures.sort(key=lambda f: order[f[0].key])
                write_failures(out, failures, sweep.modes)
            if on_cell is not None:
                on_cell(cell, outcome.rows is not None)
        failed = {c.key for c, _ in failures}
        summary = [summarise(c, read_cell(cell_path(out, c, fmt), fmt)) for c in cells
                   if c.key not in failed]
        table = _csv_text(summary_fields(sweep.modes), summary).encode("utf-8")  # a header alone if none
        write_with(out / SUMMARY_FILE, lambda f: f.write(table), force=True, what="--out")
    except GhostbustersError as exc:  # a full disk, a lost scheduler: every whole cell stays
        raise GhostbustersError(f"{exc} (the cells written are kept: --resume goes on from "
                                "them)") from None
    return SweepResult(summary, failures, played=len(todo) - len(failures), skipped=len(done),
                       seconds=time.perf_counter() - clock, cells=len(cells),
                       games=sum(int(r["games"]) for r in summary))
