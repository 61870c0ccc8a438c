"""The display's subcommands: ``ghostbusters play`` (the pygame board) and ``snapshot``.

``play`` opens a view (play, compare, bust, replay, stationary: :mod:`ghostbusters.display.shell`),
dispatched through its registry entry's ``launch`` (``snapshot``: its ``snapshot``); both
parsers take the shared options and then each view's own (``arguments_VIEW`` here, named by
the view's entry).
``--record TARGET`` keeps every turn's frame: ``out.gif`` (Pillow), ``out.mp4`` (imageio-ffmpeg)
or a folder of PNGs, at ``--fps`` frames a second, only ``--turns A:B``; a hunt's game record
goes beside it (``DIR/game.json`` or ``out.json``). With no display, ``--record`` plays
off-screen: a hunt with ``--agent A`` to its end, bust mode through its ``--probe x,y`` /
``--probe-script`` steps, a replay (``--replay game.json --record out.gif``) over its turns.
``snapshot`` writes one frame headless: of a seeded game at a turn, of bust mode after its
scripted probes (``--mode bust``), of a record (``--replay``), or of the stationary
distribution (``--stationary``). Nothing is written over an existing file without ``--force``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any, cast

from ghostbusters import kernels
from ghostbusters.cli import (
    RegistryChoices,
    add_inference_arguments,
    add_world_arguments,
    bounded_float,
    build_inference,
    check_inference_budget,
    inference_need,
    inference_options,
    inference_spec,
    non_negative_int,
    registry_help,
    world_from_args,
)
from ghostbusters.display.colours import PALETTES, SCALES
from ghostbusters.display.defaults import DEFAULTS
from ghostbusters.display.shell import VIEWS
from ghostbusters.errors import GhostbustersError
from ghostbusters.files import path_kind
from ghostbusters.game.agents import AGENTS
from ghostbusters.inference.spec import ModuleSpec
from ghostbusters.models.ghosts import GhostModel, make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.registry import Plugin
from ghostbusters.world import World

HUNT_LAYOUT, BUST_LAYOUT = "smallHunt", "room"
#: The largest --zoom and --fps taken (cells are clipped to a maximum size anyway).
MAX_ZOOM, MAX_FPS = 100.0, 1000.0
#: The fewest frames a second: a GIF frame lasts at most 655.35 s (16 bits of 1/100 s).
MIN_FPS = 0.01


def _record_target(args: argparse.Namespace, game_record: bool) -> Path | None:
    """``--record``, checked before anything is played: an animation that exists, or a folder
    that already holds frames or a game record, needs ``--force``."""
    from ghostbusters.display.export import check_free, is_animation, open_recording

    if getattr(args, "record", None) is None:
        return None
    target = Path(args.record)
    open_recording(target, args.fps, _turns(args), args.force)  # refuses bad targets, extras
    if is_animation(target):
        if game_record:
            check_free(target.with_suffix(".json"), args.force)
    elif path_kind(target, "--record") == "folder" and not args.force:
        earlier = sorted(p.name for p in target.iterdir() if p.suffix in (".png", ".json"))
        if earlier:
            raise GhostbustersError(f"--record {target} already holds {earlier[0]}"
                                    f"{f' and {len(earlier) - 1} more' if len(earlier) > 1 else ''}"
                                    "; add --force to replace them, or choose another folder")
    return target


def _turns(args: argparse.Namespace):
    from ghostbusters.display.export import TurnRange

    return TurnRange.parse(args.turns) if getattr(args, "turns", None) else TurnRange()


def _setup(args: argparse.Namespace, specs: list[str], window: Any = None):
    from ghostbusters.display.colours import hues_of
    from ghostbusters.display.window import PlaySetup

    hues_of(args.palette)
    world = world_from_args(args)
    options = inference_options(args)
    for spec in specs:
        ModuleSpec.parse(spec)  # a bad spec fails before any window opens
    check_inference_budget(specs, world.board, world.num_ghosts, options)
    return PlaySetup(world=world, specs=specs, options=options, agent=args.agent,
                     seed=args.seed, fps=args.fps, zoom=args.zoom,
                     show_ghosts=args.show_ghosts, record=_record_target(args, True),
                     record_fps=args.fps, turns=_turns(args), force=args.force,
                     palette=args.palette, belief_scale=args.belief_scale,
                     allow_truth=True,  # the board shows truth anyway
                     window=window)


def _refuse_mixing(args: argparse.Namespace, option: str, others: dict[str, bool]) -> None:
    for name, given in others.items():
        if given:
            raise GhostbustersError(f"{option} cannot be combined with {name}")


def _stationary_model(args: argparse.Namespace) -> GhostModel:
    specs = list(dict.fromkeys(s.strip() for s in args.ghosts.split(";") if s.strip()))
    if len(specs) != 1:
        raise GhostbustersError("--stationary shows one ghost model; give one --ghosts model")
    return make_ghost_model(specs[0])


def _replay_data(args: argparse.Namespace):
    from ghostbusters.analysis.replay import check_replay_budget
    from ghostbusters.display.replay_view import ReplayData
    from ghostbusters.game.record import read_record

    record = read_record(args.replay)
    options = inference_options(args)
    ModuleSpec.parse(args.inference)  # a bad spec fails with its own message
    module = inference_need(args.inference, record.board.n, record.num_ghosts, options)
    check_replay_budget(record, module, smooth=True, viterbi=True)  # the S and V keys
    return ReplayData(record, args.inference, options)


def _view(args: argparse.Namespace) -> tuple[Plugin, Any]:
    """The view ``args`` ask for, resolved through :data:`VIEWS`: ``--view NAME`` (or
    ``path/to/file.py:Class``), else the one ``--replay``, ``--stationary``, ``--mode bust``
    or ``--compare`` imply (in that order), else ``play``; and the view class when ``--view``
    named a plug-in (the play view's launcher opens that class)."""
    implied = [(name, flag) for name, (flag, asks) in ASKED_BY.items() if asks(args)]
    if args.view is None:
        name = implied[0][0] if implied else "compare" if getattr(args, "compare", None) else "play"
        return VIEWS.resolve(name), None
    plugin = VIEWS.resolve(args.view)
    if implied and plugin.entry.name != implied[0][0]:
        raise GhostbustersError(f"--view {args.view} cannot be combined with {implied[0][1]}")
    if plugin.builtin:  # --view bust is --mode bust, --view stationary is --stationary
        args.mode = "bust" if plugin.entry.name == "bust" else args.mode
        args.stationary = args.stationary or plugin.entry.name == "stationary"
        return plugin, None
    return plugin, plugin.obj


def _runner(plugin: Plugin, what: str, command: str) -> Any:
    run = plugin.entry.resolve(what, "view")
    if run is None:
        raise GhostbustersError(f"view {plugin.text!r} cannot be shown by 'ghostbusters {command}'"
                                f" (its registry entry gives no {what}=)")
    return run


def cmd_play(args: argparse.Namespace) -> int:
    plugin, cls = _view(args)
    return int(_runner(plugin, "launch", "play")(args, cls) or 0)


def launch_replay(args: argparse.Namespace, view: Any = None) -> int:
    """The replay view from ``play``'s arguments."""
    _refuse_mixing(args, "--replay", {"--stationary": args.stationary,
                                      "--compare": bool(args.compare),
                                      "--mode bust": args.mode == "bust",
                                      "--agent": args.agent is not None})
    from ghostbusters.display.replay_view import export_replay, run_replay

    if args.replay is None:
        raise GhostbustersError("the replay view needs --replay GAME.json")
    data = _replay_data(args)
    if args.record is not None:
        from ghostbusters.display.export import open_recording

        target = cast(Path, _record_target(args, False))  # --record given: a Path
        recording = open_recording(target, args.fps, _turns(args), args.force)
        written = export_replay(data, recording, show_ghosts=args.show_ghosts,
                                zoom=args.zoom, palette=args.palette,
                                belief_scale=args.belief_scale)
        print(f"wrote {written}: {args.replay}, filtered ({args.inference})")
        return 0
    return run_replay(data, fps=args.fps, zoom=args.zoom, show_ghosts=args.show_ghosts,
                      name=Path(args.replay).name, record_path=args.replay,
                      palette=args.palette, belief_scale=args.belief_scale)


def launch_stationary(args: argparse.Namespace, view: Any = None) -> int:
    """The stationary view from ``play``'s arguments."""
    _refuse_mixing(args, "--stationary", {"--compare": bool(args.compare),
                                          "--mode bust": args.mode == "bust",
                                          "--record": args.record is not None,
                                          "--agent": args.agent is not None})
    from ghostbusters.board import load_layout
    from ghostbusters.display.stationary_view import run_stationary

    layout = args.layout or HUNT_LAYOUT
    model = _stationary_model(args)
    hint = (f"render it with `ghostbusters snapshot --stationary --layout {layout} "
            f"--ghosts {model.spec()} out.png`, or print it with `ghostbusters stationary`")
    return run_stationary(load_layout(layout), model, zoom=args.zoom, hint=hint,
                          belief_scale=args.belief_scale)


def launch_bust(args: argparse.Namespace, view: Any = None) -> int:
    """Bust mode from ``play``'s arguments."""
    return _play_bust(args)


def launch_play(args: argparse.Namespace, view: Any = None) -> int:
    """A hunt in the play view (the compare view with several ``--compare`` specs, or
    ``view``, a play-view class a plug-in registered)."""
    args.layout = args.layout or HUNT_LAYOUT
    from ghostbusters.display.window import NoDisplayError, run_headless, run_window

    specs = list(args.compare) if args.compare else [args.inference]
    setup = _setup(args, specs, view)
    try:
        return run_window(setup)
    except NoDisplayError:
        if setup.record is None or setup.agent is None:
            raise
    print("no display: playing off-screen", flush=True)
    r = run_headless(setup)
    print(f"{'won' if r.won else 'lost'}  score {r.score}  moves {r.moves}  captured "
          f"{r.captured}/{r.ghosts}; game record {setup.game_record_path()}")
    return 0


def _bust_window(args: argparse.Namespace, recording=None):
    """The bust view and its script (``--probe``, ``--probe-script``), nothing played yet."""
    from ghostbusters.display.bust import BustGame, BustWindow, parse_probes, read_probe_script
    from ghostbusters.display.colours import hues_of

    hues_of(args.palette)
    args.layout = args.layout or BUST_LAYOUT
    if args.num_ghosts is None:
        args.num_ghosts = 1  # the lecture's HMM: one ghost
    world = world_from_args(args)
    if not world.sensor.labels:  # a probe reads colours; keep the user's colour parameters
        world = dataclasses.replace(world, sensor=make_sensor("colour"))
    spec = inference_spec(args)
    check_inference_budget([args.inference], world.board, world.num_ghosts,
                           inference_options(args))
    script = parse_probes(world.board, args.probe or [])
    if args.probe_script:
        script += read_probe_script(world.board, args.probe_script)

    def make_game(seed: int) -> BustGame:
        return BustGame(world, build_inference(args, spec), seed)

    window = BustWindow(make_game, args.seed, zoom=args.zoom, show_ghosts=args.show_ghosts,
                        title=args.inference, recording=recording, palette=args.palette,
                        belief_scale=args.belief_scale)
    return window, script


def _play_bust(args: argparse.Namespace) -> int:
    from ghostbusters.display.bust import run_bust
    from ghostbusters.display.export import open_recording
    from ghostbusters.display.window import NoDisplayError

    target = _record_target(args, False)
    recording = open_recording(target, args.fps, _turns(args), args.force) if target else None
    window, script = _bust_window(args, recording)
    window.play_script(script)
    try:
        return run_bust(window)
    except NoDisplayError:
        if recording is None or not script:
            raise
    window.close()
    return 0


def _png_path(args: argparse.Namespace) -> Path:
    from ghostbusters.display.export import check_free

    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise GhostbustersError(f"{out}: the snapshot is a PNG; name it something.png")
    check_free(out, args.force)
    return out


def _save_png(surface, out: Path, force: bool = True) -> None:
    from ghostbusters.display.export import encode_png, write_output
    from ghostbusters.display.render import surface_rgb

    write_output(out, encode_png(surface_rgb(surface)), force)


def snapshot_bust(args: argparse.Namespace, out: Path, view: Any = None) -> int:
    window, script = _bust_window(args)
    window.play_script(script)
    surface = window.draw()
    _save_png(surface, out, args.force)
    g = window.game
    w, h = surface.get_size()
    print(f"wrote {out}: bust mode on {g.board.name}, {g.readings_taken} reading(s), time "
          f"step {g.turn}, score {g.score}{', all busted' if g.won else ''}, {w}x{h}")
    return 0


def snapshot_replay(args: argparse.Namespace, out: Path, view: Any = None) -> int:
    from ghostbusters.display.replay_view import render_replay

    data = _replay_data(args)
    turn = min(args.turn, data.turns - 1)
    surface = render_replay(data, turn, smoothed=args.smoothed, viterbi=args.viterbi,
                            show_ghosts=args.show_ghosts, zoom=args.zoom, numbers=args.numbers,
                            palette=args.palette, belief_scale=args.belief_scale)
    _save_png(surface, out, args.force)
    ended = f"  (the record ends at turn {turn})" if turn < args.turn else ""
    view = "smoothed" if args.smoothed else f"filtered ({args.inference})"
    w, h = surface.get_size()
    print(f"wrote {out}: {args.replay} turn {turn}, {view}"
          f"{', Viterbi path' if args.viterbi else ''}, {w}x{h}{ended}")
    return 0


def snapshot_stationary(args: argparse.Namespace, out: Path, view: Any = None) -> int:
    from ghostbusters.board import load_layout
    from ghostbusters.display.stationary_view import StationaryWindow

    window = StationaryWindow(load_layout(args.layout or HUNT_LAYOUT), _stationary_model(args),
                              zoom=args.zoom, palette=args.palette,
                              belief_scale=args.belief_scale)
    window.numbers = args.numbers
    surface = window.draw()
    _save_png(surface, out, args.force)
    w, h = surface.get_size()
    print(f"wrote {out}: stationary distribution of {window.model.spec()} on "
          f"{window.board.name}, {w}x{h}: {window.result.message}")
    return 0


def _filter_work(args: argparse.Namespace, world: World) -> int:
    """About how many elements a snapshot's game puts through its filter: a step per turn,
    each over every ghost's cells (or particles, if more)."""
    particles = ModuleSpec.parse(args.inference).options.get(
        "particles", inference_options(args).get("particles"))
    per_ghost = max(world.n, particles if isinstance(particles, int) else 0)
    return args.turn * world.num_ghosts * per_ghost


def cmd_snapshot(args: argparse.Namespace) -> int:
    out = _png_path(args)
    plugin, cls = _view(args)
    bust = args.mode == "bust"
    if not bust:
        _refuse_mixing(args, "--probe/--probe-script", {"without --mode bust": bool(
            args.probe or args.probe_script)})
    if args.replay is not None:
        _refuse_mixing(args, "--replay", {"--stationary": args.stationary, "--mode bust": bust})
    else:
        _refuse_mixing(args, "without --replay, the snapshot option",
                       {"--smoothed": args.smoothed, "--viterbi": args.viterbi})
    if args.stationary:
        _refuse_mixing(args, "--stationary", {"--mode bust": bust})
    return int(_runner(plugin, "snapshot", "snapshot")(args, out, cls) or 0)


def snapshot_play(args: argparse.Namespace, out: Path, view: Any = None) -> int:
    """Turn ``--turn`` of a seeded hunt in the play view (or ``view``, a play-view class)."""
    from ghostbusters.display.window import make_play_window

    args.layout = args.layout or HUNT_LAYOUT
    args.record = None
    args.fps = 1.0
    args.compare = None
    setup = _setup(args, [args.inference], view)
    # A few turns do not pay for loading the compiled kernels (the same numbers either way).
    with kernels.only_if_worth(_filter_work(args, setup.world)):
        window = make_play_window(setup)
        while window.match.event.evidence.turn < args.turn and not window.match.over:
            window.match.step()
    window.numbers = args.numbers
    window.show_speed = False
    _save_png(window.draw(), out, args.force)
    turn = window.match.event.evidence.turn
    ended = "  (the game ended first)" if turn < args.turn else ""
    w, h = window.screen.get_size()
    print(f"wrote {out}: turn {turn}, {w}x{h}{ended}")
    return 0


def _display_arguments(p: argparse.ArgumentParser) -> None:
    add_world_arguments(p)
    p.set_defaults(layout=None)  # the mode picks the map: smallHunt to hunt, room to bust
    add_inference_arguments(p)
    p.add_argument("--zoom", type=bounded_float(0, MAX_ZOOM), default=DEFAULTS.zoom,
                   help=f"scale the cells, at most {MAX_ZOOM:g} (default 1: fit the screen)")
    p.add_argument("--show-ghosts", action="store_true", help="draw the true ghosts")
    p.add_argument("--palette", default=DEFAULTS.palette, choices=tuple(PALETTES),
                   help="the ghosts' hues: default (= okabe-ito, colour-blind safe), or bright")
    p.add_argument("--belief-scale", default=DEFAULTS.belief_scale, choices=SCALES,
                   help="how a belief becomes brightness: linear (default: brightness is the "
                        "belief over its ghost's peak; only cells of real mass glow) or log "
                        "(a thousandth of the peak still shows); key L switches in a window")
    p.add_argument("--force", action="store_true",
                   help="replace output files (--record, the snapshot) that already exist")


# -- each view's own options (the ``arguments`` of its VIEWS entry) ---------------------------

def arguments_play(p: argparse.ArgumentParser, command: str) -> None:
    """The play view: who plays."""
    if command == "play":
        registry_help(p.add_argument(
            "--agent", "-a", default=None, choices=RegistryChoices(AGENTS), metavar="AGENT",
            help="let an agent play: {names} (default: you, at the keys)"), AGENTS)
    else:
        registry_help(p.add_argument(
            "--agent", "-a", default="greedy", choices=RegistryChoices(AGENTS), metavar="AGENT",
            help="Pacman's agent: {names} (default greedy)"), AGENTS)


def arguments_compare(p: argparse.ArgumentParser, command: str) -> None:
    """The compare view: its panes (a snapshot shows one)."""
    if command == "play":
        p.add_argument("--compare", nargs="+", metavar="SPEC", default=None,
                       help="panes side by side on the same game, one inference module each, "
                            "e.g. --compare exact particle:300 particle:25")


def arguments_bust(p: argparse.ArgumentParser, command: str) -> None:
    """Bust mode: the mode that asks for it, and its scripted steps."""
    p.add_argument("--mode", choices=("hunt", "bust"), default="hunt",
                   help="hunt (Pacman) or bust (the lecture's click-to-sense HMM)" if command == "play"
                   else "hunt (a game at --turn) or bust (bust mode after its --probe steps)")
    p.add_argument("--probe", action="append", metavar="X,Y", default=None,
                   help="bust mode: probe cell X,Y (y = 0 at the bottom); repeat for a sequence")
    p.add_argument("--probe-script", metavar="FILE", default=None,
                   help="bust mode: a file of steps, one a line: 'X,Y' or 'probe X,Y', "
                        "'bust X,Y', 'wait' (# comments); after any --probe")


def arguments_replay(p: argparse.ArgumentParser, command: str) -> None:
    """The replay view: the record, and for a snapshot which beliefs and the Viterbi path."""
    if command == "play":
        p.add_argument("--replay", metavar="GAME.json", default=None,
                       help="step through a recorded game (from --record or 'run --record'), "
                            "beliefs filtered by --inference (default exact); keys S smoothed, "
                            "V Viterbi path, G true ghosts")
        return
    p.add_argument("--replay", metavar="GAME.json", default=None,
                   help="render turn T of this game record instead of playing a game")
    p.add_argument("--smoothed", action="store_true",
                   help="with --replay: smoothed (forward-backward) beliefs, not filtered")
    p.add_argument("--viterbi", action="store_true",
                   help="with --replay: overlay each ghost's most likely path up to turn T")


def arguments_stationary(p: argparse.ArgumentParser, command: str) -> None:
    """The stationary view: the flag that asks for it."""
    p.add_argument("--stationary", action="store_true",
                   help="show the stationary distribution of the --ghosts model on --layout"
                   if command == "play" else "render the stationary distribution of the --ghosts model")


#: The views one of their own options asks for (without --view), first match first: the
#: option as an error names it, and whether the parsed arguments give it.
ASKED_BY: dict[str, tuple[str, Any]] = {
    "replay": ("--replay", lambda args: args.replay is not None),
    "stationary": ("--stationary", lambda args: args.stationary),
    "bust": ("--mode bust", lambda args: args.mode == "bust"),
}


def _views_arguments(p: argparse.ArgumentParser, command: str) -> None:
    """Every registered view's own options, then ``--view``."""
    for entry in VIEWS.entries():
        add = entry.resolve("arguments", "view")
        if add is not None:
            add(p, command)
    _view_argument(p)


def _view_argument(p: argparse.ArgumentParser) -> None:
    registry_help(p.add_argument(
        "--view", default=None, metavar="VIEW",
        help="the view ({names}) or path/to/file.py:Class; default: the one --replay, "
             "--stationary, --mode bust or --compare implies, else play"), VIEWS)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "play", help="the pygame board: play with the keys, watch an agent, compare, bust",
        description="Open the pygame board. Arrows/WASD move; P pause, +/- speed, G ghosts, "
                    "B beliefs, N numbers, Shift+D particles, [ ] sensor noise, { } "
                    "particles, < > the ghosts' p, R next seed, L belief scale (linear/log), "
                    "H help (every view's keys), "
                    "Q quit; on a large board Shift+arrows or a drag pan, the wheel zooms, C "
                    "centres on Pacman, M on the strongest belief. "
                    "With --replay game.json: Right/Left (or . and ,) step, Home/End jump, "
                    "Space/P play, S filtered/smoothed, V Viterbi path, G recorded true "
                    "ghosts. --record OUT.gif / OUT.mp4 / DIR keeps every frame.")
    _display_arguments(p)
    p.add_argument("--fps", type=bounded_float(MIN_FPS, MAX_FPS, low_open=False), default=8.0,
                   help="agent turns per second, replayed turns with --replay, and the "
                        "frame rate of a --record animation (default 8)")
    p.add_argument("--record", metavar="OUT", default=None,
                   help="keep every turn's frame: OUT.gif (needs Pillow: the anim extra), "
                        "OUT.mp4 (imageio-ffmpeg: the video extra) or a folder DIR of PNGs; "
                        "a hunt's game record goes to OUT.json or DIR/game.json (games after "
                        "R: game-SEED.json). With no display it plays off-screen: a hunt "
                        "with --agent, bust mode with --probe, --replay over its turns")
    p.add_argument("--turns", metavar="A:B", default=None,
                   help="with --record: only turns A to B (inclusive; A: or :B open-ended)")
    _views_arguments(p, "play")
    p.set_defaults(handler=cmd_play)

    p = sub.add_parser("snapshot", help="play headless to a turn and write that frame as PNG",
                       description="Play a seeded game headless to turn T and write the frame; "
                                   "or bust mode after scripted probes (--mode bust --probe "
                                   "X,Y ...), turn T of a recorded game (--replay), or the "
                                   "stationary distribution (--stationary).")
    _display_arguments(p)
    p.add_argument("--turn", "-t", type=non_negative_int, default=10,
                   help="the turn to show (default 10)")
    p.add_argument("--numbers", action=argparse.BooleanOptionalAction, default=DEFAULTS.numbers,
                   help="mark each ghost's most likely cell (default: on, as in the window)")
    _views_arguments(p, "snapshot")
    p.add_argument("out", help="the PNG to write")
    p.set_defaults(handler=cmd_snapshot)
