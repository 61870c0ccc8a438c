"""The comparison plots (experiments/plots.py): series, error bars, formats, games per turn."""

from __future__ import annotations

import numpy as np
import pytest

from ghostbusters.board import load_layout
from ghostbusters.errors import GhostbustersError
from ghostbusters.experiments.compare import run_comparison
from ghostbusters.experiments.plots import (
    _error_bar,
    games_by_turn,
    plot_files,
    series,
    write_plots,
)
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.world import World

pytest.importorskip("matplotlib")
SPECS = ["exact", "particle:20", "particle:80", "joint:80", "joint:80,proposal=optimal"]


@pytest.fixture(scope="module")
def comparison():
    board = load_layout("smallHunt")
    world = World(board, (make_ghost_model("clockwise"),) * 2, make_sensor("sonar"), 40)
    return run_comparison(world, SPECS, games=3, seed=0)


def test_one_series_per_family_and_option_set(comparison):
    groups = series(comparison.modules)
    assert list(groups) == ["particle", "joint", "joint (proposal=optimal)"]
    assert [m.particles for m in groups["particle"]] == [20, 80]
    assert [m.spec for m in groups["joint (proposal=optimal)"]] == ["joint:80,proposal=optimal"]


def test_error_bars_are_the_95_percent_interval_over_games(comparison):
    per_game = np.array(comparison.tv_by_game["particle:20"])
    assert per_game.size == 3
    expected = 1.96 * per_game.std(ddof=1) / np.sqrt(3)
    assert _error_bar(comparison, "particle:20") == pytest.approx(expected) and expected > 0
    assert _error_bar(comparison, "exact") == 0.0


def test_games_by_turn_counts_the_games_still_running(comparison):
    lengths = [g["reference"]["moves"] for g in comparison.games]
    counts = games_by_turn(comparison, max(lengths) + 2)
    assert counts[0] == 3 and counts[-1] == 0
    assert counts[min(lengths) + 1] == sum(n >= min(lengths) + 1 for n in lengths)


