"""``ghostbusters serve --class NAME``: a classroom on the server, and ``--export CSV``.

- :func:`add_class_arguments` -- ``--class``, ``--class-dir`` and ``--export`` (``--force``
  is the display's own option).
- :func:`run_class` -- what ``serve`` does when ``--class`` is given: open (or create) the
  class's file, build the :class:`~ghostbusters.web.classroom.Classroom` on the command line's
  game, add its routes, observer and setups to the app, gate ``/ws`` by the join code, print
  the students' and the instructor's URLs, serve; or, with ``--export``, write the class's
  games as CSV and exit; with ``--check``, check the options and the class file's place
  and exit (no file made).
- :func:`class_options` -- a class game's setup (mode, map, ghosts, sensor, inference names)
  as the view maker's options: the command line's, with those names in it.

The instructor chooses among the names of the built-in registries, the shipped maps and what
the command line gave: never a path or a Python spec from a page.
"""

from __future__ import annotations

import argparse
import copy
import sys
from collections.abc import Mapping
from typing import Any

from ghostbusters.board import shipped_layouts
from ghostbusters.commands import play
from ghostbusters.errors import GhostbustersError
from ghostbusters.inference.spec import INFERENCE
from ghostbusters.models.ghosts import GHOST_MODELS
from ghostbusters.models.sensors import SENSORS


def add_class_arguments(p: argparse.ArgumentParser) -> None:
    from ghostbusters.web import DEFAULT_CLASS_DIR

    p.add_argument("--class", dest="class_name", metavar="NAME", default=None,
                   help="run a classroom: every student tab plays the class's game; prints a "
                        "join URL and the instructor's URL; games are kept in "
                        "CLASS_DIR/NAME.sqlite3")
    p.add_argument("--class-dir", default=DEFAULT_CLASS_DIR, metavar="DIR",
                   help=f"the folder of class files (default ./{DEFAULT_CLASS_DIR}, made if missing)")
    p.add_argument("--export", metavar="CSV", default=None,
                   help="with --class: write the class's finished games to CSV and exit "
                        "(--force replaces an existing file)")


def _first_setup(args: argparse.Namespace) -> dict[str, Any]:
    layout = args.layout or (play.BUST_LAYOUT if args.mode == "bust" else play.HUNT_LAYOUT)
    return {"mode": args.mode, "layout": layout, "ghosts": args.ghosts, "sensor": args.sensor,
            "inference": args.inference}


def _choices(args: argparse.Namespace) -> dict[str, list[str]]:
    mine = _first_setup(args)
    choices = {"mode": ["hunt", "bust"], "layout": list(shipped_layouts()),
               "ghosts": GHOST_MODELS.names(plugins=False), "sensor": SENSORS.names(plugins=False),
               "inference": INFERENCE.names(plugins=False)}
    if args.compare:
        del choices["inference"]  # the panes are the command line's
    return {k: list(dict.fromkeys([mine[k], *v])) for k, v in choices.items()}


def class_options(args: argparse.Namespace, setup: Mapping[str, Any]) -> argparse.Namespace:
    """The command line ``args`` with ``setup``'s names in them (a new map: its own ghosts)."""
    own = copy.copy(args)
    for key in ("mode", "layout", "ghosts", "sensor", "inference"):
        if key in setup:
            setattr(own, key, setup[key])
    if own.layout != _first_setup(args)["layout"]:
        own.num_ghosts = None
    return own


def lan_address() -> str:
    """This machine's address on its network (what students type), or 127.0.0.1."""
    import socket

    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.connect(("192.0.2.1", 9))  # a documentation address: nothing is sent
        return str(probe.getsockname()[0])
    except OSError:
        return "127.0.0.1"
    finally:
        probe.close()


def run_class(args: argparse.Namespace) -> int:
    """``serve --class NAME`` (see the module docstring)."""
    from ghostbusters.web.class_store import ClassStore, check_class_name, class_path, export_csv

    check_class_name(args.class_name)
    if args.export is not None:
        count = export_csv(args.class_name, args.export, args.class_dir, force=args.force)
        print(f"wrote {count} finished game(s) of class {args.class_name} to {args.export}")
        return 0
    if args.replay is not None or args.stationary:
        raise GhostbustersError("--class plays hunt or bust games (not --replay or --stationary)")
    if args.agent is not None:
        raise GhostbustersError("--class: the students play (no --agent)")
    from ghostbusters.commands.serve import build_app, view_maker
    from ghostbusters.web.app import bind, log_to_stderr, serve
    from ghostbusters.web.class_routes import JoinGate, class_routes
    from ghostbusters.web.classroom import Classroom

    path = class_path(args.class_name, args.class_dir)
    if args.check:  # the options and the first game checked; no class file made or opened
        from ghostbusters.files import check_output

        check_output(path, force=True, make_parents=True, what="class file")
        build_app(args)
        print(f"ok: would serve class {args.class_name} (games kept in {path}) on "
              f"{args.host}:{args.port}")
        return 0
    store = ClassStore(path)  # refuses a link, a folder, a file that is not a class's

    def check(setup: Mapping[str, Any]) -> None:
        view_maker(class_options(args, setup))  # checks every option, builds no view

    room = Classroom(args.class_name, store, _first_setup(args), _choices(args), seed=args.seed,
                     check=check, options=lambda setup: class_options(args, setup),
                     idle_after=min(args.idle_timeout, 120.0))
    check(room.game.setup)  # a resumed game the command line cannot play fails now
    app = JoinGate(build_app(args, class_routes(room), room, room.setup_for), room)
    sock = bind(args.host, args.port)
    port = sock.getsockname()[1]
    shown = lan_address() if args.host in ("0.0.0.0", "::", "") else args.host
    where = f"http://[{shown}]:{port}" if ":" in shown else f"http://{shown}:{port}"

    def announce(url: str) -> None:
        print(f"class {args.class_name}, game {room.game.number} (seed {room.game.seed}); "
              f"games kept in {path}", flush=True)
        print(f"students open:  {where}/?join={room.join_code}", flush=True)
        print(f"instructor (keep it private):  {where}/class/instructor#{room.instructor_token}",
              flush=True)
        print("Ctrl+C stops", file=sys.stderr, flush=True)

    log_to_stderr()
    try:
        return serve(app, args.host, args.port, announce=announce, sock=sock)
    finally:
        store.close()
