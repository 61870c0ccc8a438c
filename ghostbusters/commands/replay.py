"""The ``replay`` and ``stationary`` subcommands (registered through ``cli.COMMAND_MODULES``).

- ``ghostbusters replay game.json --inference I [--beliefs out.json] [--smooth] [--viterbi]
  [--out FILE] [--html PAGE]`` -- re-run a module on a record's evidence; print a summary
  (scored against the true cells when the record keeps them); write the beliefs, the
  whole-game analysis, and a self-contained page that scrubs the game
  (:mod:`ghostbusters.web.replay_page`).
- ``ghostbusters stationary --layout L --ghosts M [--top K]`` -- the stationary distribution of
  a ghost model on a map: whether it is unique, and the map with its most likely cells.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.files import check_output, write_text

_FILE_HELP = "write JSON here ('-' for standard output)"


def _write_json(path: str, data: Any, force: bool, what: str) -> None:
    text = json.dumps(data, separators=(",", ":")) + "\n"
    if path == "-":
        sys.stdout.write(text)
        return
    write_text(path, text, force=force, make_parents=True, what=what)


def _check_outputs(args: argparse.Namespace, options: dict[str, str | None]) -> None:
    """Fail before the work on an output that would be refused; at most one JSON to stdout."""
    to_stdout = [option for option, path in options.items() if path == "-"]
    if len(to_stdout) > 1:
        raise GhostbustersError(f"{' and '.join(to_stdout)} cannot both write to standard "
                                "output ('-'); give one of them a file")
    for option, path in options.items():
        if path is not None and path != "-":
            check_output(path, force=args.force, make_parents=True, what=option)


def _fmt(score: dict[str, float] | None, key: str) -> str:
    return "-" if score is None else f"{score[key]:.3f}"


def cmd_replay(args: argparse.Namespace) -> int:
    from tabulate import tabulate

    from ghostbusters.analysis.replay import (
        check_replay_budget,
        explain_record,
        path_score,
        replay,
        smooth_record,
        truth_scores,
    )
    from ghostbusters.cli import inference_need, inference_options, leave_room_for_the_compiler
    from ghostbusters.game.record import read_record

    _check_outputs(args, {"--beliefs": args.beliefs, "--out": args.out, "--html": args.html})
    # With JSON (or the page) on standard output, the human-readable report goes to stderr.
    report = sys.stderr if "-" in (args.beliefs, args.out, args.html) else sys.stdout
    record = read_record(args.record)
    module = inference_need(args.inference, record.board.n, record.num_ghosts,
                            inference_options(args))
    page = bool(args.html)  # the page's toggles need smoothing and Viterbi
    leave_room_for_the_compiler(check_replay_budget(record, module, smooth=args.smooth or page,
                                                    viterbi=args.viterbi or page,
                                                    to_json=bool(args.out or args.beliefs)))
    run = replay(record, args.inference, **inference_options(args))
    captured = int((record.readings[-1] < 0).sum())
    seed = "unseeded" if record.seed is None else record.seed
    print(f"{args.record}: {record.board.name}, {record.num_ghosts} ghost(s) "
          f"{'/'.join(sorted({m.spec() for m in record.ghost_models}))}, "
          f"{record.sensor.spec()}, seed {seed}, {record.turns} turns, "
          f"{captured}/{record.num_ghosts} captured", file=report)

    rows = [[f"filtered ({run.name})", _fmt(truth_scores(record, run.beliefs), "mean_p"),
             _fmt(truth_scores(record, run.beliefs), "top1"), run.resets]]
    out: dict[str, Any] = {
        "record": str(args.record),
        "inference": args.inference,
        "turns": record.turns,
        "ghosts": record.num_ghosts,
        "cells": record.board.n,
        "scores": {"filtered": truth_scores(record, run.beliefs)},
    }
    if args.smooth:
        sm = smooth_record(record)
        score = truth_scores(record, sm.smoothed)
        rows.append(["smoothed (forward-backward)", _fmt(score, "mean_p"), _fmt(score, "top1"),
                     sum(sm.resets)])
        out["scores"]["smoothed"] = score
        out["smoothed"] = sm.smoothed.tolist()
    if args.viterbi:
        ex = explain_record(record)
        hit = path_score(record, ex.paths)
        rows.append(["Viterbi path", "-", "-" if hit is None else f"{hit:.3f}", sum(ex.resets)])
        out["scores"]["viterbi_top1"] = hit
        out["viterbi"] = {"paths": ex.paths.T.tolist(),
                          "log_prob": [float(v) for v in ex.log_probs]}
    print(tabulate(rows, headers=["beliefs", "mean P(true cell)", "true cell on top / on path",
                                  "resets"]), file=report)
    if record.truth is None:
        print("(this record keeps no true cells, so nothing is scored)", file=report)
    if args.viterbi:
        for g, lp in enumerate(ex.log_probs):
            alive = int((ex.paths[:, g] >= 0).sum())
            cells = [record.board.cell(int(c)) for c in ex.paths[:alive, g][-5:]]
            print(f"ghost {g + 1}: most likely path over {alive} turns, log P = {lp:.2f}, "
                  f"ends {' '.join(f'({x},{y})' for x, y in cells)}", file=report)

    if args.beliefs:
        _write_json(args.beliefs, {
            "record": str(args.record), "inference": args.inference, "name": run.name,
            "turns": record.turns, "ghosts": record.num_ghosts, "cells": record.board.n,
            "beliefs": run.beliefs.tolist(),
        }, args.force, "--beliefs")
        print(f"wrote {args.beliefs}: beliefs per turn per ghost ({record.turns} x "
              f"{record.num_ghosts} x {record.board.n})", file=report)
    if args.out:
        _write_json(args.out, out, args.force, "--out")
        print(f"wrote {args.out}", file=report)
    if args.html:
        _write_page(args, record, report)
    return 0


def _write_page(args: argparse.Namespace, record: Any, report: Any) -> None:
    from pathlib import Path

    from tqdm import tqdm

    from ghostbusters.cli import inference_options
    from ghostbusters.display.replay_view import ReplayData
    from ghostbusters.web.replay_page import build_page, write_page

    data = ReplayData(record, args.inference, inference_options(args))
    name = Path(args.record).name
    with tqdm(total=record.turns, desc="page", unit="turn", file=sys.stderr,
              disable=not sys.stderr.isatty(), leave=False) as bar:
        if args.html == "-":
            sys.stdout.write(build_page(data, name, lambda _t: bar.update(1)))
            return
        size = write_page(args.html, data, name, force=args.force, on_turn=lambda _t: bar.update(1))
    print(f"wrote {args.html}: {record.turns} turns, {size / 1e6:.1f} MB", file=report)


def cmd_stationary(args: argparse.Namespace) -> int:
    from tabulate import tabulate

    from ghostbusters.analysis.stationary import stationary_distribution
    from ghostbusters.board import load_layout
    from ghostbusters.models.ghosts import make_ghost_model

    _check_outputs(args, {"--out": args.out})
    report = sys.stderr if args.out == "-" else sys.stdout
    board = load_layout(args.layout)
    model = make_ghost_model(args.ghosts)
    result = stationary_distribution(model, board)
    print(f"{board.name}, {model.spec()} ghost: {result.message}", file=report)
    print(f"method: {result.method}", file=report)
    if board.regions > 1:
        for r in result.regions:
            print(f"  region {r.region + 1} ({r.cells.size} cells): {r.status}, "
                  f"{r.closed} closed class(es)", file=report)
    vector = result.vector
    top = np.argsort(-vector, kind="stable")[: args.top]
    top = top[vector[top] > 0]
    marks = {int(c): str(k) for k, c in enumerate(top[:10])}
    marks.update({int(c): "+" for c in top[10:]})
    print(file=report)
    print(board.ascii(marks), file=report)
    print("\n0..9: the most likely cells, in order" + ("; +: the rest of the top cells"
                                                       if top.size > 10 else ""), file=report)
    rows = [[k, f"({x},{y})", f"{vector[c]:.4f}"]
            for k, c in enumerate(top.tolist()) for x, y in [board.cell(c)]]
    print(tabulate(rows, headers=["rank", "cell", "P"]), file=report)
    if args.out:
        _write_json(args.out, {"layout": board.name, "ghosts": model.spec(),
                               "status": result.status, "message": result.message,
                               "method": result.method,
                               "periods": list(result.periods), "vector": vector.tolist()},
                    args.force, "--out")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``replay`` and ``stationary``."""
    from ghostbusters.cli import add_inference_arguments, positive_int

    p = sub.add_parser(
        "replay", help="re-run inference, smoothing and Viterbi on a recorded game",
        description="Re-run an inference module on exactly the evidence of a game record "
                    "(from 'ghostbusters run --record'), print how well it tracked the ghosts, "
                    "and optionally smooth the game (forward-backward) and find each ghost's "
                    "most likely path (Viterbi). Each ghost is analysed on its own readings.")
    p.add_argument("record", help="a game record (.json)")
    add_inference_arguments(p)
    p.add_argument("--beliefs", metavar="FILE", default=None,
                   help="write the module's beliefs per turn per ghost (turns x ghosts x cells) "
                        "as JSON")
    p.add_argument("--smooth", action="store_true",
                   help="also smooth: P(cell at t | every reading of the game)")
    p.add_argument("--viterbi", action="store_true", help="also find the most likely paths")
    p.add_argument("--out", metavar="FILE", default=None,
                   help=_FILE_HELP + ": the scores, smoothed beliefs and Viterbi paths")
    p.add_argument("--html", metavar="PAGE", default=None,
                   help="write one self-contained HTML page ('-' for standard output) that "
                        "scrubs the game turn by turn: filtered or smoothed beliefs, Viterbi "
                        "paths and the true ghosts on or off (opens anywhere, no server)")
    p.add_argument("--force", action="store_true",
                   help="replace existing --out/--beliefs/--html files")
    p.set_defaults(handler=cmd_replay)

    p = sub.add_parser(
        "stationary", help="where a ghost's belief ends up with no readings",
        description="The stationary distribution of a ghost model on a map: whether it is "
                    "unique (or the chain is reducible or periodic), and its most likely cells.")
    p.add_argument("--layout", "-l", default="smallHunt",
                   help="a shipped map name, a .lay path, or open:WxH (default smallHunt)")
    p.add_argument("--ghosts", "-g", default="clockwise",
                   help="one ghost model, e.g. clockwise:p=0.9 (default clockwise)")
    p.add_argument("--top", type=positive_int, default=10, help="cells to list (default 10)")
    p.add_argument("--out", metavar="FILE", default=None, help=_FILE_HELP)
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    p.set_defaults(handler=cmd_stationary)
