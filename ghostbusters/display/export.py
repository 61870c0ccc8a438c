"""Every file the display writes, and animations of its frames (``--record``).

- :func:`write_output` -- the one function through which the display writes a file: the
  project's writer (:mod:`ghostbusters.files`: atomic, never through a symlink, never over an
  existing file unless ``force``).
- :func:`check_free` -- the same refusal, asked before a game starts rather than at its end.
- :func:`encode_png` -- an ``(H, W, 3)`` uint8 frame as PNG bytes (zlib; no Pillow needed).
- :func:`open_recording` -- a :class:`Recording` for ``--record TARGET``: ``out.gif`` (Pillow,
  the ``anim`` extra), ``out.mp4`` (imageio-ffmpeg, the ``video`` extra) or a folder ``DIR``
  (one PNG per frame). Each takes ``add(turn, rgb)``, keeps only the turns in ``turns``, and
  writes the animation on ``close()``; a recording that kept no frame is an error (nothing
  written).
- :class:`GifStream` -- an animated GIF encoded as its frames come, to a file: the bytes
  Pillow's ``save(save_all=True)`` writes for the list of every frame, holding two frames.
- :class:`TurnRange` -- ``--turns A:B`` (inclusive; either end may be left out).

A missing encoder is a :class:`~ghostbusters.errors.GhostbustersError` naming the extra (or,
for an MP4, the ffmpeg it looked for), raised when the recording is opened (before any game is
played). An encoder that fails later (ffmpeg exits, a broken pipe, a full disk) is one line
too, :class:`EncoderError` (exit 2): the temporary file is removed and nothing is written.

An animation is written when its recording closes: ``play --record x.gif`` when the window
closes (every game played in it, restarts included), off-screen at the game's end.

Memory does not grow with the turns: a GIF's and an MP4's frames are encoded as they come
into a temporary file beside the destination (a hidden folder in its folder, removed on close,
on an error and at exit; only SIGKILL leaves it), which the project's writer then copies into
place.
"""

from __future__ import annotations

import io
import os
import shutil
import tempfile
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, NoReturn

import numpy as np

from ghostbusters.display.png import encode_rgb
from ghostbusters.errors import GhostbustersError
from ghostbusters.files import check_output, path_kind, write_bytes, write_with

ANIMATIONS = (".gif", ".mp4")
#: Frames per second of an animation unless ``--fps`` says otherwise.
DEFAULT_FPS = 4.0


def check_free(path: Path, force: bool) -> None:
    """Refuse (one line) now what :func:`write_output` would refuse later."""
    check_output(path, force=force, make_parents=True)


def write_output(path: str | os.PathLike[str], data: bytes, force: bool = False) -> Path:
    """Write ``data`` to ``path`` through the project's one writer (atomic, no symlinks, no
    overwrite unless ``force``); returns the path."""
    return write_bytes(path, data, force=force, make_parents=True)


def encode_png(rgb: np.ndarray) -> bytes:
    """An ``(H, W, 3)`` uint8 image as PNG bytes (:mod:`ghostbusters.display.png`: zlib only)."""
    return encode_rgb(rgb)


@dataclass(frozen=True)
class TurnRange:
    """Turns ``first..last`` inclusive (``last=None``: to the end)."""

    first: int = 0
    last: int | None = None

    def __contains__(self, turn: int) -> bool:
        return turn >= self.first and (self.last is None or turn <= self.last)

    def past(self, turn: int) -> bool:
        """True once ``turn`` is beyond the range (nothing more will be kept)."""
        return self.last is not None and turn > self.last

    @classmethod
    def parse(cls, text: str) -> TurnRange:
        """``A:B``, ``A:``, ``:B`` or ``A`` (that turn only); one-line error otherwise."""
        first, sep, last = text.partition(":")
        try:
            a = int(first) if first.strip() else 0
            b = (int(last) if last.strip() else None) if sep else a
        except ValueError:
            raise GhostbustersError(f"--turns {text!r}: expected FIRST:LAST, e.g. 0:40") from None
        if a < 0 or (b is not None and b < a):
            raise GhostbustersError(f"--turns {text!r}: need 0 <= FIRST <= LAST")
        return cls(a, b)


class EncoderError(GhostbustersError):
    """An animation's encoder failed (one line: what and why; nothing was written)."""


