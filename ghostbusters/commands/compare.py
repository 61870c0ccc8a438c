"""``ghostbusters compare``: the command line of :mod:`ghostbusters.experiments.compare`.

- :func:`register` -- adds the ``compare`` subcommand.
- :func:`cmd_compare` -- with ``--agents`` or ``--bust``, hands over to
  :mod:`ghostbusters.commands.compare_agents`; otherwise parses the
  world, runs the comparison with a progress bar (stderr, only on a terminal), prints the
  table, and writes CSV, JSON and PNG plots to ``--out`` (refusing to replace an earlier
  run's files without ``--force``: :func:`check_out_dir`).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ghostbusters import budget
from ghostbusters.cli import (
    RUN_BATCH_BYTES,
    RegistryChoices,
    add_step_timeout,
    add_world_arguments,
    check_inference_budget,
    inference_need,
    positive_int,
    probability,
    registry_help,
    world_from_args,
)
from ghostbusters.errors import GhostbustersError
from ghostbusters.files import check_output, path_kind
from ghostbusters.game.agents import AGENTS

if TYPE_CHECKING:  # the command modules load what their handler runs only when it runs
    from ghostbusters.experiments.compare import Comparison
    from ghostbusters.world import World

DEFAULT_SPECS = ["exact", "particle:25", "particle:300", "particle:3000", "joint:3000"]


#: The most worker processes even --force-workers starts.
MAX_WORKERS = 256


def parse_workers(text: str, force: bool = False) -> int:
    """``--workers``: a whole number >= 1, capped at the CPU count unless ``force`` (more
    processes than cores only share the cores, and each holds its own copy of the world)."""
    try:
        value = int(text)
    except ValueError:
        raise GhostbustersError(f"--workers {text!r} is not a whole number") from None
    if value < 1:
        raise GhostbustersError(f"--workers {text!r} must be at least 1")
    cores = os.cpu_count() or 1
    if value > MAX_WORKERS:
        raise GhostbustersError(f"--workers {text!r}: at most {MAX_WORKERS}")
    if value > cores and not force:
        print(f"ghostbusters: note: --workers {value} capped at {cores}, this machine's CPU "
              "count (--force-workers to start more)", file=sys.stderr)
        return cores
    return value


def batch_size(specs: list[str], world: World, defaults: dict[str, object],
               workers: int = 1) -> int:
    """Games played at once: as many as fit ``RUN_BATCH_BYTES`` of the inference state of the
    modules ``specs`` (each game holds one of each), and what the memory budget leaves beside
    this process and the board in each of ``workers`` processes, as ``run`` does."""
    from ghostbusters.game.batch import DEFAULT_BATCH

    need = max(1, sum(inference_need(s, world.board.n, world.num_ghosts, defaults) for s in specs))
    room = (budget.get_budget() - budget.PROCESS_BYTES
            - budget.board_bytes(world.board.width, world.board.height)) // max(1, workers)
    return max(1, min(DEFAULT_BATCH, RUN_BATCH_BYTES // need, room // need))


def _table(c: Comparison) -> str:
    from tabulate import tabulate

    rows = []
    for m in c.modules:
        rows.append([
            m.spec, "" if m.particles is None else m.particles, f"{m.tv_mean:.4f}",
            f"{m.tv_p95:.4f}", f"{m.p_true:.3f}", f"{m.argmax_hit:.1%}",
            f"{m.us_per_update:,.1f}", f"{m.win_rate:.0%}", f"{m.mean_score:.1f}", m.resets,
        ])
    headers = ["module", "particles", "TV mean", "TV p95", "P(true)", "argmax hit",
               "µs/update", "wins", "score", "resets"]
    return tabulate(rows, headers=headers, disable_numparse=True,
                    colalign=("left",) + ("right",) * 9)


def cmd_compare(args: argparse.Namespace) -> int:
    if args.agents or args.bust:
        from ghostbusters.commands.compare_agents import cmd_compare_agents, cmd_compare_bust

        if args.agents and args.bust:
            raise GhostbustersError("--agents and --bust are two different comparisons")
        command = cmd_compare_agents if args.agents else cmd_compare_bust
        return command(args, inference_given=args.inference is not DEFAULT_SPECS)
    workers = parse_workers(args.workers, force=args.force_workers)
    world = world_from_args(args)
    defaults = {"particles": args.particles, "resampling": args.resampling}
    specs = list(dict.fromkeys([args.reference, *args.inference]))
    # Every game's results are kept until the summary: capped by the budget with the modules.
    results = budget.compare_bytes(args.games, len(specs), world.max_moves, world.num_ghosts)
    # A batch's other games hold their modules too, in each worker.
    batch = batch_size(specs, world, defaults, workers)
    others = workers * (batch - 1) * sum(
        inference_need(s, world.board.n, world.num_ghosts, defaults) for s in specs)
    check_inference_budget(specs, world.board, world.num_ghosts, defaults, copies=workers,
                           extra=results + others,
                           extra_what=f" and the results of {args.games:,} games")
    out = Path(args.out) if args.out else None
    if out is not None:
        check_out_dir(out, force=args.force, fmt=args.format)

    from tqdm import tqdm

    from ghostbusters.experiments.compare import run_comparison

    show = not args.quiet and sys.stderr.isatty()
    with tqdm(total=args.games, desc="compare", unit="game", file=sys.stderr,
              disable=not show, leave=False) as bar:
        result = run_comparison(
            world, args.inference, args.games, args.seed,
            defaults=defaults, agent=args.agent, workers=workers,
            reference=args.reference, batch=batch, step_timeout=args.step_timeout,
            on_game=lambda _record: bar.update(1),
        )

    cfg = result.config
    print(f"{cfg['layout']} ({cfg['cells']} cells), {len(cfg['ghosts'])} "
          f"{'/'.join(sorted(set(cfg['ghosts'])))} ghost(s), {cfg['sensor']}, {cfg['agent']} "
          f"agent, {cfg['games']} games from seed {cfg['seed']}, "
          f"{result.seconds:.1f} s with {workers} worker(s)")
    print(_table(result))
    ref = cfg["reference"]
    print(f"TV (distance to {ref}), P(true), argmax hit: per living ghost per turn, on the "
          f"readings of the games {ref} drives.\nwins, score: the same seeds with that module "
          "driving (its own evidence, since Pacman moves differently).")
    if out is not None:
        result.write_csv(out / "compare.csv", force=args.force)
        result.write_json(out / "compare.json", force=args.force)
        written = ["compare.csv", "compare.json"]
        from ghostbusters.experiments.plots import PlotsUnavailableError, write_plots

        try:
            written += [p.name for p in write_plots(result, out, args.format, args.force)]
        except PlotsUnavailableError as exc:
            print(f"ghostbusters: warning: {exc}", file=sys.stderr)
        print(f"wrote {', '.join(written)} to {out}")
    return 0


def check_out_dir(out: Path, force: bool, fmt: str = "png",
                  files: tuple[str, ...] | None = None) -> None:
    """Fail before running if ``--out`` is a file or holds an earlier run's results unasked
    (``files``: the names this run writes; default the module comparison's)."""
    from ghostbusters.experiments.plots import plot_files

    if path_kind(out, "--out") not in (None, "folder"):
        raise GhostbustersError(f"--out {out} exists and is not a directory")
    names = ("compare.csv", "compare.json", *plot_files(fmt)) if files is None else files
    earlier = [name for name in names if path_kind(out / name, "--out") is not None]
    if earlier and not force:
        raise GhostbustersError(f"--out {out} already holds {', '.join(earlier)}; add --force "
                                "to replace them, or choose another folder")
    for name in names:  # a link or a folder in the way, an unwritable folder, a full disk
        check_output(out / name, force=force, make_parents=True, what="--out")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``compare`` to the ``ghostbusters`` command."""
    p = sub.add_parser(
        "compare", help="compare inference modules against exact on the same seeded games",
        description="Run inference modules side by side on the same seeded games and readings, "
                    "with exact as the reference, and report their error, speed and the "
                    "games they win when they drive Pacman.",
    )
    add_world_arguments(p)
    p.add_argument("--inference", "-i", nargs="+", default=DEFAULT_SPECS, metavar="SPEC",
                   help="modules to compare: exact, particle:N, joint:N, package.module:Class, "
                        f"path/to/file.py:Class (default {' '.join(DEFAULT_SPECS)}); the "
                        "reference is always added")
    p.add_argument("--reference", default="exact",
                   help="the module the others are measured against and that drives the "
                        "reference games (default exact; exact-joint for dispersing ghosts)")
    p.add_argument("--particles", type=positive_int, default=None,
                   help="particles for modules whose spec does not say")
    p.add_argument("--resampling", default=None, help="resampling scheme for particle filters")
    add_step_timeout(p)
    registry_help(p.add_argument(
        "--agent", "-a", default="greedy", choices=RegistryChoices(AGENTS), metavar="AGENT",
        help="the agent each module drives: {names} (default greedy)"), AGENTS)
    p.add_argument("--agents", nargs="+", default=None, metavar="SPEC",
                   help="compare agents instead of modules, on the same seeds with one "
                        "--inference module (default exact): e.g. greedy planner clairvoyant")
    p.add_argument("--bust", action="store_true",
                   help="bust mode: the sensing advisor against probing the most likely cell, "
                        "on the same seeds (e.g. --layout room; colour readings)")
    p.add_argument("--bust-at", nargs="+", type=probability, default=[0.5], metavar="P",
                   help="with --bust: bust once a cell holds a ghost with this probability "
                        "(several: one comparison each; default 0.5)")
    p.add_argument("--games", "-n", type=positive_int, default=20,
                   help="games (seeds --seed, --seed+1, ...; default 20)")
    p.add_argument("--workers", "-w", default="1",
                   help="local processes to spread the games over (default 1); the results "
                        "do not depend on it, except the timings; at most the CPU count")
    p.add_argument("--force-workers", action="store_true",
                   help="allow more --workers than this machine has CPUs")
    p.add_argument("--out", "-o", default=None, metavar="DIR",
                   help="write compare.csv, compare.json and PNG plots (with matplotlib) here")
    p.add_argument("--format", choices=("png", "svg", "pdf"), default="png",
                   help="the plots' file format (default png; svg and pdf for slides)")
    p.add_argument("--force", action="store_true",
                   help="replace the results of an earlier run in --out")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.set_defaults(handler=cmd_compare)
