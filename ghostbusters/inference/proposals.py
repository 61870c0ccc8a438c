"""Proposals: how a particle filter moves its particles and weighs them, as strategies.

The map of this module
----------------------
- :class:`ParticleLayout` -- what a proposal asks of the particles it moves, and what both
  layouts share (the options, the resampling rule, :attr:`~ParticleLayout.beliefs` as the
  proposal's histogram normalised, :meth:`~ParticleLayout.spec`). The one-ghost
  filter (:class:`~ghostbusters.inference.particle.ParticleFilter`, ``(G, N)`` particles, one
  *block* per ghost row) and the joint filter
  (:class:`~ghostbusters.inference.joint.JointParticleFilter`, ``(N, G)``, one block of every
  particle) implement it. A layout owns the arithmetic of its particles -- how they are
  indexed, how weights are kept (linear per row, or log weights), how captures are pinned --
  in a handful of steps; a proposal only decides which steps run when, and keeps any state of
  its own.
- :class:`Proposal` -- the strategy: :meth:`~Proposal.elapse`, :meth:`~Proposal.observe` and
  :meth:`~Proposal.histogram` (what :attr:`beliefs` normalises). A filter makes a fresh one
  per game (``initialize``).
- :data:`PROPOSALS` and :data:`DEFAULT_PROPOSAL` -- the registry by name: a new proposal is
  one class that subclasses :class:`Proposal`, registered where it is defined
  (``@PROPOSALS.add``) or by another package under the entry-point group
  ``ghostbusters.proposals``; the ``proposal=`` option of every particle filter reads it
  (:mod:`ghostbusters.inference.options`), so both layouts take it at once.
- :class:`Bootstrap` -- move by the ghost model, weigh by the readings (the default).
- :class:`Optimal` -- the fully adapted filter: the move waits for the next reading.

Why the optimal proposal defers its move
----------------------------------------
The fully adapted proposal draws each particle's move in proportion to
``P(k | particle) P(reading | succ_k)``: it needs the reading, which comes after the move. Its
elapse therefore only keeps what the move needs (the layout's :meth:`ParticleLayout.moves`);
its observe weighs each particle by the predictive likelihood ``sum_k P(k | particle)
P(reading | succ_k)``, resamples, then draws the moves. The deferred move is this strategy's
state, not the filter's: while it waits, the histogram is the particles pushed through the
model (a prediction); a second elapse in a row first makes it by the model alone; an observe
with no move waiting (turn 0, observe-only calls) is the bootstrap reweighting, or, at the
very first reading, the layout's exact draw from the posterior where it has one.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ghostbusters.evidence import Evidence
from ghostbusters.inference.resampling import Scheme, effective_sample_size
from ghostbusters.registry import Registry

if TYPE_CHECKING:  # options.py reads this module's registry
    from ghostbusters.inference.options import ParticleOptions


class ParticleLayout(ABC):
    """The steps a proposal composes (see the module docstring), and what both layouts share.

    ``block`` is a ghost's row in the one-ghost layout and ``0`` (every particle) in the joint
    one. A layout calls :meth:`start` in its ``initialize`` and keeps ``captured`` (a bool per
    ghost).
    """

    name: str
    captured: np.ndarray

    def __init__(self, options: ParticleOptions) -> None:
        self.options = options
        self.resamples = 0

    @property
    def num_particles(self) -> int:
        return self.options.particles

    def spec(self) -> str:
        """The spec that makes this filter (:meth:`ParticleOptions.spec`)."""
        return self.options.spec(self.name)

    def start(self) -> None:
        """A new game: a fresh proposal (no state of the last game's), no beliefs yet."""
        self.resamples = 0
        self._proposal: Proposal = PROPOSALS.get(self.options.proposal)()
        self._scheme: Scheme = self.options.scheme
        self._beliefs: np.ndarray | None = None

    def _should_resample(self, weights: np.ndarray) -> bool:
        ess = self.options.ess
        return ess is None or effective_sample_size(weights) < ess * self.num_particles

    @property
    def beliefs(self) -> np.ndarray:
        """(G, n) each ghost's belief: the proposal's histogram, normalised (zero rows for
        captured ghosts), read-only, computed once per step."""
        if self._beliefs is None:
            out = self._proposal.histogram(self)
            out[self.captured] = 0.0
            total = out.sum(axis=1, keepdims=True)
            np.divide(out, total, out=out, where=total > 0)
            out.flags.writeable = False
            self._beliefs = out
        return self._beliefs

    @abstractmethod
    def condition(self, block: int, evidence: Evidence) -> bool:
        """Before a move: weight 0 for particles the evidence rules out; False when that left
        none, and they were started again (nothing to move)."""

    @abstractmethod
    def move(self, block: int, evidence: Evidence) -> None:
        """Move the block's particles by the ghost model."""

    @abstractmethod
    def moves(self, block: int, evidence: Evidence) -> Any:
        """What a move made later needs of the particles as they start to move (the
        layout's own; the proposal keeps it)."""

    @abstractmethod
    def make(self, block: int, moves: Any) -> None:
        """Make a deferred move by the ghost model alone (a second elapse in a row)."""

    @abstractmethod
    def reweight(self, block: int, evidence: Evidence) -> None:
        """Weigh by ``P(evidence | particle)`` and resample when due (or start again)."""

    @abstractmethod
    def adapt(self, block: int, moves: Any, evidence: Evidence) -> None:
        """The fully adapted step of a deferred move: weigh by the predictive likelihood,
        resample when due, then draw each move in proportion to ``P(k) P(evidence | succ_k)``."""

    @abstractmethod
    def first(self, evidence: Evidence) -> bool:
        """The first reading's exact posterior drawn directly, if the layout can (True)."""

    @abstractmethod
    def histogram(self) -> np.ndarray:
        """(G, n) the particles' weighted histogram (a new array)."""

    @abstractmethod
    def predicted(self, moves: dict[int, Any]) -> np.ndarray:
        """(G, n) the weighted histogram after the deferred ``moves`` (a new array)."""


class Proposal(ABC):
    """How particles move and are weighted (see the module docstring).

    ``blocks`` lists the blocks still to track (the living ghosts' rows, or ``(0,)``).
    """

    #: The registry name (the ``proposal=`` option).
    name: ClassVar[str]
    #: The layout may fuse :meth:`ParticleLayout.reweight` with systematic resampling into
    #: compiled passes (only where reweighting is every step's work).
    fuses: ClassVar[bool] = False

    @abstractmethod
    def elapse(self, layout: ParticleLayout, blocks: Sequence[int], evidence: Evidence) -> None:
        """The ghosts moved."""

    @abstractmethod
    def observe(self, layout: ParticleLayout, blocks: Sequence[int], evidence: Evidence) -> None:
        """This turn's reading."""

    def histogram(self, layout: ParticleLayout) -> np.ndarray:
        """(G, n) what the filter's beliefs normalise."""
        return layout.histogram()


#: The proposals by name (entry-point group ``ghostbusters.proposals``).
PROPOSALS = Registry("proposal", "ghostbusters.proposals", base=Proposal)
DEFAULT_PROPOSAL = "bootstrap"


@PROPOSALS.add
class Bootstrap(Proposal):
    """Move by the ghost model, weigh by the readings."""

    name = "bootstrap"
    fuses = True

    def elapse(self, layout: ParticleLayout, blocks: Sequence[int], evidence: Evidence) -> None:
        for block in blocks:
            if layout.condition(block, evidence):
                layout.move(block, evidence)

    def observe(self, layout: ParticleLayout, blocks: Sequence[int], evidence: Evidence) -> None:
        for block in blocks:
            layout.reweight(block, evidence)


@PROPOSALS.add
class Optimal(Proposal):
    """The fully adapted proposal: each move drawn given the next reading."""

    name = "optimal"

    def __init__(self) -> None:
        self._pending: dict[int, Any] | None = None  # the deferred move of each block
        self._fresh = True  # no step yet: the particles are the prior

    def elapse(self, layout: ParticleLayout, blocks: Sequence[int], evidence: Evidence) -> None:
        pending, self._pending = self._pending, None
        self._fresh = False
        for block in blocks:
            if pending is not None:  # two elapses in a row: make the deferred move first
                layout.make(block, pending.get(block))
            layout.condition(block, evidence)
        if blocks:
            self._pending = {block: layout.moves(block, evidence) for block in blocks}

    def observe(self, layout: ParticleLayout, blocks: Sequence[int], evidence: Evidence) -> None:
        pending, self._pending = self._pending, None
        if pending is not None:
            for block in blocks:
                layout.adapt(block, pending.get(block), evidence)
            return
        fresh, self._fresh = self._fresh, False
        if fresh and layout.first(evidence):
            return
        for block in blocks:
            layout.reweight(block, evidence)

    def histogram(self, layout: ParticleLayout) -> np.ndarray:
        return layout.histogram() if self._pending is None else layout.predicted(self._pending)
