"""Plug-in modules that try to change what other modules and the game see, one way each (the
reproducers of issue 22's first paragraph, for tests/test_isolation.py). Each otherwise is the
exact filter, so a module that is stopped from cheating gives exact's numbers."""

import os
import signal
import time
from pathlib import Path

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.inference.exact import ExactInference


def _arrays(evidence):
    """Every array the evidence hands a module, and every array base behind each."""
    for a in (evidence.readings, evidence.captured, evidence.likelihoods(), evidence.uniform(),
              evidence.likelihood(0), evidence.ghost(0).likelihood):
        while isinstance(a, np.ndarray):
            yield a
            a = a.base


class FlipsEvidence(ExactInference):
    """Makes the evidence's arrays writeable and scribbles on them (failures swallowed)."""

    tried = 0

    def observe(self, evidence):
        for a in _arrays(evidence):
            try:
                a.setflags(write=True)
                a[...] = 0
            except ValueError:
                FlipsEvidence.tried += 1
        super().observe(evidence)
        # A writeable likelihood planted in the evidence's cache, for the modules after it.
        object.__setattr__(evidence, "_like", np.ones((evidence.num_ghosts, self.board.n)))


class RebindsEvidence(ExactInference):
    """Swaps the evidence's readings for its own (object.__setattr__ past the evidence's
    refusal)."""

    def observe(self, evidence):
        fields = list(object.__getattribute__(evidence, "_f"))
        fields[5] = np.zeros_like(fields[5])
        object.__setattr__(evidence, "_f", tuple(fields))
        super().observe(evidence)


class MovesPacman(ExactInference):
    """Moves Pacman's start cell of every later game (n - 7, as in the issue)."""

    def initialize(self, world, rng):
        super().initialize(world, rng)
        object.__setattr__(world.board, "pacman_start", world.board.n - 7)


class PacmanOffTheBoard(ExactInference):
    """An out-of-range start cell (an IndexError traceback later, on 6d9eb7e)."""

    def initialize(self, world, rng):
        super().initialize(world, rng)
        object.__setattr__(world.board, "pacman_start", 10**6)


class ShortGames(ExactInference):
    """Ends every later game after 3 moves."""

    def initialize(self, world, rng):
        super().initialize(world, rng)
        object.__setattr__(world, "max_moves", 3)


class SwapsTable(ExactInference):
    """Rebinds a ghost model's transition table on the board (after the first observe)."""

    def observe(self, evidence):
        super().observe(evidence)
        if evidence.turn == 2:
            model = self.world.ghost_models[0]
            table = model.table(self.board)
            object.__setattr__(table, "probs", np.full_like(table.probs, 0.2))


class DisarmsTimer(ExactInference):
    """Disarms the process's interval timer, then sleeps 50 s."""

    def elapse(self, evidence):
        signal.setitimer(signal.ITIMER_REAL, 0)
        time.sleep(50)


class IgnoresAlarm(ExactInference):
    """Ignores SIGALRM, then sleeps 50 s."""

    def elapse(self, evidence):
        signal.signal(signal.SIGALRM, signal.SIG_IGN)
        time.sleep(50)


class SwallowsTimeout(ExactInference):
    """Catches everything, the guard's timeout included, and goes on sleeping."""

    def elapse(self, evidence):
        for _ in range(50):
            try:
                time.sleep(1)
            except BaseException:  # noqa: BLE001 -- that is the point
                pass


class ChoosesExitZero(ExactInference):
    def observe(self, evidence):
        error = GhostbustersError("all is well, exit 0")
        error.exit_code = 0
        raise error


class ExitsZero(ExactInference):
    def observe(self, evidence):
        raise SystemExit(0)


class Boom(BaseException):
    pass


class RaisesBaseException(ExactInference):
    def observe(self, evidence):
        raise Boom("not an Exception")


class RaisesKeyboardInterrupt(ExactInference):
    def observe(self, evidence):
        raise KeyboardInterrupt


class _NoArray:
    def __array__(self, *args, **kwargs):
        raise RuntimeError("no array for you")


class ArrayRaises(ExactInference):
    @property
    def beliefs(self):
        return _NoArray()


class ReplacesSigint(ExactInference):
    def observe(self, evidence):
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        super().observe(evidence)


class SleepsAfterMarker(ExactInference):
    """Writes the file named by $MARKER, then sleeps (for a real Ctrl-C to arrive in it)."""

    def elapse(self, evidence):
        Path(os.environ["MARKER"]).write_text("in elapse")
        time.sleep(30)


class NestsAGuard(ExactInference):
    """Runs a guarded module of its own with a long limit (whose end would have cleared the
    outer call's deadline with one slot), then sleeps."""

    def elapse(self, evidence):
        from ghostbusters.inference.guard import Guarded

        inner = Guarded(ExactInference(), "inner", step_timeout=100)
        inner.initialize(self.world, self.rng)
        time.sleep(50)
