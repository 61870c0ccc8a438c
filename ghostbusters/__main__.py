"""``python -m ghostbusters``: the same as the ``ghostbusters`` command."""

from ghostbusters.cli import main

raise SystemExit(main())
