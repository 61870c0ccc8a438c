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
import numpy, the standard library and the public part of the package:
``ghostbusters.inference.base`` (``GhostInference``, ``InferenceModule``, ``Observation``),
``ghostbusters.board`` and ``ghostbusters.models`` -- not the project's own filters. The
grader plays the games; your code gets, each turn, only what Pacman knows (never where the
ghosts are) and answers with beliefs, which the grader checks.

The game, exactly
-----------------
Each turn Pacman moves; a ghost on his new cell is caught (it leaves the board). Then every
living ghost moves by its model, all at once, each seeing where the others were (a ghost just
caught is no longer among them); a ghost that lands on Pacman's cell is caught too. Then the
sensor reads every living ghost from Pacman's cell; a caught ghost gives no reading (``None``).

What each method is told, and what it must condition on
-------------------------------------------------------
``initialize`` once, then ``observe`` the first readings; after that, every turn, ``elapse``
(the ghosts moved; Pacman is already on his new cell) then ``observe`` (the readings taken
there). Observe-only tests call ``observe`` several times in a row (the ghosts stand still
between readings); elapse-only tests call only ``elapse``.

- ``observe(reading, pacman)`` (one ghost): condition on the reading taken with Pacman on
  ``pacman``. Its likelihood is 0 on Pacman's cell: a living ghost is never there.
- ``elapse(pacman)`` (one ghost): ``pacman`` is Pacman's new cell. The ghost is still alive (a
  caught ghost's module is no longer called), so it was not on that cell before it moved:
  condition on that (probability 0 there, renormalise), *then* move the belief one step.
- The joint filter gets the whole :class:`~ghostbusters.inference.base.Observation`:
  ``.turn``, ``.pacman``, ``.readings`` (one per ghost, ``None`` once caught) and
  ``.captured`` (``(G,)`` bool). See :class:`JointParticleFilter` for captures.

Impossible evidence (every cell, or every particle, gets probability 0) resets to uniform over
every cell except Pacman's. A belief is a float array of shape ``(n,)`` summing to 1, with no
NaN or negative entry. All randomness comes from ``self.rng``.

The models you are given (use them, never your own copy)
--------------------------------------------------------
- ``self.sensor.likelihood(self.board, reading, pacman)`` -- (n,) ``P(reading | ghost cell)``,
  already 0 on Pacman's cell.
- ``self.ghost_model.table(self.board)`` -- the transition table: ``.elapse(belief)`` is one
  step of the forward algorithm, ``.probs[i]`` the five move probabilities (Stop, N, S, E, W)
  from cell ``i`` and ``.succ[i]`` the cells they lead to. ``self.ghost_model.sample(board,
  cells, rng)`` moves many particles at once; ``move_probs(board, cells, pacman, others)``
  gives ``(m, 5)`` probabilities that depend on the other ghosts (``others``: ``(m, G-1)``
  their cells, ``-1`` for a caught ghost; the ``dispersing`` model), and
  ``sample(board, cells, rng, pacman, others)`` draws from them.
- Cells are flat indices ``0..n-1`` (``self.board.n``); ``self.board.cell(i)`` is ``(x, y)``;
  ``self.board.neighbours[i, k]`` the cell move ``k`` leads to (``-1``: a wall).
