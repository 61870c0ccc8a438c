"""The options of every particle filter, declared once: one frozen, validated object.

The map of this module
----------------------
- :class:`ParticleOptions` -- ``particles``, ``resampling``, ``ess``, ``init`` and
  ``proposal``, each field declared with its default and its check (:func:`option`); made
  once per filter from the values the spec parser read
  (:func:`ghostbusters.values.spec_value`, through :meth:`ghostbusters.registry.Registry.resolve`),
  checked in ``__post_init__``, and :meth:`~ParticleOptions.spec` gives the spec back.
- :func:`check_particles`, :func:`check_ess`, :func:`check_init`, :func:`check_resampling`,
  :func:`check_proposal` -- the checks, each a one-line
  :class:`~ghostbusters.errors.GhostbustersError` naming what was wanted.

The one-ghost filter (``particle``, ``particle-ghost``) and the joint filter (``joint``) take
these options and only these; each constructor lists them (the registry and ``--help`` read a
constructor's keywords) and hands them over to :class:`ParticleOptions` unchanged. The joint
filter's own default is its particle count (one particle covers every ghost).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ghostbusters.errors import GhostbustersError
from ghostbusters.inference.proposals import DEFAULT_PROPOSAL, PROPOSALS
from ghostbusters.inference.resampling import DEFAULT_SCHEME, Scheme, get_scheme
from ghostbusters.registry import format_spec

#: The most particles per ghost a filter takes (about 45 bytes of arrays each).
MAX_PARTICLES = 10_000_000

#: The initial particles (see :mod:`ghostbusters.inference.particle`, "The initial particles").
INITS = ("stratified", "uniform", "random")
DEFAULT_INIT = "stratified"


def check_particles(particles: Any) -> int:
    """``particles`` as a whole number ``1..MAX_PARTICLES``, or :class:`GhostbustersError`."""
    try:
        value = int(particles)
    except (TypeError, ValueError, OverflowError):  # OverflowError: inf
        value = None
    if value is None or value != particles or not 1 <= value <= MAX_PARTICLES:
        raise GhostbustersError(
            f"particles must be a whole number 1..{MAX_PARTICLES:,}, got {particles!r}"
        )
    return value


def check_ess(ess: Any) -> float | None:
    """``ess`` as a fraction in ``(0, 1]`` or ``None``, or :class:`GhostbustersError`."""
    if ess is None or (isinstance(ess, str) and ess.lower() in ("none", "always", "")):
        return None
    try:
        value = float(ess)
    except (TypeError, ValueError):
        value = float("nan")
    if not 0 < value <= 1:
        raise GhostbustersError(f"ess must be a fraction in (0, 1] or None, got {ess!r}")
    return value


def check_init(init: Any) -> str:
    """``init`` if it is one of :data:`INITS`, or :class:`GhostbustersError` naming them."""
    if init not in INITS:
        raise GhostbustersError(f"unknown init {init!r}; choose from {', '.join(INITS)}")
    return str(init)


def check_resampling(resampling: Any) -> str:
    """``resampling`` as the name of a registered scheme, or :class:`GhostbustersError`."""
    name = str(resampling)
    get_scheme(name)
    return name


def check_proposal(proposal: Any) -> str:
    """``proposal`` as the name of a registered proposal, or :class:`GhostbustersError`."""
    if not isinstance(proposal, str) or proposal not in PROPOSALS:
        raise GhostbustersError(f"unknown proposal {proposal!r}; choose from {PROPOSALS.choices()}")
    return PROPOSALS.canonical(proposal)


def option(default: Any, check: Callable[[Any], Any], help: str) -> Any:
    """A field of :class:`ParticleOptions`: its default, the check that reads a value given
    for it, and one line of help."""
    return field(default=default, metadata={"check": check, "help": help})


@dataclass(frozen=True)
class ParticleOptions:
    """The options of a particle filter, checked once (see the module docstring).

    Built from any values (the spec parser's numbers and words, or a caller's); each field
    holds its checked value afterwards, and ``scheme`` the resampling function.
    """

    particles: int = option(300, check_particles, "particles (per ghost, or joint particles)")
    resampling: str = option(DEFAULT_SCHEME, check_resampling, "the resampling scheme")
    ess: float | None = option(None, check_ess, "resample when the effective sample size falls "
                               "below ess * N (a fraction in (0, 1]); None: after every reading")
    init: str = option(DEFAULT_INIT, check_init, "the initial particles: stratified, uniform "
                       "or random")
    proposal: str = option(DEFAULT_PROPOSAL, check_proposal, "how particles move and are "
                           "weighted: a registered proposal")
    scheme: Scheme = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # In field order: the first bad option is the one reported.
        for f in dataclasses.fields(self):
            if f.init:
                object.__setattr__(self, f.name, f.metadata["check"](getattr(self, f.name)))
        object.__setattr__(self, "scheme", get_scheme(self.resampling))

    def spec(self, name: str) -> str:
        """``name:particles=N,...``: the particle count and every option not at its default
        (the registry's spec syntax; parsing it gives these options back)."""
        changed = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                   if f.init and (f.name == "particles" or getattr(self, f.name) != f.default)}
        return format_spec(name, changed)
