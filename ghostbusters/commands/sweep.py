"""``ghostbusters sweep``: the command line of :mod:`ghostbusters.experiments.sweep`.

- :func:`register` -- adds the ``sweep`` subcommand.
- :func:`cmd_sweep` -- reads the sweep file, runs the sweep with a progress bar over cells
  (stderr, only on a terminal), prints the table of each combination of the axes (its blocks
  of seeds pooled) and what was written; exit 1 when some cells failed (``failures.csv`` says
  why), 0 when every cell is done.
- :func:`play_cell` -- one cell's games as ``ghostbusters run`` plays them (its batched
  games, its memory budget check), a bust cell's as ``compare --bust`` plays them
  (:func:`play_bust_cell`): what every worker runs, local or on a cluster. A worker whose map
  (by its text's digest) or package version is not the cell's refuses the cell.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ghostbusters import __version__, budget
from ghostbusters.cli import (
    DEFAULT_STEP_TIMEOUT,
    check_run_budget,
    inference_spec,
    run_games,
    world_from_args,
)
from ghostbusters.commands.compare import parse_workers
from ghostbusters.errors import GhostbustersError
from ghostbusters.files import check_input
from ghostbusters.game.loop import GameResult
from ghostbusters.world import World

TYPE_CHECKING = False  # not typing's import: every command's start-up would load the bust games
if TYPE_CHECKING:
    from ghostbusters.game.bust_batch import BustResult

#: Summary columns the printed table shows besides the axes that vary.
#: The most rows printed (summary.csv has every cell).
MAX_PRINTED = 60


def _check_version(spec: dict[str, Any]) -> None:
    """Refuse a cell planned with another version of the package."""
    if spec["version"] != __version__:
        raise GhostbustersError(f"this worker runs ghostbusters {__version__}, the sweep "
                                f"{spec['version']}: install the same version on every worker")


def _check_map(spec: dict[str, Any], world: World) -> None:
    """Refuse a cell planned with another text of its map."""
    from ghostbusters.experiments.sweep_grid import map_digest

    if map_digest(world.board.text) != spec["map"]:
        raise GhostbustersError(f"the map {spec['layout']} on this worker is not the one the "
                                "sweep was planned with (its text differs)")


def play_cell(spec: dict[str, Any], memory: int | None,
              copies: int) -> list[GameResult] | list[BustResult]:
    """The games of the cell ``spec``, as ``run --games`` plays them (a bust cell's:
    :func:`play_bust_cell`), after the memory budget (``memory``, or the worker's default;
    ``copies`` cells at once on this machine)."""
    if memory is not None:
        budget.set_budget(memory)
    _check_version(spec)
    if spec.get("mode", "hunt") == "bust":
        return play_bust_cell(spec, copies)
    args = argparse.Namespace(
        layout=spec["layout"], ghosts=spec["ghosts"], sensor=spec["sensor"],
        num_ghosts=spec["num_ghosts"], max_moves=spec["max_moves"], agent=spec["agent"],
        inference=spec["inference"], particles=None, resampling=None,
        seed=spec["first_seed"], games=spec["games"], step_timeout=DEFAULT_STEP_TIMEOUT)
    world = world_from_args(args)
    _check_map(spec, world)
    module = inference_spec(args)
    check_run_budget(args, world, copies=copies)
    from ghostbusters import kernels

    compiled = kernels.ENABLED  # the budget may switch the compiled kernels off for a cell
    try:
        return list(run_games(args, world, module, [], []))
    finally:
        kernels.ENABLED = compiled


def play_bust_cell(spec: dict[str, Any], copies: int) -> list[BustResult]:
    """The games of the bust cell ``spec``, as ``compare --bust`` plays them (its
    :func:`~ghostbusters.experiments.bust_compare.play_bust` over its batches of seeds, its
    memory budget check), with the cell's one probe rule and threshold."""
    from ghostbusters.commands.compare import batch_size
    from ghostbusters.commands.compare_agents import check_bust_budget
    from ghostbusters.experiments.bust_compare import BustPlan, play_bust
    from ghostbusters.experiments.compare import map_chunks

    world = World.from_spec(spec["layout"], spec["ghosts"], spec["sensor"], spec["num_ghosts"])
    _check_map(spec, world)
    inference = spec["inference"]
    check_bust_budget(world, inference, spec["games"], 1, copies)
    plan = BustPlan(world, ((spec["probe"], float(spec["bust_at"])),), inference,
                    spec["max_actions"])
    seeds = list(range(spec["first_seed"], spec["first_seed"] + spec["games"]))
    per_seed = map_chunks(play_bust, plan, seeds, 1, None, batch_size([inference], world, {}, copies))
    return [results[0] for results in per_seed]


