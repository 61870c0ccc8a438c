"""Every file the project writes goes through here: whole or not at all, never over a file
unasked, never through a symbolic link. Every file it reads too: capped, regular files only.

The map of this module
----------------------
- :func:`write_text`, :func:`write_bytes`, :func:`write_with` -- write a file: text, bytes, or
  whatever a callback writes to a binary file object (matplotlib's ``savefig``);
  :func:`write_json` and :func:`write_csv` for results. Each refuses
  an existing destination without ``force`` (one line naming ``--force``), refuses a
  destination that is a symbolic link or a folder, creates missing parent folders when asked,
  and writes a temporary file next to the destination (a random name, opened with
  ``O_CREAT | O_EXCL | O_NOFOLLOW``: a pre-placed file or link there is never written
  through), flushed and fsynced, then renamed over the destination. The temporary file is
  removed on every way out: an error, a full disk, Ctrl-C, SIGTERM (the CLI turns it into an
  exception, :func:`terminate_on_sigterm`; :func:`stopped` is the line and exit code the
  command line ends with on it or on Ctrl-C), a broken pipe.
- :func:`check_destination` -- only the refusals about the destination itself (for many
  files in one folder, after one :func:`check_output`).
- :func:`check_output` -- the same refusals, up front, before a command does its work: an
  existing file without ``force``, a symbolic link, a missing folder that cannot be created,
  a folder that is not writable or whose disk is full.
- :func:`read_capped` and :func:`read_text` -- the one reader of every input file (maps,
  records, probe scripts, case files): at most ``limit`` bytes of a regular file, one line if
  there is more; a FIFO or a device (``/dev/zero``) is opened without blocking and refused by
  its type before anything is read.
- :func:`read_toml` -- :func:`read_text` parsed as TOML; a syntax error is one line naming
  ``file:line:col``.
- :func:`check_input` and :func:`path_kind` -- the one check of a path argument (empty, a
  name too long, missing, the wrong kind), one line and never a traceback.
- :func:`os_error_message` -- an ``OSError`` as the words a user needs (disk full, ...).

Errors are :class:`~ghostbusters.errors.GhostbustersError`: one line, exit code 2. ``what``
names the option being served (``"--record"``), so that the line says which file is meant.
"""

from __future__ import annotations

import csv
import errno
import io
import json
import os
import re
import secrets
import signal
import stat
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, BinaryIO

from ghostbusters.errors import GhostbustersError, LayoutError
from ghostbusters.values import elide_path

PathLike = str | os.PathLike[str]
#: Refuse up front when the folder's disk has less free space than this (and the size of the
#: data, when it is known).
MIN_FREE_BYTES = 64 * 1024
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


class Terminated(SystemExit):
    """SIGTERM, raised as an exception so that every ``finally`` (temporary files) runs."""

    def __init__(self) -> None:
        super().__init__(143)


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated()


def terminate_on_sigterm() -> None:
    """Make SIGTERM raise :class:`Terminated` (main thread only; elsewhere nothing changes)."""
    try:
        signal.signal(signal.SIGTERM, _raise_terminated)
    except (ValueError, OSError):  # not the main thread, or no such signal here
        pass


def stopped(exc: BaseException) -> int:
    """A Ctrl-C (``KeyboardInterrupt``) or :class:`Terminated` as the command line ends on
    them: one line on stderr, and the exit code (130, 143)."""
    terminated = isinstance(exc, Terminated)
    print(f"ghostbusters: {'terminated' if terminated else 'interrupted'}", file=sys.stderr)
    return 143 if terminated else 130


def os_error_message(exc: OSError) -> str:
    """What went wrong, in words: ``the disk is full``, ``permission denied``, ..."""
    words = {
        errno.ENOSPC: "the disk is full (no space left on the device)",
        errno.EDQUOT: "the disk quota is exceeded",
        errno.EROFS: "the file system is read-only",
        errno.EACCES: "permission denied",
        errno.EPERM: "permission denied",
        errno.ELOOP: "it is a symbolic link (refused: nothing is written through a link)",
        errno.ENAMETOOLONG: "the name is too long",
    }
    return words.get(exc.errno or 0, exc.strerror or str(exc) or type(exc).__name__)


def _label(path: PathLike, what: str) -> str:
    shown = elide_path(path)  # a 300-character name is not echoed whole
    return f"{what} {shown}" if what else shown


def _nearest_existing(folder: Path) -> Path:
    here = folder
    while not os.path.lexists(here) and here != here.parent:
        here = here.parent
    return here


