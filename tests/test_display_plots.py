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
