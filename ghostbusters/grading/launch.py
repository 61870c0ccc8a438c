"""The sandbox launcher: set up the student's process, then exec the worker (stdlib only).

The grader runs this file as ``python -I -S -B launch.py CONFIG`` (``CONFIG`` a JSON object, plain
data); the protocol pipes it is given (``fds``) go on file descriptors 3 (from the grader) and
4 (to the grader).
Nothing of the student's runs before the ``exec`` at the end, so every layer set here is in
place before the student's first line; the grader then checks each layer from outside
(``/proc/<worker>/...``, :mod:`ghostbusters.grading.sandbox`), it does not take this file's
word for it.

In order:

1. ``PR_SET_PDEATHSIG``: the launcher dies with the grader; a new session; into the
   submission's cgroup (``memory.max`` for all its processes) when the grader made one.
2. ``unshare`` a PID, network and mount namespace (with a user namespace when not root), if
   the kernel allows it. With a PID namespace the launcher forks: the child is PID 1 of the
   namespace, so when it dies the kernel kills every process of the submission; the parent
   waits for it and exits with its status (``128 + signal`` if it was killed).
3. In the mount namespace: an empty tmpfs over the shared folders (``private``: ``/tmp``,
   ``/run``, ``/var/tmp``, ``/dev/shm``), so no other sandbox's folder and no host UNIX socket
   is there, with what the worker needs under them bound back (``keep``: its own folder, numpy
   in a virtual environment under ``/tmp``); the interpreter made reachable for the
   unprivileged user if a folder on its way is closed to others (:func:`_expose`), a fresh
   ``/proc`` (only the namespace's processes), an empty read-only ``tmpfs`` over every path
   in ``hide`` (the installed package with its reference filters, the case files), then every
   mount read-only.
4. Hard resource limits (soft = hard, so they cannot be raised): ``RLIMIT_AS``, ``CPU``,
   ``NPROC``, ``NOFILE``, ``FSIZE`` = 0, ``CORE`` = 0. The address space is the memory
   budget's share per process (``AS`` x ``NPROC`` = the budget), the whole budget only once in
   the cgroup.
5. When run as root: drop to the sandbox's own ``uid``/``gid`` (no supplementary groups);
   ``PR_SET_NO_NEW_PRIVS`` always; then a seccomp filter refusing ``socket`` and
   ``socketpair`` for ``AF_UNIX`` (no host socket reachable by its path, wherever it is),
   ``io_uring_setup`` (which could make one past the filter), and every system call of a
   foreign architecture.
6. ``chdir`` into the empty work folder and ``exec`` the worker with a sanitised environment.

Off Linux (no ``prctl``, namespaces or ``/proc``) the steps that cannot be done are skipped and
reported (``failed``); the grader's checks then list those layers as not held.
"""

import ctypes
import json
import os
import resource
import stat
import sys

CLONE_NEWNS = 0x00020000
CLONE_NEWUSER = 0x10000000
CLONE_NEWPID = 0x20000000
CLONE_NEWNET = 0x40000000
PR_SET_PDEATHSIG = 1
PR_SET_NO_NEW_PRIVS = 38
MS_RDONLY, MS_NOSUID, MS_NODEV, MS_NOEXEC = 1, 2, 4, 8
MS_REMOUNT, MS_NOATIME, MS_NODIRATIME, MS_BIND, MS_MOVE = 32, 1024, 2048, 4096, 8192
MS_REC, MS_PRIVATE, MS_RELATIME, MS_STRICTATIME = 16384, 1 << 18, 1 << 21, 1 << 24
KEPT_FLAGS = {"nosuid": MS_NOSUID, "nodev": MS_NODEV, "noexec": MS_NOEXEC,
              "noatime": MS_NOATIME, "nodiratime": MS_NODIRATIME, "relatime": MS_RELATIME,
              "strictatime": MS_STRICTATIME}
LIMITS = {"as": resource.RLIMIT_AS, "cpu": resource.RLIMIT_CPU, "nproc": resource.RLIMIT_NPROC,
          "nofile": resource.RLIMIT_NOFILE, "fsize": resource.RLIMIT_FSIZE,
          "core": resource.RLIMIT_CORE}

