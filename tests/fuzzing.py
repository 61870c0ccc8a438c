"""The fuzz harness's pieces (used by ``tests/test_fuzz_*.py``): the CLI's grammar read from the
parser object itself, hostile values, a sandbox folder per invocation, and one invocation run
in-process or as a real process.

The map of this module
----------------------
- :func:`grammar` -- every command of ``build_parser()`` with its options and positionals
  (:class:`Slot`): a new option or command is fuzzed without editing a test.
- :func:`argv_for` -- a hypothesis strategy of argument lists for one command: some of its
  options in any order, each with a value from the families that fit it (its choices, its
  registry's specs, numbers for a typed option, paths for a path-like one) mixed with every
  hostile family (:data:`HOSTILE_TEXT`, :data:`HOSTILE_NUMBERS`, :func:`path_values`).
- :data:`CAPS` -- options appended after the fuzzed ones to keep each invocation small
  (argparse still checks every fuzzed value of them: only the last one is used).
- :func:`sandbox` -- a fresh folder holding every kind of path the values name (a FIFO with
  no writer, a folder, links to a FIFO, to ``/dev/zero`` and to nothing, a valid record, ...).
- :func:`invoke` -- ``ghostbusters.cli.main(argv)`` in this process with stdout and stderr
  captured, a watchdog that turns a hang into a failure, and an audit hook that records every
  write outside the sandbox; :func:`invoke_process` -- the same as ``python -m ghostbusters``.
"""

from __future__ import annotations

import argparse
import contextlib
import inspect
import io
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hypothesis import strategies as st

REPO = Path(__file__).resolve().parent.parent
#: Seconds one in-process invocation may take before it counts as a hang.
HANG_SECONDS = 30.0
#: Options appended to every invocation of a command that has them: the work stays small
#: (a few moves, one game, one worker), however large a fuzzed value of them is.
CAPS = {"--max-moves": "3", "--games": "1", "--workers": "1", "--runs": "10",
        "--only": "no-such-benchmark", "--total-timeout": "5"}
#: Commands whose work is a fixed, long workload: fuzzed with their cheap mode forced on
#: (``fingerprint --compare A B`` compares two files; without it, it runs 48 workloads;
#: ``serve --check`` checks its options and exits; without it, it serves until stopped).
FORCED = {"fingerprint": "--compare", "serve": "--check"}


@dataclass
class Slot:
    """One option or positional of a command, as argparse defines it."""

    flags: tuple[str, ...]  # empty for a positional
    nargs: Any
    takes_value: bool
    typed: bool  # argparse converts it (a number reader)
    choices: tuple[str, ...] = ()
    registry: Any = None
    default: Any = None
    metavar: str = ""
    help: str = ""


@dataclass
class Command:
    name: str
    options: list[Slot] = field(default_factory=list)
    positionals: list[Slot] = field(default_factory=list)


def _slot(action: argparse.Action) -> Slot:
    choices = action.choices
    registry = getattr(action, "registry", None) or getattr(choices, "registry", None)
    static = tuple(str(c) for c in choices) if isinstance(choices, list | tuple) else ()
    metavar = action.metavar if isinstance(action.metavar, str) else ""
    return Slot(tuple(action.option_strings), action.nargs, action.nargs != 0, action.type is not None,
                static, registry, action.default, metavar, action.help or "")


def grammar(parser: argparse.ArgumentParser) -> tuple[Command, dict[str, Command]]:
    """The top level's options and every subcommand, read from the parser."""
    top = Command("")
    commands: dict[str, Command] = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                command = commands.setdefault(name, Command(name))
                for a in sub._actions:
                    (command.options if a.option_strings else command.positionals).append(_slot(a))
        elif action.option_strings:
            top.options.append(_slot(action))
    return top, commands


# -- values ---------------------------------------------------------------------------------------

#: Numbers a user might type and a program might choke on.
HOSTILE_NUMBERS = ["0", "-1", "-0", "1", "2", "3", "0.5", "1e-320", "5e-324", "1e308", "1e309",
                   "1e400", "nan", "NaN", "-nan", "inf", "-inf", "Infinity", "true", "0x10",
                   "1_000", "١٢", "9" * 19, "9" * 36, "9" * 4301, "1" + "0" * 5000,
                   str(2**63 - 1), str(2**63), str(-(2**63)), "1e6", "1000000", "12" * 10, " 3 ",
                   "3.0", "3.", ".5", "+4", "--3", "1/2", "10**9"]
