"""The student's process: a sandbox built, started, checked from outside, swept and removed.

The map of this module
----------------------
- :data:`STUB_MODULES` -- the only parts of the package the worker can import: the board, the
  models, the inference interface, the wire format and the worker. The project's filters
  (``ghostbusters.inference.exact``, ``particle``, ``joint``, ``exact_joint`` ...) are not
  copied, so a submission that subclasses or wraps them fails to import, with that reason.
- :class:`Sandbox` -- one worker: a fresh temporary folder (``lib/`` the stub package and a
  link to numpy, ``student/`` a copy of the student's file and its sibling ``.py`` files,
  ``work/`` the empty working folder), started through :mod:`~ghostbusters.grading.launch`
  with a sanitised environment; :meth:`Sandbox.layers` checks from ``/proc/<worker>`` which
  layers really hold on this machine; :meth:`Sandbox.sweep` kills every process of the
  submission but the worker (between tests); :meth:`Sandbox.close` kills them all and removes
  the folder.

Finding every process of the submission: with a PID namespace, every process whose PID
namespace is the worker's; without one, the grader becomes a child subreaper (orphans are
re-parented to it, not to init) and the sweep walks ``/proc`` for the launcher's descendants and
the re-parented orphans of the worker's user. It repeats until none is left (``RLIMIT_NPROC``
bounds how many there can be).
"""

from __future__ import annotations

import ctypes
import json
import os
import pwd
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import ghostbusters
from ghostbusters.files import write_text

PACKAGE_DIR = Path(ghostbusters.__file__).resolve().parent
#: The interpreter the worker runs on (the real file, not a virtual environment's link).
PYTHON = os.path.realpath(sys.executable)
#: Modules copied into the worker's stub package (paths under ``ghostbusters/``).
STUB_MODULES = ("errors.py", "budget.py", "files.py", "tables.py", "kernels.py", "registry.py",
                "board.py", "models/__init__.py", "models/ghosts.py", "models/sensors.py",
                "evidence.py", "world.py", "inference/base.py", "grading/protocol.py",
                "grading/worker.py")
#: Package files written for the stub (the real ones import everything).
STUB_INITS = {
    "__init__.py": '"""The public interface graded code can use (the grader\'s stub package)."""\n'
                   "from ghostbusters.board import MOVES, Board, parse_layout\n"
                   "from ghostbusters.errors import GhostbustersError, LayoutError\n"
                   "from ghostbusters.evidence import NO_READING, Evidence, GhostEvidence\n"
                   "from ghostbusters.inference.base import GhostInference, InferenceModule\n"
                   "from ghostbusters.models import GhostModel, Sensor, make_ghost_model, "
                   "make_sensor\n"
                   "from ghostbusters.world import World\n",
    "inference/__init__.py": '"""The inference interface only: the project\'s filters are not '
                             'available to graded code."""\n'
                             "from ghostbusters.inference.base import GhostInference, "
                             "InferenceModule, PerGhost\n",
    "grading/__init__.py": '"""The worker side of grading."""\n',
}
BOOT = ("import sys; sys.path[:0] = sys.argv[1:3]; "
        "from ghostbusters.grading.worker import main; main(sys.argv[3])")
#: Sibling files of the student's copied along (helpers of a multi-file submission).
MAX_SIBLINGS, MAX_FILE_BYTES = 50, 1 << 20
UNPRIVILEGED_USER = "nobody"
PR_SET_DUMPABLE, PR_SET_CHILD_SUBREAPER = 4, 36
LIMIT_NAMES = {"as": "Max address space", "cpu": "Max cpu time", "nproc": "Max processes",
               "nofile": "Max open files", "fsize": "Max file size", "core": "Max core file size"}


@dataclass(frozen=True)
class Limits:
    """The worker's hard resource limits."""

    memory_mb: int = 4096
    cpu_seconds: int = 600
    extra_processes: int = 16
    open_files: int = 64

    def as_config(self) -> dict[str, int]:
        return {"as": self.memory_mb << 20, "cpu": self.cpu_seconds,
                "nproc": self.extra_processes, "nofile": self.open_files, "fsize": 0, "core": 0}


def _prctl(option: int, value: int) -> bool:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(option, value, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True, mode=0o755)
    shutil.copyfile(src, dst)
    dst.chmod(0o644)


