"""The grade as people and Gradescope read it.

- :func:`shown` -- text from the submission (what it printed, its exceptions, names, its file's
  name) as it may reach a report or a terminal: every control or invisible character (escape
  sequences, carriage returns, bidirectional overrides) spelled out as in ``repr`` (``\\x1b``,
  ``\\r``), so nothing the code prints can move the cursor, recolour or overwrite a line, and
  each line of it is prefixed, so none can pass for a line of the report.
- :func:`sandbox_line` -- ``sandbox: ...``: the layers that held on this machine, and those
  that did not (the terminal's, i.e. the instructor's, view; never the student's results).
- :func:`reproduce_line` -- the command that re-runs one question verbosely: in the terminal
  with the file's path and ``--cases``; for the student (results.json) with the file's own
  name and the public question, a command they can run on their machine.
- :func:`format_case` -- one case: PASS/FAIL, its points, and after a failure the reason,
  where (map, seed; the reason names the turn and the ghost) and how to reproduce it.
- :func:`format_header` / :func:`format_summary` / :func:`format_report` -- the terminal
  report: the header (file, sandbox, an import error once), every case once, then the score
  per question and the total.
- :func:`gradescope_results` -- Gradescope's ``results.json``: ``tests`` (one per case: name,
  number, score, max_score, status, output, visibility), the total ``score``, ``output``,
  ``execution_time``; all of it student-facing, so no server path and no sandbox line (those
  are in the run's stdout, ``stdout_visibility`` hidden: the instructor's view, and in
  ``extra_data``).
- :func:`write_json` -- write it through :mod:`ghostbusters.files` (atomically, never through
  a symlink, an existing file only with ``force``).
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path
from typing import Any

from ghostbusters.files import write_text
from ghostbusters.grading.grader import CaseResult, GradeReport


def _points(x: float) -> str:
    return f"{x:g}"


def _escape(ch: str) -> str:
    return ch if ch.isprintable() or ch == "\t" else repr(ch)[1:-1]


def shown(text: str, lines: bool = False) -> str:
    """``text`` with every control or invisible character spelled out (``\\x1b``, ``\\r``,
    ``\\u202e``); with ``lines`` the newlines are kept, otherwise they are spelled out too (a
    one-line reason stays one line)."""
    text = str(text)
    if text.isprintable():
        return text
    if lines:
        return "\n".join(shown(line) for line in text.split("\n"))
    return "".join(_escape(ch) for ch in text)


def printed_lines(output: str, limit: int | None = None) -> list[str]:
    """What the code printed, line by line, each :func:`shown` (at most ``limit`` lines)."""
    rows = shown(output.strip("\n"), lines=True).split("\n")
    return rows if limit is None else rows[:limit]


def sandbox_line(report: GradeReport) -> str:
    """One line: what isolated the student's code on this machine."""
    if report.sandbox is None:
        return "sandbox: not started"
    held, missing = report.sandbox
    line = "sandbox: " + "; ".join(held)
    return line + (f" -- NOT held here: {'; '.join(missing)}" if missing else "")


def reproduce_line(report: GradeReport, question: str, student: bool = False) -> str:
    """The command that re-runs ``question`` with every detail: the grader's (the file's path,
    ``--cases``, ``--add-cases``), or with ``student`` the one the student runs at home (their file's own name
    and the public cases: no path of the machine that graded it)."""
    if student:
        return shown(shlex.join(["ghostbusters", "grade", Path(report.path).name,
                                 "--questions", question, "--verbose"]))
    cmd = ["ghostbusters", "grade", report.path, "--questions", question, "--verbose"]
    if report.cases_dir:
        cmd += ["--cases", report.cases_dir]
    for more in report.more_cases:
        cmd += ["--add-cases", more]
    return shown(shlex.join(cmd))


