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
import traceback
from collections.abc import Callable, Sequence
from typing import Any

from tabulate import tabulate

from ghostbusters.board import load_layout, shipped_layouts
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.agents import AGENTS, make_agent
from ghostbusters.game.loop import Hunter, play_game
from ghostbusters.inference.resampling import SCHEMES
from ghostbusters.inference.spec import INFERENCE, ModuleSpec
from ghostbusters.models.ghosts import GHOST_MODELS
from ghostbusters.models.sensors import SENSORS
from ghostbusters.world import DEFAULT_MAX_MOVES, World

#: The CLI's default limit on one call of a plug-in inference module (seconds).
DEFAULT_STEP_TIMEOUT = 60.0

#: Modules whose ``register(subparsers)`` adds more subcommands.
COMMAND_MODULES: list[str] = ["ghostbusters.commands.compare", "ghostbusters.commands.play",
                               "ghostbusters.commands.replay", "ghostbusters.commands.grade"]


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


def positive_float(text: str) -> float:
    """An argparse type: a number above 0."""
    return _number(text, float, lambda v: v > 0, "more than 0")


def add_world_arguments(p: argparse.ArgumentParser) -> None:
    """The options that define a game world: map, ghosts, sensor, seed, length."""
    p.add_argument("--layout", "-l", default="smallHunt",
                   help="a shipped map name, a .lay path, or open:WxH[:G] (default smallHunt)")
    p.add_argument("--ghosts", "-g", default="clockwise",
                   help=f"ghost model ({GHOST_MODELS.choices()}), with parameters as "
                        "clockwise:p=0.9; 'a;b;...' gives each ghost its own (default clockwise)")
    p.add_argument("--num-ghosts", "-k", type=positive_int, default=None,
                   help="how many ghosts (default: one per ghost start of the map)")
    p.add_argument("--sensor", default="sonar",
                   help=f"the sensor ({SENSORS.choices()}), with parameters as sonar:width=3 "
                        "(default sonar)")
    p.add_argument("--seed", type=non_negative_int, default=0, help="the first game's seed")
    p.add_argument("--max-moves", type=positive_int, default=DEFAULT_MAX_MOVES,
                   help=f"end a game after this many moves (default {DEFAULT_MAX_MOVES})")


def build_world(args: argparse.Namespace) -> World:
    """The :class:`~ghostbusters.world.World` that ``args`` describe (parsed once)."""
    if not [s for s in args.ghosts.split(";") if s.strip()]:
        raise GhostbustersError("--ghosts is empty")
    return World.from_spec(args.layout, args.ghosts, args.sensor, args.num_ghosts,
                           args.max_moves)


def add_inference_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--inference", "-i", default="exact",
                   help=f"{INFERENCE.choices()} (options as particle:300,resampling=stratified), "
                        "package.module:Class or path/to/file.py:Class (default exact)")
    p.add_argument("--particles", type=positive_int, default=None,
                   help="particles for particle filters")
    p.add_argument("--resampling", default=None, choices=SCHEMES.names(),
                   help="resampling scheme for particle filters (default systematic)")
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show the traceback of an error in a plug-in module")
    p.add_argument("--step-timeout", type=positive_float, default=DEFAULT_STEP_TIMEOUT,
                   help="stop a plug-in module whose call takes longer than this many seconds "
                        f"(default {DEFAULT_STEP_TIMEOUT:g})")


def inference_options(args: argparse.Namespace) -> dict[str, object]:
    return {"particles": args.particles, "resampling": args.resampling}


def inference_spec(args: argparse.Namespace, text: str | None = None) -> ModuleSpec:
    """The ``--inference`` spec (or ``text``), parsed once."""
    return ModuleSpec.parse(args.inference if text is None else text)


def build_inference(args: argparse.Namespace, spec: ModuleSpec):
    """A fresh module for one game: CLI defaults, and the guard's step timeout."""
    return spec.build(step_timeout=getattr(args, "step_timeout", None), **inference_options(args))


def cmd_run(args: argparse.Namespace) -> int:
    world = build_world(args)
    spec = inference_spec(args)  # fail early on a bad spec
    listeners = []
    if args.text:
        from ghostbusters.display.text import TextDisplay

        listeners.append(TextDisplay(show_ghosts=args.show_ghosts))
    results = []
    for k in range(args.games):
        hunter = Hunter(build_inference(args, spec), make_agent(args.agent))
        extra_listeners = []
        if args.record:
            from ghostbusters.game.record import Recorder, record_path

            path = args.record if args.games == 1 else record_path(args.record, args.seed + k)
            extra_listeners.append(Recorder(path, seed=args.seed + k,
                                            meta={"agent": args.agent, "inference": args.inference}))
        r = play_game(world, hunter, seed=args.seed + k, listeners=listeners + extra_listeners)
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
    print(f"{world.board.name}: {args.agent} + {args.inference}, {world.num_ghosts} "
          f"{'/'.join(sorted({m.spec() for m in world.ghost_models}))} ghost(s), "
          f"{world.sensor.spec()}")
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


def cmd_check(args: argparse.Namespace) -> int:
    from ghostbusters.game.check import check_inference

    failed = 0
    for text in args.spec:
        report = check_inference(ModuleSpec.parse(text))
        if report.ok:
            print(f"{text}: the contract holds ({report.steps} checked steps)")
        else:
            failed += 1
            print(f"{text}: {len(report.violations)} violation(s)")
            for line in report.violations:
                print(f"  {line}")
    return 1 if failed else 0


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
                   help=f"Pacman's agent ({AGENTS.choices()}; default greedy)")
    p.add_argument("--games", "-n", type=positive_int, default=1, help="games to play")
    p.add_argument("--text", action="store_true", help="print the board every turn")
    p.add_argument("--show-ghosts", action="store_true",
                   help="with --text, also mark the true ghost cells")
    p.add_argument("--record", metavar="PATH", default=None,
                   help="write each game as a JSON record (for 'ghostbusters replay'); with "
                        "--games > 1 one file per game, the seed before the suffix: "
                        "game.json -> game-0.json, game-1.json, ...")
    p.set_defaults(handler=cmd_run)

    p = sub.add_parser(
        "check", help="check an inference module against the engine's contract",
        description="Run inference modules (built-in names, package.module:Class, "
                    "path/to/file.py:Class or entry points) through seeded hunts with captures, "
                    "bust-mode probes and busts, and impossible evidence; print every violation "
                    "of the contract on one line. Exit 0 when it holds, 1 when not.")
    p.add_argument("spec", nargs="+", help="inference module spec(s)")
    p.set_defaults(handler=cmd_check)

    p = sub.add_parser("layouts", help="list the shipped maps")
    p.set_defaults(handler=cmd_layouts)

    p = sub.add_parser("bench", help="measure update times and games per second here")
    p.add_argument("--quick", action="store_true", help="fewer repetitions")
    p.add_argument("--only", default=None, help="run only benchmarks whose name contains this")
    p.set_defaults(handler=cmd_bench)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="ghostbusters",
                     description="Pacman hunts ghosts he cannot see, by reasoning over time.")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an error in a plug-in module")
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
        if getattr(args, "debug", False) and exc.__cause__ is not None:
            traceback.print_exception(exc.__cause__, file=sys.stderr)
        print(f"ghostbusters: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("ghostbusters: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