"""

from __future__ import annotations

import numpy as np

from ghostbusters.inference.base import GhostInference, InferenceModule, Observation


class ExactInference(GhostInference):
    """The forward algorithm for one ghost (q1-q3)."""

    def initialize(self, board, ghost_model, sensor, rng) -> None:
        """Start from the uniform belief over the board's ``n`` cells."""
        super().initialize(board, ghost_model, sensor, rng)
        raise NotImplementedError("ExactInference.initialize: set up the uniform belief")

    def observe(self, reading: int, pacman: int) -> None:
        """Multiply the belief by the reading's likelihood and renormalise (q1).

        Impossible evidence (total 0): uniform over every cell but ``pacman``.
        """
        raise NotImplementedError("ExactInference.observe")

    def elapse(self, pacman: int) -> None:
        """One time step (q2): zero Pacman's cell and renormalise (the ghost was not there),
        push the belief through the transition table. If Pacman's cell held all the belief,
        reset to uniform over every cell but ``pacman`` first."""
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

    def initialize(self, board, ghost_model, sensor, rng) -> None:
        """Spread the particles evenly (q4): particle ``i`` on cell ``i % n`` when N >= n;
        when N < n, particle ``i`` on cell ``(i * n) // N``."""
        super().initialize(board, ghost_model, sensor, rng)
        raise NotImplementedError("ParticleFilter.initialize")

    def observe(self, reading: int, pacman: int) -> None:
        """Weight each particle by the reading's likelihood and resample N particles (q5).

        If every weight is 0, spread the particles evenly again over every cell but
        ``pacman`` (as in initialize, with the remaining n - 1 cells) (q7).
        """
        raise NotImplementedError("ParticleFilter.observe")

    def elapse(self, pacman: int) -> None:
        """Drop (or give weight 0 to) particles on Pacman's cell -- the ghost was not there --
        then move every particle by sampling the ghost model, all at once (q6). If every
        particle was on Pacman's cell, spread them evenly over the other cells first."""
        raise NotImplementedError("ParticleFilter.elapse")

    @property
    def belief(self) -> np.ndarray:
        """(n,) the (weighted) histogram of the particles over cells, summing to 1."""
        raise NotImplementedError("ParticleFilter.belief")


class JointParticleFilter(InferenceModule):
    """One particle is every ghost's cell at once: an (N, G) array (q8-q9); ``-1`` marks a
    ghost that is caught in that particle.

    Captures are evidence, and the grader's reference (exact inference over the joint state)
    conditions on them exactly as follows; a filter that only "parks" a caught ghost fails q9
    when the others' moves depend on where it was.

    Parameters
    ----------
    particles : the number of particles N.
    """

    def __init__(self, particles: int = 600) -> None:
        self.num_particles = particles

    def initialize(self, board, ghost_models, sensor, rng) -> None:
        """Spread the particles over the joint cells ``(c_1, ..., c_G)`` uniformly (each
        ghost's cell drawn uniformly and independently)."""
        super().initialize(board, ghost_models, sensor, rng)
        raise NotImplementedError("JointParticleFilter.initialize")

    def observe(self, observation: Observation) -> None:
        """Weight each particle, then resample N particles (q8).

        The weight is the product over ghosts of:

        - a ghost with a reading: the reading's likelihood at the ghost's cell in the
          particle (0 if the particle has it caught, ``-1``);
        - a ghost reported caught for the first time (``readings[g] is None``): 1 if the
          particle has it caught (its elapse foresaw the capture), else 0. If *no* particle
          foresaw it (say, an observe-only test, where nothing moves), leave this factor out:
          the ghost is summed out;
        - a ghost caught earlier: 1.

        Then every particle has the newly caught ghosts at ``-1``. If every weight is 0, start
        again: each living ghost's cell uniform over every cell but ``observation.pacman``.
        """
        raise NotImplementedError("JointParticleFilter.observe")

    def elapse(self, observation: Observation) -> None:
        """Move every particle as the game moves the ghosts (q9), with Pacman on
        ``observation.pacman``; do not read ``observation.readings`` here (``observe``
        conditions on them):

        1. a ghost on Pacman's cell is caught by his move: set it to ``-1``;
        2. every other living ghost moves by its model given the whole particle:
           ``ghost_models[g].sample(board, cells, rng, pacman, others)`` with ``others`` the
           other ghosts' cells in the same particle *after step 1* (``-1`` for caught ones);
        3. a ghost that lands on Pacman's cell is caught: set it to ``-1``.
        """
        raise NotImplementedError("JointParticleFilter.elapse")

    @property
    def beliefs(self) -> np.ndarray:
        """(G, n) each ghost's marginal belief: the histogram of its cell over the particles
        in which it is not caught, summing to 1; zero rows for ghosts reported caught."""
        raise NotImplementedError("JointParticleFilter.beliefs")
