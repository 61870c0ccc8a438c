"""``ghostbusters serve``: the pygame board's views in a browser (:mod:`ghostbusters.web`).

The command line chooses everything that is played, with ``play``'s own options (map,
ghosts, sensor, inference, agent, ``--compare``, ``--mode bust``, ``--replay``,
``--stationary``, plug-ins through ``--view``): a page chooses nothing but its moves.
:func:`view_maker` turns the parsed options into the function that builds a session's view,
the same view class, with the same arguments, that ``play`` opens in a window;
:func:`build_app` the app (a classroom adds its routes, observer and setups there).
It listens on 127.0.0.1 unless ``--host`` says otherwise; ``--port 0`` picks a free port.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ghostbusters.cli import (
    bounded_float,
    bounded_int,
    check_inference_budget,
    inference_need,
    inference_options,
)
from ghostbusters.commands import play, serve_class
from ghostbusters.errors import GhostbustersError

DEFAULT_PORT = 8000


def view_maker(args: argparse.Namespace) -> Callable[[Any, Any], Any]:
    """``make(setup, screen)``: a new view of what ``args`` ask for, playing ``setup.seed``
    (a :class:`~ghostbusters.web.session.GameSetup`), as ``play`` would open it; every
    option is checked here, once, so a bad one fails before the server starts."""
    plugin, cls = play._view(args)
    name = plugin.entry.name if plugin.builtin else None
    if name == "replay":
        return _replay_maker(args)
    if name == "stationary":
        return _stationary_maker(args)
    if name == "bust":
        return _bust_maker(args)
    from ghostbusters.display.window import PlayWindow, make_play_window

    if cls is not None and not (isinstance(cls, type) and issubclass(cls, PlayWindow)):
        raise GhostbustersError(f"--view {args.view}: serve shows the built-in views and "
                                "plug-ins of the play view")
    args.layout = args.layout or play.HUNT_LAYOUT
    specs = list(args.compare) if args.compare else [args.inference]
    setup = play._setup(args, specs, cls)
    _check_sessions(args, specs, setup.world)

    def make(game: Any, screen: Any) -> Any:
        return make_play_window(dataclasses.replace(setup, seed=game.seed), screen)

    return make


def _check_sessions(args: argparse.Namespace, specs: Sequence[str], world: Any) -> None:
    """Refuse, before serving, ``--max-sessions`` games whose modules would not fit the
    memory budget together (``play`` checked one)."""
    sessions = getattr(args, "max_sessions", 1)
    if sessions > 1:
        options = inference_options(args)
        one = sum(inference_need(s, world.board.n, world.num_ghosts, options) for s in specs)
        check_inference_budget(specs, world.board, world.num_ghosts, options,
                               extra=(sessions - 1) * one,
                               extra_what=f", once in each of {sessions} games (--max-sessions)")


def _bust_maker(args: argparse.Namespace) -> Callable[[Any, Any], Any]:
    window, _ = play._bust_window(args)  # checks the options (and settles the map and ghosts)
    _check_sessions(args, [args.inference], window.game.world)

    def make(game: Any, screen: Any) -> Any:
        own = copy.copy(args)
        own.seed = game.seed
        window, script = play._bust_window(own)
        window.play_script(script)
        window.screen = screen
        return window

    return make


def _replay_maker(args: argparse.Namespace) -> Callable[[Any, Any], Any]:
    play._refuse_mixing(args, "--replay", {"--stationary": args.stationary,
                                           "--compare": bool(args.compare),
                                           "--mode bust": args.mode == "bust",
                                           "--agent": args.agent is not None})
    from ghostbusters.display.replay_view import ReplayWindow

    data = play._replay_data(args)
    name = Path(args.replay).name

    def make(game: Any, screen: Any) -> Any:
        return ReplayWindow(data, screen, fps=args.fps, zoom=args.zoom,
                            show_ghosts=args.show_ghosts, name=name, palette=args.palette)

    return make


def _stationary_maker(args: argparse.Namespace) -> Callable[[Any, Any], Any]:
    play._refuse_mixing(args, "--stationary", {"--compare": bool(args.compare),
                                               "--mode bust": args.mode == "bust",
                                               "--agent": args.agent is not None})
    from ghostbusters.analysis.stationary import stationary_distribution
    from ghostbusters.board import load_layout
    from ghostbusters.display.stationary_view import StationaryWindow

    board = load_layout(args.layout or play.HUNT_LAYOUT)
    model = play._stationary_model(args)
    result = stationary_distribution(model, board)  # a model without a chain is refused here

    def make(game: Any, screen: Any) -> Any:
        return StationaryWindow(board, model, screen, args.zoom, result, palette=args.palette)

    return make


def settings_from(args: argparse.Namespace) -> Any:
    """The server's :class:`~ghostbusters.web.app.Settings` from ``args``."""
    from ghostbusters.web.app import Settings, load_web

    load_web()  # without the extra: one line, before any view is built
    base = view_maker(args)
    makers: dict[int, Callable[[Any, Any], Any]] = {}

    def make(game: Any, screen: Any) -> Any:
        if game.options is None:
            return base(game, screen)
        key = id(game.options)  # a classroom's own options (a parsed Namespace), checked once
        if key not in makers:
            makers[key] = view_maker(copy.copy(game.options))
        return makers[key](game, screen)

    return Settings(make_view=make, seed=args.seed, max_sessions=args.max_sessions,
                    idle_timeout=args.idle_timeout, max_message=args.max_message)


