"""pygame, imported on first use (the rest of the package imports without it).

- :func:`load_pygame` -- the ``pygame`` module, or a one-line ``GhostbustersError`` naming
  the package if it is missing.
"""

from __future__ import annotations

import os
import sys
from typing import Any

from ghostbusters.errors import GhostbustersError


def load_pygame() -> Any:
    """The ``pygame`` module; ``GhostbustersError`` naming the package if it is missing."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    if "pygame" in sys.modules:
        return sys.modules["pygame"]
    # pygame.pkgdata imports setuptools' pkg_resources when it can: 0.1-0.2 s of every
    # window's start, and a DeprecationWarning. Without it pkgdata reads the same files from
    # pygame's folder, so it is hidden while pygame loads (and only then).
    hidden = "pkg_resources" not in sys.modules
    if hidden:
        sys.modules["pkg_resources"] = None  # type: ignore[assignment]
    try:
        import pygame
    except ImportError:
        raise GhostbustersError(
            "the pygame display needs the pygame package: pip install pygame "
            "(or use `ghostbusters run --text`)"
        ) from None
    finally:
        if hidden and sys.modules.get("pkg_resources", 0) is None:
            del sys.modules["pkg_resources"]
    return pygame