PR_SET_SECCOMP, SECCOMP_MODE_FILTER = 22, 2
AF_UNIX, EPERM = 1, 1
#: machine -> (audit architecture, system call numbers refused for AF_UNIX: socket and
#: socketpair (a datagram pair can still ``sendto`` a path); and refused outright:
#: io_uring_setup). x86_64 also has the x32 numbers (bit 30 set).
X32 = 0x40000000
SECCOMP_ARCH = {"x86_64": (0xC000003E, (41, 53, X32 | 41, X32 | 53), (425, X32 | 425)),
                "aarch64": (0xC00000B7, (198, 199), (425,))}

libc = ctypes.CDLL(None, use_errno=True)


LINUX = sys.platform.startswith("linux")


def _call(fn, *args):
    if fn(*args) != 0:
        err = ctypes.get_errno()
        raise OSError(err, os.strerror(err))


def _prctl(*args):
    """prctl where there is one (Linux); elsewhere the layer is simply missing."""
    if LINUX:
        _call(libc.prctl, *args)


def _mount(source, target, fstype, flags, data=None):
    enc = [None if x is None else x.encode() for x in (source, target, fstype, data)]
    _call(libc.mount, enc[0], enc[1], enc[2], ctypes.c_ulong(flags), enc[3])


def _unshare(want_user):
    """The namespaces that could be made, as a set of names."""
    base = CLONE_NEWPID | CLONE_NEWNET | CLONE_NEWNS
    tries = [base, CLONE_NEWPID | CLONE_NEWNET, CLONE_NEWPID, CLONE_NEWNET]
    for flags in tries:
        flags |= CLONE_NEWUSER if want_user else 0
        if libc.unshare(ctypes.c_int(flags)) == 0:
            names = {n for n, f in (("pid", CLONE_NEWPID), ("net", CLONE_NEWNET),
                                    ("mnt", CLONE_NEWNS), ("user", CLONE_NEWUSER)) if flags & f}
            if want_user:  # map our own ids only: no root inside the namespace after exec
                uid, gid = os.getuid(), os.getgid()
                with open("/proc/self/setgroups", "w") as f:
                    f.write("deny")
                with open("/proc/self/uid_map", "w") as f:
                    f.write(f"{uid} {uid} 1")
                with open("/proc/self/gid_map", "w") as f:
                    f.write(f"{gid} {gid} 1")
            return names
    return set()


def _mount_points():
    """(mount point, kept flags) of every mount, from /proc/self/mountinfo."""
    out = []
    with open("/proc/self/mountinfo") as f:
        for line in f:
            fields = line.split()
            point = fields[4].encode().decode("unicode_escape")
            flags = 0
            for opt in fields[5].split(","):
                flags |= KEPT_FLAGS.get(opt, 0)
            out.append((point, flags))
    return out


def _blocking(path):
    """(ancestor, child) where ``path`` stops being reachable by other users, or None."""
    parts = os.path.normpath(path).split(os.sep)[1:]
    for k in range(1, len(parts)):
        ancestor = os.sep + os.sep.join(parts[:k])
        if not os.stat(ancestor).st_mode & stat.S_IXOTH:
            return ancestor, parts[k]
    return None


def _expose(paths, stage):
    """Make ``paths`` reachable for the unprivileged user without changing any file: a folder
    on their way that others cannot enter (say ``/root``, mode 0700, holding the interpreter)
    is covered, in this mount namespace only, by an empty tmpfs holding just the needed
    entries, bound from the real folder. Paths stay the same."""
    for _ in range(8):
        todo: dict[str, set[str]] = {}
        for path in paths:
            where = _blocking(path)
            if where:
                todo.setdefault(where[0], set()).add(where[1])
        if not todo:
            return
        for ancestor, children in todo.items():
            _mount("tmpfs", stage, "tmpfs", MS_NOSUID | MS_NODEV, "size=64k,mode=755")
            for child in children:
                real = os.path.join(ancestor, child)
                target = os.path.join(stage, child)
                if os.path.isdir(real):
                    os.mkdir(target, 0o755)
                else:
                    open(target, "w").close()
                _mount(real, target, None, MS_BIND | MS_REC)
            _mount(stage, ancestor, None, MS_MOVE)


def _inside(path, folder):
    return path == folder or path.startswith(folder.rstrip("/") + "/")


