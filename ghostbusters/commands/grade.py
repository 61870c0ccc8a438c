"""The ``grade`` and ``starter`` subcommands (argument parsing only; the work is elsewhere)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ghostbusters.cli import bounded_float
from ghostbusters.files import check_output

#: The longest time limit per case: a day (beyond it a limit means nothing).
MAX_TIMEOUT = 86400.0


def cmd_grade(args: argparse.Namespace) -> int:
    from ghostbusters.grading.cases import load_questions
    from ghostbusters.grading.grader import check_student_path, grade, select_questions
    from ghostbusters.grading.report import format_case, format_report, write_json

    check_student_path(args.path)
    wanted = args.questions.split(",") if args.questions is not None else None
    select_questions(load_questions(), wanted)  # fail before starting any process
    if args.json:
        check_json_path(Path(args.json), force=args.force)

    def progress(result):  # one line per case while it runs, on stderr
        if not args.quiet:
            print(format_case(result).splitlines()[0], file=sys.stderr, flush=True)

    report = grade(args.path, wanted, timeout=args.timeout, progress=progress)
    print(format_report(report, verbose=args.verbose))
    if args.json:
        write_json(report, args.json, force=args.force)
        print(f"wrote {args.json}")
    return 130 if report.interrupted else 0


def check_json_path(path: Path, force: bool) -> None:
    """Fail before grading if ``--json`` cannot be written or would replace a file unasked."""
    check_output(path, force=force, what="--json")


def cmd_starter(args: argparse.Namespace) -> int:
    from ghostbusters.grading.starter import write_starter

    path = write_starter(args.dir, force=args.force)
    print(f"wrote {path}")
    print(f"grade it with: ghostbusters grade {path}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("grade", help="grade a student's inference module (headless)",
                       description="Grade a student's inference module against the shipped "
                                   "test cases; every test runs in a separate process with a "
                                   "time limit.")
    p.add_argument("path", help="the student's .py file (see `ghostbusters starter`)")
    p.add_argument("--questions", default=None,
                   help="comma-separated questions to grade, e.g. q1,q3 (default all)")
    p.add_argument("--json", default=None, metavar="FILE",
                   help="also write Gradescope's results.json format to FILE")
    p.add_argument("--force", action="store_true", help="replace an existing --json file")
    p.add_argument("--timeout", type=bounded_float(0, MAX_TIMEOUT), default=20.0, metavar="S",
                   help=f"seconds allowed per test case, at most {MAX_TIMEOUT:g} (default 20)")
    p.add_argument("--verbose", "-v", action="store_true",
                   help="show details of passed cases too")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress lines on stderr")
    p.set_defaults(handler=cmd_grade)

    p = sub.add_parser("starter", help="write the student template into a folder",
                       description="Write student_inference.py, the template students fill in "
                                   "for `ghostbusters grade`.")
    p.add_argument("dir", help="the folder to write into (created if missing)")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.set_defaults(handler=cmd_starter)
