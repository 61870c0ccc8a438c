"""Replaying a game record: any inference module, smoothing and Viterbi on its exact evidence.

- :func:`replay` -- run an inference module over a record's evidence, in the game loop's
  order (turn 0: observe; then elapse, observe), and collect its beliefs per turn.
- :func:`smooth_record`, :func:`explain_record` -- forward-backward and Viterbi for every ghost
  of a record (see :mod:`ghostbusters.analysis.smoothing`).
- :func:`check_replay_budget` -- refuse, before any of it is allocated, an analysis that would
  not fit the memory budget (:mod:`ghostbusters.budget`).
- :func:`truth_scores` -- how much belief sat on the true cells (records that keep ``truth``).

The module's random stream is the game's own inference stream (``streams(seed).inference``),
so replaying the hunter's module reproduces the game's beliefs exactly, particle filters too.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ghostbusters import budget
from ghostbusters.analysis.smoothing import (
    GameExplanation,
    GameSmoothing,
    explain_game,
    smooth_game,
)
from ghostbusters.game.record import GameRecord
from ghostbusters.game.rules import streams
from ghostbusters.inference.base import InferenceModule
from ghostbusters.inference.spec import ModuleSpec


def check_replay_budget(record: GameRecord, module_bytes: int = 0, smooth: bool = False,
                        viterbi: bool = False, to_json: bool = False) -> int:
    """Refuse a replay whose beliefs (``turns x ghosts x cells``), smoothing, Viterbi tables and
    JSON output, plus the module's own ``module_bytes``, the board and this process, would need
    more memory than the budget: one line saying how much and why. Returns the estimate."""
    g, n = record.num_ghosts, record.board.n
    need = (budget.analysis_bytes(record.turns, g, n, smooth, viterbi, to_json) + module_bytes
            + budget.PROCESS_BYTES + budget.board_bytes(record.board.width, record.board.height))
    parts = ["filtering"] + (["smoothing"] if smooth else []) + (["Viterbi"] if viterbi else [])
    budget.require(need, f"{' + '.join(parts)} of {record.turns:,} turns x {g} ghost(s) x "
                         f"{n:,} cells" + (" written as JSON" if to_json else ""))
    return need


@dataclass(frozen=True)
class Replay:
    """A module's beliefs over a record.

    Attributes
    ----------
    name : the module's name.
    beliefs : (T, G, n) the beliefs after each turn's observation.
    resets : the module's belief resets over the game.
    """

    name: str
    beliefs: np.ndarray
    resets: int


def replay(
    record: GameRecord,
    inference: InferenceModule | ModuleSpec | str = "exact",
    rng: np.random.Generator | None = None,
    **options: Any,
) -> Replay:
    """Run ``inference`` (a module, or a spec to build one) on ``record``.

    Parameters
    ----------
    rng : the module's random stream; by default the game's inference stream (seed 0 for an
        unseeded record).
    options : defaults for :func:`make_inference` (e.g. ``particles=300``).
    """
    if isinstance(inference, str | ModuleSpec):
        module = ModuleSpec.parse(inference).build(**options)
    else:
        module = inference
    if rng is None:
        rng = streams(record.seed if record.seed is not None else 0).inference
    module.initialize(record.world, rng)
    beliefs = np.empty((record.turns, record.num_ghosts, record.board.n))
    for t, ev in enumerate(record.evidences()):
        module.update(ev)
        beliefs[t] = module.beliefs
    return Replay(name=module.name, beliefs=beliefs, resets=int(module.stats().get("resets", 0)))


def smooth_record(record: GameRecord, capture: bool = True) -> GameSmoothing:
    """Filtered and smoothed beliefs, ``(T, G, n)`` each, every ghost on its own readings."""
    return smooth_game(record.world, record.evidences(), capture)


def explain_record(record: GameRecord, capture: bool = True) -> GameExplanation:
    """The most likely path of every ghost: ``paths`` ``(T, G)``, ``-1`` once captured."""
    return explain_game(record.world, record.evidences(), capture)


def truth_scores(record: GameRecord, beliefs: np.ndarray) -> dict[str, float] | None:
    """Scores of ``(T, G, n)`` beliefs against the true cells, over living ghost-turns.

    Returns ``mean_p`` (the mean belief on the true cell) and ``top1`` (how often the most
    likely cell is the true one), or ``None`` if the record keeps no truth.
    """
    if record.truth is None:
        return None
    t, g = np.nonzero(record.truth >= 0)
    if t.size == 0:
        return {"mean_p": float("nan"), "top1": float("nan")}
    cells = record.truth[t, g]
    p = beliefs[t, g, cells]
    top = np.argmax(beliefs[t, g], axis=1) == cells
    return {"mean_p": float(p.mean()), "top1": float(top.mean())}


def path_score(record: GameRecord, paths: np.ndarray) -> float | None:
    """How often a ``(T, G)`` path is on the true cell, over living ghost-turns."""
    if record.truth is None:
        return None
    alive = record.truth >= 0
    return float((paths[alive] == record.truth[alive]).mean()) if alive.any() else float("nan")
