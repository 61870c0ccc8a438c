"""Checkouts of the package for the tools that compare two of them (``fingerprint --against``,
``bench --against``): this one, a revision's in a temporary worktree, and child processes that
import a given checkout's package.

- :func:`checkout` -- the checkout this package runs from.
- :func:`worktree_of` -- a revision in a temporary detached ``git worktree``, removed after.
- :func:`child_env` / :func:`check_tree` -- a child's environment for a checkout, and the check
  that a child given it imports that checkout's package.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ghostbusters.errors import GhostbustersError

#: The folder that holds this ``ghostbusters`` package (a checkout, for an editable install).
PACKAGE_ROOT = Path(__file__).resolve().parents[2]

_WHERE = "import ghostbusters, os; print(os.path.realpath(ghostbusters.__file__))"


def git(*args: str, cwd: Path) -> str:
    """``git args`` in ``cwd``; its output, or its last line on stderr as the error."""
    done = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True)
    if done.returncode != 0:
        raise GhostbustersError((done.stderr.strip().splitlines() or ["git failed"])[-1])
    return done.stdout.strip()


def checkout() -> Path:
    """This checkout: the package's own folder when it is a git checkout (an editable
    install), else the git checkout the command runs in (a package installed from it, as
    CI installs it), else the package's folder."""
    if (PACKAGE_ROOT / ".git").exists():
        return PACKAGE_ROOT
    try:
        top = Path(git("rev-parse", "--show-toplevel", cwd=Path.cwd()))
    except (GhostbustersError, OSError):
        return PACKAGE_ROOT
    return top if (top / "ghostbusters" / "__init__.py").is_file() else PACKAGE_ROOT


def commit_of(tree: Path) -> str | None:
    """The commit checked out at ``tree`` (None outside git); local changes are not in it."""
    try:
        return git("rev-parse", "HEAD", cwd=tree)
    except (GhostbustersError, OSError):
        return None


@contextmanager
def worktree_of(rev: str, repo: Path) -> Iterator[tuple[Path, str]]:
    """``(folder, commit)``: ``rev`` of ``repo`` checked out in a temporary detached worktree,
    removed on leaving, whatever happens inside."""
    try:
        git("rev-parse", "--is-inside-work-tree", cwd=repo)
    except (GhostbustersError, OSError):
        raise GhostbustersError(f"{repo} is not a git checkout: --against needs one") from None
    try:
        commit = git("rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}", cwd=repo)
    except GhostbustersError:
        raise GhostbustersError(f"unknown revision {rev!r} in {repo}") from None
    with tempfile.TemporaryDirectory(prefix="ghostbusters-against-") as tmp:
        tree = Path(tmp) / "tree"
        git("worktree", "add", "--detach", "--quiet", str(tree), commit, cwd=repo)
        try:
            yield tree, commit
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=repo,
                           capture_output=True)
            subprocess.run(["git", "worktree", "prune"], cwd=repo, capture_output=True)


def child_env(tree: Path, extra: dict[str, str]) -> dict[str, str]:
    """The environment of a child: ``tree``'s package, no display, only the caller's own
    switches (a ``GHOSTBUSTERS_NUMBA`` of the caller's would change what is measured)."""
    env = {k: v for k, v in os.environ.items() if k != "GHOSTBUSTERS_NUMBA"}
    return {**env, "PYTHONPATH": str(tree), "SDL_VIDEODRIVER": "dummy",
            "SDL_AUDIODRIVER": "dummy", "PYTHONHASHSEED": "0", **extra}


def check_tree(tree: Path) -> None:
    """Fail unless a child with ``tree`` on its path imports that tree's package."""
    where = subprocess.run([sys.executable, "-c", _WHERE], env=child_env(tree, {}),
                           cwd=tempfile.gettempdir(), capture_output=True, text=True)
    expected = (tree / "ghostbusters" / "__init__.py").resolve()
    if where.returncode != 0 or Path(where.stdout.strip()) != expected:
        raise GhostbustersError(f"{tree} does not provide the ghostbusters package that a child "
                                f"process imports (it got {where.stdout.strip() or 'none'})")
