"""``ghostbusters bench --against REV``: every figure of the bench, here and at REV, in pairs.

One run of the whole bench is a poor comparison of two releases: on a shared machine its
figures move by 20-50% from one run to the next, and each figure also depends on what ran
before it in the same process (the allocator's state, the caches), which differs between
releases that have different figures. So each figure is measured on its own, in a fresh
process of each checkout's own ``ghostbusters bench`` (its start-up, its settings), the two
checkouts one after the other, ``pairs`` times, the order swapped from one pair to the next.
A figure's verdict is the median over the pairs of *this / REV* (a time; *REV / this* for a
rate), so a drift of the machine's speed during the run falls on both sides of each pair.

- :func:`figures` -- the bench's figures of a checkout: name, unit, higher is better.
- :func:`measure` -- one figure in a fresh process of a checkout.
- :func:`compare` / :func:`against` -- the pairs for two checkouts, or for REV and this one.
- :func:`report` -- the table and the exit code (1 when a figure is slower than the
  tolerance, or failed).
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from tabulate import tabulate

from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.checkouts import check_tree, checkout, child_env, worktree_of
from ghostbusters.files import read_text

#: The default number of pairs, and the slowdown (a fraction) a figure may show.
DEFAULT_PAIRS = 5
DEFAULT_TOLERANCE = 0.05

# A child that lists the bench's figures of the checkout it imports.
_LIST = """
import importlib, json, sys
from ghostbusters.experiments import bench
for module in bench.BENCH_MODULES:
    importlib.import_module(module)
json.dump([[b.name, b.unit, b.higher_is_better] for b in bench.BENCHMARKS], sys.stdout)
"""

# A child that runs the checkout's own `ghostbusters bench` with one figure, and writes that
# figure's value unrounded to the file named first (the table rounds it to a tenth).
_ONE = """
import dataclasses, importlib, json, sys
from ghostbusters import cli
from ghostbusters.experiments import bench
out, name, quick = sys.argv[1], sys.argv[2], sys.argv[3] == "quick"
values = []
run = bench.run_benchmarks

def only_this(quick=False, only=None):
    for module in bench.BENCH_MODULES:
        importlib.import_module(module)
    [figure] = [b for b in bench.BENCHMARKS if b.name == name]

    def measure(q):
        result = figure.measure(q)
        values.append(result[0] if isinstance(result, tuple) else result)
        return result

    bench.BENCHMARKS[:] = [dataclasses.replace(figure, measure=measure)]
    return run(quick=quick)

bench.run_benchmarks = only_this
code = cli.main(["bench", *(["--quick"] if quick else [])])
with open(out, "w") as f:
    json.dump({"code": code, "value": values[0] if values else None}, f)
sys.exit(code)
"""


@dataclass(frozen=True)
class Figure:
    name: str
    unit: str
    higher_is_better: bool


@dataclass
class Pairs:
    """One figure's values in both checkouts, pair by pair (``None``: that run failed)."""

    figure: Figure
    theirs: list[float | None] = field(default_factory=list)
    ours: list[float | None] = field(default_factory=list)
    error: str = ""

    def slowdowns(self) -> list[float]:
        """Per complete pair, how much slower this checkout is: ``this / REV`` for a time (or
        memory), ``REV / this`` for a rate; 1.0 is the same."""
        out = []
        for a, b in zip(self.theirs, self.ours):
            if a is None or b is None or a <= 0 or b <= 0:
                continue
            out.append(a / b if self.figure.higher_is_better else b / a)
        return out

    def slowdown(self) -> float | None:
        ratios = self.slowdowns()
        return statistics.median(ratios) if ratios else None


