"""The ``ghostbusters`` command: it parses arguments and calls the package, nothing more.

Each subcommand is a ``register(subparsers)`` function; the core ones are here, and the other
concepts (display, grading, experiments, ...) add theirs from a module of
:mod:`ghostbusters.commands` (``play``, ``grade``, ...), listed in :data:`COMMAND_MODULES`.
A :class:`~ghostbusters.errors.GhostbustersError` becomes one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import io
import os
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from typing import Any, NoReturn

from ghostbusters import __version__, allocator, budget, values
from ghostbusters.board import Board, load_layout, shipped_layouts
from ghostbusters.errors import GhostbustersError
from ghostbusters.files import (
    Terminated,
    check_destination,
    check_output,
    stopped,
    terminate_on_sigterm,
)
from ghostbusters.game.agents import AGENTS, make_agent
from ghostbusters.game.loop import GameResult, Hunter, play_game
from ghostbusters.inference.resampling import SCHEMES
from ghostbusters.inference.spec import INFERENCE, ModuleSpec
from ghostbusters.models.ghosts import GHOST_MODELS
from ghostbusters.models.sensors import SENSORS
from ghostbusters.world import DEFAULT_MAX_MOVES, World

#: How much inference state ``run``'s games may hold at once (they play in one batch).
RUN_BATCH_BYTES = 64 << 20
#: The CLI's default limit on one call of a plug-in inference module (seconds).
DEFAULT_STEP_TIMEOUT = 60.0

#: Modules whose ``register(subparsers)`` adds more subcommands.
COMMAND_MODULES: list[str] = ["ghostbusters.commands.compare", "ghostbusters.commands.play",
                               "ghostbusters.commands.replay", "ghostbusters.commands.grade",
                               "ghostbusters.commands.fingerprint", "ghostbusters.commands.plugins",
                               "ghostbusters.commands.sweep", "ghostbusters.commands.serve"]


class RegistryChoices:
    """A registry's names as an option's ``choices``, read only when argparse checks or shows
    them: a built-in name passes without reading the installed packages' metadata (where
    plug-ins are found), which would cost every command's start-up."""

    def __init__(self, registry: Any, specs: bool = False) -> None:
        self.registry = registry
        self.specs = specs  # also path/to/file.py:attr and package.module:attr (checked later)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and (name in self.registry or self.specs and ":" in name)

    def __iter__(self) -> Any:
        return iter(self.registry.names())


def registry_help(action: argparse.Action, registry: Any) -> argparse.Action:
    """Let ``action``'s help say ``{names}`` for ``registry``'s names, filled in when the help
    is shown (see :class:`RegistryChoices`)."""
    action.registry = registry  # type: ignore[attr-defined]
    return action


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default, unless its help already says it or there is none to show."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        registry = getattr(action, "registry", None)
        if registry is not None:
            text = text.replace("{names}", registry.choices()).replace(
                "{truth}", ", ".join(e.name for e in registry.entries() if e.sees_truth))
        if "default" in text or any(action.default is v for v in (None, False, True,
                                                                    argparse.SUPPRESS)):
            return text
        return super()._get_help_string(action) or text


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:  # one line and exit 2, a hint, not the usage
        message = values.elide_words(message)  # argparse quotes values whole
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} -h')\n")


#: The largest whole number an option takes (numpy's int64).
MAX_INT = 2**63 - 1


def _number(text: str, cast: type, ok: Callable[[float], bool], need: str) -> Any:
    try:  # the one reader of numbers (also of spec values and records)
        return values.number(text, whole=cast is int, ok=ok, need=need)
    except GhostbustersError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def bounded_int(low: int, high: int = MAX_INT) -> Callable[[str], int]:
    """An argparse type: a whole number in ``low..high``."""
    need = f"at least {low:,}" if high == MAX_INT else f"between {low:,} and {high:,}"

    def parse(text: str) -> int:
        return _number(text, int, lambda v: low <= v <= high, need)

    parse.__name__ = "whole number"
    return parse


