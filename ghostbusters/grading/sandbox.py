"""The student's process: a sandbox built, started, checked from outside, swept and removed.

The map of this module
----------------------
- :data:`STUB_MODULES` -- the only parts of the package the worker can import: the board, the
  models, the inference interface, the wire format and the worker. The project's filters
  (``ghostbusters.inference.exact``, ``particle``, ``joint``, ``exact_joint`` ...) are not
  copied, so a submission that subclasses or wraps them fails to import, with that reason.
- :func:`build_folder` -- a fresh temporary folder (``lib/`` the stub package and a link to
  numpy, ``student/`` a copy of the student's file and its sibling ``.py`` files, ``work/`` the
  empty working folder), closed to every other user (0700, or 0750 with the sandbox's own
  group). Only regular files are copied, opened without following links
  (:func:`regular_bytes`): a link (to a case file, to ``/etc/shadow``), a FIFO or a device is
  skipped and named in the report.
- :func:`sandbox_ids` -- as root, a user and group of its own for each grading run (no other
  process has them): other sandboxes' folders and processes are closed to it, and
  ``RLIMIT_NPROC`` counts its processes only.
- :func:`make_cgroup` -- a cgroup v2 with ``memory.max`` for the whole submission, where the
  grader may create one; otherwise the memory budget is split as ``RLIMIT_AS`` x
  ``RLIMIT_NPROC`` (:class:`Limits`).
- :class:`Sandbox` -- one worker, started through :mod:`~ghostbusters.grading.launch` with a
  sanitised environment; :meth:`Sandbox.layers` checks from ``/proc/<worker>`` which layers
  really hold on this machine; :meth:`Sandbox.sweep` kills every process of the submission
  but the worker (between tests); :meth:`Sandbox.close` kills them all and removes the folder
  (and the cgroup).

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
import secrets
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import ghostbusters
from ghostbusters.files import write_bytes, write_text

PACKAGE_DIR = Path(ghostbusters.__file__).resolve().parent
#: The interpreter the worker runs on (the real file, not a virtual environment's link).
PYTHON = os.path.realpath(sys.executable)
#: Modules copied into the worker's stub package (paths under ``ghostbusters/``).
STUB_MODULES = ("errors.py", "values.py", "budget.py", "files.py", "tables.py", "kernels.py", "registry.py",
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
# The stub package first (it must win over any file of the student's), the student's folder
# last, after the standard library: a student's json.py or struct.py shadows nothing.
BOOT = ("import sys; sys.path.insert(0, sys.argv[1]); sys.path.append(sys.argv[2]); "
        "from ghostbusters.grading.worker import main; main(sys.argv[3])")
#: Sibling files of the student's copied along (helpers of a multi-file submission).
MAX_SIBLINGS, MAX_FILE_BYTES = 50, 1 << 20
#: The range a root grader draws each run's own user and group from (no passwd entry, used
#: by no one else: far above the ids distributions hand out, below the subordinate-id ranges'
#: usual ceiling).
ID_BASE, ID_SPAN = 1_500_000_000, 100_000_000
#: Shared folders the worker sees empty (a private tmpfs in its mount namespace): no other
#: sandbox's folder, no host UNIX socket. The temporary folder's parent is added.
PRIVATE_DIRS = ("/tmp", "/var/tmp", "/run", "/dev/shm")
PR_SET_DUMPABLE, PR_SET_CHILD_SUBREAPER = 4, 36
LIMIT_NAMES = {"as": "Max address space", "cpu": "Max cpu time", "nproc": "Max processes",
               "nofile": "Max open files", "fsize": "Max file size", "core": "Max core file size"}


@dataclass(frozen=True)
class Limits:
    """The submission's resource budget.

    ``memory_mb`` is for the whole submission, every process together: a cgroup's
    ``memory.max`` where the grader may make one, otherwise ``RLIMIT_AS`` of
    ``memory_mb / processes`` per process with at most ``processes`` processes
    (``RLIMIT_NPROC``; threads count as processes), so that the product is the budget.
    """

    memory_mb: int = 4096
    cpu_seconds: int = 600
    #: The submission's processes at once, the worker included.
    processes: int = 8
    open_files: int = 64

    def process_mb(self, cgroup: bool) -> int:
        """The address-space limit of each process."""
        return self.memory_mb if cgroup else max(self.memory_mb // self.processes, 1)

    def as_config(self, cgroup: bool = False) -> dict[str, int]:
        return {"as": self.process_mb(cgroup) << 20, "cpu": self.cpu_seconds,
                "nproc": self.processes, "nofile": self.open_files, "fsize": 0, "core": 0}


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


class NotRegularFileError(OSError):
    """The student's own file is a link or a special file (it is not followed or read)."""


