"""``grade --calibrate CASE``: a particle case's ``tv`` bounds from many runs of the lecture's
filter, written back into its case file.

- :func:`calibrate` -- run :mod:`~ghostbusters.grading.textbook`'s filter ``runs`` times on a
  ``tv`` case (each run its own random stream) against the case's exact reference; the mean,
  sd and largest of the per-run maximum step TV and of the per-run mean TV.
- :func:`bounds` -- ``max(1.2 x largest, mean + 5 sd)``, rounded up to 3 decimals: a correct
  filter exceeds it with probability well below 1/1000.
- :func:`rewrite_case` -- the case file's text with that case's ``tv_step``, ``tv_mean`` and
  ``calibration`` lines replaced (or added) and every other byte kept.
- :func:`calibrate_case` -- all three, the file written atomically, only in a folder of
  case files given with ``--cases`` (never the installed package's).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.files import read_text, write_text
from ghostbusters.grading.cases import CASE_HEADER, Case, cases_dir, load_questions
from ghostbusters.grading.grader import (
    build_world,
    check_beliefs,
    living_per_check,
    make_scenario,
    record_game,
    run_calls,
    student_rng,
    tv_distances,
)
from ghostbusters.inference.base import InferenceModule, PerGhost
from ghostbusters.inference.spec import make_inference

CALIBRATED_BY = "the lecture's filter (grading/textbook.py)"


#: The filter each student class's bounds are calibrated with (``make_inference`` specs).
CALIBRATION_MODULES = {
    "ParticleFilter": "ghostbusters.grading.textbook:TextbookParticleFilter",
    "JointParticleFilter": "ghostbusters.grading.textbook:TextbookJointFilter",
}


def _textbook(case: Case) -> InferenceModule:
    if case.student not in CALIBRATION_MODULES:
        raise GhostbustersError(f"{case.label}: only particle cases are calibrated")
    return make_inference(CALIBRATION_MODULES[case.student], **case.options)


def calibrate(case: Case, runs: int = 1000) -> dict[str, float]:
    """The TV statistics of ``runs`` runs of the textbook filter on ``case``."""
    if case.compare != "tv":
        raise GhostbustersError(f"{case.label}: not a tv case (compare = {case.compare!r})")
    board, told, world_models, sensor = build_world(case)
    scenario = make_scenario(case, record_game(case, board, world_models, sensor))
    alive = living_per_check(scenario, len(told))
    reference = make_inference(case.reference)
    exact = [check_beliefs(b, p, a, joint=not isinstance(reference, PerGhost)) for (b, p), a in
             zip(run_calls(reference, board, told, sensor, student_rng(0), scenario), alive)]
    if any(isinstance(x, str) for x in exact):
        raise GhostbustersError(f"{case.label}: the reference gave bad beliefs")
    maxes, means = [], []
    for r in range(runs):
        module = _textbook(case)
        raw = run_calls(module, board, told, sensor, np.random.default_rng([case.seed, 1000 + r]),
                        scenario)
        beliefs = [check_beliefs(b, p, a, joint=not isinstance(module, PerGhost))
                   for (b, p), a in zip(raw, alive)]
        tv = tv_distances(beliefs, exact, alive)  # type: ignore[arg-type]
        maxes.append(tv.max())
        means.append(tv.mean())
    mx, mn = np.array(maxes), np.array(means)
    return {"runs": runs, "steps": len(exact), "max_mean": mx.mean(), "max_sd": mx.std(),
            "max_max": mx.max(), "mean_mean": mn.mean(), "mean_sd": mn.std(),
            "mean_max": mn.max()}


def _up(x: float) -> float:
    return math.ceil(x * 1000 - 1e-9) / 1000


def bounds(stats: dict[str, float]) -> tuple[float, float, str]:
    """(tv_step, tv_mean, the calibration note)."""
    step = _up(max(1.2 * stats["max_max"], stats["max_mean"] + 5 * stats["max_sd"]))
    mean = _up(max(1.2 * stats["mean_max"], stats["mean_mean"] + 5 * stats["mean_sd"]))
    note = (f"{stats['runs']} runs of {CALIBRATED_BY}: step TV max per run mean "
            f"{stats['max_mean']:.3f} sd {stats['max_sd']:.3f} largest {stats['max_max']:.3f}; "
            f"mean TV mean {stats['mean_mean']:.4f} sd {stats['mean_sd']:.4f} largest "
            f"{stats['mean_max']:.4f}; bound = max(1.2 x largest, mean + 5 sd)")
    return step, mean, note


def rewrite_case(text: str, number: int, values: dict[str, str]) -> str:
    """``text`` with the ``number``-th ``[[case]]``'s keys in ``values`` set (TOML literals);
    every other line kept as it is."""
    lines = text.splitlines(keepends=True)
    starts = [i for i, line in enumerate(lines) if CASE_HEADER.match(line)]
    if not 1 <= number <= len(starts):
        raise GhostbustersError(f"no case {number} in the file ({len(starts)} cases)")
    start = starts[number - 1] + 1
    end = starts[number] if number < len(starts) else len(lines)
    todo = dict(values)
    for i in range(start, end):
        key = lines[i].split("=", 1)[0].strip()
        if key in todo and "=" in lines[i]:
            lines[i] = f"{key} = {todo.pop(key)}\n"
    if todo:  # keys the case did not have: after its last key line
        last = max((i for i in range(start, end) if "=" in lines[i]), default=start - 1)
        extra = [f"{k} = {v}\n" for k, v in todo.items()]
        lines[last + 1:last + 1] = extra
    return "".join(lines)


def calibrate_case(spec: str, folder: Path, runs: int = 1000) -> str:
    """Calibrate case ``spec`` (``q6.2``) of the case files in ``folder`` and write its bounds
    into its file; returns what changed, as one line. The installed package's own cases are
    refused: they are rewritten in a copy (``--cases``), never in place."""
    if folder.resolve() == cases_dir().resolve():
        raise GhostbustersError(f"--cases {folder}: the installed package's own cases are not "
                                f"rewritten; copy them to a folder of your own first")
    qid, _, num = spec.partition(".")
    questions = load_questions(folder)
    if qid not in questions or not num.isdigit() \
            or not 1 <= int(num) <= len(questions[qid].cases):
        raise GhostbustersError(f"--calibrate {spec}: no such case (write it as q6.2)")
    if runs < 10:
        raise GhostbustersError("--runs must be at least 10")
    case = questions[qid].cases[int(num) - 1]
    step, mean, note = bounds(calibrate(case, runs))
    path = folder / questions[qid].source
    text = read_text(path, "case file")
    new = rewrite_case(text, case.number, {"tv_step": f"{step:g}", "tv_mean": f"{mean:g}",
                                           "calibration": '"' + note + '"'})
    write_text(path, new, force=True, what="the case file")  # rewriting it is the point
    load_questions(folder)  # the file still loads
    return (f"{case.label}: tv_step {case.tv_step:g} -> {step:g}, tv_mean {case.tv_mean:g} -> "
            f"{mean:g} ({runs} runs); wrote {path}")