#: Text that is hostile anywhere.
HOSTILE_TEXT = ["", " ", "\t", "-", "--", "-x", ":", ";", ",", "=", "a=b=c", "x" * 300,
                "é", "👻", "名前", "\u202e", "a\nb", "\udcff", "%s%n", "{}", "'\"", "."]
#: Spec suffixes: bare values, keys given twice, empty parts.
SPEC_TAILS = ["", ":", ":=", ":,", ":300,particles=5", ":p=0.5,p=0.6", ":=3", ":a=", ":a=1,a=1",
              ":300,300", ":x=1", ";", ";;", ":1:2"]
#: Names the values' files are given in :func:`sandbox`.
SANDBOX_PATHS = ["missing.json", "missing/deeper/out.png", "fifo", "fifo.json", "dir", "dir/",
                 "dir/out.png", "link-fifo.json", "link-dir", "dangling.json", "link-zero.json",
                 "empty.json", "junk.json", "nul.json", "record.json", "link-record.json",
                 "map.lay", "bad.lay", "out.png", "out.gif", "frames", "existing.png",
                 "readonly/out.png", "x" * 300, "x" * 300 + ".json", "d/" * 2100 + "f",
                 "/dev/zero", "/dev/null", "/dev/full", "/proc/self/status", "tab\tname.json",
                 "report.csv", "out.svg", "out.pdf", "game.json", "out.zip", "starter"]


def path_values() -> st.SearchStrategy[str]:
    return st.sampled_from(SANDBOX_PATHS)


def _spec_keys(registry: Any, name: str) -> list[str]:
    try:
        params = inspect.signature(registry.get(name)).parameters
    except Exception:  # a plug-in that cannot be read: no keys to try
        return []
    return [p for p in params if p not in ("self", "args", "kwargs")]


def registry_specs(registry: Any) -> st.SearchStrategy[str]:
    """Names of ``registry`` (and near misses) with options, good and hostile."""
    names = registry.names()
    keys = sorted({k for n in names for k in _spec_keys(registry, n)}) or ["x"]
    name = st.sampled_from(names + ["no-such-name", "NAME", "a.b:C", "os:system", "missing.py:X",
                                    "dir:X", "fifo:X", "link-zero.json:X"])
    value = st.sampled_from(HOSTILE_NUMBERS + HOSTILE_TEXT[:12])
    keyed = st.builds(lambda n, k, v: f"{n}:{k}={v}", name, st.sampled_from(keys), value)
    bare = st.builds(lambda n, v: f"{n}:{v}", name, value)
    twice = st.builds(lambda n, k, v, w: f"{n}:{k}={v},{k}={w}", name, st.sampled_from(keys), value,
                      value)
    tail = st.builds(lambda n, t: n + t, name, st.sampled_from(SPEC_TAILS))
    one = st.one_of(name, keyed, bare, twice, tail)
    return st.one_of(one, st.builds(lambda a, b: f"{a};{b}", one, one))


def slot_values(slot: Slot, registries: list[Any], hostile_too: bool = True
                ) -> st.SearchStrategy[str]:
    """Values for ``slot``: the families that fit it (each hostile in its own way), and every
    hostile family unless not ``hostile_too`` (the work then gets further, past the parser)."""
    hostile = st.one_of(st.sampled_from(HOSTILE_TEXT), st.sampled_from(HOSTILE_NUMBERS),
                        path_values(), st.text(max_size=12))
    fitting: list[st.SearchStrategy[str]] = []
    if slot.choices:
        fitting.append(st.sampled_from(slot.choices))
    if slot.registry is not None:
        fitting.append(registry_specs(slot.registry))
    if slot.typed:
        fitting.append(st.sampled_from(HOSTILE_NUMBERS))
    words = f"{slot.metavar} {slot.help} {' '.join(slot.flags)}".lower()
    if any(w in words for w in ("path", "file", "dir", "folder", "record", "out", ".lay", "json")):
        fitting.append(path_values())
    if isinstance(slot.default, str) and slot.default and slot.default != argparse.SUPPRESS:
        fitting.append(st.builds(lambda t: slot.default + t, st.sampled_from(SPEC_TAILS)))
    if not fitting:  # a plain text option: specs of every kind (--inference lists, --view, ...)
        fitting = [path_values()] + [registry_specs(r) for r in registries]
    if not hostile_too:
        return st.one_of(fitting)
    return st.one_of(st.one_of(fitting), st.one_of(fitting), hostile)  # two parts fitting


