"""The default ghost hues stay apart under simulated colour-vision deficiency.

Deuteranopia and protanopia are simulated with Machado, Oliveira & Fernandes (2009)'s
matrices at severity 1.0, applied to linear sRGB; the distance is CIE76 Delta E in CIELAB
(D65), all in numpy. Every pair of the default palette's eight hues must stay at least
:data:`MIN_DELTA_E` apart under each (and with normal vision): the old bright palette's cyan and
pink fall to 9.3 under deuteranopia, which this test rejects.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ghostbusters.display import colours as pal

#: The least CIE76 Delta E between two ghosts' hues (about 2.3 is a just noticeable
#: difference; 15 is a clearly different colour at a glance on a projector).
MIN_DELTA_E = 15.0

MACHADO_2009 = {
    "normal": np.eye(3),
    "protanopia": np.array([[0.152286, 1.052583, -0.204868],
                            [0.114503, 0.786281, 0.099216],
                            [-0.003882, -0.048116, 1.051998]]),
    "deuteranopia": np.array([[0.367322, 0.860646, -0.227968],
                              [0.280085, 0.672501, 0.047413],
                              [-0.011820, 0.042940, 0.968881]]),
}
SRGB_TO_XYZ = np.array([[0.4124564, 0.3575761, 0.1804375],
                        [0.2126729, 0.7151522, 0.0721750],
                        [0.0193339, 0.1191920, 0.9503041]])
D65 = np.array([0.95047, 1.0, 1.08883])


def linear(rgb: np.ndarray) -> np.ndarray:
    c = np.asarray(rgb, dtype=np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def lab(linear_rgb: np.ndarray) -> np.ndarray:
    xyz = linear_rgb @ SRGB_TO_XYZ.T / D65
    d = 6 / 29
    f = np.where(xyz > d ** 3, np.cbrt(xyz), xyz / (3 * d * d) + 4 / 29)
    return np.stack([116 * f[:, 1] - 16, 500 * (f[:, 0] - f[:, 1]), 200 * (f[:, 1] - f[:, 2])],
                    axis=1)


def seen(hues, vision: str) -> np.ndarray:
    """The CIELAB colours of ``hues`` as seen with ``vision``."""
    return lab(np.clip(linear(np.array(hues)) @ MACHADO_2009[vision].T, 0.0, 1.0))


def closest_pair(hues, vision: str) -> tuple[float, int, int]:
    colours = seen(hues, vision)
    return min((float(np.linalg.norm(colours[i] - colours[j])), i, j)
               for i, j in itertools.combinations(range(len(hues)), 2))


def test_the_colour_science_matches_known_values():
    white = seen([(255, 255, 255)], "normal")[0]
    assert white == pytest.approx([100.0, 0.0, 0.0], abs=0.01)
    red = seen([(255, 0, 0)], "normal")[0]
    assert red == pytest.approx([53.24, 80.09, 67.20], abs=0.05)  # sRGB red in CIELAB
    # Protanopia and deuteranopia keep grey grey (each matrix's rows sum to 1).
    grey = seen([(128, 128, 128)], "normal")[0]
    for vision in ("protanopia", "deuteranopia"):
        assert seen([(128, 128, 128)], vision)[0] == pytest.approx(grey, abs=0.01)


@pytest.mark.parametrize("vision", ("normal", "protanopia", "deuteranopia"))
def test_every_pair_of_default_ghost_hues_stays_apart(vision):
    distance, i, j = closest_pair(pal.hues_of("default"), vision)
    assert distance >= MIN_DELTA_E, (vision, i, j, distance)


def test_the_bright_palette_fails_it_which_is_why_it_is_not_the_default():
    distance, i, j = closest_pair(pal.hues_of("bright"), "deuteranopia")
    assert distance < MIN_DELTA_E and {i, j} == {1, 3}  # cyan and pink
    assert pal.hues_of("default") == pal.OKABE_ITO
