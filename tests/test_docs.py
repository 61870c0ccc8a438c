"""Every README and docs/ block runs as written (tests/docs_harness.py), and the harness fails
what it should: a block that fails, one that collides, a wrong expected output, a hang."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from docs_harness import REPO, DocError, prepare_folder, run_document  # tests/ is on sys.path

DOCUMENTS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]


@pytest.mark.parametrize("path", DOCUMENTS, ids=[str(p.relative_to(REPO)) for p in DOCUMENTS])
def test_the_document_runs_as_written(path, tmp_path):
    run_document(path, prepare_folder(tmp_path / "reader"))


def _run(tmp_path: Path, text: str, **options) -> int:
    tmp_path.mkdir(exist_ok=True)
    doc = tmp_path / "doc.md"
    doc.write_text(textwrap.dedent(text), encoding="utf-8")
    return run_document(doc, prepare_folder(tmp_path / "reader"), **options)


def test_a_good_document_runs_every_block_in_one_folder(tmp_path):
    ran = _run(tmp_path, '''\
        # A page

        ```console
        $ echo "one   two" && ls -d examples layouts
        one two
        examples
        layouts
        $ printf 'a long\\nline\\n' | \\
            wc -l
        2
        $ echo "game 1  6.1 ms"
        game 1 ... ms
        ```

        <!-- file: numbers.txt -->
        ```text
        3 4
        ```

        ```python
        total = sum(int(x) for x in open("numbers.txt").read().split())
        ```

        ```python
        assert total == 7  # the same namespace as the block before
        open("made-by-python.txt", "w").write("7")
        ```

        <!-- exit: 2 -->
        ```console
        $ cat made-by-python.txt && exit 2
        7
        ```

        <!-- skip: next "a window would open" -->
        ```console
        $ false
        ```

        ```toml
        shown = "only"
        ```
        ''')
    assert ran == 5


def test_a_failing_command_names_the_file_and_its_line(tmp_path):
    with pytest.raises(DocError, match=r"doc\.md:5: `\$ false` exited with 1, not 0"):
        _run(tmp_path, """\
            # A page

            ```console
            $ true
            $ false
            ```
            """)


def test_a_wrong_expected_output_fails(tmp_path):
    with pytest.raises(DocError, match=r"(?s)doc\.md:2: `\$ echo hello` printed what the document "
                                         r"does not show.*expected:\ngoodbye\ngot:\nhello"):
        _run(tmp_path, """\
            ```console
            $ echo hello
            goodbye
            ```
            """)


def test_a_block_that_writes_a_file_an_earlier_block_wrote_fails(tmp_path):
    with pytest.raises(DocError, match=r"doc\.md:7: .*--record g\.json.* exited with 2, not 0"
                                         r"(?s:.*)g\.json.*exists"):
        _run(tmp_path, """\
            ```console
            $ ghostbusters run -l oneHunt -n 1 --record g.json
            ...
            ```

            ```console
            $ ghostbusters run -l oneHunt -n 1 --record g.json
            ```
            """)
    with pytest.raises(DocError, match=r"doc\.md:6: file: a\.txt already exists"):
        _run(tmp_path / "again", """\
            <!-- file: a.txt -->
            ```text
            a
            ```
            <!-- file: a.txt -->
            ```text
            b
            ```
            """)


def test_a_python_block_that_raises_fails_with_its_traceback(tmp_path):
    with pytest.raises(DocError, match=r"(?s)doc\.md:3: the python block raised:.*doc\.md\", line 5"
                                         r".*NameError: name 'np' is not defined"):
        _run(tmp_path, """\
            Text.

            ```python
            x = 1
            y = np.zeros(3)
            ```
            """)


@pytest.mark.parametrize("text, message", [
    ('<!-- skip: next -->\n```console\n$ true\n```\n', r"doc\.md: line 1: a skip needs its reason"),
    ("<!-- skip: next a window -->\n```console\n$ true\n```\n", r"doc\.md: line 1: a skip needs its reason"),
    ('<!-- skip: end -->\n```console\n$ true\n```\n', r"doc\.md:1: 'skip: end' must follow 'skip: start'"),
    ("<!-- exit: 2 -->\n```console\n$ true\n```\n", r"doc\.md:3: `\$ true` exited with 0, not 2"),
    ("```bash\n$ ghostbusters run\n```\n", r"doc\.md:1: a block with `\$ ` commands must be"),
    ("```\n$ ghostbusters run\n```\n", r"doc\.md:1: a block with `\$ ` commands must be"),
    ("```console\nghostbusters run\n```\n", r"doc\.md:1: line 2: output before any `\$ ` command"),
    ("<!-- file: ../x.txt -->\n```text\nx\n```\n", r"doc\.md:2: file: '\.\./x\.txt' must be a relative"),
    ("<!-- exit: 2 -->\n```python\nx = 1\n```\n", r"doc\.md:2: <!-- exit: N --> goes before a console"),
    ("<!-- fil: x -->\n```text\nx\n```\n", r"doc\.md:2: unknown directive 'fil'"),
])
def test_malformed_blocks_fail_with_a_reason(tmp_path, text, message):
    with pytest.raises(DocError, match=message):
        _run(tmp_path, text)


def test_a_command_that_hangs_is_stopped_at_the_timeout(tmp_path):
    with pytest.raises(DocError, match=r"doc\.md:2: `\$ sleep 30` did not finish within 0\.5 s"):
        _run(tmp_path, "```console\n$ sleep 30\n```\n", timeout=0.5)


def test_the_readme_opens_with_a_quick_start_that_fits_on_one_screen():
    text = (REPO / "README.md").read_text(encoding="utf-8")
    sections = text.split("\n## ")
    assert sections[1].startswith("Quick start\n"), "the README's first section is the quick start"
    lines = sections[1].count("\n") + 1
    assert lines <= 50, f"the quick start is {lines} lines: more than one screen (50)"
    for command in ("python3 -m venv .venv && . .venv/bin/activate",
                    "python -m pip install . && ghostbusters play"):
        assert f"$ {command}\n" in sections[1]  # the newcomer's two commands
    # The contributors' command is CI's: .ci/run installs the test extra and runs pytest.
    assert "$ python -m pip install '.[test]' && pytest\n" in text
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert 'python -m pip install --quiet ".[test]"' in ci and ci[-1] == "pytest"