def _run(command: list[str], tree: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(command, env=child_env(tree, {}), cwd=tempfile.gettempdir(),
                          capture_output=True, text=True)


def figures(tree: Path) -> list[Figure]:
    """The figures ``tree``'s bench has, in its order."""
    done = _run([sys.executable, "-c", _LIST], tree)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise GhostbustersError(f"could not list the bench's figures of {tree}: {last}")
    return [Figure(name, unit, bool(higher)) for name, unit, higher in json.loads(done.stdout)]


def measure(tree: Path, name: str, quick: bool = False) -> tuple[float | None, str]:
    """``(value, error)``: the figure ``name`` of ``tree``'s bench, in a fresh process."""
    with tempfile.TemporaryDirectory(prefix="ghostbusters-bench-") as tmp:
        out = Path(tmp) / "value.json"
        done = _run([sys.executable, "-c", _ONE, str(out), name, "quick" if quick else "full"],
                    tree)
        if done.returncode != 0:
            return None, (done.stderr.strip().splitlines() or [f"exit {done.returncode}"])[-1]
        try:
            value = json.loads(read_text(out, "bench child's figure"))["value"]
        except (GhostbustersError, ValueError, KeyError, TypeError) as exc:
            return None, f"no figure came back: {exc}"
        return (None, "no value") if value is None else (float(value), "")


def compare(theirs: Path, ours: Path, pairs: int = DEFAULT_PAIRS, only: str | None = None,
            quick: bool = False, progress: Callable[[str], None] | None = None,
            ) -> tuple[list[Pairs], list[str], list[str]]:
    """``(pairs of each common figure, figures only in theirs, figures only in ours)``."""
    if pairs < 1:
        raise GhostbustersError(f"--pairs must be at least 1, not {pairs}")
    for tree in (theirs, ours):
        check_tree(tree)
    mine = {f.name: f for f in figures(ours)}
    other = {f.name: f for f in figures(theirs)}
    common = [f for name, f in mine.items() if name in other and (not only or only in name)]
    if not common:
        raise GhostbustersError(f"no figure of both checkouts' bench has {only!r} in its name"
                                if only else "the two checkouts' benches share no figure")
    results = [Pairs(f) for f in common]
    for p in range(pairs):
        for i, row in enumerate(results):
            sides = [(theirs, row.theirs), (ours, row.ours)]
            for tree, values in sides if (p + i) % 2 == 0 else sides[::-1]:
                value, error = measure(tree, row.figure.name, quick)
                values.append(value)
                row.error = row.error or error
            if progress:
                progress(f"pair {p + 1}/{pairs}: {row.figure.name}: {row.theirs[-1]} -> "
                         f"{row.ours[-1]}")
    only_theirs = [n for n in other if n not in mine and (not only or only in n)]
    only_ours = [n for n in mine if n not in other and (not only or only in n)]
    return results, only_theirs, only_ours


def against(rev: str, pairs: int = DEFAULT_PAIRS, only: str | None = None, quick: bool = False,
            repo: Path | None = None, progress: Callable[[str], None] | None = None,
            ) -> tuple[list[Pairs], list[str], list[str]]:
    """:func:`compare` of ``rev`` (a temporary worktree of ``repo``) and ``repo`` as it is."""
    repo = checkout() if repo is None else repo
    with worktree_of(rev, repo) as (tree, commit):
        if progress:
            progress(f"{rev} ({commit[:12]}) in {tree}, against {repo}")
        return compare(tree, repo, pairs, only, quick, progress)


def _value(x: float | None) -> str:
    return "failed" if x is None else f"{x:,.4g}"


def report(results: Sequence[Pairs], only_theirs: Sequence[str], only_ours: Sequence[str],
           label: str = "REV", tolerance: float = DEFAULT_TOLERANCE,
           load: tuple[Sequence[float], Sequence[float]] | None = None) -> tuple[str, int]:
    """The table (each figure's medians, the median slowdown over the pairs and its range) and
    the exit code: 1 when a figure is slower by more than ``tolerance`` or did not run."""
    rows, bad = [], 0
    for r in results:
        ratios, slow = r.slowdowns(), r.slowdown()
        done_a = [x for x in r.theirs if x is not None]
        done_b = [x for x in r.ours if x is not None]
        if slow is None or len(ratios) < len(r.theirs):
            verdict, change, spread = f"failed: {r.error}", "-", "-"
            bad += 1
        else:
            change = f"{100 * (slow - 1):+.1f}%"
            spread = f"{100 * (min(ratios) - 1):+.0f}..{100 * (max(ratios) - 1):+.0f}%"
            if slow > 1 + tolerance:
                verdict = "SLOWER"
                bad += 1
            else:
                verdict = "faster" if slow < 1 - tolerance else "same"
        rows.append([r.figure.name, r.figure.unit,
                     _value(statistics.median(done_a)) if done_a else "failed",
                     _value(statistics.median(done_b)) if done_b else "failed",
                     change, spread, verdict])
    pairs = max((len(r.theirs) for r in results), default=0)
    lines = [tabulate(rows, headers=["figure", "unit", label, "this", "slower by", "pairs' range",
                                     f"within {100 * tolerance:g}%?"],
                      colalign=("left", "left", "right", "right", "right", "right", "left")),
             "",
             f"{len(results)} figures, {pairs} pair(s) each, every figure in a fresh process of "
             "each checkout; 'slower by' is the median over the pairs (a time: this / REV; a "
             "rate: REV / this)."]
    if load is not None:
        before, after = load
        lines.append("load average (1, 5, 15 min): "
                     f"{' '.join(f'{x:.2f}' for x in before)} before, "
                     f"{' '.join(f'{x:.2f}' for x in after)} after")
    for name in only_theirs:
        lines.append(f"only in {label}: {name}")
    for name in only_ours:
        lines.append(f"only here: {name}")
    return "\n".join(lines), 1 if bad else 0


def loadavg() -> tuple[float, float, float]:
    try:
        return os.getloadavg()
    except OSError:  # not available here
        return (float("nan"),) * 3
