"""Lecture-quality plots of a :class:`~ghostbusters.experiments.compare.Comparison` (matplotlib).

- :func:`write_plots` -- writes the three plots below into a directory, as ``png`` (150 dpi),
  ``svg`` or ``pdf`` (:data:`FORMATS`), and returns the paths:

  * ``error_vs_particles`` -- mean TV distance to the reference against the particle count,
    log-log (so the 1/sqrt(N) law is a straight line, drawn as a guide), with 95% error bars
    over games (1.96 standard errors of the per-game mean TV);
  * ``time_vs_particles`` -- µs per update, log-log;
  * ``error_over_turns`` -- mean TV by turn with its 95% confidence band (:func:`turn_band`),
    while at least :data:`MIN_SAMPLES` living ghosts are measured at that turn, over a shaded
    count of the games still running at each turn (whole-number ticks: it is a count).

- :func:`module_colours` -- the one mapping from a module to its colour, used by every
  figure: a series (a module family and its options, :func:`series`) has one colour in all
  three, and its particle counts differ by line style in ``error_over_turns``.

- :func:`series` -- the modules grouped into plotted series: one per module family *and* set
  of options other than the particle count (``joint:3000`` and ``joint:3000,proposal=optimal``
  are two series, never one line).
- :func:`plot_files` -- the file names :func:`write_plots` writes for a format.
- :class:`PlotsUnavailableError` -- raised when matplotlib is missing; its message names the
  ``plots`` extra.

Modules without a particle count (exact, ...) are horizontal reference lines (left off a log
axis when their figure is 0). Log axes are labelled as plain numbers (50, 200, 1,000, 10,000,
0.5; never ``1e+04``). Sizes and fonts are for a slide: 10 x 6 inches, 15-18 pt text.
Files are written through :func:`ghostbusters.display.export.write_output`. matplotlib is
imported only when plotting, so the package works without it.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ghostbusters.errors import GhostbustersError

if TYPE_CHECKING:
    from ghostbusters.experiments.compare import Comparison, ModuleSummary

#: Turns with fewer living-ghost samples than this are left off the error-over-turns plot.
MIN_SAMPLES = 5
FORMATS = ("png", "svg", "pdf")
NAMES = ("error_vs_particles", "time_vs_particles", "error_over_turns")
#: The PNG file names (the default format).
FILES = tuple(f"{name}.png" for name in NAMES)
FIGSIZE = (10, 6)
DPI = 150
STYLE = {"font.size": 15, "axes.titlesize": 18, "axes.labelsize": 16, "legend.fontsize": 13,
         "xtick.labelsize": 14, "ytick.labelsize": 14, "lines.linewidth": 2.2,
         "lines.markersize": 8, "savefig.bbox": "tight"}
#: Colour-blind-safe series colours (Okabe-Ito), handed out by :func:`module_colours`.
COLOURS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000",
           "#999999")
#: Line styles of a series' particle counts on ``error_over_turns`` (fewest particles first).
DASHES = ("-", "--", "-.", ":")


class PlotsUnavailableError(GhostbustersError):
    """matplotlib is not installed."""


def plot_files(fmt: str = "png") -> tuple[str, ...]:
    return tuple(f"{name}.{fmt}" for name in NAMES)


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise PlotsUnavailableError(
            "matplotlib is not installed, so no plots: pip install 'ghostbusters[plots]'"
        ) from None
    matplotlib.use("Agg")  # files only; never a window
    import matplotlib.pyplot as plt

    return plt


def _options_label(spec: str) -> str:
    """A spec's options other than the particle count, as ``key=value, ...`` (sorted)."""
    from ghostbusters.inference.spec import ModuleSpec

    try:
        options = ModuleSpec.parse(spec).options
    except GhostbustersError:
        return spec
    rest = {k: v for k, v in options.items() if k not in ("particles", "n")}
    return ", ".join(f"{k}={v}" for k, v in sorted(rest.items()))


def series_label(m: ModuleSummary) -> str:
    """The series a module is drawn in: its family, then its options other than the particle
    count; a module without a particle count is a series of its own (its spec)."""
    if m.particles is None:
        return m.spec
    options = _options_label(m.spec)
    return m.name + (f" ({options})" if options else "")


def series(modules: list[ModuleSummary]) -> dict[str, list[ModuleSummary]]:
    """Modules with a particle count, by series label (family, then its other options), each
    sorted by particle count."""
    out: dict[str, list[ModuleSummary]] = {}
    for m in modules:
        if m.particles is not None:
            out.setdefault(series_label(m), []).append(m)
    return {k: sorted(v, key=lambda s: s.particles or 0) for k, v in out.items()}


def module_colours(modules: list[ModuleSummary]) -> dict[str, str]:
    """spec -> colour: each series (:func:`series_label`) gets the next of :data:`COLOURS` in
    the order the modules come, and every module of a series its colour. Every figure colours
    through this, so a module has one colour everywhere."""
    by_series: dict[str, str] = {}
    for m in modules:
        by_series.setdefault(series_label(m), COLOURS[len(by_series) % len(COLOURS)])
    return {m.spec: by_series[series_label(m)] for m in modules}


