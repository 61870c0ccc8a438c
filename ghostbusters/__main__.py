"""``python -m ghostbusters`` and the ``ghostbusters`` command: :func:`run`.

A Ctrl-C or SIGTERM while the program is still loading (before :func:`ghostbusters.cli.main`
handles them itself) is one line and exit code 130 or 143, never a traceback. While modules
load, the two signals end the process at once (a ``KeyboardInterrupt`` raised inside an
extension's import, numpy's for one, comes out as an ``ImportError``); once everything is
loaded they are exceptions again, which :func:`~ghostbusters.cli.main` turns into the same line.
"""

import os
import signal
import sys
from typing import Any

_LINES: dict[int, tuple[bytes, int]] = {signal.SIGINT: (b"ghostbusters: interrupted\n", 130),
          signal.SIGTERM: (b"ghostbusters: terminated\n", 143)}


def _end_while_loading(signum: int, frame: Any) -> None:
    line, code = _LINES[signum]
    os.write(2, line)
    os._exit(code)  # nothing is written yet: no file to finish, no output to flush


def run() -> int:
    """Run the command line (``sys.argv``); returns the exit code."""
    try:
        for sig in _LINES:
            signal.signal(sig, _end_while_loading)
        from ghostbusters import files
        from ghostbusters.cli import main  # the heavy imports

        signal.signal(signal.SIGINT, signal.default_int_handler)
        files.terminate_on_sigterm()
        return main()
    except (KeyboardInterrupt, SystemExit) as exc:  # between the handlers and main(), or in it
        from ghostbusters import files

        if isinstance(exc, SystemExit) and not isinstance(exc, files.Terminated):
            raise  # argparse's exit (--help, a usage error)
        return files.stopped(exc)


if __name__ == "__main__":
    sys.exit(run())