def _values_for(slot: Slot, registries: list[Any], hostile_too: bool = True
                ) -> st.SearchStrategy[list[str]]:
    one = slot_values(slot, registries, hostile_too)
    if slot.nargs in ("+", "*"):
        return st.lists(one, min_size=1 if slot.nargs == "+" else 0, max_size=3)
    if isinstance(slot.nargs, int):
        return st.lists(one, min_size=slot.nargs, max_size=slot.nargs)
    return st.lists(one, min_size=1, max_size=1)


def registries_of(top: Command, commands: dict[str, Command]) -> list[Any]:
    found: list[Any] = []
    for slot in [s for c in commands.values() for s in c.options + c.positionals] + top.options:
        if slot.registry is not None and all(slot.registry is not r for r in found):
            found.append(slot.registry)
    return found


def argv_for(command: Command, top: Command, registries: list[Any], hostile_too: bool = True
             ) -> st.SearchStrategy[list[str]]:
    """Argument lists for ``command``: top-level options, then the command, some of its options
    (sometimes repeated, sometimes without their value), its positionals, then :data:`CAPS`.
    Without ``hostile_too``: fewer options, each with a value that fits it, every positional."""
    rare = {"-h", "--help", "--version"}  # they stop before any work: seldom
    top_options = [s for s in top.options if not rare & set(s.flags)]
    options = [s for s in command.options if not rare & set(s.flags)]

    def option_args(slot: Slot) -> st.SearchStrategy[list[str]]:
        flag = st.sampled_from(slot.flags)
        if not slot.takes_value:
            return st.builds(lambda f: [f], flag)
        given = st.builds(lambda f, v: [f, *v], flag, _values_for(slot, registries, hostile_too))
        long = [f for f in slot.flags if f.startswith("--")] or list(slot.flags)
        glued = st.builds(lambda f, v: [f"{f}={v}"], st.sampled_from(long),
                          slot_values(slot, registries, hostile_too))
        if not hostile_too:
            return given
        return st.one_of(given, given, given, glued, st.builds(lambda f: [f], flag))

    def chosen(pool: list[Slot], most: int) -> st.SearchStrategy[list[str]]:
        if not pool:
            return st.just([])
        each = st.one_of([option_args(s) for s in pool])  # built once, drawn from many times
        return st.lists(each, max_size=most).map(lambda parts: [a for p in parts for a in p])

    forced = FORCED.get(command.name)
    forced_args = (option_args(next(s for s in options if forced in s.flags)) if forced
                   else st.just([]))
    positionals = st.tuples(*[_values_for(s, registries, hostile_too) for s in command.positionals])
    # A positional is sometimes left out (an error argparse reports) ...
    pos = st.one_of(positionals, positionals, positionals, st.just(())) if hostile_too else positionals
    caps = [a for flag, value in CAPS.items() if any(flag in s.flags for s in options)
            for a in (flag, value)]
    help_flag = st.sampled_from([[]] * 15 + [["-h"], ["--version"]] if hostile_too else [[]])
    return st.builds(
        lambda t, h, o, p, f: [*t, command.name, *h, *o, *f,
                               *[v for part in p for v in part], *caps],
        chosen(top_options, 1 if hostile_too else 0), help_flag,
        chosen(options, 6 if hostile_too else 3), pos, forced_args)


# -- the sandbox ------------------------------------------------------------------------------------

def make_record(folder: Path) -> Path:
    """A short valid game record (8 moves), written by the program itself."""
    from ghostbusters.cli import main

    path = folder / "record.json"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["run", "--seed", "3", "--max-moves", "8", "--record", str(path)]) == 0
    return path


def sandbox(folder: Path, record: Path) -> Path:
    """Fill ``folder`` with every kind of path :data:`SANDBOX_PATHS` names."""
    folder.mkdir(parents=True)
    os.mkfifo(folder / "fifo")
    os.mkfifo(folder / "fifo.json")
    (folder / "dir").mkdir()
    (folder / "frames").mkdir()
    (folder / "readonly").mkdir(mode=0o555)
    os.symlink("fifo", folder / "link-fifo.json")
    os.symlink("dir", folder / "link-dir")
    os.symlink("nowhere", folder / "dangling.json")
    os.symlink("/dev/zero", folder / "link-zero.json")
    os.symlink("record.json", folder / "link-record.json")
    (folder / "empty.json").write_bytes(b"")
    (folder / "junk.json").write_bytes(b"\xff\xfe{not json" * 10)
    (folder / "nul.json").write_bytes(b"{\x00}")
    (folder / "record.json").write_bytes(record.read_bytes())
    (folder / "map.lay").write_text("%%%%%\n%P G%\n%%%%%\n")
    (folder / "bad.lay").write_text("%%%%%\n%P\tG%\n%%%%\n")
    (folder / "existing.png").write_bytes(b"not a png")
    return folder


