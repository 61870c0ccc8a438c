"""PNG plots of a :class:`~ghostbusters.experiments.compare.Comparison` (matplotlib, Agg).

- :func:`write_plots` -- writes the three plots below into a directory and returns the paths:
  ``error_vs_particles.png`` (mean and 95th-percentile TV distance to exact),
  ``time_vs_particles.png`` (µs per update) and ``error_over_turns.png`` (mean TV by turn,
  while at least :data:`MIN_SAMPLES` living ghosts are measured at that turn).
- :class:`PlotsUnavailableError` -- raised when matplotlib is missing; its message names the
  ``plots`` extra.

Modules with a particle count are drawn as lines against it (one line per module class);
modules without one (exact, ...) as horizontal reference lines. matplotlib is imported only
when plotting, so the package works without it.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from ghostbusters.errors import GhostbustersError
from ghostbusters.files import write_with

if TYPE_CHECKING:
    from ghostbusters.experiments.compare import Comparison, ModuleSummary

#: Turns with fewer living-ghost samples than this are left off the error-over-turns plot.
MIN_SAMPLES = 5

FILES = ("error_vs_particles.png", "time_vs_particles.png", "error_over_turns.png")


class PlotsUnavailableError(GhostbustersError):
    """matplotlib is not installed."""


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise PlotsUnavailableError(
            "matplotlib is not installed, so no PNG plots: pip install 'ghostbusters[plots]'"
        ) from None
    matplotlib.use("Agg")  # files only; never a window
    import matplotlib.pyplot as plt

    return plt


def _families(modules: list[ModuleSummary]) -> dict[str, list[ModuleSummary]]:
    out: dict[str, list[ModuleSummary]] = {}
    for m in modules:
        if m.particles is not None:
            out.setdefault(m.name, []).append(m)
    return {k: sorted(v, key=lambda s: s.particles or 0) for k, v in out.items()}


def _save(plt: Any, fig: Any, path: Path, force: bool) -> None:
    """The figure as a PNG through the project's writer (whole or not at all), then closed."""
    try:
        write_with(path, lambda f: fig.savefig(f, format="png", dpi=100), force=force,
                   make_parents=True, what="--out")
    finally:
        plt.close(fig)


def _against_particles(plt: Any, comparison: Comparison, path: Path, title: str,
                       ylabel: str, series: list[tuple[str, str]], logy: bool,
                       force: bool) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    families = _families(comparison.modules)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (family, rows) in enumerate(families.items()):
        xs = [r.particles for r in rows]
        for field, style in series:
            label = family if len(series) == 1 else f"{family} ({field.split('_')[-1]})"
            ax.plot(xs, [getattr(r, field) for r in rows], style, marker="o",
                    color=colours[i % len(colours)], label=label)
    flat = [m for m in comparison.modules if m.particles is None]
    for j, m in enumerate(flat):
        ax.axhline(getattr(m, series[0][0]), color=colours[(len(families) + j) % len(colours)],
                   linestyle=":", label=m.spec)
    ax.set_xscale("log")
    if not families:
        ax.set_xlim(1, 1e4)
    axes = [ax.xaxis]
    if logy and any(getattr(m, series[0][0]) > 0 for m in comparison.modules):
        ax.set_yscale("log")
        axes.append(ax.yaxis)
    _plain_log_labels(axes)
    ax.set_xlabel("particles")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    _save(plt, fig, path, force)


def _plain_log_labels(axes: list[Any]) -> None:
    """Log axes ticked 1-2-5 and labelled 50, 200, 1,000 (not 5x10^1, nor unlabelled)."""
    from matplotlib import ticker

    for axis in axes:
        axis.set_major_locator(ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(ticker.FuncFormatter(lambda v, _pos: f"{v:,.4g}"))
        axis.set_minor_formatter(ticker.NullFormatter())


def _over_turns(plt: Any, comparison: Comparison, path: Path, force: bool) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    counts = comparison.ghosts_by_turn
    # The last turns of the longest games rest on a ghost or two: stop where samples get thin.
    enough = [t for t, c in enumerate(counts) if c >= min(MIN_SAMPLES, counts[0])] if counts else []
    stop = enough[-1] + 1 if enough else 0
    for spec, curve in comparison.error_by_turn.items():
        ax.plot(range(stop), curve[:stop], label=spec, linewidth=1.2)
    ax.set_xlabel("turn")
    ax.set_ylabel(f"mean TV distance to {comparison.config['reference']}")
    ax.set_title(f"Error over the turns of a game ({comparison.config['layout']}, "
                 f"{comparison.config['games']} games)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    _save(plt, fig, path, force)


def write_plots(comparison: Comparison, out_dir: Path, force: bool = False) -> list[Path]:
    """Write the comparison's PNG plots into ``out_dir`` (existing files only with ``force``);
    raises :class:`PlotsUnavailableError`."""
    plt = _pyplot()
    out_dir = Path(out_dir)
    paths = [out_dir / name for name in FILES]
    where = f"{comparison.config['layout']}, {comparison.config['games']} games"
    _against_particles(plt, comparison, paths[0], f"Error vs particles ({where})",
                       f"TV distance to {comparison.config['reference']} (per ghost per turn)",
                       [("tv_mean", "-"), ("tv_p95", "--")], logy=False, force=force)
    _against_particles(plt, comparison, paths[1], f"Time per update vs particles ({where})",
                       "µs per update (elapse + observe + beliefs)", [("us_per_update", "-")], logy=True,
                       force=force)
    _over_turns(plt, comparison, paths[2], force)
    return paths
