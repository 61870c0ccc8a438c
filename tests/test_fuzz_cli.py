"""Fuzz the command line in this process: every command and option the parser defines (read
from the parser object, see ``tests/fuzzing.py``) with hostile values. No invocation may let an
exception out, print a traceback, exit other than 0, 1 or 2, hang or write outside its sandbox.

Hypothesis is derandomized (the same invocations on every run: CI is reproducible) and keeps
no database; each invocation gets a fresh sandbox folder as its current folder. A deeper run
here: ``FUZZ_CLI=20000 pytest tests/test_fuzz_cli.py`` (``FUZZ_RECORDS`` for the records).
"""

from __future__ import annotations

import argparse
import itertools
import os

import pytest
from fuzzing import (
    CAPS,
    describe,
    every_argv,
    grammar,
    invoke,
    make_record,
    problems,
    sandbox,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ghostbusters.cli import build_parser

#: In-process invocations per run (with the record fuzz, over the 1,000 CI must run).
CLI_EXAMPLES = int(os.environ.get("FUZZ_CLI", 700))
PARSER = build_parser()
#: Hostile values anywhere, or (a third of the time) values that fit each option, so that more
#: invocations get past the parser into the work.
ARGVS = st.one_of(every_argv(PARSER), every_argv(PARSER), every_argv(PARSER, hostile_too=False))
FUZZ = settings(max_examples=CLI_EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=list(HealthCheck), print_blob=False)


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    base = tmp_path_factory.mktemp("fuzz-cli")
    record = make_record(tmp_path_factory.mktemp("fuzz-record"))
    counter = itertools.count()
    return lambda: sandbox(base / f"run-{next(counter)}", record)


def test_the_grammar_is_the_parser_s_own():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    sub.choices["run"].add_argument("--brand-new", type=int)  # a new option is fuzzed unasked
    top, commands = grammar(parser)
    assert set(commands) == set(sub.choices)
    flags = {f for s in commands["run"].options for f in s.flags}
    assert {"--brand-new", "--max-moves", "-n", "--record", "--memory-budget"} <= flags
    assert [s.flags for s in commands["replay"].positionals] == [()]
    assert {"--debug", "--version", "--memory-budget"} <= {f for s in top.options for f in s.flags}
    assert set(CAPS) <= {f for c in commands.values() for s in c.options for f in s.flags}


@FUZZ
@given(argv=ARGVS)
def test_no_invocation_crashes_hangs_or_writes_outside_its_folder(argv, folders):
    outcome = invoke(argv, folders())
    found = problems(outcome, {0, 1, 2})
    assert not found, describe(outcome, found)
