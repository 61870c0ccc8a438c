"""Bust mode's window: the rules are :class:`ghostbusters.game.bust.BustGame`.

- :class:`BustWindow`, :func:`run_bust` -- the pygame front end: clicks probe or bust, keys
  as in :data:`BUST_HELP`; the cells show the module's beliefs as colours and percentages.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ghostbusters.display import colours as pal
from ghostbusters.display.board_view import BoardView, Frame, default_cell_size
from ghostbusters.display.window_base import BoardWindow
from ghostbusters.game.bust import READING_COST, WRONG_BUST_COST, BustGame

__all__ = ["BUST_HELP", "READING_COST", "WRONG_BUST_COST", "BustGame", "BustWindow", "run_bust"]


BUST_HELP = (
    "click a cell       take a reading there (1 point; time passes)",
    "B / Space, click   bust that cell (a miss costs 10)",
    "T / Enter          let time pass without a reading",
    "G                  show / hide the ghosts",
    "R                  new game (next seed)",
    "H                  this help     Q / Esc  quit",
)


class BustWindow(BoardWindow):
    """Bust mode in a window (or on any Surface): clicks probe or bust, keys as in the help."""

    def __init__(self, make_game: Any, seed: int, zoom: float = 1.0, show_ghosts: bool = False,
                 title: str = "exact", screen: Any = None, record: Path | None = None) -> None:
        super().__init__()
        self.make_game = make_game
        self.title = title
        self.show_ghosts = show_ghosts
        self.record = record
        self.armed = False
        self.game: BustGame = make_game(seed)
        board = self.game.board
        self.cell = max(28, default_cell_size(board, 1, zoom))  # room for the percentages
        self.view = BoardView(board, self.cell, len(self.game.ghost_models), self.game.sensor)
        self.screen = self._own_screen(screen)
        self._frames = 0

    def handle(self, event: Any) -> None:
        """A left click probes or busts; other events as in every window."""
        if event.type == self.pg.MOUSEBUTTONDOWN and event.button == 1:
            self.click(self.view.cell_at(event.pos))
        else:
            super().handle(event)

    def resize(self, width: int, height: int) -> None:
        """Bust mode keeps its cell size in a resized window (the board stays at the top left)."""

    def on_key(self, name: str, char: str) -> None:
        if name in ("b", "space"):
            self.armed = not self.armed and not self.game.over
        elif name in ("t", "return", "enter") and not self.game.over:
            self.game.wait()
            self._record()
        elif name == "g":
            self.show_ghosts = not self.show_ghosts
        elif name == "r":
            self.game = self.make_game((self.game.seed or 0) + 1)
            self.armed = False

    def click(self, cell: int) -> None:
        if cell < 0 or self.game.over:
            return
        if self.armed:
            self.game.bust(cell)
            self.armed = False
        else:
            self.game.probe(cell)
        self._record()

    def frame(self) -> Frame:
        g = self.game
        marks = {}
        labels = g.sensor.labels or ()
        for cell, readings in g.probes:
            seen = [r for r in readings if r is not None]
            if seen and labels:  # the reddest reading: the nearest ghost
                marks[cell] = pal.READING_COLOURS.get(labels[min(seen)], pal.TEXT)
        note = "BUST: click a cell" if self.armed else f"readings {g.readings_taken}"
        if g.wrong_busts:
            note += f"  misses {g.wrong_busts}"
        return Frame(beliefs=g.beliefs, pacman=None, readings=g.readings, turn=g.turn,
                     score=g.score, title=f"bust mode  {self.title}  seed {g.seed}", note=note,
                     ghosts=g.ghosts if (self.show_ghosts or g.over) else None,
                     numbers="all", marks=marks)

    def draw(self) -> Any:
        self.screen.fill(pal.BACKGROUND)
        self.view.draw(self.screen, self.frame())
        g = self.game
        if g.over:
            self._box([("BUSTED!", pal.BANNER_WON),
                       (f"score {g.score}: {g.readings_taken} readings, {g.wrong_busts} misses",
                        pal.TEXT), ("R: play again    Q: quit", pal.DIM_TEXT)])
        elif self.help:
            self._help_box("Bust mode", BUST_HELP, border=None)
        return self.screen

    def _record(self) -> None:
        if self.record is None:
            return
        self._frames += 1
        self._save_frame(self.record / f"bust{self.game.seed}_{self._frames:04d}.png")


def run_bust(window: BustWindow) -> int:
    """The interactive loop of bust mode on the display (:class:`NoDisplayError` without one)."""
    from ghostbusters.display.window import open_screen

    pg = window.pg
    window.screen = open_screen(
        window.view.size,
        hint="bust mode is played with the mouse, so it needs one; for a headless hunt use "
             "`ghostbusters run --text` or `ghostbusters play --record DIR --agent greedy`",
    )
    try:
        clock = pg.time.Clock()
        while window.process_events():
            window.draw()
            pg.display.flip()
            clock.tick(30)
    finally:
        pg.display.quit()
    return 0
