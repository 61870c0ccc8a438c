"""Every file the display writes, and animations of its frames (``--record``).

- :func:`write_output` -- the one function through which the display writes a file: the
  project's writer (:mod:`ghostbusters.files`: atomic, never through a symlink, never over an
  existing file unless ``force``).
- :func:`check_free` -- the same refusal, asked before a game starts rather than at its end.
- :func:`encode_png` -- an ``(H, W, 3)`` uint8 frame as PNG bytes (zlib; no Pillow needed).
- :func:`open_recording` -- a :class:`Recording` for ``--record TARGET``: ``out.gif`` (Pillow,
  the ``anim`` extra), ``out.mp4`` (imageio-ffmpeg, the ``video`` extra) or a folder ``DIR``
  (one PNG per frame). Each takes ``add(turn, rgb)``, keeps only the turns in ``turns``, and
  writes the animation on ``close()``.
- :class:`TurnRange` -- ``--turns A:B`` (inclusive; either end may be left out).

A missing encoder is a :class:`~ghostbusters.errors.GhostbustersError` naming the extra, raised
when the recording is opened (before any game is played).
"""

from __future__ import annotations

import io
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters.display.png import encode_rgb
from ghostbusters.errors import GhostbustersError
from ghostbusters.files import check_output, path_kind, write_bytes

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
        """Write the animation (if any frame was kept); returns what was written."""
        return None

    def describe(self) -> str:
        return f"{self.frames} frame(s) in {self.target}"


class FolderRecording(Recording):
    """A PNG per frame in a folder, written as the frames come."""

    def _keep(self, rgb: np.ndarray, name: str) -> None:
        write_output(self.target / f"{name}.png", encode_png(rgb), self.force)


class GifRecording(Recording):
    """An animated GIF, looping, one frame per kept turn (Pillow)."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.image = _pillow()
        self._images: list[Any] = []

    def _keep(self, rgb: np.ndarray, name: str) -> None:
        # Palette images now: a quarter of the memory of RGB frames for a long game.
        self._images.append(self.image.fromarray(rgb).quantize(colors=255, dither=0))

    def close(self) -> Path | None:
        if not self._images:
            return None
        buffer = io.BytesIO()
        first, *rest = self._images
        # disposal 1 and optimize off: every frame is whole, so none is merged or dropped
        first.save(buffer, format="GIF", save_all=True, append_images=rest, loop=0,
                   duration=max(20, round(1000 / self.fps)), disposal=1, optimize=False)
        self._images = []
        return write_output(self.target, buffer.getvalue(), self.force)


class Mp4Recording(Recording):
    """An H.264 MP4 (imageio-ffmpeg), encoded as the frames come, written on close."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        try:
            import imageio_ffmpeg
        except ImportError:
            raise GhostbustersError("an .mp4 recording needs imageio-ffmpeg: pip install "
                                    "'ghostbusters[video]' (or record a .gif)") from None
        self._ffmpeg = imageio_ffmpeg
        self._tmp = tempfile.TemporaryDirectory(prefix="ghostbusters-mp4-")
        self._path = Path(self._tmp.name) / "video.mp4"
        self._writer: Any = None
        self._size: tuple[int, int] | None = None

    def _keep(self, rgb: np.ndarray, name: str) -> None:
        h, w = rgb.shape[:2]
        if self._writer is None:
            self._size = (w + w % 2, h + h % 2)  # H.264 wants even sides
            self._writer = self._ffmpeg.write_frames(str(self._path), self._size, fps=self.fps,
                                                     macro_block_size=1)
            self._writer.send(None)
        assert self._size is not None
        frame = np.zeros((self._size[1], self._size[0], 3), dtype=np.uint8)
        frame[:h, :w] = rgb[: self._size[1], : self._size[0]]
        self._writer.send(np.ascontiguousarray(frame))

    def close(self) -> Path | None:
        if self._writer is None:
            self._tmp.cleanup()
            return None
        self._writer.close()
        self._writer = None
        try:
            return write_output(self.target, self._path.read_bytes(), self.force)
        finally:
            self._tmp.cleanup()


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
