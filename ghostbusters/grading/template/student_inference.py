"""Your inference modules for ``ghostbusters grade student_inference.py``.

Fill in the methods marked ``raise NotImplementedError``. The grader imports this file in a
separate process and tests three classes, by these names:

=======================  ===================  =========================================
class                    interface            questions
=======================  ===================  =========================================
``ExactInference``       ``GhostInference``   q1 observe, q2 elapse, q3 full game
``ParticleFilter``       ``GhostInference``   q4 initialise, q5 observe, q6 elapse, q7 full
``JointParticleFilter``  ``InferenceModule``  q8 observe, q9 elapse (all ghosts at once)
=======================  ===================  =========================================

The protocol: ``initialize`` once, then ``observe`` the first evidence; after that, every
turn, ``elapse(evidence)`` (the ghosts moved; Pacman is already on his new cell) then
``observe(evidence)``. Observe-only tests call ``observe`` several times in a row (the ghosts
stand still); elapse-only tests call only ``elapse``. Use the models and the evidence you are
given, never your own copy of the rules:

- ``evidence.likelihood`` -- (n,) ``P(this turn's evidence | ghost cell)``: the sensor's
  likelihood of the ghost's reading, already 0 on the cells the rules rule out (Pacman's
  cell: a ghost there would have been captured). ``evidence.reading`` is the reading itself,
  ``evidence.pacman`` Pacman's cell, ``evidence.likelihood_at(cells)`` the same numbers for
  an array of cells (particles), ``evidence.uniform()`` the reset belief.
- ``evidence.ruled_out_before`` -- the cells the ghost cannot have been on before it moved
  (Pacman's new cell: he would have caught it there).
- ``self.ghost_model.table(self.board)`` -- the transition table: ``.elapse(belief)`` is one
  step of the forward algorithm, ``.probs[i]`` the five move probabilities (Stop, N, S, E, W)
  from cell ``i`` and ``.succ[i]`` the cells they lead to. ``self.ghost_model.sample(board,
  cells, rng)`` moves many particles at once; ``move_probs(board, cells, pacman, others)``
  gives probabilities that depend on the other ghosts (the ``dispersing`` model).
- Cells are flat indices ``0..n-1`` (``self.board.n``); ``self.board.cell(i)`` is ``(x, y)``.

Rules the tests check: a belief is a float array of shape ``(n,)`` that sums to 1, with no
NaN or negative entry. ``elapse`` gives the ``evidence.ruled_out_before`` cells probability 0
*before* moving the belief. If the evidence is impossible (every cell gets probability 0),
reset the belief to ``evidence.uniform()`` (uniform over every cell except Pacman's). All
randomness comes from ``self.rng``.
"""

from __future__ import annotations

import numpy as np

from ghostbusters.evidence import Evidence, GhostEvidence
from ghostbusters.inference.base import GhostInference, InferenceModule


class ExactInference(GhostInference):
    """The forward algorithm for one ghost (q1-q3)."""

    def initialize(self, world, ghost, rng) -> None:
        """Start from the uniform belief over the board's ``n`` cells (``self.board.n``)."""
        super().initialize(world, ghost, rng)
        raise NotImplementedError("ExactInference.initialize: set up the uniform belief")

    def observe(self, evidence: GhostEvidence) -> None:
        """Multiply the belief by ``evidence.likelihood`` and renormalise (q1).

        Impossible evidence (total 0): ``evidence.uniform()``.
        """
        raise NotImplementedError("ExactInference.observe")

    def elapse(self, evidence: GhostEvidence) -> None:
        """One time step (q2): zero the ``evidence.ruled_out_before`` cells, push the belief
        through the transition table, renormalise."""
        raise NotImplementedError("ExactInference.elapse")

    @property
    def belief(self) -> np.ndarray:
        """(n,) the current belief, summing to 1."""
        raise NotImplementedError("ExactInference.belief")


class ParticleFilter(GhostInference):
    """A particle filter for one ghost (q4-q7).

    Parameters
    ----------
    particles : the number of particles N.
    """

    def __init__(self, particles: int = 300) -> None:
        self.num_particles = particles

    def initialize(self, world, ghost, rng) -> None:
        """Spread the particles evenly (q4): particle ``i`` on cell ``i % n`` when N >= n;
        when N < n, particle ``i`` on cell ``(i * n) // N``."""
        super().initialize(world, ghost, rng)
        raise NotImplementedError("ParticleFilter.initialize")

    def observe(self, evidence: GhostEvidence) -> None:
        """Weight each particle by ``evidence.likelihood_at(particles)`` and resample N
        particles (q5).

        If every weight is 0, spread the particles evenly again over every cell but
        ``evidence.pacman`` (as in initialize, with the remaining n - 1 cells) (q7).
        """
        raise NotImplementedError("ParticleFilter.observe")

    def elapse(self, evidence: GhostEvidence) -> None:
        """Drop (or give weight 0 to) particles on the ``evidence.ruled_out_before`` cells,
        then move every particle by sampling the ghost model, all at once (q6)."""
        raise NotImplementedError("ParticleFilter.elapse")

    @property
    def belief(self) -> np.ndarray:
        """(n,) the (weighted) histogram of the particles over cells, summing to 1."""
        raise NotImplementedError("ParticleFilter.belief")


class JointParticleFilter(InferenceModule):
    """One particle is every ghost's cell at once: an (N, G) array (q8-q9).

    Parameters
    ----------
    particles : the number of particles N.
    """

    def __init__(self, particles: int = 600) -> None:
        self.num_particles = particles

    def initialize(self, world, rng) -> None:
        """Spread the particles over the joint cells ``(c_1, ..., c_G)`` uniformly."""
        super().initialize(world, rng)
        raise NotImplementedError("JointParticleFilter.initialize")

    def observe(self, evidence: Evidence) -> None:
        """Weight each particle by the product over living ghosts of
        ``evidence.likelihood_at(g, cells)``, then resample (q8). ``evidence.captured[g]`` is
        True once ghost ``g`` is captured: its row of beliefs is zeros from then on."""
        raise NotImplementedError("JointParticleFilter.observe")

    def elapse(self, evidence: Evidence) -> None:
        """Move every particle: each ghost's successor given the whole previous particle
        (``ghost_model.move_probs(board, cells, evidence.pacman, others)``) (q9)."""
        raise NotImplementedError("JointParticleFilter.elapse")

    @property
    def beliefs(self) -> np.ndarray:
        """(G, n) each ghost's marginal belief; zero rows for captured ghosts."""
        raise NotImplementedError("JointParticleFilter.beliefs")
