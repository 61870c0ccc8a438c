"""The layers a board view draws, each owning its legend entries (MiniGrid's objects that
draw themselves).

- :mod:`~ghostbusters.display.layers.base` -- :class:`Layer` (``draw(surface, camera,
  frame)``, ``legend()``, ``depth``) and :class:`LegendEntry`.
- :mod:`~ghostbusters.display.layers.beliefs` -- :class:`BeliefLayer` (its legend: the
  strength scale), :class:`WallLayer`, :class:`OutlineLayer`.
- :mod:`~ghostbusters.display.layers.marks` -- :class:`ParticleLayer`, :class:`PathLayer`,
  :class:`ProbeLayer`, :class:`PercentLayer`, :class:`MarkerLayer`, :class:`AxesLayer`,
  :class:`ZoomLayer`.
- :mod:`~ghostbusters.display.layers.pieces` -- :class:`JailLayer`, :class:`GhostLayer`,
  :class:`PacmanLayer` and the shapes they draw.
- :data:`STACK` -- every layer, drawn bottom (lowest ``depth``) first; a layer draws nothing
  of a frame that carries nothing for it, so every view draws through the one stack.
- :data:`HUNT_LEGEND` -- the layers whose entries a hunt's legend shows, in order (each view
  names its own: ``LEGEND`` on its window class).
"""

from __future__ import annotations

from ghostbusters.display.layers.base import Layer, LegendEntry
from ghostbusters.display.layers.beliefs import BeliefLayer, OutlineLayer, WallLayer
from ghostbusters.display.layers.marks import (
    AxesLayer,
    MarkerLayer,
    ParticleLayer,
    PathLayer,
    PercentLayer,
    ProbeLayer,
    ZoomLayer,
)
from ghostbusters.display.layers.pieces import GhostLayer, JailLayer, PacmanLayer, jail_squares

__all__ = ["HUNT_LEGEND", "STACK", "AxesLayer", "BeliefLayer", "GhostLayer", "JailLayer", "Layer",
           "LegendEntry", "MarkerLayer", "OutlineLayer", "PacmanLayer", "ParticleLayer",
           "PathLayer", "PercentLayer", "ProbeLayer", "WallLayer", "ZoomLayer", "jail_squares"]

_LAYERS: tuple[type[Layer], ...] = (
    BeliefLayer, WallLayer, OutlineLayer, ParticleLayer, PathLayer, ProbeLayer, PercentLayer,
    AxesLayer, JailLayer, GhostLayer, PacmanLayer, MarkerLayer, ZoomLayer)
STACK: tuple[type[Layer], ...] = tuple(sorted(_LAYERS, key=lambda cls: cls.depth))

HUNT_LEGEND: tuple[type[Layer], ...] = (
    BeliefLayer, PacmanLayer, GhostLayer, MarkerLayer, OutlineLayer, ParticleLayer, JailLayer)
