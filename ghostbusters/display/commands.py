"""The display's subcommands: ``ghostbusters play`` (the pygame board) and ``snapshot``.

``play`` opens the window (hunt or bust mode, one pane or ``--compare`` panes); with
``--record DIR --agent A`` and no display it plays off-screen to the end, writing a PNG per
turn. ``snapshot`` plays headless to a turn and writes that one frame.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ghostbusters.cli import (
    add_inference_arguments,
    add_world_arguments,
    build_world,
    inference_options,
    non_negative_int,
)
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.agents import AGENTS
from ghostbusters.inference.base import make_inference
from ghostbusters.models.sensors import make_sensor

HUNT_LAYOUT, BUST_LAYOUT = "smallHunt", "room"


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be more than 0")
    return value


def _folder(path: str | None) -> Path | None:
    if path is None:
        return None
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise GhostbustersError(f"--record {path}: cannot create the folder: {exc.strerror}") \
            from None
    return folder


def _setup(args: argparse.Namespace, specs: list[str]):
    from ghostbusters.display.window import PlaySetup

    board, ghost_models, sensor = build_world(args)
    options = inference_options(args)
    for spec in specs:
        make_inference(spec, **options)  # a bad spec fails before any window opens
    return PlaySetup(board=board, ghost_models=ghost_models, sensor=sensor, specs=specs,
                     options=options, agent=args.agent, seed=args.seed,
                     max_moves=args.max_moves, fps=args.fps, zoom=args.zoom,
                     show_ghosts=args.show_ghosts, record=_folder(args.record))


def cmd_play(args: argparse.Namespace) -> int:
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
          f"moves {r.moves}  captured {r.captured}/{r.ghosts}; frames in {setup.record}")
    return 0


def _play_bust(args: argparse.Namespace) -> int:
    from ghostbusters.display.bust import BustGame, BustWindow, run_bust

    args.layout = args.layout or BUST_LAYOUT
    if args.num_ghosts is None:
        args.num_ghosts = 1  # the lecture's HMM: one ghost
    board, ghost_models, sensor = build_world(args)
    if not sensor.labels:  # a probe reads colours; keep the user's colour parameters if any
        sensor = make_sensor("colour")
    options = inference_options(args)
    make_inference(args.inference, **options)

    def make_game(seed: int) -> BustGame:
        return BustGame(board, ghost_models, sensor, make_inference(args.inference, **options),
                        seed)

    window = BustWindow(make_game, args.seed, zoom=args.zoom, show_ghosts=args.show_ghosts,
                        title=args.inference, record=_folder(args.record))
    return run_bust(window)


def cmd_snapshot(args: argparse.Namespace) -> int:
    from ghostbusters.display.window import PlayWindow

    args.layout = args.layout or HUNT_LAYOUT
    args.record = None
    args.fps = 1.0
    setup = _setup(args, [args.inference])
    window = PlayWindow(setup)
    while window.match.event.observation.turn < args.turn and not window.match.over:
        window.match.step()
    window.numbers = args.numbers
    window.show_speed = False
    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise GhostbustersError(f"{out}: the snapshot is a PNG; name it something.png")
    try:
        window.pg.image.save(window.draw(), str(out))
    except Exception as exc:  # pygame.error (unwritable path) and OSError alike
        raise GhostbustersError(f"{out}: cannot write the PNG: {exc}") from None
    turn = window.match.event.observation.turn
    ended = "  (the game ended first)" if turn < args.turn else ""
    w, h = window.screen.get_size()
    print(f"wrote {out}: turn {turn}, {w}x{h}{ended}")
    return 0


def _display_arguments(p: argparse.ArgumentParser) -> None:
    add_world_arguments(p)
    p.set_defaults(layout=None)  # the mode picks the map: smallHunt to hunt, room to bust
    add_inference_arguments(p)
    p.add_argument("--zoom", type=_positive_float, default=1.0,
                   help="scale the cells (default 1: fit the screen)")
    p.add_argument("--show-ghosts", action="store_true", help="draw the true ghosts")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "play", help="the pygame board: play with the keys, watch an agent, compare, bust",
        description="Open the pygame board. Arrows/WASD move; P pause, +/- speed, G ghosts, "
                    "B beliefs, N numbers, R next seed, H help, Q quit.")
    _display_arguments(p)
    p.add_argument("--agent", "-a", default=None, choices=sorted(AGENTS),
                   help="let an agent play (default: you, at the keys)")
    p.add_argument("--fps", type=_positive_float, default=8.0,
                   help="agent turns per second (default 8)")
    p.add_argument("--compare", nargs="+", metavar="SPEC", default=None,
                   help="panes side by side on the same game, one inference module each, "
                        "e.g. --compare exact particle:300 particle:25")
    p.add_argument("--mode", choices=("hunt", "bust"), default="hunt",
                   help="hunt (Pacman) or bust (the lecture's click-to-sense HMM)")
    p.add_argument("--record", metavar="DIR", default=None,
                   help="write a PNG per turn to DIR (with --agent, runs without a display)")
    p.set_defaults(handler=cmd_play)

    p = sub.add_parser("snapshot", help="play headless to a turn and write that frame as PNG",
                       description="Play a seeded game headless to turn T and write the frame.")
    _display_arguments(p)
    p.add_argument("--turn", "-t", type=non_negative_int, default=10,
                   help="the turn to show (default 10)")
    p.add_argument("--agent", "-a", default="greedy", choices=sorted(AGENTS),
                   help="Pacman's agent (default greedy)")
    p.add_argument("--numbers", action="store_true", help="mark each ghost's most likely cell")
    p.add_argument("out", help="the PNG to write")
    p.set_defaults(handler=cmd_snapshot)
