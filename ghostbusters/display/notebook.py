"""A game's board in a notebook: the current turn of a :class:`~ghostbusters.game.loop.GameSession`
as an image.

- :func:`frame` -- the session's current turn as an ``(H, W, 3)`` uint8 RGB array, drawn by
  the one frame renderer (:mod:`ghostbusters.display.render`), no window needed.
- :func:`show` -- the same as a Pillow image, which Jupyter displays inline (the ``anim``
  extra); ``ghostbusters.show(session)``.

These are functions of the display, not methods of the session: the game layer knows no
display (the layers of the README's Architecture section).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ghostbusters.display.frame import Frame
from ghostbusters.display.render import FrameSpec, render_frame
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.loop import GameSession


def frame(session: GameSession, show_ghosts: bool = False, zoom: float = 1.0,
          palette: str = "default") -> np.ndarray:
    """The session's current turn (Pacman, the readings, the hunter's beliefs; the true ghosts
    with ``show_ghosts``) as an ``(H, W, 3)`` uint8 image."""
    game = session.game
    evidence = game.evidence
    beliefs = np.asarray(session.hunter.inference.beliefs, dtype=np.float64)
    pane = Frame(beliefs=beliefs, pacman=evidence.pacman, readings=tuple(evidence.reading_list()),
                 turn=evidence.turn, score=game.score,
                 title=f"{getattr(session.hunter.inference, 'name', 'beliefs')}   seed {session.seed}",
                 ghosts=game.ghosts.copy() if show_ghosts else None, numbers="argmax")
    return render_frame(FrameSpec(game.board, pane, sensor=game.sensor,
                                  num_ghosts=game.num_ghosts, zoom=zoom, palette=palette))


def show(session: GameSession, **options: Any) -> Any:
    """:func:`frame` as a ``PIL.Image.Image`` (a notebook shows it inline)."""
    try:
        from PIL import Image
    except ImportError:
        raise GhostbustersError("showing a frame needs Pillow: pip install 'ghostbusters[anim]'"
                                ) from None
    return Image.fromarray(frame(session, **options))