def _table(rows: list[dict[str, Any]], axes: list[str]) -> str:
    from tabulate import tabulate

    shown = [[*(r[a] for a in axes), r["games"],
              f"{r['win_rate']:.0%} [{r['win_lo']:.0%}, {r['win_hi']:.0%}]",
              f"{r['score_mean']:.1f} ± {r['score_ci95']:.1f}", f"{r['moves_mean']:.1f}"]
             for r in rows]
    return tabulate(shown, headers=[*axes, "games", "wins (95%)", "score (95%)", "moves"],
                    disable_numparse=True)


def _bust_table(rows: list[dict[str, Any]], axes: list[str]) -> str:
    """Bust cells' table: ``compare --bust``'s columns, with their 95% intervals, and the
    probes saved against ``likely`` with the same other settings (where the sweep has it)."""
    from tabulate import tabulate

    from ghostbusters.experiments.sweep_grid import BUST_AXES

    def others(r: dict[str, Any]) -> tuple[Any, ...]:
        return tuple(r[a] for a in BUST_AXES if a != "probe")

    likely = {others(r): r["probes_mean"] for r in rows if r["probe"] == "likely"}

    def saved(r: dict[str, Any]) -> str:
        base = likely.get(others(r))
        return f"{1 - r['probes_mean'] / base:.1%}" if base else ""

    shown = [[*(r[a] for a in axes), r["games"], f"{r['probes_mean']:.2f} ± {r['probes_ci95']:.2f}",
              saved(r), f"{r['misses_mean']:.2f}", f"{r['score_mean']:.1f} ± {r['score_ci95']:.1f}",
              f"{r['finished']:.0%} [{r['finished_lo']:.0%}, {r['finished_hi']:.0%}]"]
             for r in rows]
    return tabulate(shown, headers=[*axes, "games", "probes (95%)", "saved vs likely", "misses",
                                    "score (95%)", "finished (95%)"], disable_numparse=True)


