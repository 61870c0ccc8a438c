"""``ghostbusters gradescope-bundle OUT.zip [--cases DIR]``: the autograder zip Gradescope expects.

Gradescope unpacks the zip into ``/autograder/source``, runs ``setup.sh`` once when it builds
the image, then ``run_autograder`` for each submission, which must leave
``/autograder/results/results.json``. The zip holds:

- ``setup.sh`` -- installs Python if needed and makes a virtual environment
  (``GHOSTBUSTERS_VENV``, default ``/opt/ghostbusters-venv``) with the grader's dependencies
  (numpy, tabulate, tqdm): PEP 668 images refuse the system ``pip``.
- ``run_autograder`` -- finds the student's ``.py`` in ``/autograder/submission`` and runs
  ``ghostbusters grade`` on it with the bundled cases (hidden from the student's process with
  the bundled package source), ``--json`` into the results folder. If the grader itself cannot
  run, it still writes a results.json (score 0, the reason). It runs the environment's
  Python; ``GHOSTBUSTERS_AUTOGRADER_ROOT`` replaces ``/autograder`` and ``GHOSTBUSTERS_PYTHON``
  the interpreter (for testing it locally). Its terminal report (the sandbox line, server
  paths) is the run's stdout, which Gradescope shows instructors only.
- ``ghostbusters/`` -- this package (with the shipped maps), run from the source folder.
- ``cases/`` -- the case files (``--cases DIR``, default the shipped ones, and those of every
  ``--add-cases DIR``).
"""

from __future__ import annotations

import io
import stat
import zipfile
from pathlib import Path

from ghostbusters.errors import GhostbustersError
from ghostbusters.files import check_output, write_bytes
from ghostbusters.grading.cases import cases_dir, load_questions

SETUP_SH = """#!/usr/bin/env bash
# Gradescope runs this once, as root, when it builds the autograder image. The grader's
# dependencies go into a virtual environment of their own: images that follow PEP 668 refuse
# installs into the system Python.
set -euo pipefail
VENV="${GHOSTBUSTERS_VENV:-/opt/ghostbusters-venv}"
if ! command -v python3 >/dev/null 2>&1 || ! python3 -c 'import ensurepip, venv' 2>/dev/null; then
    apt-get update && apt-get install -y python3 python3-venv
fi
python3 -m venv "$VENV"
"$VENV/bin/python" -m pip install --upgrade 'numpy>=1.24' 'tabulate>=0.9' 'tqdm>=4.64' \\
    "tomli>=1.1; python_version < '3.11'"
chmod -R a+rX "$VENV"  # the submission's unprivileged user runs this Python too
"""

RUN_AUTOGRADER = """#!/usr/bin/env bash
# Gradescope runs this for every submission; it must leave results/results.json.
set -u
ROOT="${GHOSTBUSTERS_AUTOGRADER_ROOT:-/autograder}"
PY="${GHOSTBUSTERS_PYTHON:-${GHOSTBUSTERS_VENV:-/opt/ghostbusters-venv}/bin/python}"
RESULTS="$ROOT/results/results.json"
mkdir -p "$ROOT/results"
fail() {  # a results.json that says why grading could not run
    "$PY" - "$RESULTS" "$1" <<'EOF' || printf '{"score": 0, "output": "grading failed"}\\n' > "$RESULTS"
import json, sys
json.dump({"score": 0, "output": sys.argv[2], "tests": []}, open(sys.argv[1], "w"))
EOF
    exit 0
}
FILE="$(find "$ROOT/submission" -maxdepth 3 -name 'student_inference.py' -type f | head -n 1)"
[ -n "$FILE" ] || FILE="$(find "$ROOT/submission" -maxdepth 1 -name '*.py' -type f | head -n 1)"
[ -n "$FILE" ] || fail "No student_inference.py in the submission."
cd "$ROOT/source"
PYTHONPATH="$ROOT/source" "$PY" -m ghostbusters grade "$FILE" --cases "$ROOT/source/cases" \\
    --hide "$ROOT/source" --json "$RESULTS" --force
code=$?
if [ "$code" -eq 2 ] || [ ! -s "$RESULTS" ]; then
    fail "The grader could not run (exit code $code)."
fi
exit 0
"""


def _package_files() -> list[tuple[str, Path]]:
    """(name in the zip, file) for the package and its maps."""
    import ghostbusters
    from ghostbusters.board import shipped_layouts

    root = Path(ghostbusters.__file__).resolve().parent
    out = [(f"ghostbusters/{p.relative_to(root).as_posix()}", p) for p in sorted(root.rglob("*"))
           if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"
           and not p.relative_to(root).as_posix().startswith("layouts/")]
    out += [(f"ghostbusters/layouts/{path.name}", path)
            for _, path in sorted(shipped_layouts().items())]
    return out


def write_bundle(out: Path, folder: Path | None = None, force: bool = False,
                 more: tuple[Path, ...] = ()) -> Path:
    """Write the zip to ``out`` through :mod:`ghostbusters.files` (atomically, readable by its
    owner only -- it holds the hidden cases; an existing file only with ``force``)."""
    if out.suffix != ".zip":
        raise GhostbustersError(f"{out}: the bundle is a .zip")
    check_output(out, force=force, what="the bundle")
    questions = load_questions(folder, more)  # refuse bad cases before writing anything
    case_files = [q.path or (folder or cases_dir()) / q.source for q in questions.values()]
    names = [p.name for p in case_files]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:  # one cases/ folder in the zip
        raise GhostbustersError(f"two question files are called {twice[0]}: rename one")
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        for name, text in (("setup.sh", SETUP_SH), ("run_autograder", RUN_AUTOGRADER)):
            info = zipfile.ZipInfo(name)
            info.external_attr = (stat.S_IFREG | 0o755) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, text)
        for path in case_files:
            z.write(path, f"cases/{path.name}")
        for name, path in _package_files():
            z.write(path, name)
    write_bytes(out, buffer.getvalue(), force=force, what="the bundle", mode=0o600)
    return out
