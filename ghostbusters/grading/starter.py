"""``ghostbusters starter DIR``: write the student template (``template/student_inference.py``)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ghostbusters.errors import GhostbustersError
from ghostbusters.files import path_kind, write_text

TEMPLATE_NAME = "student_inference.py"


def template_text() -> str:
    """The template students start from."""
    return (resources.files("ghostbusters.grading") / "template" / TEMPLATE_NAME).read_text(
        encoding="utf-8")


def write_starter(folder: str | Path, force: bool = False) -> Path:
    """Write the template into ``folder`` (created if missing); returns the file's path.

    Raises
    ------
    GhostbustersError
        If ``folder`` is a file, cannot be created, or already holds the template (unless
        ``force``).
    """
    folder = Path(folder)
    if path_kind(folder) not in (None, "folder"):
        raise GhostbustersError(f"{folder}: exists and is not a folder")
    return write_text(folder / TEMPLATE_NAME, template_text(), force=force, make_parents=True)
