"""Grader questions as data: one TOML file a question, discovered in the package's folder and
in folders given with ``--add-cases``, each naming the planted bug it must catch; a bad file is
one line naming the file, the case and its line."""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest

from ghostbusters.cli import main
from ghostbusters.errors import GhostbustersError
from ghostbusters.grading.cases import cases_dir, load_file, load_questions, planted_bug_paths

FIXTURES = Path(__file__).parent / "grading_fixtures"
PLUGINS = Path(__file__).resolve().parents[1] / "examples" / "plugins"

GOOD = textwrap.dedent('''\
    [question]
    id = "q42"
    title = "t"
    planted_bug = "bug.py"
    student = "ExactInference"

    [[case]]
    name = "first"
    kind = "beliefs"
    layout = "room"
    points = 1

    [[case]]
    name = "second"
    kind = "beliefs"
    layout = "room"
    feed = "observe"
    points = 2
    ''')


def test_every_question_names_planted_bugs_that_exist():
    """The shipped questions' bugs are the test suite's; a question of one's own keeps its
    bug next to it (the example in examples/plugins)."""
    for q in load_questions().values():
        paths = planted_bug_paths(q, FIXTURES)
        assert paths and all(p.is_file() for p in paths), q.id
    example = load_questions(cases_dir(), (PLUGINS,))["q10"]
    assert planted_bug_paths(example) == [PLUGINS / "ruled_out_bug.py"]
    assert load_questions()["q9"].planted_bugs == ("bug_q9.py", "bug_q9_sequential.py")


def test_question_keys_are_every_cases_defaults(tmp_path):
    path = tmp_path / "q42.toml"
    path.write_text(GOOD)
    q = load_file(path)
    assert [c.student for c in q.cases] == ["ExactInference", "ExactInference"]
    assert [c.feed for c in q.cases] == ["both", "observe"]
    assert (q.points, q.path, q.planted_bugs) == (3, path, ("bug.py",))


def test_more_folders_add_questions_and_a_clash_names_both_files(tmp_path):
    (tmp_path / "mine.toml").write_text(GOOD)
    questions = load_questions(more=(tmp_path,))
    assert list(questions)[-2:] == ["q9", "q42"] and len(questions) == 10
    (tmp_path / "mine.toml").write_text(GOOD.replace('"q42"', '"q3"'))
    with pytest.raises(GhostbustersError, match=r"^mine.toml: question q3 is also in .*/q3.toml$"):
        load_questions(more=(tmp_path,))
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(GhostbustersError, match="empty: no case files"):
        load_questions(more=(empty,))


@pytest.mark.parametrize("change, message, line", [
    (('feed = "observe"', 'feed = "x"'), r"case 2 \('second'\): feed must be one of", 17),
    (("points = 2", "points = -2"), r"case 2 \('second'\): points, seed and moves", 18),
    (('layout = "room"\nfeed', 'colour = 1\nfeed'), r"case 2 \('second'\): unknown key 'colour'",
     16),
    (("points = 2\n", ""), r"case 2 \('second'\): missing key 'points'", 13),
    (('student = "ExactInference"', 'student = "Exact"'),
     r"case 1 \('first'\): student must be one of", 5),
    (('student = "ExactInference"', "student = 3"), r"\[question\]: student must be str", 5),
    (('student = "ExactInference"', 'student = "ExactInference"\nfeed = "x"'),
     r"case 1 \('first'\): feed must be one of", 6),  # a default's own line
    (('planted_bug = "bug.py"', 'planted_bug = "../bug.py"'), "planted_bug must be the name", 4),
    (('title = "t"', 'title = ["t"]'), r"needs \[question\] with id and title", 1),
])
def test_a_bad_question_file_is_one_line_with_its_file_and_line(tmp_path, change, message, line):
    path = tmp_path / "q42.toml"
    path.write_text(GOOD.replace(*change))
    with pytest.raises(GhostbustersError) as exc:
        load_file(path)
    text = str(exc.value)
    assert text.startswith("q42.toml: ") and "\n" not in text
    assert re.search(message, text), text
    assert f"(at {path}:{line}: " in text, text


def test_not_toml_names_the_line_and_column(tmp_path):
    path = tmp_path / "q42.toml"
    path.write_text(GOOD.replace('feed = "observe"', "feed = observe"))
    with pytest.raises(GhostbustersError, match=rf"^q42.toml: not valid TOML: Invalid value "
                                                rf"\(at {path}:17:8\)$"):
        load_file(path)
    path.write_text(GOOD.replace("points = 2", "points = [2"))
    with pytest.raises(GhostbustersError, match=rf"Unclosed array \(at the end of {path}\)$"):
        load_file(path)


def test_cli_add_cases_grades_and_reproduces_with_the_folder(tmp_path, capsys):
    (tmp_path / "mine.toml").write_text(GOOD)
    solution = FIXTURES / "independent_solution.py"
    assert main(["grade", str(solution), "--add-cases", str(tmp_path), "--questions", "q42",
                 "--quiet"]) == 0
    assert "q42  t: 3/3" in capsys.readouterr().out
    assert main(["grade", str(solution), "--add-cases", str(tmp_path / "nope")]) == 2
    assert "--add-cases" in capsys.readouterr().err
    from ghostbusters.grading.grader import GradeReport
    from ghostbusters.grading.report import reproduce_line

    report = GradeReport(path="hw.py", questions=[], more_cases=(str(tmp_path),))
    assert reproduce_line(report, "q42").endswith(f"--add-cases {tmp_path}")


def test_the_bundle_takes_the_added_questions(tmp_path, capsys):
    import zipfile

    (tmp_path / "mine.toml").write_text(GOOD)
    out = tmp_path / "autograder.zip"
    assert main(["gradescope-bundle", str(out), "--add-cases", str(tmp_path)]) == 0
    with zipfile.ZipFile(out) as z:
        names = [n for n in z.namelist() if n.startswith("cases/")]
    assert sorted(names) == sorted([f"cases/q{k}.toml" for k in range(1, 10)] + ["cases/mine.toml"])
