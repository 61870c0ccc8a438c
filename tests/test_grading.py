"""The autograder: the starter scores 0 (exit code 1), an independently written solution full
marks, each planted bug loses exactly its question, and broken student code (hangs, sys.exit,
print floods, crashes, garbage, import errors) fails its tests with a clear reason while the
rest are graded. Hostile submissions: tests/test_grading_hostile.py."""

from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from ghostbusters.cli import main
from ghostbusters.errors import GhostbustersError
from ghostbusters.grading.cases import cases_dir, load_file, load_questions
from ghostbusters.grading.grader import grade
from ghostbusters.grading.report import gradescope_results
from ghostbusters.grading.starter import write_starter

FIXTURES = Path(__file__).parent / "grading_fixtures"
QUESTIONS = list(load_questions())


def scores(report) -> dict[str, float]:
    return {q.id: report.question_score(q.id) for q in report.questions}


def full(report) -> dict[str, float]:
    return {q.id: q.points for q in report.questions}


SOLUTION = FIXTURES / "independent_solution.py"


@pytest.fixture(scope="module")
def reference_report():
    return grade(SOLUTION, timeout=60)


def test_shipped_cases_cover_the_nine_questions():
    assert QUESTIONS == [f"q{k}" for k in range(1, 10)]
    for q in load_questions().values():
        assert q.points > 0 and q.title


def test_an_independent_solution_scores_full_marks(reference_report, capsys):
    failed = [(r.case.label, r.message) for r in reference_report.results if not r.passed]
    assert failed == []
    assert reference_report.score == reference_report.max_score
    assert main(["grade", str(SOLUTION), "--questions", "q1,q2", "--quiet"]) == 0


def test_starter_scores_zero_and_exits_1(tmp_path, capsys):
    path = write_starter(tmp_path / "hw")
    report = grade(path, timeout=30)
    assert report.score == 0
    assert all("NotImplementedError" in r.message for r in report.results)
    assert main(["grade", str(path), "--questions", "q1"]) == 1
    out = capsys.readouterr().out
    assert out.count("q1.1 one stationary ghost") == 1  # each result printed once
    assert "Total: 0/3" in out


def test_the_sandbox_layers_are_reported(reference_report):
    from ghostbusters.grading.report import sandbox_line

    line = sandbox_line(reference_report)
    assert line.startswith("sandbox: ")
    held, _missing = reference_report.sandbox
    assert "reference filters not importable" in held
    assert any(h.startswith("hard limits") for h in held)