def _private_dirs(config, failed):
    """An empty tmpfs over each of ``config["private"]``; the ``keep`` paths under them bound
    back at the same place (from descriptors opened before they were covered)."""
    keep = [k for k in config["keep"] if os.path.exists(k)]
    keep = [k for k in keep if not any(k != q and _inside(k, q) for q in keep)]
    held = {k: os.open(k, os.O_PATH | os.O_CLOEXEC) for k in keep}
    covered: list[str] = []
    try:
        for folder in config["private"]:
            if folder in keep or any(_inside(folder, c) for c in covered):
                continue
            try:
                _mount("tmpfs", folder, "tmpfs", MS_NOSUID | MS_NODEV | MS_NOEXEC,
                       "size=64k,mode=755")
                covered.append(folder)
            except OSError as exc:
                failed.append(f"private {folder}: {exc.strerror}")
        for k in keep:
            if not any(_inside(k, c) for c in covered):
                continue
            source = f"/proc/self/fd/{held[k]}"
            if os.path.isdir(source):
                os.makedirs(k, 0o755, exist_ok=True)
            else:
                os.makedirs(os.path.dirname(k), 0o755, exist_ok=True)
                open(k, "w").close()
            _mount(source, k, None, MS_BIND | MS_REC)
    finally:
        for fd in held.values():
            os.close(fd)


def _lock_filesystem(config, names):
    """Private shared folders, fresh /proc, hidden paths, everything read-only; returns what
    failed (strings)."""
    failed: list[str] = []
    hide = config["hide"]
    _mount(None, "/", None, MS_REC | MS_PRIVATE)
    try:
        _private_dirs(config, failed)
    except OSError as exc:
        failed.append(f"private folders: {exc.strerror}")
    try:
        _expose(config["expose"], config["stage"])
    except OSError as exc:
        failed.append(f"expose the interpreter: {exc.strerror}")
    if "pid" in names:
        try:
            _mount("proc", "/proc", "proc", MS_NOSUID | MS_NODEV | MS_NOEXEC)
        except OSError as exc:
            failed.append(f"/proc: {exc.strerror}")
    for path in hide:
        if not os.path.isdir(path):  # under a private folder: gone already
            continue
        try:
            _mount("none", path, "tmpfs", MS_RDONLY | MS_NOSUID | MS_NODEV | MS_NOEXEC,
                   "size=4k,mode=555")
        except OSError as exc:
            failed.append(f"hide {path}: {exc.strerror}")
    for point, flags in _mount_points():
        try:
            _mount(None, point, None, MS_REMOUNT | MS_BIND | MS_RDONLY | flags)
        except OSError as exc:
            failed.append(f"read-only {point}: {exc.strerror}")
    return failed


def _count_processes(uid):
    """The processes of ``uid`` now (NPROC counts them all); without /proc, None."""
    if not os.path.isdir("/proc/self"):
        return None
    count = 0
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                if os.stat(f"/proc/{entry}").st_uid == uid:
                    count += 1
            except OSError:
                pass
    return count


def _join_cgroup(config, failed):
    """Into the grader's cgroup for the submission; True if in it."""
    if not config.get("cgroup"):
        return False
    try:
        with open(os.path.join(config["cgroup"], "cgroup.procs"), "w") as f:
            f.write(str(os.getpid()))
        return True
    except OSError as exc:
        failed.append(f"cgroup: {exc.strerror}")
        return False


def _seccomp(failed):
    """The filter (see the module docstring); where it cannot be set, a line in ``failed``."""
    import platform

    arch = SECCOMP_ARCH.get(platform.machine())
    if not LINUX or arch is None:
        failed.append(f"seccomp: not on {platform.machine()}")
        return
    audit, socket_calls, refused = arch

    class Filter(ctypes.Structure):
        _fields_ = [("code", ctypes.c_ushort), ("jt", ctypes.c_ubyte), ("jf", ctypes.c_ubyte),
                    ("k", ctypes.c_uint32)]

    class Program(ctypes.Structure):
        _fields_ = [("len", ctypes.c_ushort), ("filter", ctypes.POINTER(Filter))]

    load, jump_eq, ret = 0x20, 0x15, 0x06  # BPF_LD|W|ABS, BPF_JMP|JEQ|K, BPF_RET|K
    allow, deny = 0x7FFF0000, 0x00050000 | EPERM
    # seccomp_data: nr at 0, arch at 4, args[0] at 16 (its low half, little-endian)
    code = [(load, 0, 0, 4), ("arch",), (load, 0, 0, 0)]
    code += [("refuse", nr) for nr in refused] + [("socket", nr) for nr in socket_calls]
    code += [(ret, 0, 0, allow), (load, 0, 0, 16), (jump_eq, 1, 0, AF_UNIX), (ret, 0, 0, allow),
             (ret, 0, 0, deny)]
    end = len(code) - 1  # the deny
    at_allow, at_args = end - 4, end - 3  # the allow after the system call tests; args[0]
    program = []
    for i, op in enumerate(code):
        if op[0] == "arch":
            op = (jump_eq, 0, end - i - 1, audit)
        elif op[0] == "refuse":
            op = (jump_eq, end - i - 1, 0, op[1])
        elif op[0] == "socket":
            op = (jump_eq, at_args - i - 1, 0, op[1])
        program.append(op)
    assert program[at_allow][3] == allow
    filters = (Filter * len(program))(*[Filter(*op) for op in program])
    prog = Program(len(program), filters)
    try:
        _call(libc.prctl, PR_SET_SECCOMP, SECCOMP_MODE_FILTER, ctypes.byref(prog),
              ctypes.c_ulong(0), ctypes.c_ulong(0))
    except OSError as exc:
        failed.append(f"seccomp: {exc.strerror}")


