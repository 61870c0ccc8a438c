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
from ghostbusters.experiments.compare import Comparison
from ghostbusters.experiments.fingerprint_workloads import WORKLOADS, Workload
from ghostbusters.files import read_text

#: The keys (JSON) and columns (CSV) that measure the machine, not the program.
TIMING_KEYS = frozenset({"seconds", *Comparison.TIMING, *AgentComparison.TIMING,
                         *BustComparison.TIMING})

#: The folder that holds this ``ghostbusters`` package (a checkout, for an editable install).
PACKAGE_ROOT = Path(__file__).resolve().parents[2]


def checkout() -> Path:
    """This checkout: the package's own folder when it is a git checkout (an editable
    install), else the git checkout the command runs in (a package installed from it, as
    CI installs it), else the package's folder."""
    if (PACKAGE_ROOT / ".git").exists():
        return PACKAGE_ROOT
    try:
        top = Path(_git("rev-parse", "--show-toplevel", cwd=Path.cwd()))
    except (GhostbustersError, OSError):
        return PACKAGE_ROOT
    return top if (top / "ghostbusters" / "__init__.py").is_file() else PACKAGE_ROOT

FORMAT = 1
FAILED = "failed"  # the start of an output's entry when its workload did not run

# A child that runs one of the workload file's functions: file, function, arguments.
_CALL = "import runpy, sys; runpy.run_path(sys.argv[1])[sys.argv[2]](*sys.argv[3:])"
_WHERE = "import ghostbusters, os; print(os.path.realpath(ghostbusters.__file__))"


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


def _child_env(tree: Path, extra: dict[str, str]) -> dict[str, str]:
    """The environment of a child: ``tree``'s package, no display, only the workload's own
    switches (a ``GHOSTBUSTERS_NUMBA`` of the caller's would change what is measured)."""
    env = {k: v for k, v in os.environ.items() if k != "GHOSTBUSTERS_NUMBA"}
    return {**env, "PYTHONPATH": str(tree), "SDL_VIDEODRIVER": "dummy",
            "SDL_AUDIODRIVER": "dummy", "PYTHONHASHSEED": "0", **extra}


def _command(work: Workload, folder: Path) -> list[str]:
    if work.cli:
        return [sys.executable, "-m", "ghostbusters", *work.cli]
    out = str(folder / work.outputs[0])
    return [sys.executable, "-c", _CALL, fingerprint_workloads.__file__, *work.call, out]


def _check_tree(tree: Path) -> None:
    """Fail unless a child with ``tree`` on its path imports that tree's package."""
    where = subprocess.run([sys.executable, "-c", _WHERE], env=_child_env(tree, {}),
                           cwd=tempfile.gettempdir(), capture_output=True, text=True)
    expected = (tree / "ghostbusters" / "__init__.py").resolve()
    if where.returncode != 0 or Path(where.stdout.strip()) != expected:
        raise GhostbustersError(f"{tree} does not provide the ghostbusters package that a child "
                                f"process imports (it got {where.stdout.strip() or 'none'})")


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
    _check_tree(tree)
    chosen = [w for w in WORKLOADS if (not quick or w.quick) and (only is None or w.name in only)]
    extra_args = extra_args or {}
    results: dict[str, dict[str, str]] = {}
    with tempfile.TemporaryDirectory(prefix="ghostbusters-fingerprint-") as tmp:
        folder = Path(tmp)

        def one(work: Workload) -> None:
            start = time.perf_counter()
            command = _command(work, folder) + list(extra_args.get(work.name, ()))
            done = subprocess.run(command, cwd=folder, env=_child_env(tree, work.env),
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


def _git(*args: str, cwd: Path) -> str:
    done = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True)
    if done.returncode != 0:
        raise GhostbustersError((done.stderr.strip().splitlines() or ["git failed"])[-1])
    return done.stdout.strip()


def commit_of(tree: Path) -> str | None:
    """The commit checked out at ``tree`` (None outside git); local changes are not in it."""
    try:
        return _git("rev-parse", "HEAD", cwd=tree)
    except (GhostbustersError, OSError):
        return None


def against(rev: str, repo: Path | None = None, quick: bool = False, only: Sequence[str] | None = None,
            progress: Callable[[str], None] | None = None) -> tuple[dict[str, str], dict[str, str]]:
    """The fingerprints of ``rev`` (in a temporary detached worktree of ``repo``) and of
    ``repo`` as it is (``quick`` and ``only`` as :func:`fingerprint`); the worktree is removed
    even when a workload or git fails."""
    repo = checkout() if repo is None else repo
    try:
        _git("rev-parse", "--is-inside-work-tree", cwd=repo)
    except (GhostbustersError, OSError):
        raise GhostbustersError(f"{repo} is not a git checkout: --against needs one") from None
    try:
        commit = _git("rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}", cwd=repo)
    except GhostbustersError:
        raise GhostbustersError(f"unknown revision {rev!r} in {repo}") from None
    with tempfile.TemporaryDirectory(prefix="ghostbusters-against-") as tmp:
        tree = Path(tmp) / "tree"
        _git("worktree", "add", "--detach", "--quiet", str(tree), commit, cwd=repo)
        try:
            if progress:
                progress(f"{rev} ({commit[:12]}) in {tree}")
            theirs = fingerprint(tree, quick=quick, only=only, progress=progress)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=repo,
                           capture_output=True)
            subprocess.run(["git", "worktree", "prune"], cwd=repo, capture_output=True)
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