def bounded_float(low: float, high: float, low_open: bool = True) -> Callable[[str], float]:
    """An argparse type: a finite number in ``(low, high]`` (``[low, high]`` if not
    ``low_open``); infinity, NaN and absurd sizes are refused with one line."""
    need = f"{'more than' if low_open else 'at least'} {low:g} and at most {high:g}"

    def parse(text: str) -> float:
        return _number(text, float, lambda v: (v > low if low_open else v >= low) and v <= high,
                       need)

    parse.__name__ = "number"
    return parse


def positive_int(text: str) -> int:
    """An argparse type: a whole number, at least 1 (and at most :data:`MAX_INT`)."""
    return _number(text, int, lambda v: 1 <= v <= MAX_INT, "at least 1 (and fit 64 bits)")


def non_negative_int(text: str) -> int:
    """An argparse type: a whole number, 0 or more (and at most :data:`MAX_INT`)."""
    return _number(text, int, lambda v: 0 <= v <= MAX_INT, "0 or more (and fit 64 bits)")


#: The largest value :func:`positive_float` takes: far beyond any sensible speed or scale.
MAX_FLOAT = 1e6


def probability(text: str) -> float:
    """An argparse type: a number above 0, at most 1."""
    return _number(text, float, lambda v: 0 < v <= 1, "above 0 and at most 1")


def positive_float(text: str) -> float:
    """An argparse type: a finite number above 0 and at most :data:`MAX_FLOAT`."""
    return _number(text, float, lambda v: 0 < v <= MAX_FLOAT,
                   f"more than 0 and at most {MAX_FLOAT:g}")


def add_world_arguments(p: argparse.ArgumentParser) -> None:
    """The options that define a game world: map, ghosts, sensor, seed, length."""
    p.add_argument("--layout", "-l", default="smallHunt",
                   help="a shipped map name, a .lay path, or open:WxH[:G] (default smallHunt)")
    registry_help(p.add_argument(
        "--ghosts", "-g", default="clockwise",
        help="ghost model ({names}), with parameters as clockwise:p=0.9; 'a;b;...' gives each "
             "ghost its own (default clockwise)"), GHOST_MODELS)
    p.add_argument("--num-ghosts", "-k", type=positive_int, default=None,
                   help="how many ghosts (default: one per ghost start of the map)")
    registry_help(p.add_argument(
        "--sensor", default="sonar",
        help="the sensor ({names}), with parameters as sonar:width=3 (default sonar)"), SENSORS)
    p.add_argument("--seed", type=non_negative_int, default=0, help="the first game's seed")
    p.add_argument("--max-moves", type=positive_int, default=DEFAULT_MAX_MOVES,
                   help=f"end a game after this many moves (default {DEFAULT_MAX_MOVES})")


def world_from_args(args: argparse.Namespace) -> World:
    """The :class:`~ghostbusters.world.World` that ``args`` describe (parsed once)."""
    if not [s for s in args.ghosts.split(";") if s.strip()]:
        raise GhostbustersError("--ghosts is empty")
    return World.from_spec(args.layout, args.ghosts, args.sensor, args.num_ghosts,
                           args.max_moves)


def add_inference_arguments(p: argparse.ArgumentParser) -> None:
    registry_help(p.add_argument(
        "--inference", "-i", default="exact",
        help="{names} (options as particle:300,resampling=stratified), package.module:Class "
             "or path/to/file.py:Class (default exact)"), INFERENCE)
    p.add_argument("--particles", type=positive_int, default=None,
                   help="particles for particle filters")
    registry_help(p.add_argument(
        "--resampling", default=None, choices=RegistryChoices(SCHEMES, specs=True),
        metavar="SCHEME",
        help="resampling scheme for particle filters: {names}, package.module:function or "
             "path/to/file.py:function (default systematic)"), SCHEMES)
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show the traceback of an error in a plug-in module")
    add_step_timeout(p)


def add_step_timeout(p: argparse.ArgumentParser) -> None:
    p.add_argument("--step-timeout", type=positive_float, default=DEFAULT_STEP_TIMEOUT,
                   help="stop a plug-in module whose call takes longer than this many seconds "
                        f"(default {DEFAULT_STEP_TIMEOUT:g})")


def inference_options(args: argparse.Namespace) -> dict[str, Any]:
    return {"particles": args.particles, "resampling": args.resampling}


