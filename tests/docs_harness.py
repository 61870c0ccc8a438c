"""The documentation run as a reader pastes it: the harness behind ``tests/test_docs.py``.

Sybil (https://sybil.readthedocs.io, a well-kept documentation-testing library used by many
projects) lexes each Markdown file; this module gives the blocks their meaning. A document's
blocks run in order, in ONE fresh folder holding copies of the repository's ``examples/`` and
``layouts/``, as a reader would paste them into a terminal:

- A ```` ```console ```` block: each line starting ``$ `` is a shell command (a trailing ``\\``
  continues it), run by ``bash -c`` in the document's folder with this interpreter's
  ``ghostbusters`` first on ``PATH`` and no display (``SDL_VIDEODRIVER=dummy``). The lines after
  it, up to the next ``$ ``, are its expected output (stdout and stderr together, as a terminal
  shows them), compared with ``...`` matching anything and runs of whitespace normalised (doctest's
  ELLIPSIS and NORMALIZE_WHITESPACE). No lines shown: only the exit status (0) is checked. A
  command gets :data:`TIMEOUT` seconds.
- A ```` ```python ```` block runs in the document's folder; a document's python blocks share one
  namespace.
- ``<!-- file: NAME -->`` right before a block writes the block's text to NAME (never over a file
  that exists: an earlier block wrote it), instead of running it.
- ``<!-- skip: next "why" -->`` skips the next block; the reason is required.
- ``<!-- exit: N -->`` right before a console block: each of its commands must exit with N.
- Any other block (```` ```toml ````, ```` ```text ````, ...) is shown only; a ```` ```bash ````
  or unlabelled block with a ``$ `` line is refused (it looks run but would not be).

:func:`run_document` stops at the first block that fails, with ``FILE:LINE: what went wrong``.
"""

from __future__ import annotations

import doctest
import os
import re
import shutil
import signal
import subprocess
import sys
import traceback
from dataclasses import dataclass
from pathlib import Path
from unittest import SkipTest

from sybil import Document, Example, Region, Sybil
from sybil.example import SybilFailure
from sybil.parsers.abstract.lexers import LexingException
from sybil.parsers.markdown import SkipParser
from sybil.parsers.markdown.lexers import RawFencedCodeBlockLexer

import ghostbusters

REPO = Path(__file__).resolve().parent.parent
COPIED = ("examples", "layouts")  # what a reader has beside them: the checkout's folders
TIMEOUT = 60.0  # seconds per command: a block that hangs fails, it does not stall CI
SHOWN_ONLY_WITH_PROMPT = {"", "bash", "sh", "shell", "zsh"}
_CHECKER = doctest.OutputChecker()
_FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
_COMMENT = re.compile(r"<!--\s*(?P<directive>[\w-]+):\s*(?P<argument>(?:(?!-->).)*?)\s*-->\s*\Z", re.S)
_FENCE_INFO = re.compile(r"(?P<language>[^\n]*)$\n", re.M)


class DocError(AssertionError):
    """A block that did not do what its document says: ``FILE:LINE: message``."""


@dataclass(frozen=True)
class Block:
    language: str
    text: str
    directives: dict[str, str]  # file / exit, from the comments right before the block


@dataclass(frozen=True)
class Command:
    line: int  # in the document
    text: str
    expected: str


def _directives_before(text: str, start: int) -> dict[str, str]:
    """The ``<!-- name: argument -->`` comments right before position ``start`` (skip aside)."""
    found: dict[str, str] = {}
    head = text[:start]
    while (match := _COMMENT.search(head)) is not None:
        if match.group("directive") != "skip":  # Sybil's own parser handles skip
            found.setdefault(match.group("directive"), match.group("argument"))
        head = head[: match.start()]
    return found


