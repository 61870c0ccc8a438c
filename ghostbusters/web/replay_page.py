"""``replay --html``: a game record as ONE self-contained HTML page (no server, no network).

The map of this module
----------------------
- :func:`page_data` -- what the page's script reads (JSON): the record's facts, the readings
  per turn, the keys, and every frame the page can show as PNG patches (below).
- :func:`build_page` -- the page's HTML: ``static/replay.html`` with ``replay.css``,
  ``replay.js`` and the data inlined (nothing is fetched; no ``http(s)://`` anywhere).
- :func:`write_page` -- the page to a file through :func:`ghostbusters.files.write_text`
  (atomic, refused over a file without ``force``, never through a symbolic link).

The frames: the engine's, never redrawn
---------------------------------------
Every image the page shows is one the replay view draws
(:class:`~ghostbusters.display.replay_view.ReplayWindow`, through the one renderer): for each
turn, each belief view (:data:`VIEWS`: filtered, smoothed, off) with the Viterbi paths and
the true ghosts on or off, 12 frames a turn. The script only draws PNGs on a canvas at
offsets. Whole, a smallHunt frame is ~16 KB (20 MB for 100 turns), so each frame is kept as
a *patch* over another: the bands of rows where the two differ, cropped to the columns that
differ, each a PNG (indexed colour when it has at most 256 colours):

- ``static``: each view's frame at turn 0 with no overlays, whole;
- ``base``: a view's frame at a turn, over its ``static`` (with the beliefs off, little but
  Pacman and the status bar's text changes);
- ``v`` and ``g``: the frame with the Viterbi paths / the true ghosts, over ``base``;
- ``vg``: the frame with both, over ``base`` then ``v`` then ``g`` (where they overlap,
  and the status bar's note, which names both).

Bands that recur (the status bar's note; text lines the views share) are stored once. A
patch's rectangles hold every pixel of the frame there, changed or not, so drawing the
patches in that order rebuilds each frame exactly.
"""

from __future__ import annotations

import base64
import hashlib
import html
import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters.display.png import encode_indexed
from ghostbusters.display.render import surface_rgb
from ghostbusters.display.replay_view import REPLAY_KEYS, ReplayData, ReplayWindow
from ghostbusters.display.window_base import MAX_FPS, MIN_FPS, SPEED_STEP
from ghostbusters.files import read_text, write_text

#: The page's template: replay.html, replay.css, replay.js (package files).
STATIC = Path(__file__).resolve().parent / "static"
#: The belief views: the module's filtered beliefs, the smoothed ones, none.
VIEWS = ("filtered", "smoothed", "off")
#: Changed rows fewer than this apart share a band (one PNG instead of two headers).
BAND_GAP = 3
#: zlib's default level: a third smaller than the display's fastest level on these patches.
PNG_LEVEL = 6
#: The window's key methods the page has (help, quit and the numbers have no part there).
PAGE_KEYS = ("step_key", "jump", "toggle_play", "speed", "toggle_smoothed", "toggle_viterbi",
             "toggle_ghosts", "toggle_beliefs")

Patch = list[list[int]]  # [x, y, w, h, image] per band; image: an index into the PNGs


def _bands(frame: np.ndarray, under: np.ndarray) -> list[tuple[int, int, int, int]]:
    """The rectangles ``(x, y, w, h)`` that cover every pixel where ``frame`` differs from
    ``under``: bands of nearby changed rows, each cropped to its changed columns."""
    h, w, _ = frame.shape
    # Compared as rows of bytes: numpy reduces a long contiguous axis fast, a length-3 one not.
    changed = frame.reshape(h, 3 * w) != under.reshape(h, 3 * w)
    rows = np.flatnonzero(changed.any(axis=1))
    if rows.size == 0:
        return []
    starts = np.flatnonzero(np.diff(rows, prepend=-BAND_GAP - 1) > BAND_GAP)
    ends = np.append(starts[1:], rows.size) - 1
    out = []
    for a, b in zip(rows[starts].tolist(), rows[ends].tolist()):
        cols = np.flatnonzero(changed[a:b + 1].any(axis=0))
        x0, x1 = int(cols[0]) // 3, int(cols[-1]) // 3 + 1
        out.append((x0, a, x1 - x0, b + 1 - a))
    return out


class _Images:
    """The page's PNGs, each once: a band that recurs (the status bar's note, a line of text
    every view shares) is stored once and named by its index."""

    def __init__(self) -> None:
        self.pngs: list[str] = []
        self._index: dict[bytes, int] = {}

    def add(self, part: np.ndarray) -> int:
        part = np.ascontiguousarray(part)
        key = hashlib.blake2b(repr(part.shape).encode() + part.tobytes(), digest_size=16).digest()
        if key not in self._index:
            self._index[key] = len(self.pngs)
            self.pngs.append(base64.b64encode(encode_indexed(part, PNG_LEVEL)).decode())
        return self._index[key]

    def patch(self, frame: np.ndarray, under: np.ndarray) -> tuple[Patch, np.ndarray]:
        """``frame`` as a patch over ``under``, and ``under`` with the patch drawn on it."""
        patch: Patch = []
        drawn = under.copy()
        for x, y, w, h in _bands(frame, under):
            drawn[y:y + h, x:x + w] = frame[y:y + h, x:x + w]
            patch.append([x, y, w, h, self.add(frame[y:y + h, x:x + w])])
        return patch, drawn


