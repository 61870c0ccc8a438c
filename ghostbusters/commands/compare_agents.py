"""``ghostbusters compare --agents`` and ``compare --bust``: agents, and bust-mode advisors.

- :func:`cmd_compare_agents` -- the world and options of ``compare``, one inference module,
  the agents (:mod:`~ghostbusters.experiments.agent_compare`); the same progress bar,
  ``--workers`` and ``--out`` rules as the module comparison; prints the table and writes
  ``agents.csv``, ``agents.json`` and ``agent_scores.png`` (or ``--format`` svg, pdf).
- :func:`cmd_compare_bust` -- the sensing advisor against probing the most likely cell
  (:mod:`~ghostbusters.experiments.bust_compare`); writes ``bust.csv`` and ``bust.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from tabulate import tabulate

from ghostbusters import budget
from ghostbusters.cli import check_inference_budget, world_from_args
from ghostbusters.commands.compare import batch_size, check_out_dir, parse_workers
from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.agent_compare import (
    AgentComparison,
    agent_files,
    run_agent_comparison,
)
from ghostbusters.experiments.bust_compare import BustComparison, run_bust_comparison
from ghostbusters.models.sensors import make_sensor
from ghostbusters.world import World


def agent_table(result: AgentComparison) -> str:
    """The comparison as a text table."""
    rows = []
    for a in result.agents:
        diff = "" if a.vs_baseline is None else f"{a.vs_baseline:+.1f} ± {a.vs_baseline_ci95:.1f}"
        closed = "" if a.gap_closed is None else f"{a.gap_closed:.0%} ± {a.gap_closed_ci95:.0%}"
        capture = ("" if a.capture_moves is None else
                   f"{a.capture_moves:.1f} ± {a.capture_moves_ci95:.1f}")
        rows.append([a.spec, f"{a.mean_score:.1f} ± {a.ci95:.1f}", capture, diff, closed,
                     _shares(a.beats_baseline, a.ties_baseline, a.loses_to_baseline),
                     _shares(a.beats_bound, a.ties_bound, a.loses_to_bound),
                     f"{a.win_rate:.1%}", f"{a.mean_moves:.1f}", f"{a.ms_per_move:.3f}"])
    headers = ["agent", "score (95% CI)", "moves to capture", f"vs {result.baseline or '-'} (paired)",
               "gap closed", f"games > = < {result.baseline or '-'}",
               f"games > = < {result.bound or '-'}", "wins", "moves", "ms/move"]
    return tabulate(rows, headers=headers, disable_numparse=True,
                    colalign=("left",) + ("right",) * 9)


def _shares(above: float | None, same: float | None, below: float | None) -> str:
    """Per-game paired shares as ``above/same/below`` percentages (blank without the other)."""
    if above is None or same is None or below is None:
        return ""
    return f"{above:.0%}/{same:.0%}/{below:.0%}"


def cmd_compare_agents(args: argparse.Namespace, inference_given: bool) -> int:
    workers = parse_workers(args.workers, force=args.force_workers)
    inference = _one_inference(args, inference_given, "--agents")
    world = world_from_args(args)
    defaults = {"particles": args.particles, "resampling": args.resampling}
    check_inference_budget([inference], world.board, world.num_ghosts, defaults, copies=workers,
                           extra=budget.compare_bytes(args.games, len(args.agents), 0,
                                                      world.num_ghosts),
                           extra_what=f" and the results of {args.games:,} games")
    out = Path(args.out) if args.out else None
    files = agent_files(args.format)
    if out is not None:
        check_out_dir(out, force=args.force, files=files)

    from tqdm import tqdm

    show = not args.quiet and sys.stderr.isatty()
    with tqdm(total=args.games, desc="compare agents", unit="game", file=sys.stderr,
              disable=not show, leave=False) as bar:
        result = run_agent_comparison(
            world, args.agents, args.games, args.seed, inference=inference, defaults=defaults,
            workers=workers, on_game=lambda _game: bar.update(1),
            batch=batch_size([inference], world, defaults, workers),
        )
    cfg = result.config
    print(f"{cfg['layout']} ({cfg['cells']} cells), {len(cfg['ghosts'])} "
          f"{'/'.join(sorted(set(cfg['ghosts'])))} ghost(s), {cfg['sensor']}, {inference} "
          f"beliefs, {cfg['games']} games from seed {cfg['seed']}, {result.seconds:.1f} s with "
          f"{workers} worker(s)")
    print(agent_table(result))
    if result.baseline and result.bound:
        state = ("wider than" if result.gap_resolved else
                 "NOT wider than (so the shares closed mean little)")
        print(f"gap closed: share of the {result.baseline} -> {result.bound} gap in mean score; "
              f"that gap is {state} the two 95% intervals together.")
    print("moves to capture: mean over the games won; games > = <: the shares of games "
          "(paired by seed) scoring above / the same as / below that agent.\nms/move: the "
          "games are played in batches; a move's time is its share of the time the agent took "
          "to choose the batch's moves.")
    if out is not None:
        result.write_csv(out / files[0], force=args.force)
        result.write_json(out / files[1], force=args.force)
        written = list(files[:2])
        from ghostbusters.experiments.agent_compare import write_score_plot
        from ghostbusters.experiments.plots import PlotsUnavailableError

        try:
            written.append(write_score_plot(result, out / files[2], args.format,
                                            args.force).name)
        except PlotsUnavailableError as exc:
            print(f"ghostbusters: warning: {exc}", file=sys.stderr)
        print(f"wrote {', '.join(written)} to {out}")
    return 0


def bust_table(result: BustComparison) -> str:
    """The bust comparison as a text table."""
    rows = [[r.probe, f"{r.bust_at:g}", f"{r.mean_probes:.2f} ± {r.probes_ci95:.2f}",
             "" if r.probes_saved is None else f"{r.probes_saved:.1%}", f"{r.mean_misses:.2f}",
             f"{r.mean_score:.1f}", f"{r.finished:.1%}", f"{r.ms_per_action:.2f}"]
            for r in result.rows]
    headers = ["probe", "bust at", "probes (95% CI)", "probes saved vs likely", "misses",
               "score", "finished", "ms/action"]
    return tabulate(rows, headers=headers, disable_numparse=True,
                    colalign=("left",) + ("right",) * 7)


def _one_inference(args: argparse.Namespace, inference_given: bool, what: str) -> str:
    if inference_given and len(args.inference) != 1:
        raise GhostbustersError(f"with {what}, give one --inference module (the beliefs), "
                                f"not {len(args.inference)}")
    return args.inference[0] if inference_given else "exact"


def check_bust_budget(world: World, inference: str, games: int, runs: int, copies: int) -> None:
    """Refuse bust games over the memory budget: the beliefs and the advisor's tables in each
    of ``copies`` processes, and the results of ``games`` games of ``runs`` advisors."""
    from ghostbusters.game.bust_advisor import advisor_rows

    n = world.board.n
    advisor = copies * budget.advisor_bytes(advisor_rows(n), n, world.sensor.readings_on(world.board))
    check_inference_budget([inference], world.board, world.num_ghosts, {}, copies=copies,
                           extra=budget.compare_bytes(games, runs, 0, world.num_ghosts) + advisor,
                           extra_what=f", the advisor's tables and the results of {games:,} "
                                      "games")


def cmd_compare_bust(args: argparse.Namespace, inference_given: bool) -> int:
    workers = parse_workers(args.workers, force=args.force_workers)
    inference = _one_inference(args, inference_given, "--bust")
    world = world_from_args(args)
    if not world.sensor.labels:  # a probe reads colours (as in `play --mode bust`)
        world = dataclasses.replace(world, sensor=make_sensor("colour"))
    check_bust_budget(world, inference, args.games, 2 * len(args.bust_at), workers)
    out = Path(args.out) if args.out else None
    files = ("bust.csv", "bust.json")
    if out is not None:
        check_out_dir(out, force=args.force, files=files)

    from tqdm import tqdm

    show = not args.quiet and sys.stderr.isatty()
    with tqdm(total=args.games, desc="compare bust", unit="game", file=sys.stderr,
              disable=not show, leave=False) as bar:
        result = run_bust_comparison(world, args.games, args.seed,
                                     bust_at=args.bust_at, inference=inference, workers=workers,
                                     on_game=lambda _game: bar.update(1),
                                     batch=batch_size([inference], world, {}, workers))
    cfg = result.config
    print(f"bust mode on {cfg['layout']} ({cfg['cells']} cells), {len(cfg['ghosts'])} "
          f"{'/'.join(sorted(set(cfg['ghosts'])))} ghost(s), {cfg['sensor']}, {inference} "
          f"beliefs, {cfg['games']} games from seed {cfg['seed']}, {result.seconds:.1f} s with "
          f"{workers} worker(s)")
    print(bust_table(result))
    print(f"probes: readings taken until every ghost is busted (a game unfinished after "
          f"{cfg['max_actions']} actions counts what it took); info: the most informative cell, "
          "likely: the most likely cell.")
    if out is not None:
        result.write_csv(out / files[0], force=args.force)
        result.write_json(out / files[1], force=args.force)
        print(f"wrote {', '.join(files)} to {out}")
    return 0