def _error_bar(comparison: Comparison, spec: str) -> float:
    """Half the 95% interval of the mean TV: 1.96 standard errors of the per-game means."""
    per_game = np.asarray(getattr(comparison, "tv_by_game", {}).get(spec, []), dtype=float)
    per_game = per_game[np.isfinite(per_game)]
    if per_game.size < 2:
        return 0.0
    return float(1.96 * per_game.std(ddof=1) / np.sqrt(per_game.size))


def _save(plt: Any, fig: Any, path: Path, fmt: str, force: bool) -> Path:
    from ghostbusters.display.export import write_output

    buffer = io.BytesIO()
    # SVG text stays text (editable on a slide); PDFs embed TrueType fonts.
    with plt.rc_context({"svg.fonttype": "none", "pdf.fonttype": 42}):
        fig.savefig(buffer, format=fmt, dpi=DPI, metadata=_metadata(fmt))
    plt.close(fig)
    return write_output(path, buffer.getvalue(), force)


def _metadata(fmt: str) -> dict[str, Any]:
    # No creation date: the same comparison gives the same file.
    return {"png": {"Software": None}, "svg": {"Date": None},
            "pdf": {"CreationDate": None}}.get(fmt, {})


def _against_particles(plt: Any, comparison: Comparison, title: str, ylabel: str, field: str,
                       bars: bool, guide: bool) -> Any:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    groups = series(comparison.modules)
    colours = module_colours(comparison.modules)
    for label, rows in groups.items():
        xs = np.array([r.particles for r in rows], dtype=float)
        ys = np.array([getattr(r, field) for r in rows], dtype=float)
        keep = ys > 0
        err = np.array([_error_bar(comparison, r.spec) for r in rows]) if bars else None
        colour = colours[rows[0].spec]
        if err is not None:
            lower = np.minimum(err, ys * 0.999)  # a log axis cannot go to 0
            ax.errorbar(xs[keep], ys[keep], yerr=[lower[keep], err[keep]], marker="o",
                        color=colour, label=label, capsize=5, elinewidth=1.6)
        else:
            ax.plot(xs[keep], ys[keep], marker="o", color=colour, label=label)
    flat = [m for m in comparison.modules if m.particles is None and getattr(m, field) > 0]
    for m in flat:
        ax.axhline(getattr(m, field), color=colours[m.spec], linestyle=":", label=m.spec)
    if guide and groups:
        _sqrt_guide(ax, groups)
    ax.set_xscale("log")
    if any(getattr(m, field) > 0 for m in comparison.modules):
        ax.set_yscale("log")
    if not groups:
        ax.set_xlim(1, 1e4)
    _plain_log_labels([ax.xaxis, ax.yaxis])
    ax.set_xlabel("particles")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", framealpha=0.9)
    return fig


def _sqrt_guide(ax: Any, groups: dict[str, list[ModuleSummary]]) -> None:
    """A grey 1/sqrt(N) line through the first point of the longest series."""
    rows = max(groups.values(), key=len)
    pts = [(r.particles, r.tv_mean) for r in rows if r.tv_mean > 0 and r.particles]
    if len(pts) < 2:
        return
    n0, y0 = pts[0]
    xs = np.array([n0, pts[-1][0]], dtype=float)
    ax.plot(xs, y0 * np.sqrt(n0 / xs), color="0.5", linestyle="--", linewidth=1.5,
            label=r"$\propto 1/\sqrt{N}$")


def plain_number(v: float) -> str:
    """A tick label with no exponent: ``10,000``, ``5,000``, ``50``, ``2.5``, ``0.001``."""
    if v >= 1 and float(v).is_integer():
        return f"{int(v):,}"
    if v >= 1:
        return f"{v:,.4g}" if v < 1e4 else f"{v:,.0f}"
    return np.format_float_positional(v, precision=4, trim="-")


