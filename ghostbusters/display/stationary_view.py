"""A ghost model's stationary distribution on the pygame board (``play --stationary``).

- :class:`StationaryWindow` -- the board coloured by the distribution (as one ghost's belief),
  the chain's status in the title and its one-line explanation, wrapped, in the status bar.
  Keys: N the most likely cell, H help, Q/Esc quit; the window can be resized.
- :func:`render_stationary` -- the same on a new off-screen Surface (snapshots, tests).
- :func:`run_stationary` -- the window's interactive loop.

The distribution comes from :func:`~ghostbusters.analysis.stationary.stationary_distribution`,
which refuses context-dependent models (``dispersing``) with a one-line error.
"""

from __future__ import annotations

import textwrap
from typing import Any

from ghostbusters.analysis.stationary import Stationary, stationary_distribution
from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.display.camera import fit_scale
from ghostbusters.display.defaults import DEFAULTS
from ghostbusters.display.frame import Frame, Message, MostLikely
from ghostbusters.display.layers import BeliefLayer, MarkerLayer
from ghostbusters.display.render import Renderer
from ghostbusters.display.shell import register_view
from ghostbusters.display.window_base import COMMON_KEYS, BoardWindow, Key
from ghostbusters.models.ghosts import GhostModel

#: The stationary view's keyboard (help is generated from it).
STATIONARY_KEYS: tuple[Key, ...] = (
    Key(("n",), "N", "the most likely cell", "toggle_numbers"),
    *COMMON_KEYS,
)


@register_view
class StationaryWindow(BoardWindow):
    """The stationary distribution of ``model`` on ``board``, drawn on ``screen`` (or off-screen).

    Raises :class:`~ghostbusters.errors.GhostbustersError` for a model with no one-ghost chain.
    """

    name = "stationary"
    KEYS = STATIONARY_KEYS
    #: The layers its legend explains, in order.
    LEGEND = (BeliefLayer, MarkerLayer)

    def __init__(self, board: Board, model: GhostModel, screen: Any = None,
                 zoom: float = 1.0, result: Stationary | None = None,
                 palette: str = DEFAULTS.palette, belief_scale: str = DEFAULTS.belief_scale) -> None:
        super().__init__(screen)
        self.palette = palette
        self.belief_scale = belief_scale
        self.board = board
        self.model = model
        self.result: Stationary = result if result is not None else \
            stationary_distribution(model, board)
        self.numbers = DEFAULTS.numbers
        self.cell = fit_scale(board, 1, zoom)
        self._make_views(self.cell)
        self.screen = self._own_screen(screen)

    def _make_views(self, cell: float) -> None:
        self.renderer = Renderer(self.board, cell, 1, palette=self.palette,
                                 viewport=self.pane_viewport(),
                                 legend=self.LEGEND, belief_scale=self.belief_scale)
        self.view = self.renderer.views[0]

    def frame(self) -> Frame:
        r = self.result
        note = r.status + ("" if r.converged else " (not converged)")
        overlays: list = [Message(tuple(self._message_lines()))]
        if self.numbers:
            overlays.append(MostLikely())
        return Frame(beliefs=r.vector[None, :], title=f"stationary: {self.model.spec()} ghost",
                     note=note, overlays=overlays)

    def toggle_numbers(self, name: str, char: str) -> None:
        self.numbers = not self.numbers

    def draw(self) -> Any:
        """The board and its status bar (the explanation in place of the turn and readings)."""
        screen, view = self.screen, self.view
        if view.size[0] > screen.get_width() or view.size[1] > screen.get_height():
            screen.fill(pal.BACKGROUND)
            return screen
        self.renderer.draw(screen, [self.frame()])
        if self.help:
            self._help_box("Stationary view keys")
        return screen

    def _message_lines(self) -> list[str]:
        font = self.view.small
        if font is None:
            return []
        width = self.view.board_size[0] - 12
        chars = max(20, int(width / max(1, font.size("m")[0] * 0.8)))
        lines = textwrap.wrap(self.result.message, chars)
        # Shorten until two lines fit (the font is proportional; the guess above may be long).
        while chars > 20 and any(font.size(s)[0] > width for s in lines[:2]):
            chars -= 4
            lines = textwrap.wrap(self.result.message, chars)
        if len(lines) > 2:
            lines = [lines[0], textwrap.shorten(" ".join(lines[1:]), chars, placeholder=" ...")]
        return lines


def render_stationary(board: Board, model: GhostModel, zoom: float = 1.0,
                      numbers: bool = DEFAULTS.numbers,
                      belief_scale: str = DEFAULTS.belief_scale) -> Any:
    """The stationary distribution drawn on a new off-screen Surface."""
    window = StationaryWindow(board, model, zoom=zoom, belief_scale=belief_scale)
    window.numbers = numbers
    return window.draw()


def run_stationary(board: Board, model: GhostModel, zoom: float = 1.0,
                   hint: str | None = None, belief_scale: str = DEFAULTS.belief_scale) -> int:
    """Open the window until the user quits; ``GhostbustersError`` for a dispersing model or
    no display (checked in that order; ``hint`` says what to do without a display)."""
    from ghostbusters.display.shell import run_loop

    result = stationary_distribution(model, board)  # refuse a model without a chain first
    size = StationaryWindow(board, model, zoom=zoom, result=result).size
    return run_loop(lambda screen: StationaryWindow(board, model, screen, zoom, result,
                                                    belief_scale=belief_scale), size, hint)