def format_case(result: CaseResult, report: GradeReport | None = None,
                verbose: bool = False) -> str:
    """A case's line; after a failure (or with ``verbose``) the reason, where, how to rerun."""
    mark = "PASS" if result.passed else "FAIL"
    c = result.case
    lines = [f"  {mark}  {c.question}.{c.number} {shown(c.name)} "
             f"({_points(result.score)}/{_points(c.points)})"]
    if not result.passed or verbose:
        lines.append(f"        {shown(result.message)}")
    if not result.passed and result.where and not result.message.startswith("not "):
        lines.append(f"        {result.where}")
        if report is not None:
            lines.append(f"        reproduce: {reproduce_line(report, c.question)}")
    if verbose and not result.passed and c.map is not None:
        lines += [f"        | {row}" for row in c.map.strip("\n").splitlines()]
    if result.output and (verbose or not result.passed):
        lines += [f"        printed: {x[:100]}"
                  for x in printed_lines(result.output, 20 if verbose else 3)]
    return "\n".join(lines)


def format_header(report: GradeReport) -> str:
    lines = [f"Grading {shown(report.path)}", sandbox_line(report)]
    if report.import_error:
        lines.append(f"the module does not import: {shown(report.import_error)}")
    return "\n".join(lines)


def format_summary(report: GradeReport) -> str:
    """The score per question and the total (no case lines)."""
    lines = [""]
    if report.interrupted:
        lines.append("interrupted: the cases not graded score 0")
    if report.error:
        lines.append(f"grading stopped: {shown(report.error)}")
    for q in report.questions:
        lines.append(f"{q.id}  {q.title}: {_points(report.question_score(q.id))}"
                     f"/{_points(q.points)}")
    lines.append(f"Total: {_points(report.score)}/{_points(report.max_score)}"
                 f"  ({report.seconds:.1f} s)")
    return "\n".join(lines)


def format_report(report: GradeReport, verbose: bool = False) -> str:
    """The whole report as text: header, every case once (by question), summary."""
    lines = [format_header(report)]
    for q in report.questions:
        lines.append(f"\n{q.id}  {q.title}")
        lines += [format_case(r, report, verbose) for r in report.results
                  if r.case.question == q.id]
    return "\n".join(lines) + "\n" + format_summary(report)


def gradescope_results(report: GradeReport) -> dict[str, Any]:
    """Gradescope's results.json as a dict."""
    tests = []
    for r in report.results:
        c = r.case
        output = ("passed: " if r.passed else "failed: ") + shown(r.message)
        if not r.passed and r.where and not r.message.startswith("not "):
            output += (f"\n{r.where}\n"
                       f"reproduce: {reproduce_line(report, c.question, student=True)}")
        if r.output:
            output += "\n\nyour code printed:\n" + "\n".join(f"| {x}"
                                                              for x in printed_lines(r.output))
        tests.append({
            "name": f"{c.question} {c.name}",
            "number": f"{c.question[1:] if c.question[1:].isdigit() else c.question}.{c.number}",
            "score": r.score,
            "max_score": c.points,
            "status": "passed" if r.passed else "failed",
            "output": output,
            "visibility": "visible",
            "execution_time": round(r.seconds, 3),
        })
    summary = [f"{q.id} {q.title}: {_points(report.question_score(q.id))}/{_points(q.points)}"
               for q in report.questions]
    head = []
    if report.import_error:
        head.append(f"The module does not import: {shown(report.import_error)}")
    if report.interrupted:
        head.append("Grading was interrupted: the cases not graded score 0.")
    if report.error:
        head.append(f"Grading stopped: {shown(report.error)}")
    return {
        "score": report.score,
        "output": "\n".join(head + summary),
        "execution_time": round(report.seconds, 3),
        "visibility": "visible",
        # the run's stdout (the terminal report: sandbox line, server paths) is the
        # instructor's view
        "stdout_visibility": "hidden",
        "extra_data": {"sandbox": sandbox_line(report)},
        "tests": tests,
    }


def write_json(report: GradeReport, path: str | Path, force: bool = False) -> None:
    """Write :func:`gradescope_results` to ``path`` through :func:`ghostbusters.files.write_text`
    (whole or not at all; an existing file only with ``force``)."""
    write_text(path, json.dumps(gradescope_results(report), indent=2) + "\n", force=force,
               what="--json")