def inference_spec(args: argparse.Namespace, text: str | None = None) -> ModuleSpec:
    """The ``--inference`` spec (or ``text``), parsed once."""
    return ModuleSpec.parse(args.inference if text is None else text)


def build_inference(args: argparse.Namespace, spec: ModuleSpec):
    """A fresh module for one game: CLI defaults, and the guard's step timeout."""
    return spec.build(step_timeout=getattr(args, "step_timeout", None), **inference_options(args))


def inference_need(spec: str, cells: int, ghosts: int, defaults: dict[str, object]) -> int:
    """The bytes the module ``spec`` is estimated to hold for ``ghosts`` ghosts on ``cells``."""
    parsed = ModuleSpec.parse(spec)
    cls, options = parsed.cls, parsed.options
    particles = options.get("particles", defaults.get("particles"))
    if particles is None:
        try:
            default = inspect.signature(cls).parameters.get("particles")
        except (TypeError, ValueError):
            default = None
        particles = default.default if default is not None else None
    count = particles if isinstance(particles, int) and not isinstance(particles, bool) else None
    kind = parsed.entry.memory or "exact"  # the registry's entry says what to size
    if kind == "exact-joint":
        from ghostbusters.inference.exact_joint import MAX_STATES

        if float(cells) ** ghosts > MAX_STATES:
            return 0  # the module refuses that itself, with its own limit in the message
    return budget.inference_bytes(kind, cells, ghosts, count)


def check_inference_budget(specs: Sequence[str], board: Board, ghosts: int,
                           defaults: dict[str, object], copies: int = 1, extra: int = 0,
                           extra_what: str = "") -> None:
    """Refuse, before anything is allocated, modules that would not fit the memory budget
    (``copies``: how many of them live at once, one per worker process; each worker
    process counted too), with this process and ``extra`` bytes of other work (``extra_what``
    says which, in the refusal)."""
    needs = {spec: inference_need(spec, board.n, ghosts, defaults) for spec in specs}
    total = (copies * sum(needs.values()) + budget.workers_bytes(copies) + budget.PROCESS_BYTES
             + extra)
    worst = max(needs, key=needs.__getitem__)
    where = f" in each of {copies} workers" if copies > 1 else ""
    most = f" (most of it {worst})" if len(needs) > 1 else ""
    budget.require(total, f"--inference {' '.join(specs)} with {ghosts} ghost(s) on "
                          f"{board.name} ({board.n:,} cells){where}{most}{extra_what}")
    leave_room_for_the_compiler(total)


def leave_room_for_the_compiler(total: float) -> None:
    """Run the numpy paths (the same numbers, bit for bit) rather than load numba where the
    budget has no room for its compiler (:data:`~ghostbusters.budget.COMPILER_BYTES`) beside
    work estimated at ``total`` bytes; :func:`main` restores the switch."""
    from ghostbusters import kernels

    if kernels.ENABLED and total + budget.COMPILER_BYTES > budget.get_budget():
        kernels.ENABLED = False


def cmd_run(args: argparse.Namespace) -> int:
    world = world_from_args(args)
    spec = inference_spec(args)  # fail early on a bad spec
    # Many games at once (no listener): the batch's other games and its arrays count too.
    check_run_budget(args, world, batched=not (args.text or args.record))
    make_agent(args.agent, allow_truth=True)
    listeners = []
    if args.text:
        from ghostbusters.display.text import TextDisplay

        listeners.append(TextDisplay(show_ghosts=args.show_ghosts))
    paths = record_paths(args)
    from ghostbusters.game.summary import RunningSummary

    summary = RunningSummary()  # not every result: constant memory in the number of games
    clock = time.perf_counter()
    for k, r in enumerate(run_games(args, world, spec, listeners, paths)):
        summary.add(r)
        extra = "".join(f"  {k2} {v}" for k2, v in r.stats.items() if v)
        print(f"game {k + 1:>3}  seed {r.seed:<6} {'won ' if r.won else 'lost'}  "
              f"score {r.score:>5}  moves {r.moves:>4}  captured {r.captured}/{r.ghosts}"
              f"  {r.seconds * 1000:.1f} ms{extra}")
    games, wins = summary.games, summary.wins
    rows: list[list[Any]] = [
        ["games", games],
        ["wins", f"{wins} ({wins / games:.0%})"],
        ["score", f"mean {summary.score_mean:.1f}  sd "
                  f"{summary.score_sd:.1f}  min {summary.score_min}  max {summary.score_max}"],
        ["moves", f"mean {summary.moves_mean:.1f}"],
        # Games share a batch: the wall-clock time of all of them, per game.
        ["time per game", f"{(time.perf_counter() - clock) / games * 1000:.2f} ms"],
    ]
    labels = {"resets": "belief resets"}
    rows += [[labels.get(key, key.replace("_", " ")), value]
             for key, value in summary.counters.items()]
    from tabulate import tabulate  # loaded by the commands that print tables

    print()
    print(f"{world.board.name}: {args.agent} + {args.inference}, {world.num_ghosts} "
          f"{'/'.join(sorted({m.spec() for m in world.ghost_models}))} ghost(s), "
          f"{world.sensor.spec()}")
    print(tabulate(rows, tablefmt="plain"))
    return 0