# -- one invocation -----------------------------------------------------------------------------------

class Hang(BaseException):
    """Raised in the main thread by the watchdog: the invocation took too long."""


@dataclass
class Outcome:
    argv: list[str]
    code: Any
    out: str
    err: str
    seconds: float
    crash: str = ""  # an exception main() let out, with its traceback
    writes: list[str] = field(default_factory=list)  # paths written outside the sandbox


#: Libraries' caches (compiled code, matplotlib's fonts): not the program's writes.
CACHES = (f"{os.sep}__pycache__{os.sep}", f"{os.sep}matplotlib")
_watch: dict[str, Any] = {"root": None, "writes": None}
_WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND
_WRITING_EVENTS = {"os.mkdir", "os.rename", "os.replace", "os.link", "os.symlink", "os.remove",
                   "os.rmdir", "os.truncate", "os.chmod", "os.chown", "shutil.rmtree",
                   "shutil.copyfile", "shutil.move"}


def _audit(event: str, args: tuple[Any, ...]) -> None:
    root, writes = _watch["root"], _watch["writes"]
    if root is None:
        return
    if event == "open":
        path, flags = args[0], args[2]
        if not (isinstance(flags, int) and flags & _WRITE_FLAGS):
            return
        paths = [path]
    elif event in _WRITING_EVENTS:
        paths = [a for a in args[:2] if isinstance(a, str | bytes | os.PathLike)]
    else:
        return
    for p in paths:
        if isinstance(p, int):
            continue
        full = os.path.abspath(os.fsdecode(p))
        if (full == root or full.startswith(root + os.sep) or any(c in full for c in CACHES)
                or full == os.devnull):
            continue  # the sandbox, a library's cache, or nowhere (a child's quiet stream)
        writes.append(f"{event} {full}")


sys.addaudithook(_audit)


def _raise_hang(signum: int, frame: Any) -> None:
    raise Hang()


def invoke(argv: list[str], root: Path) -> Outcome:
    """``main(argv)`` in this process, with the current folder ``root`` (see the module map)."""
    from ghostbusters.cli import main

    out, err = io.StringIO(), io.StringIO()
    main_thread = threading.main_thread().ident
    done = threading.Event()

    def watchdog() -> None:
        if not done.wait(HANG_SECONDS):
            signal.pthread_kill(main_thread, signal.SIGUSR1)

    old_usr1 = signal.signal(signal.SIGUSR1, _raise_hang)
    old_cwd = os.getcwd()
    os.chdir(root)
    writes: list[str] = []
    _watch.update(root=os.path.realpath(root), writes=writes)
    timer = threading.Thread(target=watchdog, daemon=True)
    timer.start()
    crash = ""
    clock = time.perf_counter()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code: Any = main(argv)
            except SystemExit as exc:
                code = exc.code
    except Hang:
        code, crash = "hang", f"no answer after {HANG_SECONDS:g} s"
    except BaseException as exc:  # noqa: B036 -- exactly what the harness looks for
        import traceback

        code, crash = "crash", "".join(traceback.format_exception(exc))
    finally:
        done.set()
        timer.join()
        _watch.update(root=None, writes=None)
        os.chdir(old_cwd)
        signal.signal(signal.SIGUSR1, old_usr1)
    return Outcome(argv, code, out.getvalue(), err.getvalue(), time.perf_counter() - clock, crash,
                   writes)


def process_env(root: Path) -> dict[str, str]:
    """The environment of a real invocation: this checkout first, every cache in ``root``."""
    env = dict(os.environ, PYTHONPATH=str(REPO), SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy",
               HOME=str(root), TMPDIR=str(root), MPLCONFIGDIR=str(root / ".mpl"),
               XDG_CACHE_HOME=str(root / ".cache"), PYTHONDONTWRITEBYTECODE="1")
    env.pop("PYTHONSTARTUP", None)
    return env