def build_folder(student: Path) -> Path:
    """A fresh sandbox folder for ``student`` (see the module docstring)."""
    root = Path(tempfile.mkdtemp(prefix="ghostbusters-grade-"))
    root.chmod(0o755)
    lib = root / "lib" / "ghostbusters"
    for rel in STUB_MODULES:
        _copy(PACKAGE_DIR / rel, lib / rel)
    for rel, text in STUB_INITS.items():
        (lib / rel).parent.mkdir(parents=True, exist_ok=True, mode=0o755)
        write_text(lib / rel, text)
        (lib / rel).chmod(0o644)
    (root / "lib" / "numpy").symlink_to(Path(np.__file__).resolve().parent)
    mine = root / "student"
    mine.mkdir(mode=0o755)
    siblings = [p for p in sorted(student.parent.glob("*.py")) if p != student]
    for p in [student] + siblings[:MAX_SIBLINGS]:
        try:
            if p.is_file() and p.stat().st_size <= MAX_FILE_BYTES:
                _copy(p, mine / p.name)
        except OSError:
            if p == student:
                raise
    (root / "work").mkdir(mode=0o755)
    (root / "stage").mkdir(mode=0o755)
    for d in [root / "lib", *(p for p in (root / "lib").rglob("*") if p.is_dir()
                              and not p.is_symlink())]:
        d.chmod(0o755)
    return root


def interpreter_paths() -> list[Path]:
    """What the worker's interpreter needs to read: its installation and numpy."""
    paths = {Path(sys.base_prefix).resolve(), Path(PYTHON).parent,
             Path(np.__file__).resolve().parent.parent}
    return sorted(paths)


def reachable_by_others(path: Path) -> bool:
    """Whether every folder on the way to ``path`` lets other users through."""
    parts = path.resolve().parts
    return all(os.stat(Path(*parts[:k])).st_mode & 0o001 for k in range(2, len(parts)))


