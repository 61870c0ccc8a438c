"""The grade as people and Gradescope read it.

- :func:`format_case` / :func:`format_report` -- the terminal report: one line per question
  with its score, one per case with PASS/FAIL and the reason, and the total.
- :func:`gradescope_results` -- Gradescope's ``results.json``: ``tests`` (one per case: name,
  number, score, max_score, output, visibility), the total ``score``, ``output``,
  ``execution_time``.
- :func:`write_json` -- write it (always, also when nothing imported).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ghostbusters.files import write_text
from ghostbusters.grading.grader import CaseResult, GradeReport


def _points(x: float) -> str:
    return f"{x:g}"


def format_case(result: CaseResult) -> str:
    """One line for a case (the reason follows a failure)."""
    mark = "PASS" if result.passed else "FAIL"
    c = result.case
    line = f"  {mark}  {c.question}.{c.number} {c.name} ({_points(result.score)}/{_points(c.points)})"
    return line + ("" if result.passed else f"\n        {result.message}")


def format_report(report: GradeReport, verbose: bool = False) -> str:
    """The whole report as text."""
    lines = [f"Grading {report.path}"]
    if report.import_error:
        lines.append(f"  the module does not import: {report.import_error}")
    if report.interrupted:
        lines.append("  interrupted: the cases not graded score 0")
    for q in report.questions:
        got = report.question_score(q.id)
        lines.append("")
        lines.append(f"{q.id}  {q.title}: {_points(got)}/{_points(q.points)}")
        for r in report.results:
            if r.case.question != q.id:
                continue
            lines.append(format_case(r))
            if verbose and r.passed:
                lines.append(f"        {r.message}")
            if r.output and (verbose or not r.passed):
                first = r.output.strip().splitlines()[:3]
                lines += [f"        | {x[:100]}" for x in first]
    lines.append("")
    lines.append(f"Total: {_points(report.score)}/{_points(report.max_score)}"
                 f"  ({report.seconds:.1f} s)")
    return "\n".join(lines)


def gradescope_results(report: GradeReport) -> dict[str, Any]:
    """Gradescope's results.json as a dict."""
    tests = []
    for r in report.results:
        c = r.case
        output = ("passed: " if r.passed else "failed: ") + r.message
        if r.output:
            output += "\n\nyour code printed:\n" + r.output
        tests.append({
            "name": f"{c.question} {c.name}",
            "number": f"{c.question[1:] if c.question[1:].isdigit() else c.question}.{c.number}",
            "score": r.score,
            "max_score": c.points,
            "output": output,
            "visibility": "visible",
            "execution_time": round(r.seconds, 3),
        })
    summary = [f"{q.id} {q.title}: {_points(report.question_score(q.id))}/{_points(q.points)}"
               for q in report.questions]
    if report.import_error:
        summary.insert(0, f"The module does not import: {report.import_error}")
    if report.interrupted:
        summary.insert(0, "Grading was interrupted: the cases not graded score 0.")
    return {
        "score": report.score,
        "output": "\n".join(summary),
        "execution_time": round(report.seconds, 3),
        "visibility": "visible",
        "stdout_visibility": "hidden",
        "tests": tests,
    }


def write_json(report: GradeReport, path: str | Path, force: bool = False) -> None:
    """Write :func:`gradescope_results` to ``path`` through :func:`ghostbusters.files.write_text`
    (whole or not at all; an existing file only with ``force``)."""
    write_text(path, json.dumps(gradescope_results(report), indent=2) + "\n", force=force,
               what="--json")
