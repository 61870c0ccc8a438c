"""Fingerprint every output of a checkout, to show a restructuring left them bit-identical.

``ghostbusters fingerprint --out FILE.json`` (also ``python -m
ghostbusters.experiments.fingerprint ...``, the same command) runs the fixed workloads of
:mod:`~ghostbusters.experiments.fingerprint_workloads` -- ``run --record`` with exact,
exact-ghost, particle, particle-ghost, joint and exact-joint; ``compare`` of modules, agents and
bust mode; ``replay`` with smoothing and Viterbi; ``snapshot`` PNGs; 300 steps of the native
vector env and of ``Hunt-v0`` with beliefs; a few again with ``GHOSTBUSTERS_NUMBA=0`` -- each as
a child process of this checkout's code in a temporary folder, and records a SHA-256 per output
file. ``--against REV`` does that in a temporary detached ``git worktree`` of REV (removed
afterwards, whatever happens) and here, and prints which outputs differ; ``--compare A B``
compares two saved fingerprints.

The workloads are always *this* file's list: against REV, the children load this checkout's
workload file by path with REV's tree first on ``sys.path`` (checked: the package they import
is REV's), so REV needs no fingerprint of its own.

Timings are not outputs: before hashing, JSON files lose the keys in :data:`TIMING_KEYS` --
``seconds`` (the top level of compare.json, agents.json and bust.json), ``us_per_update``
(compare.json's ``modules``), ``ms_per_move`` (agents.json's ``agents``) and ``ms_per_action``
(bust.json's ``rows``) -- and CSV files lose those columns. A file with none of them is hashed
as it is, byte for byte; ``time_vs_particles.png`` (a plot of timings) is not hashed.

- :func:`fingerprint` -- run the workloads in one checkout; the ``{output: sha256}`` dict.
- :func:`against` -- the fingerprints of REV and of this checkout.
- :func:`differences` / :func:`report` -- the outputs that differ, and the table.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments import fingerprint_workloads
from ghostbusters.experiments.agent_compare import AgentComparison
from ghostbusters.experiments.bust_compare import BustComparison
from ghostbusters.experiments.checkouts import check_tree, checkout, child_env, commit_of, worktree_of
from ghostbusters.experiments.compare import Comparison
from ghostbusters.experiments.fingerprint_workloads import WORKLOADS, Workload
from ghostbusters.files import read_text

#: The keys (JSON) and columns (CSV) that measure the machine, not the program.
TIMING_KEYS = frozenset({"seconds", *Comparison.TIMING, *AgentComparison.TIMING,
                         *BustComparison.TIMING})

FORMAT = 1
FAILED = "failed"  # the start of an output's entry when its workload did not run

# A child that runs one of the workload file's functions: file, function, arguments.
_CALL = "import runpy, sys; runpy.run_path(sys.argv[1])[sys.argv[2]](*sys.argv[3:])"


def _strip(value):
    """``value`` without :data:`TIMING_KEYS`, and whether it had any."""
    if isinstance(value, dict):
        out, hit = {}, False
        for key, item in value.items():
            if key in TIMING_KEYS:
                hit = True
                continue
            out[key], sub = _strip(item)
            hit = hit or sub
        return out, hit
    if isinstance(value, list):
        items = [_strip(item) for item in value]
        return [item for item, _ in items], any(sub for _, sub in items)
    return value, False


def normalised(path: Path) -> bytes:
    """The bytes of ``path`` that are hashed: its timings removed (see the module docstring)."""
    data = path.read_bytes()
    if path.suffix == ".json":
        try:
            stripped, hit = _strip(json.loads(data))
        except ValueError:  # not JSON after all: its bytes are the output
            return data
        if hit:
            return json.dumps(stripped, indent=2).encode()
    elif path.suffix == ".csv":
        rows = list(csv.reader(io.StringIO(data.decode())))
        keep = [k for k, name in enumerate(rows[0] if rows else []) if name not in TIMING_KEYS]
        if rows and len(keep) < len(rows[0]):
            text = io.StringIO()
            csv.writer(text, lineterminator="\n").writerows([[r[k] for k in keep] for r in rows])
            return text.getvalue().encode()
    return data


def _command(work: Workload, folder: Path) -> list[str]:
    if work.cli:
        return [sys.executable, "-m", "ghostbusters", *work.cli]
    out = str(folder / work.outputs[0])
    return [sys.executable, "-c", _CALL, fingerprint_workloads.__file__, *work.call, out]


def fingerprint(tree: Path | None = None, quick: bool = False, only: Sequence[str] | None = None,
                extra_args: dict[str, Sequence[str]] | None = None, jobs: int = 2,
                progress: Callable[[str], None] | None = None) -> dict[str, str]:
    """Run the workloads with the package of ``tree``; ``{output file: sha256}`` (the file's
    path in the workloads' folder, which names its workload).

    ``quick`` keeps the reduced set, ``only`` the named workloads; ``extra_args`` appends
    arguments to named CLI workloads (for tests: a deliberate change); ``jobs`` children run
    at a time. A workload that fails gets one entry ``"failed: exit N: <its last line on
    stderr>"``.
    """
    tree = checkout() if tree is None else tree
    check_tree(tree)
    chosen = [w for w in WORKLOADS if (not quick or w.quick) and (only is None or w.name in only)]
    extra_args = extra_args or {}
    results: dict[str, dict[str, str]] = {}
    with tempfile.TemporaryDirectory(prefix="ghostbusters-fingerprint-") as tmp:
        folder = Path(tmp)

        def one(work: Workload) -> None:
            start = time.perf_counter()
            command = _command(work, folder) + list(extra_args.get(work.name, ()))
            done = subprocess.run(command, cwd=folder, env=child_env(tree, work.env),
                                  capture_output=True, text=True)
            found = [sorted(folder.glob(pattern)) for pattern in work.outputs]
            if done.returncode != 0 or not all(found):
                last = (done.stderr.strip().splitlines() or ["an output file is missing"])[-1]
                results[work.name] = {work.name: f"{FAILED}: exit {done.returncode}: {last}"}
            else:
                results[work.name] = {
                    path.relative_to(folder).as_posix(): hashlib.sha256(normalised(path)).hexdigest()
                    for paths in found for path in paths}
            if progress:
                progress(f"{work.name}: {time.perf_counter() - start:.1f} s")

        # Two children at a time (each its own process and files: the order cannot matter);
        # the workloads that read another's files wait for the first round.
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            for round_ in ([w for w in chosen if not w.reads], [w for w in chosen if w.reads]):
                list(pool.map(one, round_))
    hashes: dict[str, str] = {}
    for work in chosen:
        hashes.update(results[work.name])
    return hashes


def against(rev: str, repo: Path | None = None, quick: bool = False, only: Sequence[str] | None = None,
            progress: Callable[[str], None] | None = None) -> tuple[dict[str, str], dict[str, str]]:
    """The fingerprints of ``rev`` (in a temporary detached worktree of ``repo``) and of
    ``repo`` as it is (``quick`` and ``only`` as :func:`fingerprint`); the worktree is removed
    even when a workload or git fails."""
    repo = checkout() if repo is None else repo
    with worktree_of(rev, repo) as (tree, commit):
        if progress:
            progress(f"{rev} ({commit[:12]}) in {tree}")
        theirs = fingerprint(tree, quick=quick, only=only, progress=progress)
    if progress:
        progress(f"this checkout ({repo})")
    return theirs, fingerprint(repo, quick=quick, only=only, progress=progress)


def differences(a: dict[str, str], b: dict[str, str]) -> list[tuple[str, str]]:
    """Every output of either, with ``identical`` or ``DIFFERENT`` (a failed or missing one
    is always DIFFERENT, with the reason)."""
    rows = []
    for name in [*a, *(k for k in b if k not in a)]:
        x, y = a.get(name), b.get(name)
        if x is None or y is None:
            rows.append((name, f"DIFFERENT (only in {'B' if x is None else 'A'})"))
        elif x.startswith(FAILED) or y.startswith(FAILED):
            rows.append((name, f"DIFFERENT ({x if x.startswith(FAILED) else y})"))
        else:
            rows.append((name, "identical" if x == y else "DIFFERENT"))
    return rows


def report(a: dict[str, str], b: dict[str, str], label_a: str = "A",
           label_b: str = "B") -> tuple[str, int]:
    """The table of :func:`differences` and the exit code: 1 if any output differs, else 0."""
    rows = differences(a, b)
    width = max((len(name) for name, _ in rows), default=6)
    lines = [f"{'output':<{width}}  {label_a} vs {label_b}"]
    lines += [f"{name:<{width}}  {status}" for name, status in rows]
    changed = sum(status != "identical" for _, status in rows)
    lines.append(f"{len(rows) - changed} identical, {changed} different" if rows else "no outputs")
    return "\n".join(lines), 1 if changed or not rows else 0


def to_json(hashes: dict[str, str], quick: bool, tree: Path | None = None) -> dict:
    """A fingerprint file's content."""
    tree = checkout() if tree is None else tree
    return {"format": FORMAT, "commit": commit_of(tree), "quick": quick,
            "python": sys.version.split()[0], "outputs": hashes}


def load(path: str) -> dict[str, str]:
    """The outputs of a fingerprint file (one-line errors for a missing or foreign file)."""
    text = read_text(path, "fingerprint file")  # capped; a FIFO or a device refused unread
    try:
        data = json.loads(text)
        outputs = data["outputs"]
        if data.get("format") != FORMAT or not isinstance(outputs, dict):
            raise ValueError
    except (ValueError, KeyError, TypeError, AttributeError):
        raise GhostbustersError(f"{path} is not a fingerprint file (format {FORMAT})") from None
    return {str(k): str(v) for k, v in outputs.items()}


if __name__ == "__main__":  # the same command as `ghostbusters fingerprint`, from the CLI's parser
    sys.exit(subprocess.call([sys.executable, "-m", "ghostbusters", "fingerprint", *sys.argv[1:]],
                             env={**os.environ, "PYTHONPATH": os.pathsep.join(
                                 [str(checkout()), *filter(None, [os.environ.get("PYTHONPATH")])])}))
