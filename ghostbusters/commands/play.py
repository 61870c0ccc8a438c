"""The display's subcommands: ``ghostbusters play`` (the pygame board) and ``snapshot``.

``play`` opens the window (hunt or bust mode, one pane or ``--compare`` panes); with
``--record DIR`` it writes a PNG per turn and the game record ``DIR/game.json``, and with
``--agent A`` and no display it plays off-screen to the end. ``play --replay game.json`` steps
through a recorded game (filtered or smoothed beliefs, the Viterbi path, the true ghosts);
``play --stationary`` shows a ghost model's stationary distribution. ``snapshot`` writes one
frame headless: of a seeded game at a turn, of a record (``--replay``), or of the stationary
distribution (``--stationary``).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from ghostbusters.cli import (
    add_inference_arguments,
    add_world_arguments,
    bounded_float,
    build_inference,
    build_world,
    check_inference_budget,
    inference_need,
    inference_options,
    inference_spec,
    non_negative_int,
)
from ghostbusters.errors import GhostbustersError
from ghostbusters.files import check_output, os_error_message
from ghostbusters.game.agents import AGENTS
from ghostbusters.inference.spec import ModuleSpec
from ghostbusters.models.ghosts import GhostModel, make_ghost_model
from ghostbusters.models.sensors import make_sensor

HUNT_LAYOUT, BUST_LAYOUT = "smallHunt", "room"
#: The largest --zoom and --fps taken (cells are clipped to a maximum size anyway).
MAX_ZOOM, MAX_FPS = 100.0, 1000.0


def _folder(path: str | None, force: bool = False) -> Path | None:
    """The ``--record`` folder, created; one holding an earlier run's frames or records is
    refused unless ``force``."""
    if path is None:
        return None
    folder = Path(path)
    check_output(folder / "game.json", force=True, make_parents=True, what="--record")
    earlier = sorted(p.name for pattern in ("game*.json", "game*.png", "bust*.png")
                     for p in folder.glob(pattern)) if folder.is_dir() else []
    if earlier and not force:
        shown = ", ".join(earlier[:3]) + (", ..." if len(earlier) > 3 else "")
        raise GhostbustersError(f"--record {path} already holds an earlier recording ({shown}); "
                                "add --force to replace it, or choose another folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise GhostbustersError(f"--record {path}: cannot create the folder: "
                                f"{os_error_message(exc)}") from None
    return folder


def _setup(args: argparse.Namespace, specs: list[str]):
    from ghostbusters.display.window import PlaySetup

    world = build_world(args)
    options = inference_options(args)
    for spec in specs:
        ModuleSpec.parse(spec)  # a bad spec fails before any window opens
    check_inference_budget(specs, world.board, world.num_ghosts, options)
    return PlaySetup(world=world, specs=specs, options=options, agent=args.agent,
                     seed=args.seed, fps=args.fps, zoom=args.zoom,
                     show_ghosts=args.show_ghosts, record=_folder(args.record, args.force))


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


def cmd_play(args: argparse.Namespace) -> int:
    if args.replay is not None:
        _refuse_mixing(args, "--replay", {"--stationary": args.stationary,
                                          "--compare": bool(args.compare),
                                          "--mode bust": args.mode == "bust",
                                          "--record": args.record is not None,
                                          "--agent": args.agent is not None})
        from ghostbusters.display.replay_view import run_replay

        return run_replay(_replay_data(args), fps=args.fps, zoom=args.zoom,
                          show_ghosts=args.show_ghosts, name=Path(args.replay).name,
                          record_path=args.replay)
    if args.stationary:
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
        return run_stationary(load_layout(layout), model, zoom=args.zoom, hint=hint)
    if args.mode == "bust":
        return _play_bust(args)
    args.layout = args.layout or HUNT_LAYOUT
    from ghostbusters.display.window import NoDisplayError, run_headless, run_window

    specs = list(args.compare) if args.compare else [args.inference]
    setup = _setup(args, specs)
    try:
        return run_window(setup)
    except NoDisplayError:
        if setup.record is None or setup.agent is None:
            raise
    r = run_headless(setup)
    print(f"no display: played off-screen. {'won' if r.won else 'lost'}  score {r.score}  "
          f"moves {r.moves}  captured {r.captured}/{r.ghosts}; frames and the game record "
          f"{setup.record / 'game.json'} in {setup.record}")
    return 0


def _play_bust(args: argparse.Namespace) -> int:
    from ghostbusters.display.bust import BustGame, BustWindow, run_bust

    args.layout = args.layout or BUST_LAYOUT
    if args.num_ghosts is None:
        args.num_ghosts = 1  # the lecture's HMM: one ghost
    world = build_world(args)
    if not world.sensor.labels:  # a probe reads colours; keep the user's colour parameters
        world = dataclasses.replace(world, sensor=make_sensor("colour"))
    spec = inference_spec(args)

    def make_game(seed: int) -> BustGame:
        return BustGame(world, build_inference(args, spec), seed)

    window = BustWindow(make_game, args.seed, zoom=args.zoom, show_ghosts=args.show_ghosts,
                        title=args.inference, record=_folder(args.record, args.force))
    return run_bust(window)


def _png_path(path: str, force: bool) -> Path:
    out = Path(path)
    if out.suffix.lower() != ".png":
        raise GhostbustersError(f"{out}: the snapshot is a PNG; name it something.png")
    return check_output(out, force=force, make_parents=True)  # before any work


def _save_png(surface, out: Path, force: bool) -> None:
    from ghostbusters.display.board_view import load_pygame
    from ghostbusters.display.window_base import save_png

    save_png(load_pygame(), surface, out, force=force)


def _snapshot_replay(args: argparse.Namespace, out: Path) -> int:
    from ghostbusters.display.replay_view import render_replay

    data = _replay_data(args)
    turn = min(args.turn, data.turns - 1)
    surface = render_replay(data, turn, smoothed=args.smoothed, viterbi=args.viterbi,
                            show_ghosts=args.show_ghosts, zoom=args.zoom, numbers=args.numbers)
    _save_png(surface, out, args.force)
    ended = f"  (the record ends at turn {turn})" if turn < args.turn else ""
    view = "smoothed" if args.smoothed else f"filtered ({args.inference})"
    w, h = surface.get_size()
    print(f"wrote {out}: {args.replay} turn {turn}, {view}"
          f"{', Viterbi path' if args.viterbi else ''}, {w}x{h}{ended}")
    return 0


def _snapshot_stationary(args: argparse.Namespace, out: Path) -> int:
    from ghostbusters.board import load_layout
    from ghostbusters.display.stationary_view import StationaryWindow

    window = StationaryWindow(load_layout(args.layout or HUNT_LAYOUT), _stationary_model(args),
                              zoom=args.zoom)
    window.numbers = args.numbers
    surface = window.draw()
    _save_png(surface, out, args.force)
    w, h = surface.get_size()
    print(f"wrote {out}: stationary distribution of {window.model.spec()} on "
          f"{window.board.name}, {w}x{h}: {window.result.message}")
    return 0


def cmd_snapshot(args: argparse.Namespace) -> int:
    from ghostbusters.display.window import PlayWindow

    out = _png_path(args.out, args.force)
    if args.replay is not None:
        _refuse_mixing(args, "--replay", {"--stationary": args.stationary})
        return _snapshot_replay(args, out)
    _refuse_mixing(args, "without --replay, the snapshot option",
                   {"--smoothed": args.smoothed, "--viterbi": args.viterbi})
    if args.stationary:
        return _snapshot_stationary(args, out)
    args.layout = args.layout or HUNT_LAYOUT
    args.record = None
    args.fps = 1.0
    setup = _setup(args, [args.inference])
    window = PlayWindow(setup)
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
    p.add_argument("--zoom", type=bounded_float(0, MAX_ZOOM), default=1.0,
                   help=f"scale the cells, at most {MAX_ZOOM:g} (default 1: fit the screen)")
    p.add_argument("--show-ghosts", action="store_true", help="draw the true ghosts")
    p.add_argument("--force", action="store_true",
                   help="replace existing output files (snapshot PNG, --record folder)")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "play", help="the pygame board: play with the keys, watch an agent, compare, bust",
        description="Open the pygame board. Arrows/WASD move; P pause, +/- speed, G ghosts, "
                    "B beliefs, N numbers, R next seed, H help, Q quit. With --replay "
                    "game.json: Right/Left (or . and ,) step, Home/End jump, Space/P play, "
                    "S filtered/smoothed, V Viterbi path, G recorded true ghosts.")
    _display_arguments(p)
    p.add_argument("--agent", "-a", default=None, choices=AGENTS.names(),
                   help="let an agent play (default: you, at the keys)")
    p.add_argument("--fps", type=bounded_float(0, MAX_FPS), default=8.0,
                   help="agent turns per second, or replayed turns with --replay (default 8)")
    p.add_argument("--compare", nargs="+", metavar="SPEC", default=None,
                   help="panes side by side on the same game, one inference module each, "
                        "e.g. --compare exact particle:300 particle:25")
    p.add_argument("--mode", choices=("hunt", "bust"), default="hunt",
                   help="hunt (Pacman) or bust (the lecture's click-to-sense HMM)")
    p.add_argument("--record", metavar="DIR", default=None,
                   help="write a PNG per turn to DIR and the game record DIR/game.json (for "
                        "'ghostbusters replay' and --replay; games after R: "
                        "DIR/game-SEED.json); with --agent, runs without a display")
    p.add_argument("--replay", metavar="GAME.json", default=None,
                   help="step through a recorded game (from --record or 'run --record'), "
                        "beliefs filtered by --inference (default exact); keys S smoothed, "
                        "V Viterbi path, G true ghosts")
    p.add_argument("--stationary", action="store_true",
                   help="show the stationary distribution of the --ghosts model on --layout")
    p.set_defaults(handler=cmd_play)

    p = sub.add_parser("snapshot", help="play headless to a turn and write that frame as PNG",
                       description="Play a seeded game headless to turn T and write the frame; "
                                   "or render turn T of a recorded game (--replay), or the "
                                   "stationary distribution (--stationary).")
    _display_arguments(p)
    p.add_argument("--turn", "-t", type=non_negative_int, default=10,
                   help="the turn to show (default 10)")
    p.add_argument("--agent", "-a", default="greedy", choices=AGENTS.names(),
                   help="Pacman's agent (default greedy)")
    p.add_argument("--numbers", action="store_true", help="mark each ghost's most likely cell")
    p.add_argument("--replay", metavar="GAME.json", default=None,
                   help="render turn T of this game record instead of playing a game")
    p.add_argument("--smoothed", action="store_true",
                   help="with --replay: smoothed (forward-backward) beliefs, not filtered")
    p.add_argument("--viterbi", action="store_true",
                   help="with --replay: overlay each ghost's most likely path up to turn T")
    p.add_argument("--stationary", action="store_true",
                   help="render the stationary distribution of the --ghosts model")
    p.add_argument("out", help="the PNG to write")
    p.set_defaults(handler=cmd_snapshot)