@pytest.mark.parametrize("fmt, magic", [("png", b"\x89PNG"), ("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_each_format_and_no_overwrite_unforced(comparison, tmp_path, fmt, magic):
    paths = write_plots(comparison, tmp_path, fmt)
    assert [p.name for p in paths] == list(plot_files(fmt))
    assert all(p.read_bytes().startswith(magic) for p in paths)
    with pytest.raises(GhostbustersError, match="exists"):
        write_plots(comparison, tmp_path, fmt)
    write_plots(comparison, tmp_path, fmt, force=True)


def test_error_plot_is_log_log_and_slide_sized(comparison, tmp_path):
    from PIL import Image

    import ghostbusters.experiments.plots as plots

    plt = plots._pyplot()
    with plt.rc_context(plots.STYLE):
        fig = plots._against_particles(plt, comparison, "t", "y", "tv_mean", bars=True,
                                       guide=True)
    ax = fig.axes[0]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    labels = ax.get_legend_handles_labels()[1]
    assert "joint" in labels and "joint (proposal=optimal)" in labels
    plt.close(fig)
    path = write_plots(comparison, tmp_path)[0]
    w, h = Image.open(path).size
    assert w >= 1200 and h >= 700  # 10 x 6 inches at 150 dpi, for a projector


def test_bad_format_is_refused(comparison, tmp_path):
    with pytest.raises(GhostbustersError, match="--format"):
        write_plots(comparison, tmp_path, "jpg")


# -- the figures' properties, through matplotlib's own objects --------------------------------

def figures(comparison):
    import ghostbusters.experiments.plots as plots

    plt = plots._pyplot()
    with plt.rc_context(plots.STYLE):
        error = plots._against_particles(plt, comparison, "t", "y", "tv_mean", bars=True,
                                         guide=True)
        timing = plots._against_particles(plt, comparison, "t", "µs", "us_per_update",
                                          bars=False, guide=False)
        turns = plots._over_turns(plt, comparison)
    for fig in (error, timing, turns):
        fig.canvas.draw()  # the ticks are placed at drawing
    return plt, error, timing, turns


def line_colours(ax) -> dict[str, str]:
    from matplotlib.colors import to_hex

    drawn = {line.get_label(): to_hex(line.get_color()) for line in ax.get_lines()
             if not line.get_label().startswith("_")}
    for bars in ax.containers:  # an errorbar's label is its container's, its line the data's
        drawn[bars.get_label()] = to_hex(bars.lines[0].get_color())
    return drawn


def test_one_colour_per_module_across_every_figure(comparison):
    from matplotlib.colors import to_hex

    import ghostbusters.experiments.plots as plots

    colours = plots.module_colours(comparison.modules)
    # One colour per series (family and options), each series its own.
    assert colours["particle:20"] == colours["particle:80"]
    assert len({colours[s] for s in ("exact", "particle:20", "joint:80",
                                     "joint:80,proposal=optimal")}) == 4
    plt, error, timing, turns = figures(comparison)
    over_turns = line_colours(turns.axes[0])
    assert {spec: over_turns[spec] for spec in SPECS} == {s: to_hex(colours[s]) for s in SPECS}
    # The particle-count plots: each series' line (the error bars' line too) in its colour.
    for fig in (error, timing):
        drawn = line_colours(fig.axes[0])
        for label, rows in plots.series(comparison.modules).items():
            assert drawn[label] == to_hex(colours[rows[0].spec])
    # particle:20 and :80 share a colour on the turns plot; their line styles tell them apart.
    styles = {line.get_label(): line.get_linestyle() for line in turns.axes[0].get_lines()}
    assert styles["particle:20"] != styles["particle:80"]
    for fig in (error, timing, turns):
        plt.close(fig)


def test_error_over_turns_has_95_percent_bands_and_whole_number_ticks(comparison):
    from matplotlib.collections import PolyCollection
    from matplotlib.ticker import MaxNLocator

    import ghostbusters.experiments.plots as plots

    plt, error, timing, turns = figures(comparison)
    ax, shade = turns.axes
    bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
    # One band per module with an error (not the reference against itself), in its colour.
    banded = [s for s in SPECS if plots.turn_band(comparison, s, 5).any()]
    assert set(banded) == set(SPECS) - {"exact"} and len(bands) == len(banded)
    assert {c.get_label() for c in bands} == {f"_band {s}" for s in banded}
    # The band at a turn is 1.96 clustered standard errors, by hand for one turn.
    t, spec = 3, "particle:20"
    s = np.array([g[t] for g in comparison.turn_tv_by_game[spec]])
    c = np.array([g[t] for g in comparison.turn_count_by_game], dtype=float)
    m = s.sum() / c.sum()
    expected = 1.96 * np.sqrt(((s - m * c) ** 2).sum() * 3 / 2) / c.sum()
    assert plots.turn_band(comparison, spec, 5)[t] == pytest.approx(expected) and expected > 0
    assert m == pytest.approx(comparison.error_by_turn[spec][t])
    # Counts and turns get whole-number ticks only.
    for axis in (shade.yaxis, ax.xaxis):
        locator = axis.get_major_locator()
        assert isinstance(locator, MaxNLocator) and locator._integer
        assert all(float(v).is_integer() for v in axis.get_ticklocs())
    for fig in (error, timing, turns):
        plt.close(fig)


def test_time_vs_particles_labels_every_tick_the_same_way(comparison):
    import ghostbusters.experiments.plots as plots

    assert [plots.plain_number(v) for v in (10_000, 5_000, 200, 50, 2.5, 0.5, 0.001, 1e5)] == [
        "10,000", "5,000", "200", "50", "2.5", "0.5", "0.001", "100,000"]
    plt, error, timing, turns = figures(comparison)
    ax = timing.axes[0]
    ax.set_xlim(20, 20_000)  # across 1,000 and 10,000: the old labels read "5,000" and "1e+04"
    timing.canvas.draw()
    for axis in (ax.xaxis, ax.yaxis):
        labels = [t.get_text() for t in axis.get_ticklabels() if t.get_text()]
        assert labels and not any("e" in s or "^" in s for s in labels), labels
        assert all(float(s.replace(",", "")) > 0 for s in labels)
    assert {"1,000", "10,000"} <= {t.get_text() for t in ax.xaxis.get_ticklabels()}
    for fig in (error, timing, turns):
        plt.close(fig)
