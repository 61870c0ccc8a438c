"""The real exit path: ``python -m ghostbusters`` and the console script as processes, fuzzed
arguments and Ctrl-C / SIGTERM at random moments. Every exit code is 0, 1, 2, 130 or 143;
stderr never holds a traceback; a signal leaves no temporary file behind.

A signal is sent once the process has loaded the package's first module (``-X importtime``
says when, see ``tests/fuzzing.py``): before that the interpreter itself is starting up.
"""

from __future__ import annotations

import itertools
import signal
import time

import pytest
from fuzzing import (
    describe,
    every_argv,
    finish,
    make_record,
    problems,
    sandbox,
    start_process,
    wait_ready,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ghostbusters.cli import build_parser

#: Processes the property test starts (each ~0.5 s of start-up).
PROCESS_EXAMPLES = 14
#: Work long enough (minutes) for a signal to land in the middle of it (games, records being
#: written, a comparison's JSON).
LONG_WORK = [["run", "-n", "100000"], ["run", "-n", "2000", "--record", "games/g.json"],
             ["compare", "-n", "300", "--out", "cmp.json"]]
CODES = {0, 1, 2, 130, 143}


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    base = tmp_path_factory.mktemp("fuzz-processes")
    record = make_record(tmp_path_factory.mktemp("fuzz-process-record"))
    counter = itertools.count()
    return lambda: sandbox(base / f"run-{next(counter)}", record)


def _leftovers(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob(".*.tmp"))


@pytest.mark.parametrize("entry", ["-m", "script"])
@pytest.mark.parametrize("delay", [0.0, 0.05, 0.15, 0.3])
def test_ctrl_c_while_starting_up_is_one_line_and_exit_130(tmp_path, entry, delay):
    process = start_process(["run", "-n", "100000"], tmp_path, entry)
    before = wait_ready(process)
    time.sleep(delay)  # the package's heavy imports take longer than this
    process.send_signal(signal.SIGINT)
    outcome = finish(process, ["run", "-n", "100000"], before)
    assert outcome.code == 130, describe(outcome, [f"exit {outcome.code}"])
    assert outcome.err.splitlines() == ["ghostbusters: interrupted"], outcome.err


@pytest.mark.parametrize("entry", ["-m", "script"])
def test_sigterm_while_starting_up_is_one_line_and_exit_143(tmp_path, entry):
    process = start_process(["run", "-n", "100000"], tmp_path, entry)
    before = wait_ready(process)
    process.send_signal(signal.SIGTERM)
    outcome = finish(process, ["run", "-n", "100000"], before)
    assert outcome.code == 143 and outcome.err.splitlines() == ["ghostbusters: terminated"]


ARGVS = every_argv(build_parser()).filter(lambda argv: not any("\x00" in a for a in argv))


STOPS = {signal.SIGINT: 130, signal.SIGTERM: 143}
DELAYS = st.sampled_from([0.0, 0.1, 0.3, 0.6, 1.0, 2.0])
#: Fuzzed arguments, signalled or not; or long work, always signalled (else it runs minutes).
RUNS = st.one_of(st.tuples(ARGVS, st.sampled_from([None, *STOPS]), DELAYS),
                 st.tuples(st.sampled_from(LONG_WORK), st.sampled_from(list(STOPS)), DELAYS))


@settings(max_examples=PROCESS_EXAMPLES, deadline=None, derandomize=True, database=None,
          suppress_health_check=list(HealthCheck), print_blob=False)
@given(run=RUNS)
def test_a_process_exits_0_1_2_130_or_143_whatever_arrives(folders, run):
    argv, stop, delay = run
    folder = folders()
    process = start_process(argv, folder)
    before = wait_ready(process)
    if stop is not None:
        time.sleep(delay)
        if process.poll() is None:
            process.send_signal(stop)
    outcome = finish(process, argv, before)
    found = problems(outcome, CODES)
    if stop is None and outcome.code in (130, 143):
        found.append("a signal's exit code, with no signal sent")
    if argv in LONG_WORK and outcome.code != STOPS[stop]:
        found.append(f"exit code {outcome.code}, not {STOPS[stop]}, for work the signal stopped")
    found += [f"left behind {name}" for name in _leftovers(folder)]
    assert not found, describe(outcome, found) + f"\n  signal {stop} after {delay} s"