def _limit(config, uid, failed, in_cgroup=False):
    limits = dict(config["limits"])
    if in_cgroup:  # the cgroup holds the whole submission: each process may use it all
        limits["as"] = config["cgroup_as"]
    # NPROC counts every process of the user (threads too): leave room for a few more.
    count = _count_processes(uid)
    if count is None:
        del limits["nproc"]
        failed.append("limit nproc: cannot count the user's processes")
    else:
        limits["nproc"] = count + int(limits.get("nproc", 16))
    for name, value in limits.items():
        try:
            resource.setrlimit(LIMITS[name], (int(value), int(value)))
        except (ValueError, OSError) as exc:  # a limit this system does not take
            failed.append(f"limit {name}: {exc}")


def _wire(read_fd, write_fd):
    """The protocol pipes onto descriptors 3 and 4 (whatever numbers they came on)."""
    r, w = os.dup(read_fd), os.dup(write_fd)
    os.dup2(r, 3, inheritable=True)
    os.dup2(w, 4, inheritable=True)
    for fd in {r, w, read_fd, write_fd} - {3, 4}:
        os.close(fd)
    os.set_inheritable(3, True)  # dup2 onto itself keeps close-on-exec
    os.set_inheritable(4, True)


def main():
    config = json.loads(sys.argv[1])
    _wire(*config["fds"])
    _prctl(PR_SET_PDEATHSIG, 9, 0, 0, 0)
    os.setsid()
    failed: list[str] = []
    in_cgroup = _join_cgroup(config, failed)
    root = os.getuid() == 0
    names = _unshare(want_user=not root) if LINUX and config.get("namespaces", True) else set()
    if "pid" in names:
        child = os.fork()
        if child:  # stays outside, waits, passes the status on
            os.close(3)
            os.close(4)
            _, status = os.waitpid(child, 0)
            os._exit(128 + os.WTERMSIG(status) if os.WIFSIGNALED(status)
                     else os.WEXITSTATUS(status))
        _prctl(PR_SET_PDEATHSIG, 9, 0, 0, 0)
    failed += _lock_filesystem(config, names) if "mnt" in names else []
    uid = config["uid"] if root and config.get("uid") is not None else os.getuid()
    gid = config["gid"] if root and config.get("gid") is not None else os.getgid()
    if uid != os.getuid() and "mnt" not in names and any(_blocking(p) for p in config["expose"]):
        # the interpreter sits where the unprivileged user cannot enter, and without a mount
        # namespace nothing can show it to them: keep the user (the grader says so)
        failed.append("unprivileged user: the interpreter is not reachable for it")
        uid, gid = os.getuid(), os.getgid()
    _limit(config, uid, failed, in_cgroup)
    if root and uid != 0:
        os.setgroups([])
        os.setgid(gid)
        os.setuid(uid)
    _prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0)
    _seccomp(failed)
    os.chdir(config["cwd"])
    os.umask(0o077)
    report = json.dumps({"namespaces": sorted(names), "failed": failed}).encode()
    os.write(4, len(report).to_bytes(4, "big") + report)  # before any student code runs
    os.execve(config["python"], config["argv"], config["env"])


if __name__ == "__main__":
    main()