_KINDS = ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"),
          (stat.S_ISCHR, "a device"), (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket"))


def regular_bytes(path: Path) -> bytes | str:
    """The bytes of ``path`` if it is a regular file of at most :data:`MAX_FILE_BYTES`,
    checked before reading and opened without following a link (``lstat``, ``O_NOFOLLOW``,
    the same file by ``fstat``); otherwise why not (``"a symbolic link"`` ...)."""
    try:
        before = os.lstat(path)
        kind = next((name for test, name in _KINDS if test(before.st_mode)), None)
        if kind is not None or not stat.S_ISREG(before.st_mode):
            return kind or "not a regular file"
        if before.st_size > MAX_FILE_BYTES:
            return f"larger than {MAX_FILE_BYTES >> 20} MiB"
        # O_NONBLOCK: a FIFO swapped in after the lstat cannot hang the grader
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        return exc.strerror or "unreadable"
    try:
        now = os.fstat(fd)
        if not stat.S_ISREG(now.st_mode) or (now.st_dev, now.st_ino) != (before.st_dev,
                                                                         before.st_ino):
            return "replaced while it was copied"
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        return exc.strerror or "unreadable"
    finally:
        os.close(fd)
    return data if len(data) <= MAX_FILE_BYTES else f"larger than {MAX_FILE_BYTES >> 20} MiB"


def build_folder(student: Path, gid: int | None = None) -> tuple[Path, list[str]]:
    """A fresh sandbox folder for ``student`` (see the module docstring) and the files of the
    student's folder that were not copied, each as ``"name (why)"``.

    ``gid``: the sandbox's own group (a root grader), which alone may enter the folder (0750);
    otherwise the folder is 0700. Raises :class:`NotRegularFileError` when the student's own file is
    a link or a special file.
    """
    root = Path(tempfile.mkdtemp(prefix="ghostbusters-grade-"))
    try:
        return root, _fill_folder(root, student, gid)
    except BaseException:
        shutil.rmtree(root, ignore_errors=True)
        raise


def _fill_folder(root: Path, student: Path, gid: int | None) -> list[str]:
    if gid is not None:
        os.chown(root, 0, gid)
        root.chmod(0o750)
    else:
        root.chmod(0o700)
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
    main = regular_bytes(student)
    if isinstance(main, str):
        raise NotRegularFileError(f"{student.name} is {main}: only a regular file is graded "
                             f"(links are not followed)")
    names = sorted(e.name for e in os.scandir(student.parent)
                   if e.name.endswith(".py") and e.name != student.name)
    skipped = []
    for name in names[:MAX_SIBLINGS]:
        data = regular_bytes(student.parent / name)
        if isinstance(data, str):
            skipped.append(f"{name} ({data})")
        else:
            write_bytes(mine / name, data)
            (mine / name).chmod(0o644)
    if len(names) > MAX_SIBLINGS:
        skipped.append(f"{len(names) - MAX_SIBLINGS} more .py files (at most {MAX_SIBLINGS})")
    write_bytes(mine / student.name, main)
    (mine / student.name).chmod(0o644)
    (root / "work").mkdir(mode=0o755)
    (root / "stage").mkdir(mode=0o755)
    for d in [root / "lib", *(p for p in (root / "lib").rglob("*") if p.is_dir()
                              and not p.is_symlink())]:
        d.chmod(0o755)
    return skipped


def sandbox_ids() -> tuple[int, int] | None:
    """A user and group id no process has, for one grading run (root only; else None)."""
    if os.getuid() != 0:
        return None
    for _ in range(100):
        uid = ID_BASE + secrets.randbelow(ID_SPAN)
        if all(f is None or f[1] != uid for f in map(_stat_fields, _pids())):
            return uid, uid
    raise RuntimeError("no free user id for the sandbox")


def _cgroup2_home() -> Path | None:
    """This process's own cgroup v2 folder, or None (no cgroup v2, or not mounted here)."""
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
        mounts = Path("/proc/self/mountinfo").read_text().splitlines()
    except OSError:
        return None
    rel = next((line[3:] for line in lines if line.startswith("0::")), None)
    if rel is None:
        return None
    for line in mounts:
        left, _, right = line.partition(" - ")
        fields = left.split()
        if right.split()[:1] == ["cgroup2"] and len(fields) > 4:
            top = fields[3].rstrip("/")
            if rel == top or rel.startswith(top + "/") or top == "":
                return Path(fields[4]) / rel[len(top):].lstrip("/")
    return None


def _control(path: Path, text: str) -> None:
    """Write a cgroup control file (a kernel interface, not a file of the project's: written
    in place, in one write, as the kernel wants)."""
    fd = os.open(path, os.O_WRONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
    try:
        os.write(fd, text.encode())
    finally:
        os.close(fd)


def make_cgroup(limit_bytes: int) -> Path | None:
    """A fresh cgroup v2 below the grader's own, with ``memory.max`` = ``limit_bytes`` and no
    swap, or None where the grader may not make one (no cgroup v2, no memory controller, not
    delegated, or the grader's cgroup holds processes and cannot hand the controller down)."""
    home = _cgroup2_home()
    if home is None:
        return None
    made = None
    try:
        if "memory" not in (home / "cgroup.controllers").read_text().split():
            return None
        control = home / "cgroup.subtree_control"
        if "memory" not in control.read_text().split():
            _control(control, "+memory")
        made = Path(tempfile.mkdtemp(prefix="ghostbusters-grade-", dir=home))
        _control(made / "memory.max", str(int(limit_bytes)))
        if (made / "memory.swap.max").exists():
            _control(made / "memory.swap.max", "0")
        return made
    except OSError:
        if made is not None:
            remove_cgroup(made)
        return None


def remove_cgroup(path: Path) -> None:
    """Kill whatever is left in the cgroup and remove it (best effort)."""
    try:
        _control(path / "cgroup.kill", "1")
    except OSError:
        pass
    for _ in range(50):
        try:
            path.rmdir()
            return
        except FileNotFoundError:
            return
        except OSError:  # busy while the last processes die
            time.sleep(0.01)


def interpreter_paths() -> list[Path]:
    """What the worker's interpreter needs to read: its installation and numpy."""
    paths = {Path(sys.base_prefix).resolve(), Path(PYTHON).parent,
             Path(np.__file__).resolve().parent.parent}
    return sorted(paths)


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


def _hidden_in(view: str, path: Path, mounted: bool) -> bool:
    """Whether ``path`` is hidden in the worker's view (``/proc/<pid>/root``): gone, or an
    empty folder. Without access to the view, whether something is mounted on it."""
    try:
        return not os.listdir(view + str(path))
    except FileNotFoundError:
        return True
    except OSError:
        return mounted


def _private_in(view: str, folder: Path, keep: list[Path], mounted: bool) -> bool:
    """Whether the worker sees ``folder`` empty but for the ways to the paths it keeps."""
    allowed = {k.relative_to(folder).parts[0] for k in keep
               if k != folder and k.is_relative_to(folder)}
    try:
        return mounted and set(os.listdir(view + str(folder))) <= allowed
    except FileNotFoundError:
        return True
    except OSError:
        return mounted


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
                 namespaces: bool = True, ids: tuple[int, int] | None = None) -> None:
        self.student = Path(student)
        self.limits = limits
        wanted = list(dict.fromkeys([PACKAGE_DIR, *(Path(h).resolve() for h in hide)]))
        # a folder inside another hidden one is hidden with it (and cannot be mounted over)
        self.hide = tuple(p for p in wanted
                          if not any(p != q and p.is_relative_to(q) for q in wanted))
        self.namespaces = namespaces
        self.proc: subprocess.Popen[bytes] | None = None
        self.worker_pid: int | None = None
        self.to_worker = self.from_worker = -1
        self.launch_report: dict[str, Any] = {}
        self._subreaper = False
        #: the sandbox's own user and group (a root grader; see :func:`sandbox_ids`)
        self._uid: int | None
        self._gid: int | None
        self._uid, self._gid = ids if ids is not None and os.getuid() == 0 else (None, None)
        self.root, self.skipped = build_folder(self.student, self._gid)
        self.cgroup: Path | None = None

    def keep_paths(self) -> list[Path]:
        """What the worker needs that may sit under a private folder: its own folder, the
        interpreter and numpy."""
        return [self.root.resolve(), *interpreter_paths()]

    def private_dirs(self) -> list[Path]:
        """The shared folders the worker sees empty (those that exist here)."""
        dirs = [Path(d) for d in PRIVATE_DIRS] + [self.root.resolve().parent]
        out = []
        for d in dirs:
            if d.is_dir() and not d.is_symlink() and d.resolve() not in out and d != Path("/"):
                out.append(d.resolve())
        return out

    # -- starting ------------------------------------------------------------------------
    def start(self) -> None:
        """Start the launcher; returns once the worker's pid and layers are known."""
        from ghostbusters.grading.protocol import ProtocolError, decode_json

        grader_read, worker_write = os.pipe()
        worker_read, grader_write = os.pipe()
        student_copy = self.root / "student" / self.student.name
        config: dict[str, Any] = {
            "python": PYTHON,
            "argv": [PYTHON, "-I", "-S", "-B", "-c", BOOT, str(self.root / "lib"),
                     str(self.root / "student"), str(student_copy)],
            "env": {"PATH": "/usr/bin:/bin", "HOME": str(self.root / "work"),
                    "TMPDIR": str(self.root / "work"), "LANG": "C.UTF-8", "LC_ALL": "C.UTF-8",
                    "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"},
            "cwd": str(self.root / "work"),
            "hide": [str(p) for p in self.hide if p.is_dir()],
            "uid": self._uid, "gid": self._gid,
            "namespaces": self.namespaces,
            "private": [str(d) for d in self.private_dirs()],
            "keep": [str(k) for k in self.keep_paths()],
            "fds": [worker_read, worker_write],
            "expose": [str(p) for p in interpreter_paths()],
            "stage": str(self.root / "stage"),
        }

        # the whole submission's memory in one cgroup where the grader may make one; the
        # launcher lifts the address space to the whole budget only once it is inside
        self.cgroup = make_cgroup(self.limits.memory_mb << 20)
        config["limits"] = self.limits.as_config(cgroup=False)
        config["cgroup"] = str(self.cgroup) if self.cgroup is not None else None
        config["cgroup_as"] = self.limits.as_config(cgroup=True)["as"]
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
        if "pid" not in self.launch_report.get("namespaces", []):
            self._subreaper = _prctl(PR_SET_CHILD_SUBREAPER, 1)

    def _find_worker(self) -> int:
        assert self.proc is not None
        if "pid" not in self.launch_report.get("namespaces", []):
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
        held: list[str] = []
        missing: list[str] = []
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
            cgroup_text = Path(f"/proc/{pid}/cgroup").read_text()
        except OSError as exc:
            return held, missing + [f"cannot inspect the worker ({exc.strerror})"]
        fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        uid = int(fields.get("Uid", "0").split()[1])
        if os.getuid() == 0:
            why = ("runs as root: the interpreter is not reachable for an unprivileged user "
                   "without a mount namespace"
                   if any(str(f).startswith("unprivileged")
                          for f in self.launch_report.get("failed", []))
                   else "runs as root")
            check(uid != 0 and uid == self._uid,
                  f"unprivileged user of its own (uid {uid}, no other process has it)",
                  f"unprivileged user ({why})")
        elif ns["user"]:
            held.append("user namespace")
        check(fields.get("NoNewPrivs", "0").strip() == "1", "no new privileges",
              "no-new-privileges")
        check(fields.get("Seccomp", "0").strip() == "2",
              "no UNIX sockets (seccomp refuses AF_UNIX sockets and io_uring)",
              "seccomp (a host UNIX socket the worker can see is reachable)")
        mode = self.root.stat().st_mode & 0o777
        check(mode & 0o007 == 0 and (mode & 0o070 == 0 or self._gid is not None),
              f"sandbox folder closed to others ({mode:o})",
              f"sandbox folder open to others ({mode:o})")
        view = f"/proc/{pid}/root"
        if ns["mnt"]:
            # the last mount on a point is the one seen (stacked mounts hide the earlier)
            points = {m[4]: m for m in (line.split() for line in mountinfo.splitlines())}
            writable = [p for p, m in points.items() if not m[5].startswith("ro")]
            check(not writable, "read-only filesystem",
                  f"read-only filesystem ({len(writable)} mounts writable)")
            hidden = [p for p in self.hide if p.is_dir() and _hidden_in(view, p, str(p) in points)]
            check(len(hidden) == sum(1 for p in self.hide if p.is_dir()),
                  "package source and cases hidden", "package source hidden")
            private = self.private_dirs()
            leaks = [str(d) for d in private if not _private_in(view, d, self.keep_paths(),
                                                                 str(d) in points)]
            check(not leaks, f"private empty {', '.join(map(str, private))} (no other "
                             f"sandbox's folder, no host socket)",
                  f"private {', '.join(leaks)} (the host's are seen)")
        else:
            missing.append("mount namespace (filesystem readable; writes stopped by FSIZE=0)")
            missing.append("private /tmp and /run (no mount namespace: other sandboxes' folders "
                           "are closed by their own user; host sockets by seccomp only)")
        want = self.limits.as_config()
        rows = {}
        for line in limits_text.splitlines()[1:]:
            for key, label in LIMIT_NAMES.items():
                if line.startswith(label):
                    rows[key] = line[len(label):].split()[:2]
        joined = self.cgroup is not None and any(
            line.startswith("0::") and self.cgroup.name in line for line in
            cgroup_text.splitlines())
        if joined:
            want["as"] = self.limits.as_config(cgroup=True)["as"]
        bad = [k for k in want if k != "nproc" and (k not in rows or rows[k][0] != rows[k][1]
                                                     or rows[k][0] != str(want[k]))]
        bad += [] if "nproc" in rows and rows["nproc"][0] == rows["nproc"][1] else ["nproc"]
        per = self.limits.process_mb(joined)
        check(not bad,
              f"hard limits (AS {per} MiB, CPU {self.limits.cpu_seconds} s, "
              f"NPROC {self.limits.processes}, NOFILE {self.limits.open_files}, "
              f"FSIZE 0, CORE 0)",
              f"hard limits ({', '.join(b.upper() for b in bad)} not set)")
        if joined:
            held.append(f"memory for the whole submission: cgroup v2 memory.max "
                        f"{self.limits.memory_mb} MiB")
        else:
            check(not {"as", "nproc"} & set(bad),
                  f"memory for the whole submission: {self.limits.memory_mb} MiB as AS {per} MiB "
                  f"x NPROC {self.limits.processes} (no cgroup v2 memory controller to use here)",
                  "memory for the whole submission (AS or NPROC not set)")
        held += ["reference filters not importable", "fresh empty working folder"]
        if self.skipped:
            held.append(f"regular files only (not copied: {'; '.join(self.skipped)})")
        else:
            held.append("regular files only (links and special files are not copied)")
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
        if self.cgroup is not None:
            remove_cgroup(self.cgroup)
            self.cgroup = None
        shutil.rmtree(self.root, ignore_errors=True)


def protect_grader() -> None:
    """Make the grader's own process not inspectable by processes of the same user
    (``/proc/<grader>/mem``, ptrace) where the kernel allows it."""
    _prctl(PR_SET_DUMPABLE, 0)