def cmd_sweep(args: argparse.Namespace) -> int:
    from ghostbusters.experiments.sweep import SUMMARY_FILE, pooled, pooled_row, run_sweep
    from ghostbusters.experiments.sweep_grid import load_sweep

    if args.scheduler and args.executor != "dask":
        raise GhostbustersError("--scheduler needs --executor dask")
    # A LocalCluster of one worker would be a slower local run: two by default.
    default = "2" if args.executor == "dask" else "1"
    workers = parse_workers(args.workers or default, force=args.force_workers)
    sweep = load_sweep(check_input(args.sweep, "sweep file"))
    out = Path(args.out)
    if args.plots is not None:
        from ghostbusters.experiments.sweep_plots import check_plottable, pyplot

        pyplot()  # no matplotlib, or nothing to plot: said before the sweep, not after it
        check_plottable(sweep)

    from tqdm import tqdm

    show = not args.quiet and sys.stderr.isatty()
    bar = tqdm(desc="sweep", unit="cell", file=sys.stderr, disable=not show, leave=False)

    def started(todo: int, done: int) -> None:
        bar.reset(total=todo)
        if done:
            print(f"ghostbusters: resuming: {done} of {todo + done} cells done already",
                  file=sys.stderr)

    with bar:
        result = run_sweep(sweep, out, play_cell, executor=args.executor, workers=workers,
                           scheduler=args.scheduler, fmt=args.format, resume=args.resume,
                           force=args.force,
                           memory=budget.get_budget() if args.memory_budget else None,
                           on_start=started, on_cell=lambda _cell, _ok: bar.update(1))
    where = (f"on {args.scheduler}" if args.scheduler else
             f"with {workers} {'Dask' if args.executor == 'dask' else 'local'} worker(s)")
    print(f"{sweep.source}: {result.cells} cells of {sweep.games} games; played "
          f"{result.played}, kept {result.skipped}, failed {len(result.failures)}, "
          f"{result.seconds:.1f} s {where}")
    if result.summary:
        # One row per combination of the axes, its blocks of seeds pooled.
        rows = [pooled_row(p) for p in pooled(sweep, out, args.format)]
        from ghostbusters.experiments.sweep_grid import MODE_AXES

        for mode in sweep.modes:  # a table per mode: their columns differ
            shown = [r for r in rows[:MAX_PRINTED] if r["mode"] == mode]
            axes = [a for a in sweep.varying() if a in MODE_AXES[mode]]
            if shown:
                print((_table if mode == "hunt" else _bust_table)(shown, axes))
        if len(rows) > MAX_PRINTED:
            print(f"... and {len(rows) - MAX_PRINTED} more rows (every cell: "
                  f"{out / SUMMARY_FILE})")
    for cell, reason in result.failures:
        values = [cell.mode if a == "mode" else cell.spec[a] for a in sweep.varying()
                  if a == "mode" or a in cell.spec]  # (a mode's own axes)
        print(f"failed: {cell.key[:12]} {' '.join(str(v) for v in values)}"
              f" seed {cell.spec['first_seed']}: {reason}")
    print(f"wrote {SUMMARY_FILE}, failures.csv and cells/ to {out}")
    if args.plots is not None:
        from ghostbusters.experiments.sweep_plots import write_sweep_plots

        for path in write_sweep_plots(sweep, out, Path(args.plots), cells_fmt=args.format,
                                      force=args.force):
            print(f"wrote {path}")
    return 1 if result.failures else 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``sweep`` to the ``ghostbusters`` command."""
    p = sub.add_parser(
        "sweep", help="play a grid of settings (a TOML file), resumable, locally or on Dask",
        description="Play every cell of a sweep file's grid (maps x ghost models x sensors x "
                    "modules x agents x ... x blocks of seeds) and write one file of games per "
                    "cell, failures.csv and summary.csv (win rate, score and moves with 95% "
                    "intervals; with mode = \"bust\", compare --bust's probes, misses, score and "
                    "finished share) to --out. A cell's results depend on its settings and seeds "
                    "alone, never on the executor, the workers or the order.")
    p.add_argument("sweep", metavar="SWEEP.toml", help="the sweep file (see docs/sweeps.md)")
    p.add_argument("--out", "-o", required=True, metavar="DIR", help="the folder of results")
    p.add_argument("--resume", action="store_true",
                   help="keep the cells already in --out (a sweep stopped at any moment) and "
                        "play the others")
    p.add_argument("--force", action="store_true",
                   help="replace the results of another sweep in --out (with --resume: keep "
                        "the cells the two share), or play this one again")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local processes (default), or a Dask cluster: --scheduler ADDRESS, "
                        "else a LocalCluster of --workers workers (needs the [dask] extra)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="with --executor dask: the scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--workers", "-w", default=None,
                   help="local processes, or the LocalCluster's workers (default 1; 2 for "
                        "Dask); at most the CPU count")
    p.add_argument("--force-workers", action="store_true",
                   help="allow more --workers than this machine has CPUs")
    p.add_argument("--format", choices=("csv", "parquet"), default="csv",
                   help="the cell files' format (default csv; parquet needs pyarrow)")
    p.add_argument("--plots", default=None, metavar="DIR",
                   help="then write the grid's plots (score and time vs particles, agents' "
                        "scores, with 95%% bands) as PNGs into DIR; with --resume on a "
                        "finished sweep, only the plots (needs matplotlib)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.set_defaults(handler=cmd_sweep)