@pytest.fixture(scope="module")
def bug_reports():
    """Every planted bug graded at once: the workers run side by side (the grader mostly waits
    for them), each in its own sandbox."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(3) as pool:
        reports = pool.map(lambda q: grade(FIXTURES / f"bug_{q}.py", timeout=60), QUESTIONS)
        return dict(zip(QUESTIONS, reports))


@pytest.mark.parametrize("question", QUESTIONS)
def test_each_planted_bug_loses_exactly_its_question(question, reference_report, bug_reports):
    report = bug_reports[question]
    got, want = scores(report), full(reference_report)
    assert got[question] < want[question]
    assert {q: s for q, s in got.items() if q != question} == \
        {q: s for q, s in want.items() if q != question}


def student(tmp_path: Path, body: str, name: str = "student.py") -> Path:
    """A submission next to a copy of the independent solution (a helper module it may use)."""
    (tmp_path / "independent_solution.py").write_text(SOLUTION.read_text())
    path = tmp_path / name
    path.write_text("import sys\n" + textwrap.dedent(body))
    return path


def test_a_hang_times_out_and_the_rest_is_graded(tmp_path):
    path = student(tmp_path, """
        from independent_solution import ExactInference as _E, ParticleFilter  # noqa: F401

        class ExactInference(_E):
            def observe(self, evidence):
                while True:
                    pass
        """)
    report = grade(path, ["q1", "q4"], timeout=1.0)
    assert scores(report) == {"q1": 0, "q4": report.questions[1].points}
    assert all("timed out after 1 s" in r.message for r in report.results[:3])
    # The worker stops the loop in the call that overran, so the message names it.
    assert all(re.search(r"turn \d+, ghost 1, in observe: timed out after 1 s", r.message)
               for r in report.results[:3]), [r.message for r in report.results[:3]]


def test_a_hang_that_swallows_the_workers_alarm_still_times_out(tmp_path):
    """Code that catches every exception (the worker's OutOfTime too) is stopped by the
    grader's own deadline: the test fails, the worker is killed, the rest is graded."""
    path = student(tmp_path, """
        from independent_solution import ExactInference as _E, ParticleFilter  # noqa: F401

        class ExactInference(_E):
            def elapse(self, evidence):
                while True:
                    try:
                        while True:
                            pass
                    except BaseException:
                        pass
        """)
    report = grade(path, ["q2", "q4"], timeout=1.0)
    assert scores(report) == {"q2": 0, "q4": report.questions[1].points}
    assert all("timed out after 1 s" in r.message for r in report.results
               if r.case.question == "q2")


def test_sys_exit_print_flood_and_os_exit_fail_only_their_tests(tmp_path):
    path = student(tmp_path, """
        import os
        from independent_solution import ExactInference as _E, ParticleFilter as _P

        class ExactInference(_E):
            def observe(self, evidence):
                sys.exit(3)

        class ParticleFilter(_P):
            def observe(self, evidence):
                while True:
                    print("spam " * 100)
        """)
    report = grade(path, ["q1", "q2", "q4", "q5"], timeout=20)
    by_q = scores(report)
    assert by_q["q1"] == 0 and by_q["q5"] == 0
    assert by_q["q2"] == load_questions()["q2"].points
    assert by_q["q4"] == load_questions()["q4"].points
    messages = {r.case.question: r.message for r in report.results if not r.passed}
    assert "sys.exit(3)" in messages["q1"]
    assert "output flood" in messages["q5"]

    crash = student(tmp_path, """
        import os
        from independent_solution import ExactInference as _E

        class ExactInference(_E):
            def elapse(self, evidence):
                os._exit(7)
        """, "crash.py")
    report = grade(crash, ["q1", "q2"], timeout=20)
    assert scores(report)["q1"] > 0 and scores(report)["q2"] == 0
    assert "exit code 7" in report.results[-1].message


@pytest.mark.parametrize("belief, reason", [
    ("np.ones((2, self.board.n)) / (2 * self.board.n)", "shape"),
    ("np.full(self.board.n, np.nan)", "NaN"),
    ("np.r_[-0.5, np.full(self.board.n - 1, 1.5 / (self.board.n - 1))]", "negative"),
    ("np.ones(self.board.n)", "sums to"),
    ("'not numbers'", "not an array of numbers"),
])
def test_garbage_beliefs_fail_with_the_reason(tmp_path, belief, reason):
    path = student(tmp_path, f"""
        import numpy as np
        from independent_solution import ExactInference as _E

        class ExactInference(_E):
            @property
            def belief(self):
                return {belief}
        """)
    report = grade(path, ["q1"], timeout=20)
    assert report.score == 0
    assert all(reason in r.message for r in report.results), report.results[0].message


def test_an_exception_names_the_students_line(tmp_path):
    path = student(tmp_path, """
        from independent_solution import ExactInference as _E

        class ExactInference(_E):
            def observe(self, evidence):
                return 1 / 0
        """)
    report = grade(path, ["q1"], timeout=20)
    assert "ZeroDivisionError" in report.results[0].message
    assert report.results[0].message.startswith("turn 0, ghost 1, in observe: ")
    assert "student.py:7 in observe" in report.results[0].message


def test_a_module_that_does_not_import_fails_everything_and_writes_json(tmp_path, capsys):
    path = tmp_path / "broken.py"
    path.write_text("import numpy\nraise RuntimeError('oops')\n")
    out = tmp_path / "results.json"
    assert main(["grade", str(path), "--json", str(out)]) == 1
    data = json.loads(out.read_text())
    assert data["score"] == 0
    assert len(data["tests"]) == sum(len(q.cases) for q in load_questions().values())
    assert all("does not import" in t["output"] for t in data["tests"])
    assert "RuntimeError: oops" in data["output"]
    text = capsys.readouterr().out
    assert text.count("RuntimeError: oops") == 1  # the import error is reported once


def test_json_has_gradescopes_format(reference_report, tmp_path):
    data = gradescope_results(reference_report)
    assert set(data) >= {"score", "tests", "output"}
    assert data["score"] == sum(t["score"] for t in data["tests"]) == reference_report.max_score
    for t in data["tests"]:
        assert {"name", "score", "max_score", "output"} <= set(t)
        assert isinstance(t["name"], str) and isinstance(t["output"], str)
        assert t["score"] == t["max_score"]
    json.dumps(data)  # serialisable


def test_cli_grade_questions_and_report(tmp_path, capsys):
    out = tmp_path / "r.json"
    bug = FIXTURES / "bug_q3.py"
    code = main(["grade", str(bug), "--questions", "q3", "--json", str(out)])
    text = capsys.readouterr().out
    assert code == 1
    assert "q3  Exact inference: full game: 4/5" in text
    assert "FAIL  q3.2" in text and "NaN" in text
    assert "Total: 4/5" in text
    # what a student needs to find the failure again: map, seed, turn, ghost, the command
    assert "seed 8" in text and "turn " in text and "ghost 1" in text and "inline map" in text
    assert f"reproduce: ghostbusters grade {bug} --questions q3 --verbose" in text
    data = json.loads(out.read_text())
    assert data["score"] == 4
    assert "reproduce: ghostbusters grade" in data["tests"][1]["output"]


@pytest.mark.parametrize("argv, message", [
    (["grade", "no/such/file.py"], "no such file"),
    (["grade", "{fixtures}"], "not a file"),
    (["grade", "{fixtures}/../test_grading.py", "--questions", "q1,q42"], "unknown question q42"),
    (["grade", "{fixtures}/../conftest.txt"], "no such file"),
    (["grade", "{fixtures}/_bugs.py", "--timeout", "0"], "must be more than 0"),
])
def test_cli_bad_input_exits_2_with_one_line(argv, message, capsys):
    argv = [a.replace("{fixtures}", str(FIXTURES)) for a in argv]
    if "--timeout" in argv:  # argparse's own check: usage, then one error line
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        assert message in capsys.readouterr().err.strip().splitlines()[-1]
        return
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert len(err.splitlines()) == 1


def test_not_python_file(tmp_path, capsys):
    path = tmp_path / "notes.txt"
    path.write_text("hi")
    assert main(["grade", str(path)]) == 2
    assert "not a Python file" in capsys.readouterr().err


def test_starter_command(tmp_path, capsys):
    assert main(["starter", str(tmp_path / "hw")]) == 0
    written = tmp_path / "hw" / "student_inference.py"
    text = written.read_text()
    for cls in ("class ExactInference(GhostInference)", "class ParticleFilter(GhostInference)",
                "class JointParticleFilter(InferenceModule)"):
        assert cls in text
    assert main(["starter", str(tmp_path / "hw")]) == 2
    assert "already exists" in capsys.readouterr().err
    assert main(["starter", str(tmp_path / "hw"), "--force"]) == 0
    assert main(["starter", str(written)]) == 2


def test_bad_case_files_name_the_file(tmp_path):
    bad = tmp_path / "q1.toml"
    bad.write_text('[question]\nid = "q1"\ntitle = "t"\n[[case]]\nname = "x"\n')
    with pytest.raises(GhostbustersError, match=r"q1.toml: case 1 \('x'\): missing key"):
        load_file(bad)
    bad.write_text('[question]\nid = "q1"\ntitle = "t"\n[[case]]\nname = "x"\npoints = 1\n'
                   'kind = "beliefs"\nstudent = "ExactInference"\nlayout = "room"\nfeed = "x"\n')
    with pytest.raises(GhostbustersError, match="q1.toml: case 1 .*feed must be"):
        load_file(bad)
    bad.write_text("not = [toml")
    with pytest.raises(GhostbustersError, match="q1.toml: not valid TOML"):
        load_file(bad)
    bad.write_text('[question]\nid = "q1"\ntitle = "t"\n[[case]]\nname = "x"\npoints = 1\n'
                   'kind = "beliefs"\nstudent = "ExactInference"\nlayout = "room"\ncolour = 1\n')
    with pytest.raises(GhostbustersError, match="unknown key 'colour'"):
        load_file(bad)


def test_json_is_never_replaced_unasked(tmp_path, capsys):
    out = tmp_path / "results.json"
    out.write_text("earlier results\n")
    ref = str(SOLUTION)
    assert main(["grade", ref, "--questions", "q1", "--json", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists" in err[0] and "--force" in err[0]
    assert out.read_text() == "earlier results\n"
    assert main(["grade", ref, "--questions", "q1", "--json", str(out), "--quiet", "--force"]) == 0
    assert json.loads(out.read_text())["score"] == 3
    assert f"wrote {out}" in capsys.readouterr().out


@pytest.mark.parametrize("where, message", [("folder", "is a folder"),
                                            ("missing/r.json", "no folder")])
def test_bad_json_path_fails_before_grading_and_creates_nothing(tmp_path, capsys, where,
                                                                message):
    (tmp_path / "folder").mkdir()
    ref = str(SOLUTION)
    assert main(["grade", ref, "--questions", "q1", "--json", str(tmp_path / where), "--quiet"]) == 2
    captured = capsys.readouterr()
    assert message in captured.err and captured.out == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder"]


def test_interrupted_grading_still_writes_the_summary_and_the_json(tmp_path, capsys,
                                                                   monkeypatch):
    import ghostbusters.grading.grader as grader

    real = grader.run_case
    calls = []

    def interrupt_third(case, runner, *key):  # Ctrl-C while the third case runs
        calls.append(case)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(case, runner, *key)

    monkeypatch.setattr(grader, "run_case", interrupt_third)
    out = tmp_path / "results.json"
    code = main(["grade", str(SOLUTION), "--questions", "q1,q2", "--json", str(out), "--quiet"])
    text = capsys.readouterr().out
    assert code == 130
    assert "interrupted" in text and "Total: 2/6" in text
    data = json.loads(out.read_text())
    assert data["score"] == 2 and len(data["tests"]) == 6
    assert [t["score"] for t in data["tests"]] == [1, 1, 0, 0, 0, 0]
    assert all(t["output"] == "failed: " + grader.NOT_RUN for t in data["tests"][2:])
    assert "interrupted" in data["output"]


def test_a_syntax_error_names_the_students_line(tmp_path):
    path = tmp_path / "student.py"
    path.write_text("x = 1\ndef f(:\n    pass\n")
    report = grade(path, ["q1"], timeout=20)
    assert report.import_error == "SyntaxError: invalid syntax (at student.py:2: def f(:)"


# -- report, streams and wire (issue 20) ----------------------------------------------------
def test_student_streams_are_a_keyed_hash_of_the_seed():
    from ghostbusters.grading.grader import stream_key, student_rng, student_seed

    key = stream_key()
    assert len(key) == 32 and key != stream_key()
    seed = student_seed(key, 18)
    assert seed == student_seed(key, 18) != student_seed(key, 19)
    assert seed != student_seed(stream_key(), 18) and seed >= 2 ** 64  # 128 bits, not 18
    assert 18 not in student_rng(seed).bit_generator.seed_seq.entropy


def test_shown_spells_out_control_characters():
    from ghostbusters.grading.report import printed_lines, shown

    assert shown("plain text: 1/2") == "plain text: 1/2"
    assert shown("a\rb\x1b[2Kc\u202ed\x00\ne\tf") == "a\\rb\\x1b[2Kc\\u202ed\\x00\\ne\tf"
    assert shown("one\ntwo\r", lines=True) == "one\ntwo\\r"
    assert printed_lines("\nx\n\x1b[1Ay\n", 1) == ["x"]


def test_gradescope_output_reproduces_with_the_students_file_name_and_no_server_path(
        tmp_path, capsys):
    """What the student reads (results.json) names their own file and the public question;
    the sandbox line and the server's paths are in the terminal (the run's stdout, which
    Gradescope shows instructors only); --quiet prints no sandbox line either."""
    server = tmp_path / "autograder"
    (server / "submission").mkdir(parents=True)
    (server / "source" / "cases").mkdir(parents=True)
    submission = server / "submission" / "student_inference.py"
    submission.write_text((FIXTURES / "bug_q3.py").read_text())
    for helper in (SOLUTION, FIXTURES / "_bugs.py"):
        (server / "submission" / helper.name).write_text(helper.read_text())
    cases = server / "source" / "cases"
    (cases / "q3.toml").write_text((cases_dir() / "q3.toml").read_text())
    out = tmp_path / "results.json"
    assert main(["grade", str(submission), "--cases", str(cases), "--json", str(out)]) == 1
    terminal = capsys.readouterr().out
    data = json.loads(out.read_text())
    student_view = json.dumps({k: v for k, v in data.items() if k != "extra_data"})
    assert str(tmp_path) not in student_view and "sandbox:" not in student_view
    failed = [t["output"] for t in data["tests"] if t["status"] == "failed"]
    assert failed and all("reproduce: ghostbusters grade student_inference.py --questions q3 "
                          "--verbose" in f for f in failed)
    assert data["stdout_visibility"] == "hidden"
    assert data["extra_data"]["sandbox"].startswith("sandbox: ")
    # the instructor's view: the sandbox line and the command with the server's paths
    assert "\nsandbox: " in terminal
    assert f"reproduce: ghostbusters grade {submission} --questions q3 --verbose --cases {cases}" \
        in terminal
    assert main(["grade", str(submission), "--cases", str(cases), "--quiet"]) == 1
    assert "sandbox" not in capsys.readouterr().out


def test_calibrate_without_cases_refuses_and_leaves_the_package_alone(capsys):
    before = {p.name: p.read_bytes() for p in cases_dir().glob("*.toml")}
    assert main(["grade", "--calibrate", "q6.1", "--runs", "10"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--cases DIR" in err[0]
    assert main(["grade", "--calibrate", "q6.1", "--cases", str(cases_dir()), "--runs", "10"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "installed package's own cases" in err[0]
    assert {p.name: p.read_bytes() for p in cases_dir().glob("*.toml")} == before


def test_the_bundle_is_private_and_setup_installs_into_a_virtual_environment(tmp_path, capsys):
    """setup.sh makes a virtual environment and installs with its pip (a PEP 668 image refuses
    the system pip); run here with a stand-in python3 that records what it is asked."""
    import os
    import stat
    import subprocess
    import zipfile

    bundle = tmp_path / "autograder.zip"
    assert main(["gradescope-bundle", str(bundle)]) == 0
    assert stat.S_IMODE(bundle.stat().st_mode) == 0o600
    with zipfile.ZipFile(bundle) as z:
        setup = z.read("setup.sh").decode()
        run = z.read("run_autograder").decode()
    fake = tmp_path / "bin"
    fake.mkdir()
    log = tmp_path / "log"
    (fake / "python3").write_text(textwrap.dedent(f"""\
        #!/bin/sh
        echo "python3 $*" >> {log}
        if [ "$1" = "-m" ] && [ "$2" = "venv" ]; then
            mkdir -p "$3/bin"
            printf '#!/bin/sh\\necho "venv-python $*" >> {log}\\n' > "$3/bin/python"
            chmod +x "$3/bin/python"
        fi
        """))
    (fake / "python3").chmod(0o755)
    venv = tmp_path / "venv"
    env = dict(os.environ, PATH=f"{fake}:/usr/bin:/bin", GHOSTBUSTERS_VENV=str(venv))
    (tmp_path / "setup.sh").write_text(setup)
    done = subprocess.run(["bash", str(tmp_path / "setup.sh")], env=env, capture_output=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr.decode()
    calls = log.read_text().splitlines()
    assert f"python3 -m venv {venv}" in calls
    installs = [c for c in calls if " pip install " in f" {c} "]
    assert installs and all(c.startswith("venv-python -m pip install") for c in installs)
    assert '${GHOSTBUSTERS_VENV:-/opt/ghostbusters-venv}/bin/python' in run


def test_moving_the_joint_ghosts_one_after_another_loses_q9(reference_report):
    """q9.3: a joint filter whose ghosts move in turn, each seeing the others' new cells,
    loses the case the simultaneous move passes (it scored full marks before the case)."""
    report = grade(FIXTURES / "bug_q9_sequential.py", ["q9"], timeout=60)
    failed = [r.case.number for r in report.results if not r.passed]
    assert failed == [3]
    assert re.search(r"turn \d+, after observe, ghost \d: total-variation distance to exact "
                     r"beliefs [\d.]+ > [\d.]+; at \(\d+,\d+\) the reference has [\d.]+, yours "
                     r"[\d.]+", report.results[2].message), report.results[2].message
    assert [r.passed for r in reference_report.results if r.case.question == "q9"] == [True] * 3


def test_a_mean_tv_failure_names_the_turn_ghost_and_cell_that_differ_most():
    from dataclasses import replace

    from ghostbusters.grading.grader import (
        build_world,
        compare_tv,
        living_per_check,
        make_scenario,
        record_game,
        run_calls,
        student_rng,
    )
    from ghostbusters.inference.spec import make_inference

    case = replace(load_questions()["q6"].cases[0], tv_step=1.0, tv_mean=1e-3)
    board, told, world_models, sensor = build_world(case)
    scenario = make_scenario(case, record_game(case, board, world_models, sensor))
    alive = living_per_check(scenario, len(told))
    exact = [b for b, _ in run_calls(make_inference("exact-ghost"), board, told, sensor,
                                     student_rng(0), scenario)]
    yours = [0.9 * e + 0.1 / board.n for e in exact]
    yours[4] = exact[4].copy()
    yours[4][1] = np.roll(exact[4][1], 1)  # the largest difference: step 5, ghost 2
    worst = int(np.argmax(np.abs(yours[4][1] - exact[4][1])))
    x, y = board.cell(worst)
    message = compare_tv(yours, exact, alive, case, scenario, board)
    assert message.startswith("every turn, every ghost: mean total-variation distance")
    turn = scenario.calls[4][1].turn
    assert message.endswith(f"they differ most at turn {turn}, after elapse, ghost 2: at "
                            f"({x},{y}) the reference has {exact[4][1][worst]:.4f}, yours "
                            f"{yours[4][1][worst]:.4f}"), message


def test_the_template_answers_what_the_grader_checks():
    """The template states the grader's own tolerances, the reset counter, the order of
    ``others``, the simultaneous move and that the shipped maps are not in the sandbox."""
    from ghostbusters.grading.grader import NEGATIVE_TOLERANCE, SUM_TOLERANCE
    from ghostbusters.grading.starter import template_text

    text = " ".join(template_text().split())

    def plain(x):  # 1e-06 as a person writes it: 1e-6
        return f"{x:.0e}".replace("e-0", "e-")

    assert f"sums to 1 within {plain(SUM_TOLERANCE)}" in text
    assert f"no entry below -{plain(NEGATIVE_TOLERANCE)}" in text
    assert text.count("self.count_reset()") >= 3 and "ghostbusters check" in text
    assert "np.delete(particles, g, axis=1)" in text
    assert "never the cells they move to in this step" in text
    assert 'load_layout("oneHunt")`` fails there' in text
    assert "none of all N particles" in text and "each decided on its own" in text
    assert "at random (``self.rng``)" in text and "uniform, ``1 / n`` on every cell" in text
