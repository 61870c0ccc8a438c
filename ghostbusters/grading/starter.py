"""``ghostbusters starter DIR``: write the student template (``template/student_inference.py``)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ghostbusters.errors import GhostbustersError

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
    if folder.exists() and not folder.is_dir():
        raise GhostbustersError(f"{folder}: exists and is not a folder")
    target = folder / TEMPLATE_NAME
    if target.exists() and not force:
        raise GhostbustersError(f"{target} already exists (use --force to overwrite it)")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        target.write_text(template_text(), encoding="utf-8")
    except OSError as exc:
        raise GhostbustersError(f"{target}: cannot write: {exc.strerror}") from None
    return target
