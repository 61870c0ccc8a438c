"""``ghostbusters plugins``: every kind of plug-in and its entries, read from the registries.

:func:`registries` is the one list of the kinds (ghost models, sensors, agents, inference
modules, particle proposals, resampling schemes, views); the command prints each entry's
name, aliases, help and capabilities, and the names installed packages add through entry
points (not loaded).
"""

from __future__ import annotations

import argparse

from ghostbusters.registry import Entry, Registry


def registries() -> list[Registry]:
    """Every registry, in the order the command prints them."""
    from ghostbusters.display.shell import VIEWS
    from ghostbusters.game.agents import AGENTS
    from ghostbusters.inference.proposals import PROPOSALS
    from ghostbusters.inference.resampling import SCHEMES
    from ghostbusters.inference.spec import INFERENCE
    from ghostbusters.models.ghosts import GHOST_MODELS
    from ghostbusters.models.sensors import SENSORS

    return [GHOST_MODELS, SENSORS, AGENTS, INFERENCE, PROPOSALS, SCHEMES, VIEWS]


def _capabilities(entry: Entry) -> str:
    said = [f"memory: {entry.memory}"] if entry.memory else []
    said += ["sees the true ghosts"] if entry.sees_truth else []
    said += [c for c in ("launch", "snapshot") if getattr(entry, c) is not None]
    return ", ".join(said)


def cmd_plugins(args: argparse.Namespace) -> int:
    from tabulate import tabulate

    for k, registry in enumerate(registries()):
        rows = [[e.name + (f" ({', '.join(e.aliases)})" if e.aliases else ""), e.help,
                 _capabilities(e)] for e in registry.entries()]
        rows += [[name, "(an installed package's entry point)", ""]
                 for name in registry.names() if name not in {e.name for e in registry.entries()}]
        group = f"  (entry points: {registry.group})" if registry.group else ""
        print(("\n" if k else "") + f"{registry.kind}{group}")
        print(tabulate(rows, tablefmt="plain"))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plugins", help="list every registered plug-in: models, sensors, agents, "
                                       "inference, proposals, resampling schemes, views",
                       description="List the registered plug-ins of every kind, with their help "
                                   "and capabilities (the memory estimate, whether an agent "
                                   "sees the true ghosts, what a view can show).")
    p.set_defaults(handler=cmd_plugins)
