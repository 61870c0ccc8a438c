"""PNG bytes of an RGB frame, with the standard library's zlib only (no Pillow, no pygame).

- :func:`encode_rgb` -- an ``(H, W, 3)`` uint8 image as a PNG: 8-bit RGB, no interlace, every
  row unfiltered, one IDAT chunk.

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


def encode_rgb(rgb: np.ndarray, level: int = LEVEL) -> bytes:
    """``rgb`` (``(H, W, 3)`` uint8) as the bytes of a PNG file."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"a PNG frame is an (H, W, 3) uint8 array, not {rgb.dtype} {rgb.shape}")
    h, w, _ = rgb.shape
    rows = np.zeros((h, 1 + 3 * w), dtype=np.uint8)  # each row: filter type 0, then its pixels
    rows[:, 1:] = rgb.reshape(h, 3 * w)
    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)  # 8 bits, RGB, deflate, no interlace
    return (SIGNATURE + _chunk(b"IHDR", header)
            + _chunk(b"IDAT", zlib.compress(rows.tobytes(), level)) + _chunk(b"IEND", b""))