def _first_line(exc: BaseException) -> str:
    """The first non-empty line of ``exc``'s message (ffmpeg's errors run to pages), elided."""
    lines = [t.strip() for t in str(exc).splitlines() if t.strip()]
    text = lines[0] if lines else type(exc).__name__
    return text if len(text) <= 160 else text[:157] + "..."


class Recording:
    """Frames in, one output out. Subclasses say how frames are kept and written."""

    def __init__(self, target: Path, fps: float, turns: TurnRange, force: bool) -> None:
        self.target = target
        self.fps = float(fps)
        self.turns = turns
        self.force = force
        self.frames = 0  # frames kept so far

    def wants(self, turn: int) -> bool:
        return turn in self.turns

    def add(self, turn: int, rgb: np.ndarray, name: str | None = None) -> None:
        """Keep the frame of ``turn`` if it is in range (``name``: a folder's file stem)."""
        if turn in self.turns:
            self._keep(rgb, name or f"turn{turn:04d}")
            self.frames += 1

    def _keep(self, rgb: np.ndarray, name: str) -> None:
        raise NotImplementedError

    def close(self) -> Path | None:
        """Write the animation; returns what was written (refused if no frame was kept)."""
        if not self.frames:
            _nothing(self)
        return None

    def describe(self) -> str:
        return f"{self.frames} frame(s) in {self.target}"


class FolderRecording(Recording):
    """A PNG per frame in a folder, written as the frames come."""

    def _keep(self, rgb: np.ndarray, name: str) -> None:
        write_output(self.target / f"{name}.png", encode_png(rgb), self.force)


def _image_ends(data: bytes) -> list[int]:
    """The offset just past each image (its descriptor, colour table and data) of a GIF."""
    flags = data[10]
    pos = 13 + (3 << ((flags & 7) + 1) if flags & 0x80 else 0)
    ends = []
    while pos < len(data) and data[pos] != 0x3B:  # up to the trailer
        image = data[pos] == 0x2C
        if image:  # descriptor, local colour table, LZW code size, then sub-blocks
            local = data[pos + 9]
            pos += 10 + (3 << ((local & 7) + 1) if local & 0x80 else 0) + 1
        else:  # 0x21, an extension: its label, then sub-blocks
            pos += 2
        while data[pos]:
            pos += data[pos] + 1
        pos += 1
        if image:
            ends.append(pos)
    return ends


class GifStream:
    """An animated GIF written as its frames come, holding two frames (not all of them).

    The bytes are exactly Pillow's for ``first.save(fp, "GIF", save_all=True,
    append_images=rest, loop=0, duration=..., disposal=1, optimize=False)`` over every frame:
    each frame is Pillow's own encoding of it after the frame before (its pair saved alone:
    the header and the first frame, then each later frame, cropped to what changed). Frame
    ``k`` is written once frame ``k + 1`` differs from it, because Pillow folds a repeated
    frame into the one before by adding its duration; a GIF of one distinct frame is
    Pillow's single-frame file.
    """

    def __init__(self, out: IO[bytes], duration: int) -> None:
        self.out = out
        self.duration = duration
        self._prev: tuple[Any, int] | None = None  # the frame before the pending one
        self._pending: tuple[Any, int] | None = None  # (image, duration so far)
        self._written = 0  # frames written

    @staticmethod
    def _same(a: Any, b: Any) -> bool:
        if a.size != b.size:
            return False
        if a.getpalette() == b.getpalette():
            return bool(a.tobytes() == b.tobytes())
        return bool(a.convert("RGB").tobytes() == b.convert("RGB").tobytes())

    def _save(self, frames: list[tuple[Any, int]]) -> bytes:
        buffer = io.BytesIO()
        (first, d0), *rest = frames
        durations = [d0] + [d for _, d in rest]
        # disposal 1 and optimize off: every frame is whole (none is merged but repeats)
        first.save(buffer, format="GIF", save_all=True, append_images=[im for im, _ in rest],
                   loop=0, duration=durations if rest else d0, disposal=1, optimize=False)
        return buffer.getvalue()

    def add(self, image: Any) -> None:
        """One more frame (a palette image)."""
        if self._pending is not None and self._same(self._pending[0], image):
            self._pending = (self._pending[0], self._pending[1] + self.duration)
            return
        if self._pending is not None and self._prev is not None:
            self._flush()
        self._prev, self._pending = self._pending, (image, self.duration)

    def _flush(self) -> None:
        """Write the pending frame (its duration is final) after the one before it."""
        assert self._prev is not None and self._pending is not None
        data = self._save([self._prev, self._pending])
        first_end, second_end = _image_ends(data)[:2]
        if not self._written:  # the header and the first frame come with the second
            self.out.write(data[:first_end])
            self._written = 1
        self.out.write(data[first_end:second_end])
        self._written += 1

    def close(self) -> int:
        """Finish the file; the frames written (repeats folded in), 0 if none came."""
        if self._pending is None:
            return 0
        if self._prev is None:  # one distinct frame: Pillow's single-frame file
            self.out.write(self._save([self._pending]))
            return 1
        self._flush()
        self.out.write(b";")
        return self._written