def _check_folder(path: Path, folder: Path, what: str, make_parents: bool, need: int) -> None:
    label = _label(path, what)
    existing = _nearest_existing(folder)
    if existing != folder and not make_parents:
        raise GhostbustersError(f"{label}: there is no folder {elide_path(folder)}")
    if path_kind(existing, what) != "folder":
        raise GhostbustersError(f"{label}: {elide_path(existing)} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise GhostbustersError(f"{label}: cannot write in {elide_path(existing)}: "
                                "permission denied")
    try:
        vfs = os.statvfs(existing)
    except (OSError, AttributeError):  # no statvfs (Windows): the write will say
        return
    free = vfs.f_bavail * vfs.f_frsize
    if vfs.f_blocks and free < max(need, MIN_FREE_BYTES):
        raise GhostbustersError(f"{label}: the disk is full ({free:,} bytes free in "
                                f"{elide_path(existing)})")


def check_destination(path: PathLike, what: str, force: bool) -> None:
    """Refuse a destination that exists (without ``force``), is a link, a folder or not a
    regular file; the destination's folder is :func:`check_output`'s to check."""
    label = _label(path, what)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    except NotADirectoryError:
        raise GhostbustersError(f"{label}: a part of the path is a file, not a folder") from None
    except OSError as exc:
        raise GhostbustersError(f"{label}: {os_error_message(exc)}") from None
    if stat.S_ISLNK(st.st_mode):
        raise GhostbustersError(f"{label} is a symbolic link; refusing to write through it "
                                "(remove it or choose another name)")
    if stat.S_ISDIR(st.st_mode):
        raise GhostbustersError(f"{label} is a folder, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise GhostbustersError(f"{label} exists and is not a regular file")
    if not force:
        raise GhostbustersError(f"{label} already exists; add --force to replace it")


def check_output(path: PathLike, *, force: bool = False, make_parents: bool = False,
                 what: str = "", need: int = 0) -> Path:
    """Refuse now what :func:`write_with` would refuse later; returns ``path`` as a Path.

    ``need`` is the number of bytes about to be written, if known (for the free-space check).
    """
    target = Path(path)
    if target.name in ("", ".", ".."):
        raise GhostbustersError(f"{_label(path, what)}: give a file name")
    check_destination(target, what, force)
    _check_folder(target, target.parent if str(target.parent) else Path("."), what,
                  make_parents, need)
    return target


def write_with(path: PathLike, write: Callable[[BinaryIO], object], *, force: bool = False,
               make_parents: bool = False, what: str = "", mode: int = 0o666) -> Path:
    """Write ``path`` with ``write(file)``, whole or not at all (see the module docstring);
    ``mode`` the new file's permissions (less the umask), from its creation on."""
    target = check_output(path, force=force, make_parents=make_parents, what=what)
    label = _label(path, what)
    folder = target.parent if str(target.parent) else Path(".")
    if make_parents:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise GhostbustersError(f"{label}: cannot create the folder "
                                    f"{elide_path(folder)}: {os_error_message(exc)}") from None
    tmp = folder / f".{target.name}.{secrets.token_hex(6)}.tmp"
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC
    try:
        fd = os.open(tmp, flags, mode)
    except OSError as exc:
        raise GhostbustersError(f"{label}: cannot write: {os_error_message(exc)}") from None
    try:
        try:
            with os.fdopen(fd, "wb") as f:
                write(f)
                f.flush()
                os.fsync(f.fileno())
            check_destination(target, what, force)  # nothing appeared there meanwhile
            if force:
                os.replace(tmp, target)  # a rename: replaces a file, never writes through one
            else:
                _link_new(tmp, target, label)
        except OSError as exc:
            raise GhostbustersError(f"{label}: cannot write: {os_error_message(exc)}; "
                                    "nothing was written") from None
    finally:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
    _sync_folder(folder)
    return target


def _link_new(tmp: Path, target: Path, label: str) -> None:
    """Put ``tmp`` at ``target`` only if ``target`` still does not exist (atomically)."""
    try:
        os.link(tmp, target, follow_symlinks=False)
    except FileExistsError:
        raise GhostbustersError(f"{label} already exists; add --force to replace it") from None
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK):
            raise
        os.replace(tmp, target)  # a file system without hard links: checked just before


