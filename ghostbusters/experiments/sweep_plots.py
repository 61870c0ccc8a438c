"""Plots across a finished sweep's grid (matplotlib), in the style of
:mod:`ghostbusters.experiments.plots` (its sizes, fonts and colours).

- :func:`write_sweep_plots` -- writes the plots the grid supports into a folder and returns
  their paths:

  * ``score_vs_particles`` -- mean score against the particle count (log axis) with its 95%
    band, one line per module family (and options) and combination of the other axes that
    vary; modules without a particle count (``exact``) are dotted lines with their band;
  * ``time_vs_particles`` -- CPU seconds per game on its worker (the whole game: moves,
    inference, agent; CPU, not wall time, so a loaded machine does not move it), log-log,
    with its 95% band over the blocks of seeds;
  * ``agents`` -- each agent's mean score with its 95% interval (points with error bars),
    side by side for each combination of the other axes that vary (the maps, say).

Each point pools a combination's blocks of seeds (:func:`~ghostbusters.experiments.sweep.pooled`).
The particle plots need an ``inference`` axis with a particle count; ``agents`` an ``agent``
axis of two or more. (The belief error against exact inference is ``compare``'s plot: it
needs the exact beliefs every turn, which a sweep does not keep.)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.agent_compare import mean_ci
from ghostbusters.experiments.plots import (
    COLOURS,
    FIGSIZE,
    FORMATS,
    STYLE,
    _plain_log_labels,
    _save,
)
from ghostbusters.experiments.plots import _pyplot as pyplot
from ghostbusters.experiments.sweep import Pooled, pooled
from ghostbusters.experiments.sweep_grid import MODE_AXES, Sweep
from ghostbusters.inference.spec import ModuleSpec

NAMES = ("score_vs_particles", "time_vs_particles", "agents")
NO_HUNTS = ("--plots: the plots are of hunt cells, and this sweep has none (its bust cells' "
            "table is summary.csv)")
NOTHING = "--plots: the sweep varies neither a particle count nor the agent"


def _particles(spec: str) -> tuple[str, int | None]:
    """A module spec's series label (family and options but the count) and particle count."""
    parsed = ModuleSpec.parse(spec)
    options = dict(parsed.options)
    count = options.pop("particles", None)
    rest = ", ".join(f"{k}={v}" for k, v in sorted(options.items()))
    return parsed.name + (f" ({rest})" if rest else ""), count


def check_plottable(sweep: Sweep) -> list[str]:
    """The hunt cells' varying axes, or the one-line error of a grid with nothing to plot
    (read from the sweep file: said before the sweep is played, not after)."""
    hunt = sweep.grids().get("hunt")
    if hunt is None:
        raise GhostbustersError(NO_HUNTS)
    varying = [a for a in sweep.varying() if a in MODE_AXES["hunt"]]
    if "agent" not in varying and all(_particles(spec)[1] is None for spec in hunt["inference"]):
        raise GhostbustersError(NOTHING)
    return varying


def _band(values: np.ndarray) -> tuple[float, float]:
    mean, ci95, _ = mean_ci(values)
    return mean, ci95


def _label(axes: dict[str, Any], names: list[str]) -> str:
    return ", ".join(str(axes[a]) for a in names)


def _against_particles(plt: Any, combos: list[Pooled], others: list[str], field: str,
                       ylabel: str, title: str, log_y: bool) -> Any:
    """One colour per combination of the other axes (a map, say), one line style per module
    family; a module without a particle count is a dotted line in its combination's colour."""
    fig, ax = plt.subplots(figsize=FIGSIZE)
    contexts = list(dict.fromkeys(_label(c.axes, others) for c in combos))
    families = list(dict.fromkeys(_particles(c.axes["inference"])[0] for c in combos
                                  if _particles(c.axes["inference"])[1] is not None))
    lines: dict[tuple[str, str], list[tuple[int, float, float]]] = {}
    for c in combos:
        family, count = _particles(c.axes["inference"])
        mean, half = _band(getattr(c, field))
        context = _label(c.axes, others)
        colour = COLOURS[contexts.index(context) % len(COLOURS)]
        if count is None:
            name = f"{c.axes['inference']}: {context}" if context else c.axes["inference"]
            ax.axhline(mean, color=colour, linestyle=":", label=name)
            ax.axhspan(mean - half, mean + half, color=colour, alpha=0.1, linewidth=0)
        else:
            lines.setdefault((family, context), []).append((count, mean, half))
    for (family, context), points in lines.items():
        points.sort()
        xs, ys, hs = (np.array(v, dtype=float) for v in zip(*points))
        colour = COLOURS[contexts.index(context) % len(COLOURS)]
        style = ("-", "--", "-.")[families.index(family) % 3]
        ax.plot(xs, ys, marker="o", color=colour, linestyle=style,
                label=f"{family}: {context}" if context else family)
        low = np.maximum(ys - hs, ys * 0.01) if log_y else ys - hs
        ax.fill_between(xs, low, ys + hs, color=colour, alpha=0.2, linewidth=0)
    ax.set_xscale("log")
    if log_y:
        ax.set_yscale("log")
    _plain_log_labels([ax.xaxis, ax.yaxis])
    ax.set_xlabel("particles")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    _legend(ax)
    return fig