class _Spooled(Recording):
    """A recording encoded as it comes into a temporary file beside the destination (a hidden
    folder of its own, removed on close, on an error, or at exit), copied into place by the
    project's writer on :meth:`close`."""

    suffix = ""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self._path: Path | None = None
        self._cleanup: weakref.finalize | None = None

    def _begin(self) -> Path:
        if self._path is None:
            folder = self.target.parent if str(self.target.parent) else Path(".")
            try:
                folder.mkdir(parents=True, exist_ok=True)
                tmp = tempfile.mkdtemp(prefix=f".{self.target.name}.", suffix=".tmp", dir=folder)
            except OSError as exc:
                raise GhostbustersError(f"--record {self.target}: cannot write beside it: "
                                        f"{exc.strerror or exc}") from None
            self._cleanup = weakref.finalize(self, shutil.rmtree, tmp, True)
            self._path = Path(tmp) / f"frames{self.suffix}"
        return self._path

    def _finish(self) -> None:
        """Close the encoder (the file at :attr:`_path` is then whole)."""

    def close(self) -> Path | None:
        try:
            if self._path is None:
                _nothing(self)
            self._finish()
            path = self._path

            def copy(f: IO[bytes]) -> None:
                with open(path, "rb") as src:
                    shutil.copyfileobj(src, f, 1 << 20)

            return write_with(self.target, copy, force=self.force, make_parents=True)
        finally:
            self._abandon()

    def _abandon(self) -> None:
        cleanup, self._cleanup, self._path = self._cleanup, None, None
        if cleanup is not None:
            cleanup()

    #: The encoder's name in a failure's message.
    encoder = ""

    def _failed(self, exc: BaseException) -> NoReturn:
        """The encoder failed: clean up, then one line (the encoder's own error kept)."""
        self._abandon()
        raise EncoderError(f"--record {self.target}: the {self.encoder} failed "
                           f"({_first_line(exc)}); nothing was written") from None


class GifRecording(_Spooled):
    """An animated GIF, looping, one frame per kept turn (Pillow), encoded as they come."""

    suffix = ".gif"
    encoder = "GIF encoder (Pillow)"

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self._file: IO[bytes] | None = None
        self._gif: GifStream | None = None
        self.image = _pillow()

    def _keep(self, rgb: np.ndarray, name: str) -> None:
        path = self._begin()
        try:
            if self._gif is None:
                self._file = open(path, "wb")
                self._gif = GifStream(self._file, max(20, round(1000 / self.fps)))
            # Palette images: what Pillow encodes (and a quarter of an RGB frame).
            self._gif.add(self.image.fromarray(rgb).quantize(colors=255, dither=0))
        except (OSError, ValueError) as exc:  # a full disk, a file gone, a frame Pillow refuses
            self._failed(exc)

    def _finish(self) -> None:
        assert self._gif is not None and self._file is not None
        try:
            self._gif.close()
            self._file.close()
        except (OSError, ValueError) as exc:
            self._failed(exc)

    def _abandon(self) -> None:
        if self._file is not None:
            self._file.close()
        self._file, self._gif = None, None
        super()._abandon()


