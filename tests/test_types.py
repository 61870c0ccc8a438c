"""The type check (``mypy``, run by ``.ci/run``) refuses the plug-in mistake it is there for.

``AGENTS.register(name, target, "description")`` once passed the description as the
aliases, so every letter of it was an alias (``--agent e`` played the clairvoyant). The
run-time guard is :class:`ghostbusters.registry.Entry`'s; this test shows the checker
reports the same mistakes before anything runs: a description passed by position where
only keywords are taken, and a string where a tuple of names is expected. It also refuses a
write to an inference module's ``resets`` (the base class's count).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("mypy")

ROOT = Path(__file__).resolve().parents[1]

SNIPPET = '''\
from ghostbusters.registry import Registry

AGENTS = Registry("agent")
AGENTS.register("good", "pkg.module:Agent", aliases=("g",), help="a good entry")
AGENTS.register("positional", "pkg.module:Agent", "a description")
AGENTS.register("string", "pkg.module:Agent", aliases="abc")
'''


def _mypy(tmp_path: Path, src: Path, text: str) -> subprocess.CompletedProcess[str]:
    src.write_text(textwrap.dedent(text))
    env = {**os.environ, "MYPYPATH": str(ROOT)}  # this checkout's package, not an installed one
    return subprocess.run(
        [sys.executable, "-m", "mypy", "--no-error-summary", "--cache-dir",
         str(tmp_path / "cache"), str(src)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


def test_the_checker_refuses_a_description_passed_as_the_aliases(tmp_path: Path) -> None:
    src = tmp_path / "snippet.py"
    run = _mypy(tmp_path, src, SNIPPET)
    errors: dict[int, str] = {}
    for line in run.stdout.splitlines():
        if line.startswith(str(src)) and ": error:" in line:
            number = int(line[len(str(src)) + 1:].split(":")[0])
            errors[number] = errors.get(number, "") + line
    assert run.returncode == 1, run.stdout + run.stderr
    assert sorted(errors) == [5, 6], run.stdout  # not line 4, the good one
    assert 'Too many positional arguments for "register" of "Registry"' in errors[5]
    assert 'Argument "aliases" to "register" of "Registry" has incompatible type "str"' in errors[6]


RESETS = '''\
from ghostbusters.inference.exact import ExactInference

module = ExactInference()
module.count_reset()
module.resets += 1
'''


def test_the_checker_refuses_a_write_to_resets(tmp_path: Path) -> None:
    """``resets`` is the base class's count (``count_reset``); a write is refused before
    anything runs, as it is at run time."""
    src = tmp_path / "resets.py"
    run = _mypy(tmp_path, src, RESETS)
    errors = [line for line in run.stdout.splitlines() if ": error:" in line]
    assert run.returncode == 1 and len(errors) == 1, run.stdout + run.stderr
    assert errors[0].startswith(f"{src}:5:") and 'Property "resets"' in errors[0] \
        and "is read-only" in errors[0], errors