def _plain_log_labels(axes: list[Any]) -> None:
    """Log axes ticked 1-2-5 and labelled 50, 200, 1,000, 10,000 (:func:`plain_number`: never
    5x10^1 or 1e+04, nor unlabelled)."""
    from matplotlib import ticker

    for axis in axes:
        if axis.get_scale() != "log":
            continue
        axis.set_major_locator(ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(ticker.FuncFormatter(lambda v, _pos: plain_number(v)))
        axis.set_minor_formatter(ticker.NullFormatter())


def games_by_turn(comparison: Comparison, turns: int) -> np.ndarray:
    """(turns,) how many of the reference games were still running at each turn."""
    lengths = np.array([g["reference"]["moves"] for g in comparison.games], dtype=np.int64)
    t = np.arange(turns)
    return (lengths[None, :] >= t[:, None]).sum(axis=1)


def turn_band(comparison: Comparison, spec: str, turns: int) -> np.ndarray:
    """(turns,) half the 95% confidence interval of ``spec``'s mean TV at each turn: 1.96
    standard errors of a ratio of sums over games (the games are the independent units; a
    game's ghosts are not), ``sqrt(G/(G-1) * sum_g (s_g - m c_g)^2) / sum_g c_g`` with ``s_g``
    a game's summed TV at that turn, ``c_g`` its living ghosts, ``m`` the turn's mean; 0
    where fewer than two games reach the turn (or without the per-game sums)."""
    sums = comparison.turn_tv_by_game.get(spec, [])
    counts = comparison.turn_count_by_game
    if not sums or len(sums) != len(counts):
        return np.zeros(turns)
    s = np.zeros((len(sums), turns))
    c = np.zeros((len(sums), turns))
    for g, (sg, cg) in enumerate(zip(sums, counts)):
        k = min(turns, len(sg), len(cg))
        s[g, :k], c[g, :k] = sg[:k], cg[:k]
    total = c.sum(axis=0)
    mean = s.sum(axis=0) / np.maximum(total, 1)
    games = (c > 0).sum(axis=0)
    spread = ((s - mean * c) ** 2).sum(axis=0) * games / np.maximum(games - 1, 1)
    return np.where(games >= 2, 1.96 * np.sqrt(spread) / np.maximum(total, 1), 0.0)


def _over_turns(plt: Any, comparison: Comparison) -> Any:
    from matplotlib import ticker

    fig, ax = plt.subplots(figsize=FIGSIZE)
    counts = comparison.ghosts_by_turn
    # The last turns of the longest games rest on a ghost or two: stop where samples get thin.
    enough = [t for t, c in enumerate(counts) if c >= min(MIN_SAMPLES, counts[0])] if counts else []
    stop = enough[-1] + 1 if enough else 0
    running = games_by_turn(comparison, stop)
    shade = ax.twinx()
    shade.fill_between(range(stop), running, step="mid", color="0.92", zorder=0,
                       label="games still running (right axis)")
    shade.set_ylabel("games still running", color="0.4")
    shade.set_ylim(0, max(1, int(running.max()) if running.size else 1) * 1.05)
    shade.tick_params(axis="y", colors="0.4")
    shade.yaxis.set_major_locator(ticker.MaxNLocator(integer=True))  # a count of games
    ax.xaxis.set_major_locator(ticker.MaxNLocator(integer=True))  # turns
    ax.set_zorder(shade.get_zorder() + 1)
    ax.patch.set_visible(False)  # the curves over the shading
    colours = module_colours(comparison.modules)
    by_spec = {m.spec: m for m in comparison.modules}
    groups = series(comparison.modules)
    turns = np.arange(stop)
    for spec, curve in comparison.error_by_turn.items():
        colour = colours.get(spec, COLOURS[0])
        m = by_spec.get(spec)
        rows = groups.get(series_label(m), []) if m is not None else []
        rank = next((k for k, r in enumerate(rows) if r.spec == spec), 0)
        y = np.asarray(curve[:stop], dtype=float)
        band = turn_band(comparison, spec, stop)
        if band.any():
            ax.fill_between(turns, np.maximum(y - band, 0), y + band, color=colour, alpha=0.18,
                            linewidth=0, label="_band " + spec)
        ax.plot(turns, y, label=spec, color=colour, linestyle=DASHES[rank % len(DASHES)])
    ax.set_xlabel("turn")
    ax.set_ylabel(f"mean TV distance to {comparison.config['reference']}\n(shaded: 95% CI)")
    ax.set_title(f"Error over the turns of a game ({comparison.config['layout']}, "
                 f"{comparison.config['games']} games)")
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    h2, l2 = shade.get_legend_handles_labels()
    # Below the axes: a legend of many modules must not hide the curves.
    ax.legend(handles + h2, labels + l2, loc="upper center", bbox_to_anchor=(0.5, -0.14),
              ncol=3 if len(labels) > 4 else 2, frameon=False)
    return fig


def write_plots(comparison: Comparison, out_dir: Path, fmt: str = "png",
                force: bool = False) -> list[Path]:
    """Write the comparison's plots into ``out_dir`` as ``fmt``; raises
    :class:`PlotsUnavailableError` without matplotlib."""
    if fmt not in FORMATS:
        raise GhostbustersError(f"--format {fmt!r}: choose from {', '.join(FORMATS)}")
    plt = _pyplot()
    out_dir = Path(out_dir)
    where = f"{comparison.config['layout']}, {comparison.config['games']} games"
    ref = comparison.config["reference"]
    paths = []
    with plt.rc_context(STYLE):
        figures = [
            _against_particles(plt, comparison, f"Error vs particles ({where})",
                               f"mean TV distance to {ref}\n(per ghost per turn; 95% CI)",
                               "tv_mean", bars=True, guide=True),
            _against_particles(plt, comparison, f"Time per update vs particles ({where})",
                               "µs per update", "us_per_update", bars=False, guide=False),
            _over_turns(plt, comparison),
        ]
        for name, fig in zip(plot_files(fmt), figures):
            paths.append(_save(plt, fig, out_dir / name, fmt, force))
    return paths