def invoke_process(argv: list[str], root: Path, timeout: float = 120.0) -> Outcome:
    """``python -m ghostbusters argv`` in ``root``; exit code as the process reports it."""
    clock = time.perf_counter()
    try:
        done = subprocess.run([sys.executable, "-m", "ghostbusters", *argv], cwd=root,
                              env=process_env(root), capture_output=True, timeout=timeout,
                              stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return Outcome(argv, "hang", "", "", timeout, f"no answer after {timeout:g} s")
    return Outcome(argv, done.returncode, done.stdout.decode(errors="replace"),
                   done.stderr.decode(errors="replace"), time.perf_counter() - clock)


def problems(outcome: Outcome, codes: set[int]) -> list[str]:
    """What is wrong with ``outcome``: a crash, a hang, an exit code outside ``codes``, a
    traceback on stderr (unless ``--debug`` asked for one), a write outside the sandbox."""
    found = []
    if outcome.crash:
        found.append(f"{outcome.code}: {outcome.crash}")
    elif outcome.code not in codes:
        found.append(f"exit code {outcome.code!r}, not one of {sorted(codes)}")
    if "Traceback" in outcome.err and "--debug" not in outcome.argv:
        found.append("a traceback on stderr")
    found += [f"wrote outside the sandbox: {w}" for w in outcome.writes]
    return found


def describe(outcome: Outcome, found: list[str]) -> str:
    return (f"ghostbusters {' '.join(json.dumps(a) if not a or ' ' in a else a for a in outcome.argv)}"
            f"\n  -> {'; '.join(found)}\n  stderr: {outcome.err[-2000:]}")


def every_argv(parser: argparse.ArgumentParser, hostile_too: bool = True
               ) -> st.SearchStrategy[list[str]]:
    """Argument lists for any command of ``parser`` (each command equally often)."""
    top, commands = grammar(parser)
    registries = registries_of(top, commands)
    return st.one_of([argv_for(commands[n], top, registries, hostile_too) for n in sorted(commands)])


#: ``python -X importtime`` prints a line as each import ends: the first package module that
#: ends after this one is imported after ``run()`` has set its handlers (Ctrl-C, SIGTERM);
#: before that the interpreter and the first light modules are loading.
READY_AFTER = "ghostbusters.files"


def start_process(argv: list[str], root: Path, entry: str = "-m") -> subprocess.Popen[bytes]:
    """``ghostbusters argv`` in ``root`` as ``python -m`` (``entry="-m"``) or as the console
    script pip writes for ``[project.scripts]`` (``entry="script"``), timing its imports."""
    if entry == "-m":
        head = ["-m", "ghostbusters"]
    else:
        scripts = REPO.joinpath("pyproject.toml").read_text().split("[project.scripts]")[1]
        target = scripts.split('ghostbusters = "')[1].split('"')[0]
        module, function = target.split(":")
        head = ["-c", f"import sys\nfrom {module} import {function}\nsys.exit({function}())"]
    return subprocess.Popen([sys.executable, "-X", "importtime", *head, *argv], cwd=root,
                            env=process_env(root), stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def wait_ready(process: subprocess.Popen[bytes], timeout: float = 60.0) -> list[bytes]:
    """Read ``process``'s stderr until its handlers are set (see :data:`READY_AFTER`), or to
    its end; returns the lines read."""
    lines: list[bytes] = []
    end = time.monotonic() + timeout
    assert process.stderr is not None
    seen = False
    while time.monotonic() < end:
        line = process.stderr.readline()
        if not line:
            break
        lines.append(line)
        name = line.rstrip().rsplit(b"|", 1)[-1].strip().decode(errors="replace")
        if seen and name.startswith("ghostbusters."):
            break
        seen = seen or name == READY_AFTER
    return lines


def finish(process: subprocess.Popen[bytes], argv: list[str], before: list[bytes],
           timeout: float = 120.0) -> Outcome:
    """Wait for ``process``; its exit code as a shell reports it (killed by signal N: 128 + N,
    as when a signal comes while the interpreter is already shutting down) and its stderr
    without the import-time lines."""
    clock = time.perf_counter()
    try:
        out, err = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        return Outcome(argv, "hang", "", "", timeout, f"no answer after {timeout:g} s")
    text = b"".join(before).decode(errors="replace") + err.decode(errors="replace")
    kept = "".join(line for line in text.splitlines(keepends=True)
                   if not line.startswith("import time:"))
    code = process.returncode if process.returncode >= 0 else 128 - process.returncode
    return Outcome(argv, code, out.decode(errors="replace"), kept,
                   time.perf_counter() - clock)