class Mp4Recording(_Spooled):
    """An H.264 MP4 (imageio-ffmpeg), encoded as the frames come, written on close."""

    suffix = ".mp4"

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        try:
            import imageio_ffmpeg
        except ImportError:
            raise GhostbustersError("an .mp4 recording needs imageio-ffmpeg: pip install "
                                    "'ghostbusters[video]' (or record a .gif)") from None
        self._ffmpeg = imageio_ffmpeg
        self._writer: Any = None
        self._size: tuple[int, int] | None = None
        self.exe = _ffmpeg_exe(imageio_ffmpeg, self.target)
        self.encoder = f"MP4 encoder ({self.exe})"

    def _keep(self, rgb: np.ndarray, name: str) -> None:
        h, w = rgb.shape[:2]
        path = self._begin()
        # ffmpeg is a child process: it may be missing, exit, or close its pipe at any frame.
        try:
            if self._writer is None:
                self._size = (w + w % 2, h + h % 2)  # H.264 wants even sides
                # ffmpeg quiet: its pages of log would bury the one line a failure gives
                self._writer = self._ffmpeg.write_frames(str(path), self._size, fps=self.fps,
                                                         macro_block_size=1,
                                                         ffmpeg_log_level="quiet")
                self._writer.send(None)
            assert self._size is not None
            frame = np.zeros((self._size[1], self._size[0], 3), dtype=np.uint8)
            frame[:h, :w] = rgb[: self._size[1], : self._size[0]]
            self._writer.send(np.ascontiguousarray(frame))
        except Exception as exc:  # noqa: BLE001 -- whatever the encoder raises is one line
            self._failed(exc)

    def _finish(self) -> None:
        writer, self._writer = self._writer, None
        try:
            writer.close()
        except Exception as exc:  # noqa: BLE001 -- ffmpeg failing as it finishes the file
            self._failed(exc)
        path = self._path
        if path is None or not path.is_file() or not path.stat().st_size:
            # an ffmpeg that took every frame and exited without a file (imageio says nothing)
            self._failed(RuntimeError("it wrote no file"))

    def _abandon(self) -> None:
        writer, self._writer = getattr(self, "_writer", None), None
        if writer is not None:
            try:
                writer.close()
            except Exception:  # noqa: BLE001 -- an encoder already gone: only cleaning up
                pass
        super()._abandon()


def _ffmpeg_exe(imageio_ffmpeg: Any, target: Path) -> str:
    """The ffmpeg an MP4 will run (``IMAGEIO_FFMPEG_EXE``, imageio-ffmpeg's own, or the
    system's), checked to be an executable file now, before any game is played."""
    try:
        exe = str(imageio_ffmpeg.get_ffmpeg_exe())
    except RuntimeError:
        raise GhostbustersError(f"--record {target}: no ffmpeg found for the MP4 (install "
                                "ffmpeg or set IMAGEIO_FFMPEG_EXE; or record a .gif)") from None
    found = exe if os.path.dirname(exe) else shutil.which(exe)
    if not found or not os.path.isfile(found) or not os.access(found, os.X_OK):
        raise GhostbustersError(f"--record {target}: ffmpeg {exe!r} is not an executable file "
                                "(IMAGEIO_FFMPEG_EXE names it?); or record a .gif")
    return exe


def _nothing(rec: Recording) -> NoReturn:
    """A recording that kept no frame: one line, nothing written."""
    turns = rec.turns
    span = f"{turns.first}:{'' if turns.last is None else turns.last}"
    raise GhostbustersError(f"--record {rec.target}: no frame was recorded (no turn of --turns "
                            f"{span} was played); nothing was written")


def _pillow() -> Any:
    try:
        from PIL import Image
    except ImportError:
        raise GhostbustersError("a .gif recording needs Pillow: pip install "
                                "'ghostbusters[anim]' (or record PNG frames to a folder)") from None
    return Image


def is_animation(target: str | os.PathLike[str]) -> bool:
    return Path(target).suffix.lower() in ANIMATIONS


def open_recording(target: str | os.PathLike[str], fps: float = DEFAULT_FPS,
                   turns: TurnRange | None = None, force: bool = False) -> Recording:
    """The :class:`Recording` for ``--record target`` (checked before anything is played)."""
    path = Path(target)
    turns = turns or TurnRange()
    suffix = path.suffix.lower()
    if suffix in ANIMATIONS:
        check_free(path, force)
        cls = GifRecording if suffix == ".gif" else Mp4Recording
        return cls(path, fps, turns, force)
    if path.suffix.lower() in (".png", ".jpg", ".jpeg", ".webm", ".avi", ".mov"):
        raise GhostbustersError(f"--record {path}: record a .gif, an .mp4 or a folder of PNGs")
    if path_kind(path, "--record") not in (None, "folder"):
        raise GhostbustersError(f"--record {path}: exists and is not a folder")
    if os.path.islink(path):
        raise GhostbustersError(f"--record {path}: is a symbolic link; not writing through it")
    return FolderRecording(path, fps, turns, force)
