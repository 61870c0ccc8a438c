"""Your inference modules for ``ghostbusters grade student_inference.py``.

Fill in the methods marked ``raise NotImplementedError``. The grader tests three classes, by
these names:

=======================  ===================  =========================================
class                    interface            questions
=======================  ===================  =========================================
``ExactInference``       ``GhostInference``   q1 observe, q2 elapse, q3 full game
``ParticleFilter``       ``GhostInference``   q4 initialise, q5 observe, q6 elapse, q7 full
``JointParticleFilter``  ``InferenceModule``  q8 observe, q9 elapse (all ghosts at once)
=======================  ===================  =========================================

How your code runs
------------------
Your file runs in a sandbox: a separate process as an unprivileged user, with no network, no
files to write, limited memory, CPU time and processes, and a time limit per test. It can
import numpy, the standard library and the public part of the package --
``ghostbusters.inference.base`` (``GhostInference``, ``InferenceModule``),
``ghostbusters.evidence``, ``ghostbusters.world``, ``ghostbusters.board`` and
``ghostbusters.models`` -- not the project's own filters. The shipped maps are not in the
sandbox either (``load_layout("oneHunt")`` fails there): use the ``self.board`` you are given.
The grader plays the games; your code gets, each turn, only what Pacman knows (never where the
ghosts are) and answers with beliefs, which the grader checks. Your ``self.rng`` is seeded
afresh for every grading run, so particle results vary a little from run to run (within the
bounds).

The game, exactly
-----------------
Each turn Pacman moves; a ghost on his new cell is caught (it leaves the board). Then every
living ghost moves by its model, all at once, each seeing where the others were (a ghost just
caught is no longer among them); a ghost that lands on Pacman's cell is caught too. Then the
sensor reads every living ghost from Pacman's cell; a caught ghost gives no reading.

What each method is told, and what it must condition on
-------------------------------------------------------
``initialize`` once, then ``observe`` the first evidence; after that, every turn,
``elapse(evidence)`` (the ghosts moved; Pacman is already on his new cell) then
``observe(evidence)`` with the same turn's evidence. Observe-only tests call ``observe``
several times in a row (the ghosts stand still between readings); elapse-only tests call only
``elapse``. Use the models and the evidence you are given, never your own copy of the rules.

The one-ghost classes get a ``GhostEvidence`` (a caught ghost's module is no longer called):

- ``evidence.likelihood`` -- (n,) ``P(this turn's evidence | ghost cell)``: the sensor's
  likelihood of the ghost's reading, already 0 on the cells the rules rule out (Pacman's
  cell: a living ghost is never there). ``evidence.reading`` is the reading itself,
  ``evidence.pacman`` Pacman's cell, ``evidence.likelihood_at(cells)`` the same numbers for
  an array of cells (particles), ``evidence.uniform()`` the reset belief.
- ``evidence.ruled_out_before`` -- the cells the ghost cannot have been on before it moved
  (Pacman's new cell: he would have caught it there). ``elapse`` conditions on this (gives
  those cells probability 0 and renormalises) *before* it moves the belief.

The joint filter gets the whole ``Evidence``: ``.turn``, ``.pacman``, ``.readings`` (``(G,)``,
``NO_READING`` = -1 for a ghost not read), ``.captured`` (``(G,)`` bool, the ghosts caught so
far), ``.likelihood_at(g, cells)``. See :class:`JointParticleFilter` for what a capture means.

Impossible evidence (every cell, or every particle, gets probability 0) resets the belief to
``evidence.uniform()`` (uniform over every cell except Pacman's). Every reset -- this one, and
the particle filters' "spread them evenly again" / "start again" below -- is counted by
``self.count_reset()`` (``self.resets``, read-only, is the count: 0 after
``super().initialize``; the grader does not score it, but ``ghostbusters check`` checks that
impossible evidence is counted). A belief is a float array
of shape ``(n,)`` (the joint filter: ``(G, n)``) in which each living ghost's row sums to 1
within 1e-6, with no NaN or infinity and no entry below -1e-12 (a caught ghost's row in the
joint filter is exactly 0). All randomness comes from ``self.rng``.

The models you are given
------------------------
- ``self.ghost_model.table(self.board)`` -- the transition table: ``.elapse(belief)`` is one
  step of the forward algorithm, ``.probs[i]`` the five move probabilities (Stop, N, S, E, W)
  from cell ``i`` and ``.succ[i]`` the cells they lead to. ``self.ghost_model.sample(board,
  cells, rng)`` moves many particles at once; ``move_probs(board, cells, pacman, others)``
  gives ``(m, 5)`` probabilities that depend on the other ghosts (``others``: ``(m, G-1)``
  their cells, ``-1`` for a caught ghost; the ``dispersing`` model), and
  ``sample(board, cells, rng, pacman, others)`` draws from them. For ghost ``g`` the columns
  of ``others`` are the other ghosts in their own order, ghost ``g`` left out:
  ``np.delete(particles, g, axis=1)``.
- Cells are flat indices ``0..n-1`` (``self.board.n``); ``self.board.cell(i)`` is ``(x, y)``.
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
        """One time step (q2): zero the ``evidence.ruled_out_before`` cells and renormalise
        (if nothing is left, start from ``evidence.uniform()``), push the belief through the
        transition table."""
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
        ``evidence.pacman`` (as in initialize, with the remaining n - 1 cells) (q7); that is a
        reset (``self.count_reset()``).

        If you keep weights rather than dropping particles in ``elapse``, multiply them by the
        likelihood here (a particle ``elapse`` gave weight 0 stays at 0) before resampling;
        after resampling every particle has the same weight again.
        """
        raise NotImplementedError("ParticleFilter.observe")

    def elapse(self, evidence: GhostEvidence) -> None:
        """Drop (or give weight 0 to) particles on the ``evidence.ruled_out_before`` cells --
        the ghost was not there -- then move every particle by sampling the ghost model, all
        at once (q6). If every particle was on those cells, spread them evenly over the other
        cells first (as in initialize, without the ``ruled_out_before`` cells) and move them
        as usual; that is a reset (``self.count_reset()``)."""
        raise NotImplementedError("ParticleFilter.elapse")

    @property
    def belief(self) -> np.ndarray:
        """(n,) the (weighted) histogram of the particles over cells, summing to 1."""
        raise NotImplementedError("ParticleFilter.belief")


