"""Many bust games per call: ``B`` games of bust mode played through one
:class:`~ghostbusters.game.bust.Busts`, each following the advisor to its end.

- :func:`play_busts` -- the games of ``seeds`` at once, each following a
  :class:`~ghostbusters.game.bust_advisor.BustAdvisor`; one :class:`BustResult` per seed.
- :class:`ExactBusts`, :class:`ModuleBusts` -- the beliefs of the batch: the one exact filter
  over every game (:class:`~ghostbusters.inference.exact.ExactFilter`, elapse and observe on
  rows), or one inference module per game fed its row's
  :class:`~ghostbusters.evidence.Evidence`.

Why the results do not depend on the batch
------------------------------------------
Game ``k`` is the :class:`~ghostbusters.game.bust.BustGame` of ``seeds[k]`` followed by
:meth:`BustAdvisor.play <ghostbusters.game.bust_advisor.BustAdvisor.play>` (both are
:meth:`BustAdvisor.follow <ghostbusters.game.bust_advisor.BustAdvisor.follow>`, the game
alone its batch of one): it draws from
the same streams (:func:`~ghostbusters.game.rules.streams`), its rules are the same
:class:`Busts` steps (the one game is their batch of one), and the advice and the exact
filter are the per-game ones over rows. At each step the games still playing split by their
advice into the rows that probe and the rows that bust; a game that is over, or out of
actions, takes no more rows.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ghostbusters.evidence import BustTurns
from ghostbusters.game.bust import Busts
from ghostbusters.game.bust_advisor import BustAdvisor
from ghostbusters.game.rules import Streams, streams
from ghostbusters.inference.base import InferenceModule
from ghostbusters.inference.exact import ExactFilter, ExactInference
from ghostbusters.world import World


@dataclass(frozen=True)
class BustResult:
    """One game: finished (every ghost busted), probes, missed busts, score, actions (probes
    and busts) and its share of the batch's seconds (advice and updates)."""

    finished: bool
    probes: int
    misses: int
    score: int
    seconds: float
    actions: int


class ExactBusts:
    """The ``exact`` beliefs of every game of the batch: one :class:`ExactFilter`."""

    def __init__(self, world: World, size: int) -> None:
        self.filter = ExactFilter(world, size)

    def start(self, rows: np.ndarray, games: list[Streams]) -> None:
        self.filter.restart(rows)
        self.filter.resets[rows] = 0

    def elapse(self, rows: np.ndarray, turns: BustTurns) -> None:
        if rows.size:  # (the filter's tables take at least one row)
            self.filter.elapse(turns.ruled_out_before(), turns.captured, turns.reset_rows, rows)

    def observe(self, rows: np.ndarray, turns: BustTurns) -> None:
        if rows.size:
            self.filter.observe(turns.likelihoods(), turns.captured, turns.reset_rows, rows)

    def beliefs(self, rows: np.ndarray) -> np.ndarray:
        out: np.ndarray = self.filter.beliefs[rows]
        return out


class ModuleBusts:
    """One inference module per game, on its game's inference stream."""

    def __init__(self, world: World, size: int, make: Callable[[], InferenceModule]) -> None:
        self.world, self.make = world, make
        self.modules: list[InferenceModule | None] = [None] * size

    def _module(self, b: int) -> InferenceModule:
        module = self.modules[b]
        assert module is not None
        return module

    def start(self, rows: np.ndarray, games: list[Streams]) -> None:
        for b, game in zip(rows.tolist(), games):
            module = self.modules[b] = self.make()
            module.initialize(self.world, game.inference)

    def elapse(self, rows: np.ndarray, turns: BustTurns) -> None:
        for i, b in enumerate(rows.tolist()):
            self._module(b).elapse(turns.game(i))

    def observe(self, rows: np.ndarray, turns: BustTurns) -> None:
        for i, b in enumerate(rows.tolist()):
            self._module(b).observe(turns.game(i))

    def beliefs(self, rows: np.ndarray) -> np.ndarray:
        return np.stack([np.asarray(self._module(b).beliefs, dtype=np.float64)
                         for b in rows.tolist()])


def play_busts(world: World, make_inference: Callable[[], InferenceModule], advisor: BustAdvisor,
               seeds: Sequence[int], max_actions: int) -> list[BustResult]:
    """The bust games of ``seeds``, all at once, each following ``advisor`` until every ghost
    is busted or ``max_actions`` probes and busts are spent; the results in seed order."""
    size = len(seeds)
    rows = np.arange(size)
    busts = Busts(world, size)
    beliefs = (ExactBusts(world, size) if type(make_inference()) is ExactInference
               else ModuleBusts(world, size, make_inference))
    games = [streams(s) for s in seeds]
    busts.start(rows, [g.world for g in games])
    beliefs.start(rows, games)
    beliefs.elapse(rows, busts.time_step(rows))  # the first time step (as a new game's)
    advisor.start_batch(world.board, world.ghost_models, world.sensor)
    seconds = np.zeros(size)

    def probe(probing: np.ndarray, at: np.ndarray) -> None:  # a time step, then the readings
        beliefs.elapse(probing, busts.time_step(probing))
        beliefs.observe(probing, busts.read(probing, at))

    def bust(busting: np.ndarray, at: np.ndarray) -> None:
        beliefs.observe(busting, busts.bust(busting, at)[1])

    advisor.follow(rows, beliefs.beliefs, probe, bust, lambda active: busts.won[active],
                   max_actions, seconds)
    won = busts.won
    caught = (busts.ghosts < 0).sum(axis=1)
    return [BustResult(bool(won[b]), int(busts.readings_taken[b]), int(busts.wrong_busts[b]),
                       int(busts.score[b]), float(seconds[b]),
                       int(busts.readings_taken[b] + busts.wrong_busts[b] + caught[b]))
            for b in range(size)]