def _stat_fields(pid: int) -> tuple[int, int] | None:
    """(ppid, uid) of a process, or None if it is gone (a zombie is gone: it can do nothing,
    and its parent, or the namespace's end, reaps it)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            text = f.read().decode("ascii", "replace")
        uid = os.stat(f"/proc/{pid}").st_uid
    except OSError:
        return None
    fields = text[text.rfind(")") + 2:].split()
    if fields[0] in ("Z", "X"):
        return None
    return int(fields[1]), uid


def _pids() -> list[int]:
    try:
        return [int(e) for e in os.listdir("/proc") if e.isdigit()]
    except OSError:  # no /proc (not Linux): the process group is all there is to go on
        return []


def _ns(pid: int | str, kind: str) -> str | None:
    try:
        return os.readlink(f"/proc/{pid}/ns/{kind}")
    except OSError:
        return None


class Sandbox:
    """One sandboxed worker for a student's file (see the module docstring).

    Parameters
    ----------
    student : the student's ``.py`` file.
    limits : the hard resource limits.
    hide : paths the worker must not see (besides the installed package), e.g. case folders.
    namespaces : try PID / network / mount (/ user) namespaces.
    """

    def __init__(self, student: Path, limits: Limits, hide: tuple[Path, ...] = (),
                 namespaces: bool = True) -> None:
        self.student = Path(student)
        self.limits = limits
        wanted = list(dict.fromkeys([PACKAGE_DIR, *(Path(h).resolve() for h in hide)]))
        # a folder inside another hidden one is hidden with it (and cannot be mounted over)
        self.hide = tuple(p for p in wanted
                          if not any(p != q and p.is_relative_to(q) for q in wanted))
        self.namespaces = namespaces
        self.root = build_folder(self.student)
        self.proc: subprocess.Popen[bytes] | None = None
        self.worker_pid: int | None = None
        self.to_worker = self.from_worker = -1
        self.launch_report: dict[str, object] = {}
        self._subreaper = False
        self._uid: int | None = None
        self._gid: int | None = None
        if os.getuid() == 0:
            try:
                entry = pwd.getpwnam(UNPRIVILEGED_USER)
                self._uid, self._gid = entry.pw_uid, entry.pw_gid
            except KeyError:
                pass

    # -- starting ------------------------------------------------------------------------
    def start(self) -> None:
        """Start the launcher; returns once the worker's pid and layers are known."""
        from ghostbusters.grading.protocol import ProtocolError, decode_json

        grader_read, worker_write = os.pipe()
        worker_read, grader_write = os.pipe()
        student_copy = self.root / "student" / self.student.name
        config = {
            "python": PYTHON,
            "argv": [PYTHON, "-I", "-S", "-B", "-c", BOOT, str(self.root / "lib"),
                     str(self.root / "student"), str(student_copy)],
            "env": {"PATH": "/usr/bin:/bin", "HOME": str(self.root / "work"),
                    "TMPDIR": str(self.root / "work"), "LANG": "C.UTF-8", "LC_ALL": "C.UTF-8",
                    "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"},
            "cwd": str(self.root / "work"),
            "hide": [str(p) for p in self.hide if p.is_dir()],
            "uid": self._uid, "gid": self._gid,
            "limits": self.limits.as_config(),
            "namespaces": self.namespaces,
            "fds": [worker_read, worker_write],
            "expose": [str(p) for p in interpreter_paths()],
            "stage": str(self.root / "stage"),
        }

        launcher = Path(__file__).with_name("launch.py")
        self.proc = subprocess.Popen(
            [sys.executable, "-I", "-S", "-B", str(launcher), json.dumps(config)],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            pass_fds=(worker_read, worker_write), cwd=str(self.root / "work"),
            env=config["env"], close_fds=True,
        )
        os.close(worker_read)
        os.close(worker_write)
        self.to_worker, self.from_worker = grader_write, grader_read
        deadline = time.monotonic() + 30
        try:
            from ghostbusters.grading.protocol import _read_exactly

            size = int.from_bytes(_read_exactly(grader_read, 4, deadline, self.alive), "big")
            if size > 1 << 16:
                raise ProtocolError("the launcher's report is too long")
            self.launch_report = decode_json(_read_exactly(grader_read, size, deadline,
                                                           self.alive))
        except (TimeoutError, ProtocolError) as exc:
            self.close()
            raise RuntimeError(f"the sandbox did not start ({exc})") from None
        self.worker_pid = self._find_worker()
        if "pid" not in self.launch_report.get("namespaces", []):  # type: ignore[operator]
            self._subreaper = _prctl(PR_SET_CHILD_SUBREAPER, 1)

    def _find_worker(self) -> int:
        assert self.proc is not None
        if "pid" not in self.launch_report.get("namespaces", []):  # type: ignore[operator]
            return self.proc.pid
        for _ in range(200):
            for pid in _pids():
                f = _stat_fields(pid)
                if f is not None and f[0] == self.proc.pid:
                    return pid
            time.sleep(0.005)
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    @property
    def returncode(self) -> int | None:
        return None if self.proc is None else self.proc.poll()

    # -- what held -----------------------------------------------------------------------
    def layers(self) -> tuple[list[str], list[str]]:
        """(layers that hold, layers that do not), checked from ``/proc/<worker>``."""
        held, missing = [], []
        pid = self.worker_pid
        if pid is None:
            return held, ["no worker"]

        def check(ok: bool, yes: str, no: str) -> None:
            (held if ok else missing).append(yes if ok else no)

        ns = {k: _ns(pid, k) not in (None, _ns("self", k)) for k in ("pid", "net", "mnt", "user")}
        check(ns["pid"], "PID namespace (every process dies with the worker)",
              "PID namespace (fallback: subreaper + process sweep)")
        check(ns["net"], "no network (network namespace)", "network namespace (network open)")
        try:
            status = Path(f"/proc/{pid}/status").read_text()
            mountinfo = Path(f"/proc/{pid}/mountinfo").read_text() if ns["mnt"] else ""
            limits_text = Path(f"/proc/{pid}/limits").read_text()
        except OSError as exc:
            return held, missing + [f"cannot inspect the worker ({exc.strerror})"]
        fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        uid = int(fields.get("Uid", "0").split()[1])
        if os.getuid() == 0:
            why = ("runs as root: the interpreter is not reachable for an unprivileged user "
                   "without a mount namespace"
                   if any(str(f).startswith("unprivileged")
                          for f in self.launch_report.get("failed", []))  # type: ignore[union-attr]
                   else "runs as root")
            check(uid != 0, f"unprivileged user (uid {uid})", f"unprivileged user ({why})")
        elif ns["user"]:
            held.append("user namespace")
        check(fields.get("NoNewPrivs", "0").strip() == "1", "no new privileges",
              "no-new-privileges")
        if ns["mnt"]:
            # the last mount on a point is the one seen (stacked mounts hide the earlier)
            points = {m[4]: m for m in (line.split() for line in mountinfo.splitlines())}
            writable = [p for p, m in points.items() if not m[5].startswith("ro")]
            hidden = [str(p) for p in self.hide if p.is_dir() and str(p) in points]
            check(not writable, "read-only filesystem",
                  f"read-only filesystem ({len(writable)} mounts writable)")
            check(len(hidden) == sum(1 for p in self.hide if p.is_dir()),
                  "package source and cases hidden", "package source hidden")
        else:
            missing.append("mount namespace (filesystem readable; writes stopped by FSIZE=0)")
        want = self.limits.as_config()
        rows = {}
        for line in limits_text.splitlines()[1:]:
            for key, label in LIMIT_NAMES.items():
                if line.startswith(label):
                    rows[key] = line[len(label):].split()[:2]
        bad = [k for k in want if k != "nproc" and (k not in rows or rows[k][0] != rows[k][1]
                                                     or rows[k][0] != str(want[k]))]
        bad += [] if "nproc" in rows and rows["nproc"][0] == rows["nproc"][1] else ["nproc"]
        check(not bad,
              f"hard limits (AS {self.limits.memory_mb} MiB, CPU {self.limits.cpu_seconds} s, "
              f"NPROC +{self.limits.extra_processes}, NOFILE {self.limits.open_files}, "
              f"FSIZE 0, CORE 0)",
              f"hard limits ({', '.join(b.upper() for b in bad)} not set)")
        held += ["reference filters not importable", "fresh empty working folder"]
        return held, missing

    # -- stopping ------------------------------------------------------------------------
    def _members(self) -> set[int]:
        """Every live process of the submission (the launcher and worker included)."""
        if self.proc is None:
            return set()
        found = {self.proc.pid}
        target = _ns(self.worker_pid, "pid") if self.worker_pid else None
        own = _ns("self", "pid")
        table = {pid: f for pid in _pids() if (f := _stat_fields(pid)) is not None}
        if target is not None and target != own:
            found |= {pid for pid in table if _ns(pid, "pid") == target}
        grew = True
        while grew:  # descendants by parent links
            more = {pid for pid, (ppid, _) in table.items() if ppid in found} - found
            grew = bool(more)
            found |= more
        if self._subreaper:  # orphans re-parented to us, of the submission's user
            uid = self._uid if self._uid is not None else os.getuid()
            me = os.getpid()
            found |= {pid for pid, (ppid, u) in table.items() if ppid == me and u == uid}
        return {pid for pid in found if pid in table}

    def _kill(self, pids: set[int]) -> None:
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        for pid in pids:  # reap those that were (or became) our children
            try:
                os.waitpid(pid, os.WNOHANG)
            except OSError:
                pass

    def sweep(self) -> int:
        """Kill every process of the submission except the launcher and the worker; returns
        how many were killed."""
        keep = {p for p in (self.proc.pid if self.proc else None, self.worker_pid) if p}
        killed = 0
        for _ in range(100):
            victims = self._members() - keep
            if not victims:
                break
            killed += len(victims)
            self._kill(victims)
            time.sleep(0.002)
        return killed

    def close(self) -> None:
        """Kill every process of the submission, close the pipes, remove the folder."""
        if self.proc is not None:
            try:  # the launcher's session: everything that did not start its own
                os.killpg(self.proc.pid, signal.SIGKILL)
            except OSError:
                pass
            for _ in range(100):
                members = self._members()
                if not members:
                    break
                self._kill(members)
                if self.proc.poll() is None:
                    try:
                        self.proc.wait(0.05)
                    except subprocess.TimeoutExpired:
                        pass
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                pass
        for fd in (self.to_worker, self.from_worker):
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.to_worker = self.from_worker = -1
        shutil.rmtree(self.root, ignore_errors=True)


def protect_grader() -> None:
    """Make the grader's own process not inspectable by processes of the same user
    (``/proc/<grader>/mem``, ptrace) where the kernel allows it."""
    _prctl(PR_SET_DUMPABLE, 0)
