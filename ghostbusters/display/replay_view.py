"""A recorded game on the pygame board, stepped forwards and backwards (``play --replay``).

- :class:`ReplayData` -- what a replay shows, from a :class:`~ghostbusters.game.record.GameRecord`
  and an inference spec: filtered beliefs (the module re-run on the record's evidence), the
  smoothed beliefs and the Viterbi paths (computed the first time they are asked for), the
  score and Pacman's facing per turn.
- :class:`ReplayWindow` -- the board at turn ``t`` with the keys: Right/Left or ``.``/``,``
  step, Home/End jump, Space/P play or pause at ``fps``, +/- speed, S filtered/smoothed, V the
  Viterbi path, G the recorded true ghosts, B beliefs, N argmax numbers, H help, Q/Esc quit.
  It draws on any Surface, so snapshots and tests run off-screen.
- :func:`render_replay` -- one frame of a record on a new off-screen Surface.
- :func:`run_replay` -- the window's interactive loop.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np

from ghostbusters.analysis.replay import explain_record, replay, smooth_record
from ghostbusters.display.camera import fit_scale
from ghostbusters.display.defaults import DEFAULTS
from ghostbusters.display.export import Recording
from ghostbusters.display.frame import Frame, MostLikely, Pacman, Paths, TrueGhosts
from ghostbusters.display.layers import (
    BeliefLayer,
    GhostLayer,
    JailLayer,
    MarkerLayer,
    OutlineLayer,
    PacmanLayer,
    PathLayer,
)
from ghostbusters.display.render import Renderer
from ghostbusters.display.shell import register_view
from ghostbusters.display.window_base import COMMON_KEYS, SPEED_KEYS, BoardWindow, Key
from ghostbusters.game.record import GameRecord
from ghostbusters.game.rules import CAPTURE_POINTS, TURN_COST

FILTERED, SMOOTHED = "filtered", "smoothed"

#: The replay view's keyboard (help is generated from it).
REPLAY_KEYS: tuple[Key, ...] = (
    Key(("right", "."), "Right / .", "next turn", "step_key", (".",)),
    Key(("left", ","), "Left / ,", "previous turn", "step_key", (",",)),
    Key(("home", "end"), "Home / End", "first / last turn", "jump"),
    Key(("space", "p"), "Space / P", "play / pause", "toggle_play"),
    *SPEED_KEYS,
    Key(("s",), "S", "filtered / smoothed beliefs", "toggle_smoothed"),
    Key(("v",), "V", "Viterbi path (most likely path so far)", "toggle_viterbi"),
    Key(("g",), "G", "recorded true ghosts", "toggle_ghosts"),
    Key(("b",), "B", "beliefs on / off", "toggle_beliefs"),
    Key(("n",), "N", "each ghost's most likely cell", "toggle_numbers"),
    *COMMON_KEYS,
)


class ReplayData:
    """A record's beliefs, paths and per-turn facts for the display.

    Parameters
    ----------
    record : the game.
    inference : the spec of the module whose filtered beliefs are shown (default exact).
    options : defaults for :func:`~ghostbusters.inference.spec.make_inference`.
    """

    def __init__(self, record: GameRecord, inference: str = "exact",
                 options: dict[str, Any] | None = None) -> None:
        self.record = record
        self.inference = inference
        self.options = dict(options or {})
        self.filtered = replay(record, inference, **self.options).beliefs

    @property
    def turns(self) -> int:
        return self.record.turns

    @cached_property
    def smoothed(self) -> np.ndarray:
        """(T, G, n) forward-backward beliefs (computed on first use)."""
        return smooth_record(self.record).smoothed

    @cached_property
    def paths(self) -> np.ndarray:
        """(T, G) each ghost's most likely path, ``-1`` once captured (computed on first use)."""
        return explain_record(self.record).paths

    @cached_property
    def scores(self) -> np.ndarray:
        """(T,) the score at each turn, from the game's own points per capture and per move."""
        captured = (self.record.readings < 0).sum(axis=1)
        return CAPTURE_POINTS * captured - TURN_COST * np.arange(self.turns)

    @cached_property
    def facing(self) -> np.ndarray:
        """(T,) Pacman's last real move at each turn (a Stop keeps the one before; 0 at first)."""
        p = self.record.pacman
        moves = np.zeros(self.turns, dtype=np.int64)
        if self.turns > 1:
            nb = self.record.board.neighbours[p[:-1]]  # (T-1, 5); column 0 is Stop
            moved = nb[:, 1:] == p[1:, None]
            moves[1:] = np.where(moved.any(axis=1), moved.argmax(axis=1) + 1, 0)
        # Carry the last non-Stop move forward: the index of the latest turn that moved.
        last = np.maximum.accumulate(np.where(moves > 0, np.arange(self.turns), 0))
        return moves[last]

    def beliefs(self, t: int, smoothed: bool) -> np.ndarray:
        """(G, n) the beliefs shown at turn ``t``."""
        return (self.smoothed if smoothed else self.filtered)[t]

    def path_rows(self, t: int) -> list[list[int]]:
        """Each ghost's most likely path over turns ``0..t`` (captured turns left out)."""
        upto = self.paths[: t + 1].T
        return [row[row >= 0].tolist() for row in upto]