class _Reader:
    """One document's run: its folder, the evaluators of its blocks."""

    def __init__(self, folder: Path, timeout: float) -> None:
        self.folder = folder
        self.timeout = timeout
        self.env = _environment()
        self.failed_line: int | None = None  # a console block's failing command, if any

    def parse_blocks(self, document: Document):
        for region in RawFencedCodeBlockLexer(info_pattern=_FENCE_INFO)(document):
            language = region.lexemes["language"].strip().split(" ")[0]
            block = Block(language, region.lexemes["source"],
                          _directives_before(document.text, region.start))
            yield Region(region.start, region.end, block, self.evaluate)

    def parse_skips(self, document: Document):
        for region in SkipParser()(document):
            action, reason = region.parsed
            line = document.text.count("\n", 0, region.start) + 1
            if action in ("next", "start") and not re.fullmatch(r"(\"[^\"]+\"|'[^']+')", reason or ""):
                raise ValueError(f'line {line}: a skip needs its reason, quoted: '
                                 f'<!-- skip: {action} "why" -->')
            yield region

    def evaluate(self, example: Example) -> str | None:
        block: Block = example.parsed
        unknown = set(block.directives) - {"file", "exit"}
        if unknown:
            return f"unknown directive {sorted(unknown)[0]!r} (file, exit or skip)"
        if "file" in block.directives:
            return self.write(block.directives["file"], block.text)
        if block.language == "console":
            return self.console(example, block)
        if "exit" in block.directives:
            return "<!-- exit: N --> goes before a console block"
        if block.language == "python":
            return self.run_python(example)
        if block.language in SHOWN_ONLY_WITH_PROMPT and any(
                line.startswith("$ ") for line in block.text.splitlines()):
            return "a block with `$ ` commands must be ```console (or it is shown, never run)"
        return None  # shown only

    def write(self, name: str, text: str) -> str | None:
        target = self.folder / name
        if Path(name).is_absolute() or ".." in Path(name).parts:
            return f"file: {name!r} must be a relative path inside the document's folder"
        if os.path.lexists(target):
            return f"file: {name} already exists (an earlier block wrote it)"
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text, encoding="utf-8")
        return None

    def run_python(self, example: Example) -> str | None:
        # Padded so that a traceback's line numbers are the document's own.
        code = compile("\n" * example.line + example.parsed.text, example.path, "exec",
                       dont_inherit=True)
        here = os.getcwd()
        os.chdir(self.folder)
        try:
            exec(code, example.namespace)
        except Exception as error:  # the reader would see this traceback: from the block on
            frames = traceback.extract_tb(error.__traceback__)
            first = next(i for i, frame in enumerate(frames) if frame.filename == example.path)
            return "the python block raised:\n" + "".join(
                traceback.format_list(frames[first:]) + traceback.format_exception_only(error))
        finally:
            os.chdir(here)
        return None

    def console(self, example: Example, block: Block) -> str | None:
        try:
            commands = parse_console(block.text, example.line + 1)
        except ValueError as error:
            return str(error)
        status = int(block.directives.get("exit", "0"))
        for command in commands:
            problem = self.run(command, status)
            if problem:
                self.failed_line = command.line
                return problem
        return None

    def run(self, command: Command, status: int) -> str | None:
        process = subprocess.Popen(["bash", "-c", command.text], cwd=self.folder, env=self.env,
                                   stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, start_new_session=True)
        try:
            raw, _ = process.communicate(timeout=self.timeout)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)  # its children too: the session is its own
            process.communicate()
            return f"`$ {command.text}` did not finish within {self.timeout:g} s"
        got = raw.decode("utf-8", errors="replace")
        if process.returncode != status:
            return (f"`$ {command.text}` exited with {process.returncode}, not {status}; "
                    f"its output:\n{_tail(got)}")
        if command.expected.strip() and not _CHECKER.check_output(command.expected + "\n", got,
                                                                  _FLAGS):
            return (f"`$ {command.text}` printed what the document does not show.\n"
                    f"expected:\n{command.expected}\ngot:\n{_tail(got)}")
        return None


def parse_console(text: str, first_line: int) -> list[Command]:
    """A console block's commands and their expected outputs (``first_line``: the text's)."""
    commands: list[Command] = []
    lines = text.splitlines()
    index = 0
    while index < len(lines):
        line = lines[index]
        if not line.startswith("$ "):
            if line.strip():
                raise ValueError(f"line {first_line + index}: output before any `$ ` command")
            index += 1
            continue
        start = index
        parts = [line[2:]]
        while parts[-1].endswith("\\") and index + 1 < len(lines):
            index += 1
            parts.append(lines[index])
        index += 1
        expected: list[str] = []
        while index < len(lines) and not lines[index].startswith("$ "):
            expected.append(lines[index])
            index += 1
        commands.append(Command(first_line + start, "\n".join(parts), "\n".join(expected).strip()))
    if not commands:
        raise ValueError("a console block with no `$ ` command")
    return commands


def _tail(output: str, lines: int = 40) -> str:
    kept = output.splitlines()
    cut = len(kept) - lines
    return "\n".join(([f"[... {cut} lines ...]"] if cut > 0 else []) + kept[-lines:])


def _environment() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env.update(SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy", PYGAME_HIDE_SUPPORT_PROMPT="1",
               MPLBACKEND="Agg")
    source = Path(ghostbusters.__file__).resolve().parent.parent
    if (source / "pyproject.toml").is_file():  # a checkout: its commands run its code
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(source), env.get("PYTHONPATH")]))
    return env


def prepare_folder(folder: Path) -> Path:
    """``folder`` with copies of the repository's examples/ and layouts/, as a reader has them."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in COPIED:
        shutil.copytree(REPO / name, folder / name)
    return folder


def run_document(path: Path, folder: Path, *, timeout: float = TIMEOUT) -> int:
    """Run ``path``'s blocks in order in ``folder``; the number run (not skipped, not shown only).

    Raises :class:`DocError` at the first block that fails, naming the file and the line.
    """
    reader = _Reader(folder, timeout)
    name = path.relative_to(REPO) if path.is_relative_to(REPO) else path
    try:
        document = Sybil(parsers=[reader.parse_skips, reader.parse_blocks]).parse(path)
    except (ValueError, LexingException) as error:
        raise DocError(f"{name}: {error}") from None
    ran = 0
    for example in document:
        try:
            example.evaluate()
        except SkipTest:
            continue
        except SybilFailure as failure:
            line = reader.failed_line or example.line
            raise DocError(f"{name}:{line}: {failure.result}") from None
        except Exception as error:  # a malformed directive (Sybil's skip raises these)
            raise DocError(f"{name}:{example.line}: {error}") from None
        block = example.parsed
        if isinstance(block, Block) and (block.language in ("console", "python")
                                         or "file" in block.directives):
            ran += 1
    return ran
