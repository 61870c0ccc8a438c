"""PNG bytes of an RGB frame, with the standard library's zlib only (no Pillow, no pygame).

- :func:`encode_rgb` -- an ``(H, W, 3)`` uint8 image as a PNG: 8-bit RGB, no interlace, every
  row unfiltered, one IDAT chunk.
- :func:`encode_indexed` -- the same pixels as an indexed-colour PNG (one byte a pixel, a
  palette) when they hold at most 256 colours, else :func:`encode_rgb`'s: a third of the
  rows' bytes, so flat colour costs a third (a replay page's patches).

A frame the display draws is flat colour over large areas, so plain rows compress about as well
as filtered ones, and the encoder costs one row-framed copy of the pixels and one ``zlib``
pass (a 760x824 frame: 5 ms, 30 ms if every pixel differs; importing Pillow alone is 10 ms).
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: zlib's fastest level: as small as Pillow's level-3 files on a frame of flat colour (20 KB
#: for a 760x824 frame), smaller on a noisy one, and 4x faster than zlib's default there.
LEVEL = 1


def _chunk(kind: bytes, data: bytes) -> bytes:
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind))))


def _checked(rgb: np.ndarray) -> np.ndarray:
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"a PNG frame is an (H, W, 3) uint8 array, not {rgb.dtype} {rgb.shape}")
    return rgb


def encode_rgb(rgb: np.ndarray, level: int = LEVEL) -> bytes:
    """``rgb`` (``(H, W, 3)`` uint8) as the bytes of a PNG file."""
    rgb = _checked(rgb)
    h, w, _ = rgb.shape
    rows = np.zeros((h, 1 + 3 * w), dtype=np.uint8)  # each row: filter type 0, then its pixels
    rows[:, 1:] = rgb.reshape(h, 3 * w)
    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)  # 8 bits, RGB, deflate, no interlace
    return (SIGNATURE + _chunk(b"IHDR", header)
            + _chunk(b"IDAT", zlib.compress(rows.tobytes(), level)) + _chunk(b"IEND", b""))


def encode_indexed(rgb: np.ndarray, level: int = LEVEL) -> bytes:
    """``rgb`` as an 8-bit indexed-colour PNG (the same pixels), or as :func:`encode_rgb` when
    it holds more than 256 colours."""
    rgb = _checked(rgb)
    h, w, _ = rgb.shape
    key = (rgb[..., 0].astype(np.uint32) << 16) | (rgb[..., 1].astype(np.uint32) << 8) | rgb[..., 2]
    colours, index = np.unique(key.ravel(), return_inverse=True)
    if colours.size > 256:
        return encode_rgb(rgb, level)
    palette = np.stack([(colours >> s) & 255 for s in (16, 8, 0)], axis=1).astype(np.uint8)
    rows = np.zeros((h, 1 + w), dtype=np.uint8)
    rows[:, 1:] = index.reshape(h, w)
    header = struct.pack(">IIBBBBB", w, h, 8, 3, 0, 0, 0)  # 8 bits, indexed colour
    return (SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"PLTE", palette.tobytes())
            + _chunk(b"IDAT", zlib.compress(rows.tobytes(), level)) + _chunk(b"IEND", b""))
