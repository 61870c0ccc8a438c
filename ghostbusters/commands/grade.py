"""The ``grade``, ``starter`` and ``gradescope-bundle`` subcommands (argument parsing and
output only; the work is elsewhere).

``grade`` exit codes: 0 only at full marks, 1 when a test failed (or grading failed), 2 for
bad usage, 130 when interrupted (Ctrl-C, SIGTERM, SIGHUP). With ``--json`` the results file is
written in every one of those cases but bad usage, after every student process is gone.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
from collections.abc import Iterator
from pathlib import Path

from ghostbusters.cli import bounded_float, bounded_int
from ghostbusters.errors import GhostbustersError
from ghostbusters.files import check_input, check_output

#: The longest time limit per case: a day (beyond it a limit means nothing).
MAX_TIMEOUT = 86400.0
#: The whole run's default budget: Gradescope kills an autograder after 10 minutes by default,
#: with no results; 8 leave 2 for the image's start, the grader's own and the results file.
TOTAL_TIMEOUT = 480.0
#: The most runs --calibrate takes (1,000 take about a minute; a million, most of a day).
MAX_RUNS = 1_000_000


@contextlib.contextmanager
def _signals_ignored() -> Iterator[None]:
    """No signal may cut the block short (main thread only)."""
    signals = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    try:
        previous = {s: signal.signal(s, signal.SIG_IGN) for s in signals}
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def cmd_grade(args: argparse.Namespace) -> int:
    from ghostbusters.grading.cases import load_questions
    from ghostbusters.grading.grader import (
        NOT_RUN,
        CaseResult,
        GradeReport,
        Interrupted,
        check_student_path,
        grade,
        interrupt_on_signals,
        select_questions,
    )
    from ghostbusters.grading.report import (
        format_case,
        format_summary,
        sandbox_line,
        shown,
        write_json,
    )

    folder = check_input(args.cases, "--cases", "folder") if args.cases is not None else None
    more = tuple(check_input(m, "--add-cases", "folder") for m in args.add_cases or ())
    hide = tuple(check_input(h, "--hide", "folder") for h in args.hide or ())
    if args.calibrate:
        if folder is None:  # never the installed package's own case files
            raise GhostbustersError("--calibrate writes into the case files of a --cases "
                                    "folder: give --cases DIR (copy the shipped cases there "
                                    "first)")
        return _calibrate(args, folder)
    if args.path is None:
        raise GhostbustersError("grade: give the student's .py file (or --calibrate CASE)")
    check_student_path(args.path)
    wanted = args.questions.split(",") if args.questions is not None else None
    select_questions(load_questions(folder, more), wanted)  # fail before starting any process
    if args.json:
        check_json_path(Path(args.json), force=args.force)

    questions = select_questions(load_questions(folder, more), wanted)
    titles = {q.id: q.title for q in questions}
    shell = GradeReport(path=str(args.path), questions=questions,
                        cases_dir=str(folder) if folder else None,
                        more_cases=tuple(str(m) for m in more))
    seen: set[str] = set()

    def progress(result: CaseResult) -> None:  # each case once, as it is known
        if args.quiet:
            return
        q = result.case.question
        if q not in seen:
            seen.add(q)
            print(f"\n{q}  {titles[q]}", flush=True)
        print(format_case(result, shell, args.verbose), flush=True)

    try:
        with interrupt_on_signals():  # also before the first case and after the last
            print(f"Grading {shown(args.path)}", flush=True)
            report = grade(args.path, wanted, timeout=args.timeout, folder=folder,
                           progress=progress, hide=hide,
                           total_timeout=args.total_timeout, more=more)
    except GhostbustersError:
        raise
    except (KeyboardInterrupt, Interrupted):  # outside grade()'s loop: nothing was graded
        shell.interrupted = True
        shell.results = [CaseResult(c, False, NOT_RUN) for q in questions for c in q.cases]
        report = shell
    except Exception as exc:  # a grader-side failure: still a results file, every case 0
        shell.error = f"grader error: {type(exc).__name__}: {exc}"
        shell.results = [CaseResult(c, False, f"not run: {shell.error}")
                         for q in questions for c in q.cases]
        report = shell
    with _signals_ignored():  # the summary and the results file, whatever arrives now
        if not args.quiet:  # the layers are the instructor's business, not the summary's
            print("\n" + sandbox_line(report))
        if report.import_error:
            print(f"the module does not import: {shown(report.import_error)}")
        print(format_summary(report).lstrip("\n"))
        if args.json:
            try:
                write_json(report, args.json, args.force)
            except OSError as exc:
                raise GhostbustersError(f"--json {args.json}: {exc.strerror}") from None
            print(f"wrote {args.json}")
    if report.interrupted:
        return 130
    return 0 if report.full_marks else 1


def _calibrate(args: argparse.Namespace, folder: Path) -> int:
    from ghostbusters.grading.calibration import calibrate_case

    print(calibrate_case(args.calibrate, folder, runs=args.runs))
    return 0


def check_json_path(path: Path, force: bool) -> None:
    """Fail before grading if ``--json`` cannot be written or would replace a file unasked."""
    check_output(path, force=force, what="--json")


def cmd_starter(args: argparse.Namespace) -> int:
    from ghostbusters.grading.starter import write_starter

    path = write_starter(args.dir, force=args.force)
    print(f"wrote {path}")
    print(f"grade it with: ghostbusters grade {path}")
    return 0


def cmd_bundle(args: argparse.Namespace) -> int:
    from ghostbusters.grading.bundle import write_bundle

    folder = Path(args.cases) if args.cases else None
    more = tuple(check_input(m, "--add-cases", "folder") for m in args.add_cases or ())
    path = write_bundle(Path(args.out), folder, force=args.force, more=more)
    print(f"wrote {path} (upload it as the Gradescope autograder)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("grade", help="grade a student's inference module (headless)",
                       description="Grade a student's inference module against the test cases; "
                                   "the student's code runs in a sandboxed process with a time "
                                   "limit per test. Exit code 0 only at full marks, 1 when a "
                                   "test failed, 2 for bad usage, 130 when interrupted.")
    p.add_argument("path", nargs="?", default=None,
                   help="the student's .py file (see `ghostbusters starter`)")
    p.add_argument("--questions", default=None,
                   help="comma-separated questions to grade, e.g. q1,q3 (default all)")
    p.add_argument("--cases", default=None, metavar="DIR",
                   help="a folder of (hidden) case files instead of the shipped ones")
    p.add_argument("--add-cases", action="append", metavar="DIR",
                   help="a folder of more question files (one TOML file a question), graded "
                        "with the shipped ones or --cases' (repeatable)")
    p.add_argument("--hide", action="append", metavar="DIR",
                   help="a folder the student's code must not see (repeatable)")
    p.add_argument("--json", default=None, metavar="FILE",
                   help="also write Gradescope's results.json format to FILE")
    p.add_argument("--force", action="store_true", help="replace an existing --json file")
    p.add_argument("--timeout", type=bounded_float(0, MAX_TIMEOUT), default=20.0, metavar="S",
                   help=f"seconds allowed per test case, start-up not counted, at most "
                        f"{MAX_TIMEOUT:g} (default 20)")
    p.add_argument("--total-timeout", type=bounded_float(0, MAX_TIMEOUT), default=TOTAL_TIMEOUT,
                   metavar="S",
                   help=f"seconds for the whole run; the tests left then fail with that reason and "
                        f"the results are still written (default {TOTAL_TIMEOUT:g}: Gradescope's "
                        f"default limit is 10 minutes)")
    p.add_argument("--verbose", "-v", action="store_true",
                   help="show details of passed cases too, and the maps of failed ones")
    p.add_argument("--quiet", "-q", action="store_true",
                   help="only the summary (no case lines, no sandbox line)")
    p.add_argument("--calibrate", default=None, metavar="CASE",
                   help="recompute the tv bounds of a particle case (e.g. q6.2) from runs of "
                        "the lecture's filter and write them into its case file in --cases DIR "
                        "(required)")
    p.add_argument("--runs", type=bounded_int(10, MAX_RUNS), default=1000,
                   help=f"runs for --calibrate, 10 to {MAX_RUNS:,} (default 1000)")
    p.set_defaults(handler=cmd_grade)

    p = sub.add_parser("starter", help="write the student template into a folder",
                       description="Write student_inference.py, the template students fill in "
                                   "for `ghostbusters grade`.")
    p.add_argument("dir", help="the folder to write into (created if missing)")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.set_defaults(handler=cmd_starter)

    p = sub.add_parser("gradescope-bundle", help="write a Gradescope autograder zip",
                       description="Write the autograder zip Gradescope expects: setup.sh, "
                                   "run_autograder, this package and the cases.")
    p.add_argument("out", help="the .zip to write")
    p.add_argument("--cases", default=None, metavar="DIR",
                   help="the case files to grade with (default the shipped ones)")
    p.add_argument("--add-cases", action="append", metavar="DIR",
                   help="a folder of more question files to bundle with them (repeatable)")
    p.add_argument("--force", action="store_true", help="replace an existing zip")
    p.set_defaults(handler=cmd_bundle)
