"""Shared test set-up: no test needs a display or a sound card."""

import os

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")


@pytest.fixture
def pygame_display():
    """pygame's display module, started on the dummy driver and shut after the test."""
    import pygame

    pygame.display.init()
    yield
    pygame.display.quit()