def _legend(ax: Any) -> None:
    """Inside the axes while it is short; beside them (right) when it would hide the lines."""
    if len(ax.get_legend_handles_labels()[0]) <= 6:
        ax.legend(loc="best", framealpha=0.9)
    else:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), framealpha=0.9)


def _agents(plt: Any, combos: list[Pooled], others: list[str], title: str) -> Any:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    agents = list(dict.fromkeys(c.axes["agent"] for c in combos))
    contexts = list(dict.fromkeys(_label(c.axes, others) for c in combos))
    width = 0.8 / len(agents)
    for i, agent in enumerate(agents):
        xs, ys, hs = [], [], []
        for k, context in enumerate(contexts):
            scores = [c.scores for c in combos
                      if c.axes["agent"] == agent and _label(c.axes, others) == context]
            if scores:
                mean, half = _band(np.concatenate(scores))
                xs.append(k + (i - (len(agents) - 1) / 2) * width)
                ys.append(mean)
                hs.append(half)
        # Points, not bars: the axis starts near the scores, so a few points' gap shows.
        ax.errorbar(xs, ys, yerr=hs, fmt="o", capsize=5, elinewidth=1.6,
                    color=COLOURS[i % len(COLOURS)], label=agent)
    ax.set_xticks(range(len(contexts)), [c or "all" for c in contexts])
    ax.set_ylabel("mean score (95% CI)")
    ax.set_title(title)
    ax.grid(True, axis="y", alpha=0.3)
    _legend(ax)
    return fig


def write_sweep_plots(sweep: Sweep, out: Path, plot_dir: Path, fmt: str = "png",
                      cells_fmt: str = "csv", force: bool = False) -> list[Path]:
    """Write the plots ``sweep``'s grid supports (see the module docstring) from the cells in
    ``out`` into ``plot_dir``; a one-line error when it supports none."""
    if fmt not in FORMATS:
        raise GhostbustersError(f"plot format {fmt!r}: choose from {', '.join(FORMATS)}")
    varying = check_plottable(sweep)
    every = pooled(sweep, out, cells_fmt)
    combos = [c for c in every if c.mode == "hunt"]  # bust cells: their table, no plots
    if not every:
        raise GhostbustersError(f"--plots: no finished cells in {out}")
    if not combos:
        raise GhostbustersError(NO_HUNTS)
    counts = [_particles(c.axes["inference"])[1] for c in combos]
    figures: list[tuple[str, Any]] = []
    plt = pyplot()
    games = f"{sweep.games * sweep.spec['seeds']['count']} games a point"
    with plt.rc_context(STYLE):
        if any(n is not None for n in counts):
            others = [a for a in varying if a not in ("inference", "agent")]
            if "agent" in varying:
                others.append("agent")
            figures.append((NAMES[0], _against_particles(
                plt, combos, others, "scores", "mean score (95% band)",
                f"Score vs particles ({games})", log_y=False)))
            figures.append((NAMES[1], _against_particles(
                plt, combos, others, "cpu_per_game", "CPU seconds per game (95% band)",
                f"Time per game vs particles ({games})", log_y=True)))
        if "agent" in varying:
            others = [a for a in varying if a != "agent"]
            figures.append((NAMES[2], _agents(plt, combos, others,
                                              f"Agents' scores ({games})")))
    if not figures:
        raise GhostbustersError(NOTHING)
    with plt.rc_context(STYLE):  # its tight box keeps a legend beside the axes
        return [_save(plt, fig, plot_dir / f"{name}.{fmt}", fmt, force) for name, fig in figures]
