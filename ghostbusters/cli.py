"""The ``ghostbusters`` command: it parses arguments and calls the package, nothing more.

Each subcommand is a ``register(subparsers)`` function; the core ones are here, and the other
concepts (display, grading, experiments, ...) add theirs from their own ``commands`` module,
listed in :data:`COMMAND_MODULES`. A :class:`~ghostbusters.errors.GhostbustersError` becomes
one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import sys
from collections.abc import Callable, Sequence
from typing import Any

from tabulate import tabulate

from ghostbusters.board import Board, load_layout, shipped_layouts
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.agents import AGENTS, make_agent
from ghostbusters.game.loop import Hunter, play_game
from ghostbusters.game.rules import DEFAULT_MAX_MOVES
from ghostbusters.inference.base import make_inference
from ghostbusters.models.ghosts import GHOST_MODELS, GhostModel, make_ghost_model
from ghostbusters.models.sensors import Sensor, make_sensor

#: Modules whose ``register(subparsers)`` adds more subcommands.
COMMAND_MODULES: list[str] = ["ghostbusters.experiments.commands", "ghostbusters.display.commands",
                               "ghostbusters.game.commands", "ghostbusters.grading.commands"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line and exit 2, as argparse does, plus a hint
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _number(text: str, cast: type, ok: Callable[[float], bool], need: str) -> Any:
    try:
        value = cast(text)
    except ValueError:
        kind = "a whole number" if cast is int else "a number"
        raise argparse.ArgumentTypeError(f"{text!r} is not {kind}") from None
    if not ok(value):
        raise argparse.ArgumentTypeError(f"{text!r} must be {need}")
    return value


def positive_int(text: str) -> int:
    """An argparse type: a whole number, at least 1."""
    return _number(text, int, lambda v: v >= 1, "at least 1")


def non_negative_int(text: str) -> int:
    """An argparse type: a whole number, 0 or more."""
    return _number(text, int, lambda v: v >= 0, "0 or more")


def probability(text: str) -> float:
    """An argparse type: a number above 0, at most 1."""
    return _number(text, float, lambda v: 0 < v <= 1, "above 0 and at most 1")


def positive_float(text: str) -> float:
    """An argparse type: a number above 0."""
    return _number(text, float, lambda v: v > 0, "more than 0")


def add_world_arguments(p: argparse.ArgumentParser) -> None:
    """The options that define a game world: map, ghosts, sensor, seed, length."""
    p.add_argument("--layout", "-l", default="smallHunt",
                   help="a shipped map name, a .lay path, or open:WxH[:G] (default smallHunt)")
    p.add_argument("--ghosts", "-g", default="clockwise",
                   help=f"ghost model ({', '.join(GHOST_MODELS)}), with parameters as "
                        "clockwise:p=0.9; 'a;b;...' gives each ghost its own (default clockwise)")
    p.add_argument("--num-ghosts", "-k", type=positive_int, default=None,
                   help="how many ghosts (default: one per ghost start of the map)")
    p.add_argument("--sensor", default="sonar", help="sonar or colour (default sonar)")
    p.add_argument("--seed", type=non_negative_int, default=0, help="the first game's seed")
    p.add_argument("--max-moves", type=positive_int, default=DEFAULT_MAX_MOVES,
                   help=f"end a game after this many moves (default {DEFAULT_MAX_MOVES})")


def build_world(args: argparse.Namespace) -> tuple[Board, list[GhostModel], Sensor]:
    """The board, one ghost model per ghost, and the sensor that ``args`` describe."""
    board = load_layout(args.layout)
    count = args.num_ghosts or len(board.ghost_starts)
    if count > len(board.ghost_starts):
        raise GhostbustersError(
            f"{board.name} has {len(board.ghost_starts)} ghost starts; --num-ghosts {count} "
            "is too many"
        )
    specs = [s for s in args.ghosts.split(";") if s.strip()]
    if not specs:
        raise GhostbustersError("--ghosts is empty")
    if len(specs) not in (1, count):
        raise GhostbustersError(f"--ghosts lists {len(specs)} models for {count} ghosts")
    models = [make_ghost_model(s) for s in specs]
    ghost_models = models * count if len(models) == 1 else models
    return board, ghost_models, make_sensor(args.sensor)


def add_inference_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--inference", "-i", default="exact",
                   help="exact, particle[:N], joint[:N], package.module:Class or "
                        "path/to/file.py:Class (default exact)")
    p.add_argument("--particles", type=positive_int, default=None,
                   help="particles for particle filters")
    p.add_argument("--resampling", default=None, help="resampling scheme for particle filters")


def inference_options(args: argparse.Namespace) -> dict[str, object]:
    return {"particles": args.particles, "resampling": args.resampling}


def cmd_run(args: argparse.Namespace) -> int:
    board, ghost_models, sensor = build_world(args)
    make_inference(args.inference, **inference_options(args))  # fail early on a bad spec
    make_agent(args.agent, allow_truth=True)
    listeners = []
    if args.text:
        from ghostbusters.display.text import TextDisplay

        listeners.append(TextDisplay(show_ghosts=args.show_ghosts))
    results = []
    for k in range(args.games):
        hunter = Hunter(make_inference(args.inference, **inference_options(args)),
                        make_agent(args.agent, allow_truth=True))
        extra_listeners = []
        if args.record:
            from ghostbusters.game.record import Recorder, record_path

            path = args.record if args.games == 1 else record_path(args.record, args.seed + k)
            extra_listeners.append(Recorder(path, seed=args.seed + k,
                                            meta={"agent": args.agent, "inference": args.inference}))
        r = play_game(board, ghost_models, sensor, hunter, seed=args.seed + k,
                      max_moves=args.max_moves, listeners=listeners + extra_listeners)
        results.append(r)
        extra = "".join(f"  {k2} {v}" for k2, v in r.stats.items() if v)
        print(f"game {k + 1:>3}  seed {r.seed:<6} {'won ' if r.won else 'lost'}  "
              f"score {r.score:>5}  moves {r.moves:>4}  captured {r.captured}/{r.ghosts}"
              f"  {r.seconds * 1000:.1f} ms{extra}")
    scores = [r.score for r in results]
    moves = [r.moves for r in results]
    wins = sum(r.won for r in results)
    counters = {key: sum(r.stats.get(key, 0) for r in results)
                for key in dict.fromkeys(k for r in results for k in r.stats)}
    rows = [
        ["games", len(results)],
        ["wins", f"{wins} ({wins / len(results):.0%})"],
        ["score", f"mean {statistics.fmean(scores):.1f}  sd "
                  f"{statistics.pstdev(scores):.1f}  min {min(scores)}  max {max(scores)}"],
        ["moves", f"mean {statistics.fmean(moves):.1f}"],
        ["time per game", f"{statistics.fmean(r.seconds for r in results) * 1000:.2f} ms"],
    ]
    labels = {"resets": "belief resets"}
    rows += [[labels.get(key, key.replace("_", " ")), value] for key, value in counters.items()]
    print()
    print(f"{board.name}: {args.agent} + {args.inference}, {len(ghost_models)} "
          f"{'/'.join(sorted({m.spec() for m in ghost_models}))} ghost(s), {sensor.spec()}")
    print(tabulate(rows, tablefmt="plain"))
    return 0


def cmd_layouts(args: argparse.Namespace) -> int:
    rows = []
    for name, path in shipped_layouts().items():
        b = load_layout(str(path))
        rows.append([name, f"{b.width}x{b.height}", b.n, len(b.ghost_starts)])
    print(tabulate(rows, headers=["layout", "size", "cells", "ghosts"]))
    print("\nAlso: any .lay file by path, and open:WxH[:G] (an open room of W x H cells).")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from ghostbusters.experiments.bench import run_benchmarks

    return run_benchmarks(quick=args.quick, only=args.only)


def register_core(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="play headless games and print the results",
                       description="Play seeded headless games and print each result and a "
                                   "summary.")
    add_world_arguments(p)
    add_inference_arguments(p)
    p.add_argument("--agent", "-a", default="greedy",
                   help=f"Pacman's agent: {', '.join(AGENTS)}, with options as "
                        "lookahead:horizon=3 (default greedy; clairvoyant sees the true ghosts, "
                        "an evaluation bound)")
    p.add_argument("--games", "-n", type=positive_int, default=1, help="games to play")
    p.add_argument("--text", action="store_true", help="print the board every turn")
    p.add_argument("--show-ghosts", action="store_true",
                   help="with --text, also mark the true ghost cells")
    p.add_argument("--record", metavar="PATH", default=None,
                   help="write each game as a JSON record (for 'ghostbusters replay'); with "
                        "--games > 1 one file per game, the seed before the suffix: "
                        "game.json -> game-0.json, game-1.json, ...")
    p.set_defaults(handler=cmd_run)

    p = sub.add_parser("layouts", help="list the shipped maps")
    p.set_defaults(handler=cmd_layouts)

    p = sub.add_parser("bench", help="measure update times and games per second here")
    p.add_argument("--quick", action="store_true", help="fewer repetitions")
    p.add_argument("--only", default=None, help="run only benchmarks whose name contains this")
    p.set_defaults(handler=cmd_bench)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="ghostbusters",
                     description="Pacman hunts ghosts he cannot see, by reasoning over time.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    register_core(sub)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except GhostbustersError as exc:
        print(f"ghostbusters: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("ghostbusters: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