def build_app(args: argparse.Namespace, extra_routes: Sequence[Any] = (), observer: Any = None,
              setup_for: Any = None) -> Any:
    """The app ``args`` describe, its first view built once (a bad option fails here)."""
    from ghostbusters.display.pygame_import import load_pygame
    from ghostbusters.web.app import create_app
    from ghostbusters.web.session import GameSetup

    settings = settings_from(args)
    settings.make_view(GameSetup(args.seed), load_pygame().Surface((1, 1)))
    return create_app(settings, extra_routes, observer, setup_for)


def cmd_serve(args: argparse.Namespace) -> int:
    from ghostbusters.web.app import bind, log_to_stderr, serve

    if args.class_name is not None:  # a classroom: ghostbusters.commands.serve_class
        return serve_class.run_class(args)
    if args.export is not None:
        raise GhostbustersError("--export needs --class NAME (the class whose games to write)")
    app = build_app(args)
    if args.check:
        view = app.state.server.settings.make_view
        print(f"ok: would serve the {_view_name(args, view)} view on {args.host}:{args.port}, "
              f"seed {args.seed}, at most {args.max_sessions} games")
        return 0
    sock = bind(args.host, args.port)
    log_to_stderr()
    return serve(app, args.host, args.port, sock=sock)


def _view_name(args: argparse.Namespace, make: Callable[[Any, Any], Any]) -> str:
    from ghostbusters.display.pygame_import import load_pygame
    from ghostbusters.web.session import GameSetup

    return str(make(GameSetup(args.seed), load_pygame().Surface((1, 1))).name)


def add_serve_arguments(p: argparse.ArgumentParser) -> None:
    """The server's own options (after ``play``'s)."""
    p.add_argument("--host", default="127.0.0.1",
                   help="the address to listen on (default 127.0.0.1: this machine only; "
                        "0.0.0.0 lets other machines in)")
    p.add_argument("--port", type=bounded_int(0, 65535), default=DEFAULT_PORT,
                   help=f"the port (default {DEFAULT_PORT}; 0: a free one, printed)")
    p.add_argument("--max-sessions", type=bounded_int(1, 100_000), default=64,
                   help="the most games (browser tabs) at once (default 64)")
    p.add_argument("--idle-timeout", type=bounded_float(0, 7 * 86400), default=900.0,
                   help="end a game after this many seconds without a move (default 900)")
    p.add_argument("--max-message", type=bounded_int(256, 65536), default=1024,
                   help="the largest message a page may send, in bytes (default 1024)")
    p.add_argument("--check", action="store_true",
                   help="check the options and build the first game, then exit without serving")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "serve", help="play the board in a web browser (needs the web extra)",
        description="Serve the pygame board's views to web browsers: every tab plays its own "
                    "seeded game, with the board's keys, clicks, help and live controls. The "
                    "options choose what is played, as for 'ghostbusters play'.")
    play._display_arguments(p)
    for action in p._actions:  # play's --force is for the files it writes; serve writes none
        if action.dest == "force":
            action.help = argparse.SUPPRESS
    p.add_argument("--fps", type=bounded_float(play.MIN_FPS, play.MAX_FPS, low_open=False),
                   default=8.0, help="agent turns per second, replayed turns with --replay "
                                     "(default 8)")
    play._views_arguments(p, "play")
    add_serve_arguments(p)
    serve_class.add_class_arguments(p)
    p.set_defaults(handler=cmd_serve)

