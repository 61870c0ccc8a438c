"""A game's board in a notebook: the current turn of a :class:`~ghostbusters.game.loop.GameSession`
as an image.

- :func:`frame` -- the session's current turn as an ``(H, W, 3)`` uint8 RGB array, drawn by
  the one frame renderer (:mod:`ghostbusters.display.render`), no window needed.
- :func:`show` -- the same as a Pillow image, which Jupyter displays inline (the ``anim``
  extra); ``ghostbusters.show(session)``.

Both take the window's options with the window's defaults
(:data:`~ghostbusters.display.defaults.DEFAULTS`): what ``ghostbusters play`` opens with is
what ``show(session)`` draws.

These are functions of the display, not methods of the session: the game layer knows no
display (the layers of docs/architecture.md).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ghostbusters.display.defaults import DEFAULTS
from ghostbusters.display.frame import Frame, MostLikely, Pacman, TrueGhosts
from ghostbusters.display.render import FrameSpec, render_frame
from ghostbusters.errors import GhostbustersError
from ghostbusters.game.loop import GameSession


def frame(session: GameSession, show_ghosts: bool = DEFAULTS.show_ghosts,
          zoom: float = DEFAULTS.zoom, palette: str = DEFAULTS.palette,
          belief_scale: str = DEFAULTS.belief_scale, numbers: bool = DEFAULTS.numbers) -> np.ndarray:
    """The session's current turn (Pacman, the readings, the hunter's beliefs) as an
    ``(H, W, 3)`` uint8 image.

    Parameters (defaults: the window's, :data:`~ghostbusters.display.defaults.DEFAULTS`)
    ----------
    show_ghosts : draw the true ghosts (the window's key G; default off).
    zoom : scale the cells (default 1: the board fitted to about 1280 x 760 pixels).
    palette : the ghosts' hues, ``"default"`` (Okabe-Ito, colour-blind safe) or ``"bright"``.
    belief_scale : ``"linear"`` (default: a cell's brightness is its belief over its ghost's
        peak) or ``"log"`` (a thousandth of the peak still shows; key L).
    numbers : each ghost's number on its most likely cell (default on; key N).
    """
    game = session.game
    evidence = game.evidence
    beliefs = np.asarray(session.hunter.inference.beliefs, dtype=np.float64)
    overlays: list = [] if evidence.pacman is None else [Pacman(evidence.pacman)]
    if show_ghosts:
        overlays.append(TrueGhosts(game.ghosts.copy()))
    if numbers:
        overlays.append(MostLikely())
    pane = Frame(beliefs=beliefs, readings=tuple(evidence.reading_list()),
                 turn=evidence.turn, score=game.score,
                 title=f"{getattr(session.hunter.inference, 'name', 'beliefs')}   seed {session.seed}",
                 overlays=overlays)
    return render_frame(FrameSpec(game.board, pane, sensor=game.sensor, num_ghosts=game.num_ghosts,
                                  zoom=zoom, palette=palette, belief_scale=belief_scale))


def show(session: GameSession, **options: Any) -> Any:
    """:func:`frame` as a ``PIL.Image.Image`` (a notebook shows it inline); ``options`` are
    :func:`frame`'s (``show_ghosts``, ``zoom``, ``palette``, ``belief_scale``, ``numbers``),
    each defaulting to the window's. An unknown option is a one-line error."""
    try:
        from PIL import Image
    except ImportError:
        raise GhostbustersError("showing a frame needs Pillow: pip install 'ghostbusters[anim]'"
                                ) from None
    known = ("show_ghosts", "zoom", "palette", "belief_scale", "numbers")
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise GhostbustersError(f"show(): unknown option {unknown[0]!r}; the options are "
                                f"{', '.join(known)}")
    return Image.fromarray(frame(session, **options))