@register_view
class ReplayWindow(BoardWindow):
    """A record drawn at one turn, with the keys of the module docstring.

    Parameters
    ----------
    data : the replay.
    screen : the Surface to draw on; ``None`` makes an off-screen one of the right size.
    fps : turns per second when playing.
    zoom : scales the cells.
    show_ghosts : start with the recorded true ghosts shown.
    name : the record's name in the status bar (e.g. its file name).
    """

    name = "replay"
    KEYS = REPLAY_KEYS
    #: The layers its legend explains, in order.
    LEGEND = (BeliefLayer, PacmanLayer, GhostLayer, MarkerLayer, OutlineLayer, PathLayer, JailLayer)

    def __init__(self, data: ReplayData, screen: Any = None, fps: float = 8.0, zoom: float = 1.0,
                 show_ghosts: bool = False, name: str = "", palette: str = DEFAULTS.palette,
                 belief_scale: str = DEFAULTS.belief_scale) -> None:
        super().__init__(screen)
        self.data = data
        self.belief_scale = belief_scale
        self.record_name = name
        self.palette = palette
        self.turn = 0
        self.smoothed = False
        self.viterbi = False
        self.show_ghosts = show_ghosts and data.record.truth is not None
        self.show_beliefs = True
        self.numbers = DEFAULTS.numbers
        self.playing = False
        self.fps = float(fps)
        self.message = ""  # a passing note in the status bar (e.g. "no true cells recorded")
        rec = data.record
        self.cell = fit_scale(rec.board, 1, zoom)
        self._make_views(self.cell)
        self.screen = self._own_screen(screen)

    @property
    def last(self) -> int:
        return self.data.turns - 1

    # -- state ------------------------------------------------------------------------------

    def seek(self, t: int) -> None:
        """Show turn ``t`` (clamped to the record)."""
        self.turn = int(np.clip(t, 0, self.last))
        self.message = ""

    def _make_views(self, cell: float) -> None:
        rec = self.data.record
        self.renderer = Renderer(rec.board, cell, rec.num_ghosts, rec.sensor,
                                 palette=self.palette, viewport=self.pane_viewport(),
                                 legend=self.LEGEND, belief_scale=self.belief_scale)
        self.view = self.renderer.views[0]

    # -- input ------------------------------------------------------------------------------

    def step_key(self, name: str, char: str) -> None:
        self.playing = False
        forward = name in ("right", ".") or char == "."
        self.seek(self.turn + (1 if forward else -1))

    def jump(self, name: str, char: str) -> None:
        self.seek(0 if name == "home" else self.last)

    def toggle_play(self, name: str, char: str) -> None:
        self.playing = not self.playing
        self._due = 0.0
        if self.playing and self.turn >= self.last:
            self.seek(0)  # play again from the start

    def toggle_smoothed(self, name: str, char: str) -> None:
        self.smoothed = not self.smoothed

    def toggle_viterbi(self, name: str, char: str) -> None:
        self.viterbi = not self.viterbi

    def toggle_ghosts(self, name: str, char: str) -> None:
        if self.data.record.truth is None:
            self.message = "this record keeps no true ghost cells"
        else:
            self.show_ghosts = not self.show_ghosts

    def toggle_beliefs(self, name: str, char: str) -> None:
        self.show_beliefs = not self.show_beliefs

    def toggle_numbers(self, name: str, char: str) -> None:
        self.numbers = not self.numbers

    def tick(self, seconds: float) -> int:
        """Let ``seconds`` pass while playing; returns the turns stepped (stops at the end)."""
        if not self.playing:
            return 0
        stepped = self._run_clock(seconds, lambda: self.turn < self.last, self._next_turn)
        if self.turn >= self.last:
            self.playing = False
        return stepped

    def _next_turn(self) -> None:
        self.turn += 1

    # -- drawing ----------------------------------------------------------------------------

    def frame(self) -> Frame:
        """The :class:`Frame` of the current turn and view."""
        d, t = self.data, self.turn
        rec = d.record
        obs = rec.evidence(t)
        which = f"{SMOOTHED} (forward-backward)" if self.smoothed else f"{FILTERED} ({d.inference})"
        title = f"{which}   turn {t} of {self.last}"
        notes = [self.message] if self.message else []
        if self.viterbi:
            notes.append("Viterbi path")
        if self.show_ghosts:
            notes.append("true ghosts")
        if self.playing:
            notes.append(f"playing {self.fps:g}/s")
        elif self.record_name:
            notes.append(self.record_name)
        overlays: list = [] if obs.pacman is None else [Pacman(obs.pacman, int(d.facing[t]))]
        if self.show_ghosts and rec.truth is not None:
            overlays.append(TrueGhosts(rec.truth[t]))
        if self.viterbi:
            overlays.append(Paths(d.path_rows(t)))
        if self.numbers:
            overlays.append(MostLikely())
        return Frame(beliefs=d.beliefs(t, self.smoothed), readings=tuple(obs.reading_list()),
                     turn=t, score=int(d.scores[t]), title=title, note="  ".join(notes),
                     show_beliefs=self.show_beliefs, overlays=overlays)

    def draw(self) -> Any:
        """Draw the current frame (and the help on top); returns the Surface."""
        self.renderer.draw(self.screen, [self.frame()])
        if self.help:
            self._help_box("Replay keys")
        return self.screen


