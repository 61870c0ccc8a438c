"""What a layer is: it draws its part of a frame and owns its legend entries.

- :class:`Layer` -- ``draw(surface, camera, frame)`` draws onto the board area (nothing when
  the frame carries nothing for it), ``legend()`` its entries (none on a board where they
  mean nothing), ``depth`` its place in the stack (lower is drawn first), ``fit(camera)``
  for what it keeps per cell size.
- :class:`LegendEntry` -- an icon in a line-high square, then its label; :meth:`~LegendEntry.width`
  is what the status bar flows into rows.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ghostbusters.board import Board
from ghostbusters.display import colours as pal
from ghostbusters.display.camera import Camera
from ghostbusters.display.frame import Frame
from ghostbusters.display.style import Style


class LegendEntry:
    """``icon(target, box, line)`` draws the entry's icon in ``box``; ``label`` follows it."""

    def __init__(self, label: str, icon: Callable[[Any, Any, int], None]) -> None:
        self.label = label
        self.icon = icon

    def width(self, style: Style, camera: Camera) -> int:
        text = style.text(self.label, pal.DIM_TEXT, small=True)
        return style.line + 4 + (text.get_width() if text is not None else 0)

    def draw(self, target: Any, x: int, y: int, style: Style, camera: Camera) -> None:
        line = style.line
        self.icon(target, style.pg.Rect(x, y, line - 2, line - 2), line)
        text = style.text(self.label, pal.DIM_TEXT, small=True)
        if text is not None:
            target.blit(text, (x + line + 4, y + (line - text.get_height()) // 2))


class Layer:
    """One layer of a view's stack over ``board``, drawing with ``style`` (the view's hues and
    fonts) for ``num_ghosts`` ghosts."""

    #: Lower layers are drawn first.
    depth = 0

    def __init__(self, board: Board, style: Style, num_ghosts: int) -> None:
        self.pg = style.pg
        self.board = board
        self.style = style
        self.num_ghosts = num_ghosts

    def fit(self, camera: Camera) -> None:
        """The camera's cell size changed (a layer that keeps something per size remakes it)."""

    def draw(self, surface: Any, camera: Camera, frame: Frame) -> None:
        raise NotImplementedError

    def legend(self) -> tuple[LegendEntry, ...]:
        return ()
