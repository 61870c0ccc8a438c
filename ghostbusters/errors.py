"""The one exception type users see: a clear message and an exit code, never a traceback."""

from __future__ import annotations


class GhostbustersError(Exception):
    """A problem with the user's input (a map, an argument, a module to load).

    The CLI prints ``str(error)`` on one line and exits with :attr:`exit_code`.
    """

    exit_code: int = 2


class LayoutError(GhostbustersError):
    """A map that cannot be read; the message starts with ``file:line:col``."""

    def __init__(self, source: str, line: int, col: int, message: str) -> None:
        self.source, self.line, self.col = source, line, col
        super().__init__(f"{source}:{line}:{col}: {message}")
