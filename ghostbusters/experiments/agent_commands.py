"""``ghostbusters compare --agents``: the command line of :mod:`~ghostbusters.experiments.agent_compare`.

- :func:`cmd_compare_agents` -- the world and options of ``compare``, one inference module,
  the agents; the same progress bar, ``--workers`` and ``--out`` rules as the module
  comparison; prints the table and writes ``agents.csv``, ``agents.json`` and
  ``agent_scores.png``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tabulate import tabulate

from ghostbusters.cli import build_world
from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.agent_compare import FILES, AgentComparison, run_agent_comparison
from ghostbusters.experiments.commands import check_out_dir, parse_workers


def agent_table(result: AgentComparison) -> str:
    """The comparison as a text table."""
    rows = []
    for a in result.agents:
        diff = "" if a.vs_baseline is None else f"{a.vs_baseline:+.1f} ± {a.vs_baseline_ci95:.1f}"
        closed = "" if a.gap_closed is None else f"{a.gap_closed:.0%}"
        rows.append([a.spec, f"{a.mean_score:.1f} ± {a.ci95:.1f}", diff, closed,
                     f"{a.win_rate:.1%}", f"{a.mean_moves:.1f}", f"{a.ms_per_move:.3f}"])
    headers = ["agent", "score (95% CI)", f"vs {result.baseline or '-'} (paired)", "gap closed",
               "wins", "moves", "ms/move"]
    return tabulate(rows, headers=headers, disable_numparse=True,
                    colalign=("left",) + ("right",) * 6)


def cmd_compare_agents(args: argparse.Namespace, inference_given: bool) -> int:
    workers = parse_workers(args.workers)
    if inference_given and len(args.inference) != 1:
        raise GhostbustersError("with --agents, give one --inference module (the agents' "
                                f"beliefs), not {len(args.inference)}")
    inference = args.inference[0] if inference_given else "exact"
    board, ghost_models, sensor = build_world(args)
    defaults = {"particles": args.particles, "resampling": args.resampling}
    out = Path(args.out) if args.out else None
    if out is not None:
        check_out_dir(out, force=args.force, files=FILES)

    from tqdm import tqdm

    show = not args.quiet and sys.stderr.isatty()
    with tqdm(total=args.games, desc="compare agents", unit="game", file=sys.stderr,
              disable=not show, leave=False) as bar:
        result = run_agent_comparison(
            board, ghost_models, sensor, args.agents, args.games, args.seed,
            inference=inference, defaults=defaults, max_moves=args.max_moves, workers=workers,
            on_game=lambda _game: bar.update(1),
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
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        result.write_csv(out / FILES[0])
        result.write_json(out / FILES[1])
        written = list(FILES[:2])
        from ghostbusters.experiments.agent_compare import write_score_plot
        from ghostbusters.experiments.plots import PlotsUnavailableError

        try:
            written.append(write_score_plot(result, out / FILES[2]).name)
        except PlotsUnavailableError as exc:
            print(f"ghostbusters: warning: {exc}", file=sys.stderr)
        print(f"wrote {', '.join(written)} to {out}")
    return 0