def render_replay(data: ReplayData, turn: int, smoothed: bool = False, viterbi: bool = False,
                  show_ghosts: bool = False, zoom: float = 1.0, numbers: bool = DEFAULTS.numbers,
                  palette: str = DEFAULTS.palette, belief_scale: str = DEFAULTS.belief_scale) -> Any:
    """Turn ``turn`` (clamped to the record) of a replay drawn on a new off-screen Surface."""
    window = ReplayWindow(data, zoom=zoom, show_ghosts=show_ghosts, palette=palette,
                          belief_scale=belief_scale)
    window.seek(turn)
    window.smoothed, window.viterbi, window.numbers = smoothed, viterbi, numbers
    return window.draw()


def export_replay(data: ReplayData, recording: Recording, smoothed: bool = False,
                  viterbi: bool = False, show_ghosts: bool = False, zoom: float = 1.0,
                  numbers: bool = DEFAULTS.numbers, palette: str = DEFAULTS.palette,
                  belief_scale: str = DEFAULTS.belief_scale) -> str:
    """Every turn of the record in ``recording``'s range as frames, off-screen; returns what
    was written."""
    window = ReplayWindow(data, zoom=zoom, show_ghosts=show_ghosts, palette=palette,
                          belief_scale=belief_scale)
    window.smoothed, window.viterbi, window.numbers = smoothed, viterbi, numbers
    window.recording = recording
    for t in range(data.turns):
        if recording.turns.past(t):
            break
        window.seek(t)
        window.capture(t)
    return window.finish_recording() or ""


def run_replay(data: ReplayData, fps: float = 8.0, zoom: float = 1.0, show_ghosts: bool = False,
               name: str = "", record_path: str = "game.json", palette: str = DEFAULTS.palette,
               belief_scale: str = DEFAULTS.belief_scale) -> int:
    """Open the replay window until the user quits; ``NoDisplayError`` without a display."""
    from ghostbusters.display.shell import run_loop

    size = ReplayWindow(data, zoom=zoom, palette=palette).size
    hint = (f"render a turn with `ghostbusters snapshot --replay {record_path} --turn T "
            "out.png` (add --smoothed / --viterbi), or every turn with `ghostbusters play "
            f"--replay {record_path} --record replay.gif`")
    return run_loop(lambda screen: ReplayWindow(data, screen, fps=fps, zoom=zoom,
                                                show_ghosts=show_ghosts, name=name,
                                                palette=palette, belief_scale=belief_scale),
                    size, hint)