class JointParticleFilter(InferenceModule):
    """One particle is every ghost's cell at once: an (N, G) array (q8-q9); ``-1`` marks a
    ghost that is caught in that particle.

    Captures are evidence, and the grader's reference (exact inference over the joint state)
    conditions on them exactly as described here; a filter that only "parks" a caught ghost
    fails q9 when the others' moves depend on where it was.

    Parameters
    ----------
    particles : the number of particles N.
    """

    def __init__(self, particles: int = 600) -> None:
        self.num_particles = particles

    def initialize(self, world, rng) -> None:
        """Spread the particles over the joint cells ``(c_1, ..., c_G)`` uniformly (each
        ghost's cell drawn uniformly and independently)."""
        super().initialize(world, rng)
        raise NotImplementedError("JointParticleFilter.initialize")

    def observe(self, evidence: Evidence) -> None:
        """Weight each particle, then resample N particles (q8).

        The weight is the product over ghosts of:

        - a living ghost (``not evidence.captured[g]``): ``evidence.likelihood_at(g, cells)``
          at its cell in the particle (0 if the particle has it caught, ``-1``);
        - a ghost reported caught for the first time: 1 if the particle has it caught (its
          elapse foresaw the capture), else 0. If *no* particle foresaw it (say, an
          observe-only test, where nothing moves), leave this factor out: the ghost is
          summed out. "No particle" means none of all N particles (as the last resampling
          left them, all of equal weight), whatever their other factors. Two ghosts caught
          in the same turn are two such factors, each decided on its own;
        - a ghost caught earlier: 1.

        Then every particle has the caught ghosts at ``-1``; their rows of beliefs are zeros
        from then on. If every weight is 0, start again (a reset: ``self.count_reset()``): draw
        each living ghost's cell in each particle at random (``self.rng``), independently and
        uniformly over every cell but ``evidence.pacman``; the caught ghosts stay ``-1``.
        """
        raise NotImplementedError("JointParticleFilter.observe")

    def elapse(self, evidence: Evidence) -> None:
        """Move every particle as the game moves the ghosts (q9), with Pacman on
        ``evidence.pacman``; do not read the readings or ``captured`` here (``observe``
        conditions on them):

        1. a ghost on Pacman's cell is caught by his move: set it to ``-1``;
        2. every other living ghost moves by its model given the whole particle:
           ``ghost_models[g].sample(board, cells, rng, pacman, others)`` with ``others`` the
           other ghosts' cells in the same particle *after step 1* (``-1`` for caught ones):
           all at once, each seeing where the others were, never the cells they move to in
           this step (move them from a copy; q9 checks it);
        3. a ghost that lands on Pacman's cell is caught: set it to ``-1``.
        """
        raise NotImplementedError("JointParticleFilter.elapse")

    @property
    def beliefs(self) -> np.ndarray:
        """(G, n) each ghost's marginal belief: the histogram of its cell over the particles
        in which it is not caught, summing to 1; zero rows for ghosts reported caught (by an
        ``observe``). A ghost that every particle has caught while no ``observe`` has yet
        reported it (after ``elapse``, in elapse-only tests) is still living: its row is
        uniform, ``1 / n`` on every cell."""
        raise NotImplementedError("JointParticleFilter.beliefs")
