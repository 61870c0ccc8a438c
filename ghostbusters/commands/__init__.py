"""The subcommands of ``ghostbusters`` beyond the core ones in :mod:`ghostbusters.cli`, one module
per concept; each has a ``register(subparsers)`` listed in ``cli.COMMAND_MODULES``."""