def _frames(window: ReplayWindow, view: str) -> dict[tuple[bool, bool], np.ndarray]:
    """The window's frames at its turn in ``view``, by (Viterbi, true ghosts)."""
    window.smoothed = view == "smoothed"
    window.show_beliefs = view != "off"
    ghosts = (False, True) if window.data.record.truth is not None else (False,)
    out = {}
    for v in (False, True):
        for g in ghosts:
            window.viterbi, window.show_ghosts = v, g
            out[v, g] = surface_rgb(window.draw())
    return out


def _facts(data: ReplayData, name: str) -> list[list[str]]:
    rec = data.record
    board = rec.board
    specs = [m.spec() for m in rec.ghost_models]
    models = ", ".join(f"{specs.count(s)} x {s}" for s in dict.fromkeys(specs))
    facts = [["record", name], ["map", f"{board.name} ({board.width}x{board.height}, {board.n} cells)"],
             ["ghosts", models], ["sensor", rec.sensor.spec()],
             ["seed", "unseeded" if rec.seed is None else str(rec.seed)],
             ["turns", f"{rec.turns} (at most {rec.max_moves} moves)"],
             ["filtered by", data.inference + "".join(f", {k}={v}" for k, v in data.options.items()
                                                      if v is not None)],
             ["true ghosts", "recorded" if rec.truth is not None else "not recorded"]]
    if rec.result is not None:
        facts.append(["result", ", ".join(f"{k} {json.dumps(v)}" for k, v in rec.result.items())])
    facts += [[f"meta: {k}", json.dumps(v) if not isinstance(v, str) else v]
              for k, v in rec.meta.items()]
    return facts


def page_data(data: ReplayData, name: str = "",
              on_turn: Callable[[int], None] | None = None) -> dict[str, Any]:
    """The page's data (see the module docstring); ``name`` is the record's, for the facts;
    ``on_turn(t)`` is called as each turn's frames are done (a progress bar)."""
    rec = data.record
    window = ReplayWindow(data)
    window.seek(0)
    static = {view: _frames(window, view)[False, False] for view in VIEWS}
    images = _Images()
    whole = {view: images.add(frame) for view, frame in static.items()}
    patches: dict[str, list[dict[str, Patch]]] = {view: [] for view in VIEWS}
    for t in range(rec.turns):
        window.seek(t)
        for view in VIEWS:
            frames = _frames(window, view)
            turn: dict[str, Patch] = {}
            turn["base"], base = images.patch(frames[False, False], static[view])
            if (True, True) in frames:
                turn["v"], with_v = images.patch(frames[True, False], base)
                turn["g"], with_g = images.patch(frames[False, True], base)
                both = with_v.copy()
                for x, y, w, h, _ in turn["g"]:  # g's rectangles drawn over base and v
                    both[y:y + h, x:x + w] = with_g[y:y + h, x:x + w]
                turn["vg"], _ = images.patch(frames[True, True], both)
            else:
                turn["v"], _ = images.patch(frames[True, False], base)
            patches[view].append(turn)
        if on_turn is not None:
            on_turn(t)
    h, w, _ = static["off"].shape
    turns = []
    for t in range(rec.turns):
        ev = rec.evidence(t)
        x, y = rec.board.cell(int(rec.pacman[t]))
        turns.append({"pacman": f"({x},{y})", "score": int(data.scores[t]),
                      "readings": [rec.sensor.format(r) for r in ev.reading_list()]})
    keys = [[k.label, k.action] for k in REPLAY_KEYS if k.method in PAGE_KEYS and k.label]
    return {"name": name, "width": w, "height": h, "turns": rec.turns, "ghosts": rec.num_ghosts,
            "truth": rec.truth is not None, "inference": data.inference,
            "facts": _facts(data, name), "keys": keys,
            "fps": {"start": window.fps, "min": MIN_FPS, "max": MAX_FPS, "step": SPEED_STEP},
            "static": whole, "patches": patches, "images": images.pngs, "rows": turns}


def _static(name: str) -> str:
    """A file of the page's template, read like every other input (``files.read_text``)."""
    return read_text(STATIC / name, "the replay page's template")


def build_page(data: ReplayData, name: str = "",
               on_turn: Callable[[int], None] | None = None) -> str:
    """The self-contained HTML page of ``data`` (``name``: the record's, shown on the page;
    ``on_turn``: as for :func:`page_data`)."""
    # Inside <script>, "</script>" or "<!--" in a string (a record's free-form meta) would end
    # or bend the element: every "<" is written as JSON's own escape.
    payload = json.dumps(page_data(data, name, on_turn), separators=(",", ":")).replace("<", "\\u003c")
    title = html.escape(name)
    parts = {"/*REPLAY_CSS*/": _static("replay.css"), "/*REPLAY_JS*/": _static("replay.js"),
             "/*REPLAY_DATA*/": payload, "REPLAY_TITLE": title}
    # One pass: a mark inside a replacement (a record named "REPLAY_TITLE") stays as it is.
    page = re.sub("|".join(re.escape(m) for m in parts), lambda m: parts[m.group(0)],
                  _static("replay.html"))
    return page


def write_page(path: str | Path, data: ReplayData, name: str = "", force: bool = False,
               on_turn: Callable[[int], None] | None = None) -> int:
    """Write the page to ``path`` (see :func:`build_page`); returns its size in bytes."""
    page = build_page(data, name, on_turn)
    write_text(path, page, force=force, make_parents=True, what="--html")
    return len(page.encode())