def check_run_budget(args: argparse.Namespace, world: World, batched: bool = True,
                     copies: int = 1) -> None:
    """Refuse ``run``'s games beyond the memory budget: the module, and when ``batched`` the
    batch's other games and arrays (``copies``: processes doing the same at once)."""
    need = inference_need(args.inference, world.board.n, world.num_ghosts, inference_options(args))
    per_game = budget.run_game_bytes(need, world.num_ghosts, world.board.n)
    check_inference_budget([args.inference], world.board, world.num_ghosts,
                           inference_options(args), copies=copies,
                           extra=copies * (run_batch(args, world) * per_game - need) if batched
                           else 0)


def run_games(args: argparse.Namespace, world: World, spec: ModuleSpec, listeners: list,
              paths: list[str]) -> Iterator[GameResult]:
    """``run``'s games in the order of their seeds: many at once through the batched core,
    or one at a time where a listener watches every turn (``--text``, ``--record``)."""
    seeds = range(args.seed, args.seed + args.games)  # lazy: constant memory in the games
    if not (listeners or paths):
        from ghostbusters import kernels
        from ghostbusters.game.batch import play_games

        # Numba pays for itself only over enough filter work (cells x ghosts x turns).
        work = args.games * world.num_ghosts * world.board.n * min(world.max_moves, 100)
        with kernels.only_if_worth(work):
            yield from play_games(world, lambda: build_inference(args, spec),
                                  lambda: make_agent(args.agent, allow_truth=True), seeds,
                                  batch=run_batch(args, world))
        return
    for k, seed in enumerate(seeds):
        hunter = Hunter(build_inference(args, spec), make_agent(args.agent, allow_truth=True))
        extra_listeners = []
        if paths:
            from ghostbusters.game.record import Recorder

            extra_listeners.append(Recorder(paths[k], seed=seed, force=args.force,
                                            make_parents=True,
                                            meta={"agent": args.agent, "inference": args.inference}))
        yield play_game(world, hunter, seed=seed, listeners=listeners + extra_listeners)


