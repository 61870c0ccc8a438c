"""``python -m ghostbusters`` and the ``ghostbusters`` command: :func:`run`.

A Ctrl-C or SIGTERM while the program is still loading (before :func:`ghostbusters.cli.main`
handles them itself) is one line and exit code 130 or 143, never a traceback: nothing heavy is
imported before the handlers are in place (the package's ``__init__`` loads its API lazily).
"""


def run() -> int:
    """Run the command line (``sys.argv``); returns the exit code."""
    try:
        from ghostbusters import files  # light: the standard library and two small modules

        files.terminate_on_sigterm()
        from ghostbusters.cli import main

        return main()
    except (KeyboardInterrupt, SystemExit) as exc:  # before main() handles them, or in it
        from ghostbusters import files  # again, if the Ctrl-C came while it was loading

        if isinstance(exc, SystemExit) and not isinstance(exc, files.Terminated):
            raise  # argparse's exit (--help, a usage error)
        return files.stopped(exc)


if __name__ == "__main__":
    raise SystemExit(run())
