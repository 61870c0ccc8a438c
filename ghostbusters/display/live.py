"""Live teaching controls: sensor noise, the ghosts' p and the particle count, changed mid-game.

- :class:`Tuning` -- the three settings of a game (from its sensor, ghost models and the
  inference specs), one step up or down (:meth:`Tuning.step`), and the models they make
  (rebuilt through :func:`~ghostbusters.models.ghosts.make_ghost_model` /
  :func:`~ghostbusters.models.sensors.make_sensor`: one model, two uses, never a copy).
- :func:`with_particles` -- an inference spec with its particle count replaced.
- :func:`takes_particles` -- whether a spec's module has a particle count.
- :func:`install_models` -- hand new ghost models and sensor to a running game.

Keys (the play view's table): ``[`` / ``]`` sensor noise (its ``width``) down / up, ``{`` /
``}`` particles halved / doubled, ``<`` / ``>`` the ghosts' ``p`` down / up by 0.1.

From the change on, the world samples from the new models; every inference module is rebuilt
with the new models and count and re-run on the game's readings so far (its own seeded stream
per change), so the panes show what that module believes now, and a game with the same seed
and the same changes at the same turns is the same game.
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ghostbusters.game.rules import Game
from ghostbusters.inference.particle import check_particles
from ghostbusters.inference.spec import ModuleSpec
from ghostbusters.models.ghosts import GhostModel, make_ghost_model
from ghostbusters.models.sensors import Sensor, make_sensor
from ghostbusters.registry import format_spec

MIN_WIDTH, MAX_WIDTH = 0, 15
MIN_PARTICLES, MAX_PARTICLES = 10, 1_000_000
P_STEP = 0.1


def takes_particles(spec: str) -> bool:
    """True if ``spec``'s module class has a ``particles`` parameter."""
    cls = ModuleSpec.parse(spec).cls
    try:
        return "particles" in inspect.signature(cls).parameters
    except (TypeError, ValueError):
        return False


def with_particles(spec: str, count: int) -> str:
    """``spec`` with ``particles=count`` (a bare number or ``particles=``/``n=`` replaced)."""
    head, _, rest = spec.partition(":")
    items = [s for s in rest.split(",") if s.strip()]
    keep = [s for s in items if not (s.strip().isdigit()
                                     or s.split("=")[0].strip() in ("particles", "n"))]
    return f"{head}:" + ",".join([f"particles={count}", *keep])


def particles_of_spec(spec: str, default: int | None = None) -> int | None:
    """The particle count ``spec`` makes (its own, else ``default``, else the class's)."""
    if not takes_particles(spec):
        return None
    parsed = ModuleSpec.parse(spec)
    cls, options = parsed.cls, parsed.options
    value = options.get("particles", options.get("n", default))
    if value is None:
        value = inspect.signature(cls).parameters["particles"].default
    return check_particles(value)  # the filter's own check: refused as `run` refuses it


@dataclass(frozen=True)
class Tuning:
    """The live settings; ``None`` where the game has no such setting."""

    width: int | None
    p: float | None
    particles: int | None  # the first particle filter's count; the others keep their ratio
    changes: int = 0  # how many changes so far (keys each rebuilt module's random stream)
    base: int | None = None  # the first particle filter's count at the start
    default: int | None = None  # ``--particles``, for specs that do not say

    @classmethod
    def of(cls, sensor: Sensor, ghost_models: Sequence[GhostModel], specs: Sequence[str],
           particles: int | None = None) -> Tuning:
        width = sensor.params().get("width")
        ps = [m.params()["p"] for m in ghost_models if "p" in m.params()]
        counts = [c for c in (particles_of_spec(s, particles) for s in specs) if c is not None]
        count = counts[0] if counts else None
        return cls(None if width is None else int(width), float(ps[0]) if ps else None, count,
                   base=count, default=particles)

    def step(self, what: str, up: bool) -> Tuning | None:
        """One step of ``what`` (``"width"``, ``"p"``, ``"particles"``); ``None`` if the game has
        no such setting or it is at its limit."""
        if what == "width" and self.width is not None:
            value = int(np.clip(self.width + (1 if up else -1), MIN_WIDTH, MAX_WIDTH))
            new = replace(self, width=value) if value != self.width else None
        elif what == "p" and self.p is not None:
            p = round(float(np.clip(self.p + (P_STEP if up else -P_STEP), 0.0, 1.0)), 2)
            new = replace(self, p=p) if p != self.p else None
        elif what == "particles" and self.particles is not None:
            value = int(np.clip(self.particles * 2 if up else self.particles // 2,
                                MIN_PARTICLES, MAX_PARTICLES))
            new = replace(self, particles=value) if value != self.particles else None
        else:
            return None
        return None if new is None else replace(new, changes=self.changes + 1)

    def sensor(self, sensor: Sensor) -> Sensor:
        if self.width is None:
            return sensor
        return make_sensor(format_spec(sensor.name, {**sensor.params(), "width": self.width}))

    def ghost_models(self, models: Sequence[GhostModel]) -> list[GhostModel]:
        """The models with ``p`` replaced (models without a ``p`` stay as they are); ghosts that
        shared a model share the new one."""
        made: dict[int, GhostModel] = {}
        out = []
        for m in models:
            if id(m) not in made:
                params = m.params()
                made[id(m)] = make_ghost_model(format_spec(m.name, {**params, "p": self.p})) \
                    if "p" in params and self.p is not None else m
            out.append(made[id(m)])
        return out

    def specs(self, specs: Sequence[str]) -> list[str]:
        """``specs`` (the game's first ones) with every particle count scaled as the first's
        has been, so panes of 300 and 25 particles stay 8 times apart in a comparison."""
        if self.particles is None or not self.base:
            return list(specs)
        out = []
        for s in specs:
            count = particles_of_spec(s, self.default)
            if count is None:
                out.append(s)
            else:
                scaled = int(np.clip(round(count * self.particles / self.base), 1, MAX_PARTICLES))
                out.append(with_particles(s, scaled))
        return out

    def describe(self, sensor_name: str) -> str:
        parts = []
        if self.width is not None:
            parts.append(f"{sensor_name} width {self.width}")
        if self.p is not None:
            parts.append(f"ghosts' p {self.p:g}")
        if self.particles is not None:
            parts.append(f"particles {self.particles:,}")
        return "   ".join(parts)

    def as_meta(self, turn: int) -> dict[str, object]:
        return {"turn": int(turn), "sensor_width": self.width, "ghost_p": self.p,
                "particles": self.particles}


def install_models(game: Game, ghost_models: Sequence[GhostModel], sensor: Sensor) -> None:
    """From now on ``game`` moves its ghosts by ``ghost_models`` and reads by ``sensor``."""
    game.change_world(replace(game.world, ghost_models=tuple(ghost_models), sensor=sensor))