def _sync_folder(folder: Path) -> None:
    """Make the rename itself durable (best effort: not every system opens folders)."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_bytes(path: PathLike, data: bytes, **options: object) -> Path:
    """Write ``data`` to ``path`` (options as :func:`write_with`)."""
    return write_with(path, lambda f: f.write(data), **options)  # type: ignore[arg-type]


def write_text(path: PathLike, text: str, **options: object) -> Path:
    """Write ``text`` as UTF-8 to ``path`` (options as :func:`write_with`)."""
    return write_bytes(path, text.encode("utf-8"), **options)


def write_json(path: PathLike, data: Any, **options: object) -> Path:
    """Write ``data`` as indented JSON (options as :func:`write_with`)."""
    return write_text(path, json.dumps(data, indent=2) + "\n", **options)


def write_csv(path: PathLike, rows: Sequence[dict[str, Any]], *,
              fieldnames: Sequence[str] | None = None, **options: object) -> Path:
    """Write ``rows`` (dicts with the same keys) as CSV with a header row: ``fieldnames``, or
    the first row's keys (then there must be at least one row)."""
    buffer = io.StringIO(newline="")
    writer = csv.DictWriter(buffer, fieldnames=list(fieldnames if fieldnames is not None else rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return write_text(path, buffer.getvalue(), **options)


#: The most a small text input (a probe script, a case file) may be.
MAX_TEXT_BYTES = 1024 * 1024


def _kind_of(mode: int) -> str:
    """A file's kind in words, as refusals say it."""
    if stat.S_ISREG(mode):
        return "file"
    if stat.S_ISDIR(mode):
        return "folder"
    if stat.S_ISFIFO(mode):
        return "named pipe (FIFO)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "device"
    if stat.S_ISSOCK(mode):
        return "socket"
    return "special file"


def path_kind(path: PathLike, what: str = "") -> str | None:
    """What ``path`` is, following links: ``"file"``, ``"folder"``, another kind in words
    (``"device"``, ``"named pipe (FIFO)"``, ...), or ``None`` if nothing is there. Never
    blocks and never raises but a one-line error: an empty path, a name too long for the
    system, a NUL character, a folder that cannot be searched."""
    text = os.fspath(path)
    label = _label(text, what)
    if not str(text).strip():
        raise GhostbustersError(f"{what or 'a path'}: empty; give a path")
    try:
        return _kind_of(os.stat(text).st_mode)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except ValueError:  # an embedded NUL
        raise GhostbustersError(f"{label}: a path cannot hold a NUL character") from None
    except OSError as exc:
        raise GhostbustersError(f"{label}: {os_error_message(exc)}") from None


def check_input(path: PathLike, what: str = "", kind: str = "file") -> Path:
    """The one check of a path the program reads (``kind`` ``"file"`` or ``"folder"``): it
    exists and is that kind (a FIFO or a device is refused: nothing blocks on it or reads it
    without end); one line otherwise (see :func:`path_kind`). Returns it as a Path."""
    found = path_kind(path, what)
    label = _label(path, what)
    if found is None:
        raise GhostbustersError(f"{label}: no such {kind}")
    if found != kind:
        an = "an" if found[0] in "aeiou" else "a"
        raise GhostbustersError(f"{label}: is {an} {found}, not a {kind}")
    return Path(path)


def read_capped(path: PathLike, limit: int, what: str = "file", why: str = "") -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them (never more than
    ``limit + 1`` read, whatever the file grows to); a one-line error if it is larger (``why``
    says where the limit comes from), missing, a folder, a FIFO or a device (opened without
    blocking, refused by its type before any read) or unreadable."""
    source = elide_path(path)
    reason = why or f"the most a {what} may be"
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | _CLOEXEC)
    except ValueError:  # an embedded NUL
        raise GhostbustersError(f"{source}: a path cannot hold a NUL character") from None
    except OSError as exc:
        raise GhostbustersError(f"{source}: cannot read the {what}: "
                                f"{os_error_message(exc)}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):  # by its type: a FIFO or a device is never read
            kind = _kind_of(st.st_mode)
            an = "an" if kind[0] in "aeiou" else "a"
            raise GhostbustersError(f"{source}: the {what} is {an} {kind}, not a regular "
                                    "file (refused unread)")
        if st.st_size > limit:  # refused without reading
            raise GhostbustersError(f"{source}: {st.st_size:,} bytes, larger than "
                                    f"{limit:,} bytes, {reason}")
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(limit + 1)
    except OSError as exc:
        raise GhostbustersError(f"{source}: cannot read the {what}: "
                                f"{os_error_message(exc)}") from None
    finally:
        os.close(fd)
    if len(data) > limit:
        raise GhostbustersError(f"{source}: larger than {limit:,} bytes (read no further), "
                                f"{reason}")
    return data


def read_text(path: PathLike, what: str, limit: int = MAX_TEXT_BYTES, why: str = "") -> str:
    """:func:`read_capped` decoded as UTF-8 (a byte-order mark allowed); text that does not
    decode is one line naming ``file:line:col``."""
    data = read_capped(path, limit, what=what, why=why)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise LayoutError(elide_path(path), line, col,
                          f"this {what} is not UTF-8 text") from None


#: Where tomllib says a syntax error is.
_TOML_AT = re.compile(r"\(at line (\d+), column (\d+)\)")


def read_toml(path: PathLike, what: str, limit: int = MAX_TEXT_BYTES) -> tuple[dict[str, Any], str]:
    """The TOML file ``path`` parsed, and its text (for locating keys); a syntax error is one
    line, ``path:line:col: not valid TOML: ...``."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # Python 3.10
        import tomli as tomllib

    text = read_text(path, what, limit)
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        found = _TOML_AT.search(str(exc))  # or "(at end of document)": the last line
        where = f"{found[1]}:{found[2]}" if found else f"{len(text.splitlines()) or 1}:1"
        message = _TOML_AT.sub("", str(exc)).replace("(at end of document)", "(at the end)")
        raise GhostbustersError(f"{elide_path(path)}:{where}: not valid TOML: "
                                f"{message.strip()}") from None