def run_batch(args: argparse.Namespace, world: World) -> int:
    """How many of ``run``'s games play at once: as many as fit :data:`RUN_BATCH_BYTES` of
    inference state and what the memory budget leaves beside this process and the board
    (the results do not depend on it), and no more than there are games."""
    from ghostbusters.game.batch import DEFAULT_BATCH

    need = inference_need(args.inference, world.board.n, world.num_ghosts, inference_options(args))
    per_game = budget.run_game_bytes(need, world.num_ghosts, world.board.n)
    room = (budget.get_budget() - budget.PROCESS_BYTES
            - budget.board_bytes(world.board.width, world.board.height))
    return max(1, min(DEFAULT_BATCH, args.games, RUN_BATCH_BYTES // max(need, 1),
                      room // per_game))


def record_paths(args: argparse.Namespace) -> list[str]:
    """``run --record``'s file per game, each checked before any game is played."""
    if not args.record:
        return []
    from ghostbusters.game.record import record_path

    paths = [args.record] if args.games == 1 else [
        str(record_path(args.record, args.seed + k)) for k in range(args.games)]
    check_output(paths[0], force=args.force, make_parents=True, what="--record")
    for path in paths[1:]:  # the same folder: only each file itself is left to check
        check_destination(path, force=args.force, what="--record")
    return paths


def cmd_layouts(args: argparse.Namespace) -> int:
    from tabulate import tabulate

    rows = []
    for name, path in shipped_layouts().items():
        b = load_layout(str(path))
        rows.append([name, f"{b.width}x{b.height}", b.n, len(b.ghost_starts)])
    print(tabulate(rows, headers=["layout", "size", "cells", "ghosts"]))
    print("\nAlso: any .lay file by path, and open:WxH[:G] (an open room of W x H cells).")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    from ghostbusters.game.check import BUST_WORLD, HUNT_WORLD, check_inference

    worlds = [World.from_spec(*where) for where in (HUNT_WORLD, BUST_WORLD)]
    for text in args.spec:  # each module on each of the checks' worlds, before any is run
        for world in worlds:
            check_inference_budget([text], world.board, world.num_ghosts, {})
    failed = 0
    for text in args.spec:
        report = check_inference(ModuleSpec.parse(text), step_timeout=args.step_timeout)
        if report.ok:
            print(f"{text}: the contract holds ({report.steps} checked steps)")
        else:
            failed += 1
            print(f"{text}: {len(report.violations)} violation(s)")
            for line in report.violations:
                print(f"  {line}")
    return 1 if failed else 0


def cmd_bench(args: argparse.Namespace) -> int:
    if args.against is None:
        if args.pairs is not None or args.tolerance is not None:
            raise GhostbustersError("--pairs and --tolerance compare with --against REV: give it")
        from ghostbusters.experiments.bench import run_benchmarks

        return run_benchmarks(quick=args.quick, only=args.only)
    from ghostbusters.experiments import bench_against as ab

    pairs = ab.DEFAULT_PAIRS if args.pairs is None else args.pairs
    tolerance = ab.DEFAULT_TOLERANCE if args.tolerance is None else args.tolerance / 100
    before = ab.loadavg()
    results, only_theirs, only_ours = ab.against(
        args.against, pairs, args.only, args.quick,
        progress=lambda line: print(f"bench: {line}", file=sys.stderr, flush=True))
    text, code = ab.report(results, only_theirs, only_ours, label=args.against,
                           tolerance=tolerance, load=(before, ab.loadavg()))
    print(text)
    return code


def register_core(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="play headless games and print the results",
                       description="Play seeded headless games and print each result and a "
                                   "summary.")
    add_world_arguments(p)
    add_inference_arguments(p)
    registry_help(p.add_argument(
        "--agent", "-a", default="greedy",
        help="Pacman's agent ({names}; default greedy), with options as planner:info=2; "
             "{truth} see(s) the true ghosts (an evaluation bound)"), AGENTS)
    p.add_argument("--games", "-n", type=bounded_int(1, 10**7), default=1, help="games to play")
    p.add_argument("--text", action="store_true", help="print the board every turn")
    p.add_argument("--show-ghosts", action="store_true",
                   help="with --text, also mark the true ghost cells")
    p.add_argument("--record", metavar="PATH", default=None,
                   help="write each game as a JSON record (for 'ghostbusters replay'); with "
                        "--games > 1 one file per game, the seed before the suffix: "
                        "game.json -> game-0.json, game-1.json, ... (folders are created)")
    p.add_argument("--force", action="store_true", help="replace existing --record files")
    p.set_defaults(handler=cmd_run)

    p = sub.add_parser(
        "check", help="check an inference module against the engine's contract",
        description="Run inference modules (built-in names, package.module:Class, "
                    "path/to/file.py:Class or entry points) through seeded hunts with captures, "
                    "bust-mode probes and busts, and impossible evidence; print every violation "
                    "of the contract on one line. Exit 0 when it holds, 1 when not.")
    p.add_argument("spec", nargs="+", help="inference module spec(s)")
    add_step_timeout(p)
    p.set_defaults(handler=cmd_check)

    p = sub.add_parser("layouts", help="list the shipped maps",
                       description="List the maps that ship with ghostbusters: size, cells "
                                   "(open squares a ghost can reach) and ghost starts.")
    p.set_defaults(handler=cmd_layouts)

    p = sub.add_parser("bench", help="measure update times and games per second here",
                       description="Measure, on this machine, the update times of the "
                                   "inference modules, games per second, display frames, "
                                   "smoothing and Viterbi, against the project's targets.")
    p.add_argument("--quick", action="store_true",
                   help="fewer repetitions: indicative figures, marked '~', not a verdict")
    p.add_argument("--only", default=None, help="run only benchmarks whose name contains this")
    p.add_argument("--against", metavar="REV", default=None,
                   help="compare with git revision REV (a temporary worktree): each figure in a "
                        "fresh process of each, in alternating pairs; exit 1 if one is slower "
                        "than --tolerance")
    p.add_argument("--pairs", type=positive_int, default=None,
                   help="with --against: pairs of runs per figure (default 5)")
    p.add_argument("--tolerance", type=positive_float, default=None, metavar="PCT",
                   help="with --against: the slowdown in percent a figure may show (default 5)")
    p.set_defaults(handler=cmd_bench)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="ghostbusters",
                     description="Pacman hunts ghosts he cannot see, by reasoning over time.")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an error in a plug-in module")
    parser.add_argument("--version", action="version", version=f"ghostbusters {__version__}")
    parser.add_argument("--memory-budget", metavar="SIZE", default=None, help=MEMORY_HELP)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    register_core(sub)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    for command in sub.choices.values():  # also after the command: `run ... --memory-budget 4G`
        command.add_argument("--memory-budget", metavar="SIZE", default=argparse.SUPPRESS,
                             help=MEMORY_HELP)
    return parser


MEMORY_HELP = ("refuse work estimated to need more memory than SIZE, e.g. 4G or 512M "
               "(default: half the memory available)")


class _SafeStdout:
    """Standard output that a closed pipe (``ghostbusters run ... | head``) cannot stop: after
    the first broken pipe, further output is dropped and the work (writing files) goes on."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self.broken = False

    def write(self, text: str) -> int:
        if not self.broken:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._break()
        return len(text)

    def flush(self) -> None:
        if not self.broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._break()

    def _break(self) -> None:
        self.broken = True
        try:  # so that the interpreter's own flush at exit finds somewhere to write
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
            os.close(devnull)
        except (OSError, ValueError, io.UnsupportedOperation):
            pass

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _refuse_empty(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """An option given as ``""`` (``--record ""``) is refused, never taken as left out."""
    choices = next(a for a in parser._actions if a.dest == "command").choices
    assert isinstance(choices, dict)  # the subcommands' parsers, by name
    command = choices[args.command]
    for action in [*parser._actions, *command._actions]:
        value = getattr(args, action.dest, None)
        given = value if isinstance(value, list) else [value]
        if any(isinstance(v, str) and not v.strip() for v in given):
            name = "/".join(action.option_strings) or action.metavar or action.dest
            command.error(f"argument {name}: an empty value; give one or leave the option out")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    allocator.raise_mmap_floor()  # first, while the heap is small (see the module docstring)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:  # bare `ghostbusters`: the help, as a usage error
        parser.print_help()
        return 2
    _refuse_empty(parser, args)
    terminate_on_sigterm()
    from ghostbusters import kernels

    compiled = kernels.ENABLED  # leave_room_for_the_compiler may switch it off for a command
    saved, stdout = sys.stdout, _SafeStdout(sys.stdout)
    sys.stdout = stdout
    try:
        if args.memory_budget is not None:
            budget.set_budget(budget.parse_size(args.memory_budget))
        return int(args.handler(args) or 0)
    except GhostbustersError as exc:
        if getattr(args, "debug", False) and exc.__cause__ is not None:
            traceback.print_exception(exc.__cause__, file=sys.stderr)
        print(f"ghostbusters: error: {values.elide_words(str(exc))}", file=sys.stderr)
        return exc.exit_code
    except MemoryError:
        print(f"ghostbusters: error: out of memory (the budget is {budget.human(budget.get_budget())}"
              "; try a smaller map, fewer particles or turns, or --memory-budget)", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, Terminated) as exc:
        return stopped(exc)
    except BrokenPipeError:
        return 0
    finally:
        budget.set_budget(None)
        kernels.ENABLED = compiled
        if sys.stdout is stdout:
            sys.stdout = saved
