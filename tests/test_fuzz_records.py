"""Fuzz the record schema: a valid game record, mutated (a field replaced by a hostile JSON
value, removed, added, a list cut short or grown, the text cut or corrupted), fed to
``replay`` and ``snapshot --replay`` in this process. Each refusal is one line with exit code
2; nothing lets an exception out, prints a traceback or hangs.

Hypothesis is derandomized (CI replays the same records every run) and keeps no database.
"""

from __future__ import annotations

import copy
import itertools
import json
import os

import pytest
from fuzzing import describe, invoke, make_record, problems
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

#: Mutated records per run (with the CLI fuzz, over the 1,000 invocations CI must run).
RECORD_EXAMPLES = int(os.environ.get("FUZZ_RECORDS", 300))
#: JSON values a record's fields should never hold.
HOSTILE_JSON = [10**400, -(10**400), 2**63, 2**64 + 1, -(2**63) - 1, -1, 0, 1, 7, 1.5, -0.0, 1e308,
                5e-324, float("nan"), float("inf"), float("-inf"), True, False, None, "", "x" * 300,
                "9" * 5000, "smallHunt", "open:3x3", "%%%\n%P%\n%%%", [], {}, [[]], [None] * 3,
                [0] * 5000, [10**400], [[1, 2]] * 3, {"p": 0.5, "q": 1}, {"p": float("nan")}]
COMMANDS = [["replay", "rec.json"], ["replay", "rec.json", "--smooth", "--viterbi"],
            ["replay", "rec.json", "--inference", "particle:20", "--out", "out.json"],
            ["snapshot", "--replay", "rec.json", "out.png"],
            ["snapshot", "--replay", "rec.json", "--turn", "3", "--smoothed", "out.png"],
            ["play", "--replay", "rec.json", "--record", "frames"]]


def _paths(node, here=()):
    yield here
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*here, key))
    elif isinstance(node, list):
        for k, value in enumerate(node[:3]):
            yield from _paths(value, (*here, k))


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    return json.loads(make_record(tmp_path_factory.mktemp("fuzz-records")).read_text())


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    base = tmp_path_factory.mktemp("fuzz-replays")
    counter = itertools.count()

    def fresh():
        folder = base / f"run-{next(counter)}"
        (folder / "frames").mkdir(parents=True)
        return folder

    return fresh


def _mutate(record, mutations):
    data = copy.deepcopy(record)
    for path, op, value in mutations:
        parent, key = data, None
        try:
            for step in path[:-1]:
                parent = parent[step]
            key = path[-1] if path else None
            if key is None:
                data = value if op == "replace" else data
            elif op == "replace":
                parent[key] = value
            elif op == "delete":
                del parent[key]
            elif op == "grow" and isinstance(parent[key], list):
                parent[key] = parent[key] + parent[key][-1:] * 3
            elif op == "cut" and isinstance(parent[key], list):
                parent[key] = parent[key][: len(parent[key]) // 2]
            elif op == "add" and isinstance(parent[key], dict):
                parent[key]["extra"] = value
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed the path
    return data


def _record_text(record, draw_mutations, how, cut):
    text = json.dumps(_mutate(record, draw_mutations))
    if how == "cut":
        return text[: cut % (len(text) + 1)].encode()
    if how == "byte":
        at = cut % len(text)
        return text[:at].encode() + b"\xff" + text[at + 1:].encode()
    if how == "deep":
        head = b'{"format": "ghostbusters-record", "version": 1, "turns": '
        return head + b"[" * 100_000 + b"]" * 100_000 + b"}"
    if how == "twice":
        return text.replace('"seed":', '"seed": 1, "seed":', 1).encode()
    if how == "bom":
        return b"\xef\xbb\xbf" + text.encode()
    if how == "utf16":
        return text.encode("utf-16")
    return text.encode()


def _fields(record):
    return sorted(set(_paths(record)), key=repr)


@settings(max_examples=RECORD_EXAMPLES, deadline=None, derandomize=True, database=None,
          suppress_health_check=list(HealthCheck), print_blob=False)
@given(data=st.data())
def test_a_mutated_record_is_replayed_or_refused_in_one_line(record, folders, data):
    mutation = st.tuples(st.sampled_from(_fields(record)),
                         st.sampled_from(["replace", "replace", "replace", "delete", "grow", "cut",
                                          "add"]),
                         st.sampled_from(HOSTILE_JSON))
    mutations = data.draw(st.lists(mutation, min_size=1, max_size=3), label="mutations")
    how = data.draw(st.sampled_from(["json"] * 12 + ["cut", "byte", "deep", "twice", "bom",
                                                     "utf16"]), label="text")
    cut = data.draw(st.integers(0, 10**6), label="cut")
    argv = data.draw(st.sampled_from(COMMANDS), label="command")
    folder = folders()
    (folder / "rec.json").write_bytes(_record_text(record, mutations, how, cut))
    outcome = invoke(argv, folder)
    found = problems(outcome, {0, 1, 2})
    if outcome.code == 2 and not found and len(outcome.err.splitlines()) != 1:
        found.append("a refusal of more than one line")
    assert not found, describe(outcome, found) + f"\n  mutations: {mutations!r} ({how})"
