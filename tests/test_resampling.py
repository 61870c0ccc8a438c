"""Resampling schemes: unbiased offspring counts, no zero-weight offspring, the registry."""

from __future__ import annotations

import numpy as np
import pytest

from ghostbusters.errors import GhostbustersError
from ghostbusters.inference.resampling import (
    SCHEMES,
    effective_sample_size,
    get_scheme,
    normalise_log_weights,
)


@pytest.mark.parametrize("name", sorted(SCHEMES.names()))
def test_mean_offspring_counts_are_n_times_w(name):
    """Over R seeded rounds, the mean count of each particle is within 5 standard errors of
    N w_i, using the multinomial variance N w (1 - w) (an upper bound for the other schemes'
    per-particle variance) plus 1/4 for the rounding of the deterministic schemes.

    False-failure rate: a mean of 4,000 independent rounds is normal to a good approximation;
    beyond 5 standard errors on either side has probability 5.7e-7 per particle, below
    3e-5 for the 47 particles of positive weight together (union bound); the zero-weight
    particles are exact."""
    rng = np.random.default_rng(7)
    n, rounds = 50, 4000
    w = rng.gamma(0.5, size=n)
    w[[3, 17, 49]] = 0.0  # zeros, the last one included
    w /= w.sum()
    scheme = get_scheme(name)
    counts = np.zeros(n)
    for _ in range(rounds):
        idx = scheme(w, n, rng)
        assert idx.shape == (n,) and idx.dtype == np.int64
        counts += np.bincount(idx, minlength=n)
    mean = counts / rounds
    se = np.sqrt((n * w * (1 - w) + 0.25) / rounds)
    assert np.all(np.abs(mean - n * w) <= 5 * se)
    assert mean[[3, 17, 49]].sum() == 0.0


@pytest.mark.parametrize("name", sorted(SCHEMES.names()))
def test_schemes_take_unnormalised_weights_and_other_sizes(name):
    rng = np.random.default_rng(1)
    w = np.array([0.0, 3.0, 0.0, 1.0, 0.0])
    idx = get_scheme(name)(w, 1000, rng)
    assert idx.size == 1000 and set(np.unique(idx)) <= {1, 3}
    # 1,000 draws of p = 0.75: the multinomial's sd is 0.0137 (the other schemes' less), so
    # 0.06 is 4.4 sd: a false failure has probability below 1.2e-5 (normal approximation).
    assert abs((idx == 1).mean() - 0.75) < 0.06
    one = get_scheme(name)(np.array([0.0, 0.0, 2.0]), 7, rng)
    assert one.tolist() == [2] * 7


def test_low_variance_schemes_are_nearly_deterministic():
    rng = np.random.default_rng(3)
    w = np.array([0.5, 0.25, 0.125, 0.125])
    for name in ("systematic", "stratified", "residual"):
        counts = np.bincount(get_scheme(name)(w, 8, rng), minlength=4)
        if name != "stratified":
            assert counts.tolist() == [4, 2, 1, 1]
        assert counts.sum() == 8


def test_unknown_scheme_is_a_clear_error():
    with pytest.raises(GhostbustersError, match="unknown resampling scheme 'nope'.*systematic"):
        get_scheme("nope")


def test_bad_weights_raise():
    with pytest.raises(ValueError):
        get_scheme("systematic")(np.zeros(4), 4, np.random.default_rng(0))


def test_log_weights_and_ess():
    w, log_total = normalise_log_weights(np.array([-1000.0, -1001.0, -np.inf]))
    assert w.sum() == pytest.approx(1.0) and w[2] == 0.0
    assert w[0] / w[1] == pytest.approx(np.e)
    assert log_total == pytest.approx(-1000 + np.log(1 + np.exp(-1)))
    zero, lt = normalise_log_weights(np.full(3, -np.inf))
    assert not zero.any() and lt == -np.inf
    assert effective_sample_size(np.full(10, 0.1)) == pytest.approx(10)
    assert effective_sample_size(np.array([1.0, 0, 0])) == pytest.approx(1)
    assert effective_sample_size(np.zeros(3)) == 0.0


@pytest.mark.skipif(not __import__("ghostbusters.kernels").kernels.ENABLED,
                    reason="numba (the [fast] extra) is not installed")
@pytest.mark.parametrize("n, m", [(5, 7), (1000, 1000), (70_000, 70_000), (100_000, 40_000)])
def test_the_compiled_systematic_resampler_is_the_numpy_one(n, m):
    from ghostbusters import kernels
    from ghostbusters.inference.resampling import _systematic_parents

    rng = np.random.default_rng(n + m)
    for zeros_at in (None, "ends") if n > 10 else (None,):
        w = rng.random(n) ** 3
        if zeros_at == "ends":
            w[:3] = 0.0
            w[-5:] = 0.0
        u = float(rng.random())
        out = np.empty(m, dtype=np.int64)
        kernels.systematic_parents(w, m, u, out)
        assert np.array_equal(out, _systematic_parents(w, m, u))
    out = np.zeros(m, dtype=np.int64)
    assert kernels.systematic_parents(np.zeros(n), m, 0.5, out) == 0.0 and not out.any()


@pytest.mark.skipif(not __import__("ghostbusters.kernels").kernels.ENABLED,
                    reason="numba (the [fast] extra) is not installed")
@pytest.mark.parametrize("n, m", [(1, 4), (5, 7), (1000, 300), (70_000, 70_000)])
def test_the_fused_weigh_and_comb_give_the_numpy_weights_and_children(n, m):
    """``weigh`` is ``w *= like`` with cumsum's total and the last positive weight;
    ``systematic_comb`` writes ``cells[parents]`` for the numpy path's parents."""
    from ghostbusters import kernels
    from ghostbusters.inference.resampling import _systematic_parents

    rng = np.random.default_rng(n * 7 + m)
    for zeros in ("none", "ends", "all but one"):
        w = rng.random(n)
        like = rng.random(n) ** 2
        if zeros == "ends" and n > 10:
            like[:4] = 0.0
            like[-6:] = 0.0
        if zeros == "all but one":
            like[:] = 0.0
            like[n // 2] = 0.25
        expected = w * like
        total, last = kernels.weigh(w, like)
        assert np.array_equal(w, expected)
        assert total == np.cumsum(expected)[-1]
        assert last == np.flatnonzero(expected > 0)[-1]
        cells = rng.integers(0, 1000, n).astype(np.int32)
        u = float(rng.random())
        children = np.empty(m, dtype=np.int32)
        kernels.systematic_comb(w, m, u, total, last, cells, children)
        assert np.array_equal(children, cells[_systematic_parents(w, m, u)])
    assert kernels.weigh(np.ones(3), np.zeros(3)) == (0.0, -1)
    # Equal weights and u = 0 put points exactly on the running sums: each goes to the next.
    w = np.ones(4)
    children = np.empty(4, dtype=np.int32)
    kernels.systematic_comb(w, 4, 0.0, 4.0, 3, np.arange(10, 14, dtype=np.int32), children)
    assert children.tolist() == (10 + _systematic_parents(w, 4, 0.0)).tolist() == [10, 11, 12, 13]


SCHEME_FILE = '''
import numpy as np

from ghostbusters.inference.resampling import systematic

with open({log!r}, "a") as f:  # how many times the file ran
    f.write("ran\\n")


def backwards(weights, m, rng):
    """Systematic resampling of the weights in reverse order."""
    w = np.asarray(weights)[::-1]
    return w.size - 1 - systematic(w, m, rng)
'''


def _scheme_file(tmp_path):
    log = tmp_path / "runs.log"
    path = tmp_path / "my_scheme.py"
    path.write_text(SCHEME_FILE.format(log=str(log)))
    return path, log


def test_a_scheme_by_path_or_module_runs_its_file_once(tmp_path):
    """Loaded like every plug-in (path.py:fn, module:fn); a file loaded by path runs once,
    however often the spec is resolved, and again only once it changed."""
    path, log = _scheme_file(tmp_path)
    spec = f"{path}:backwards"
    schemes = [get_scheme(spec) for _ in range(3)]
    assert schemes[0] is schemes[1] is schemes[2]
    assert log.read_text() == "ran\n"
    w = np.array([0.0, 0.5, 0.0, 0.5])
    assert sorted(schemes[0](w, 4, np.random.default_rng(0)).tolist()) == [1, 1, 3, 3]
    path.write_text(path.read_text() + "\n# edited: one line longer\n")
    assert get_scheme(spec) is not schemes[0] and log.read_text() == "ran\nran\n"
    assert get_scheme("ghostbusters.inference.resampling:residual") is get_scheme("residual")


@pytest.mark.parametrize("spec, message", [
    ("systematic:m=3", "takes no options"),
    ("{path}:nothing_here", "has no nothing_here"),
    ("{path}", "name the class, as .*my_scheme.py:"),
    ("no/such/file.py:fn", "no file"),
])
def test_bad_scheme_specs_are_one_line_errors(tmp_path, spec, message):
    path, _ = _scheme_file(tmp_path)
    with pytest.raises(GhostbustersError, match=message) as exc:
        get_scheme(spec.format(path=path))
    assert "\n" not in str(exc.value)


def test_a_scheme_file_drives_the_particle_filter_from_the_command_line(tmp_path, capsys):
    from ghostbusters.cli import main

    path, log = _scheme_file(tmp_path)
    argv = ["run", "--inference", "particle:200", "--games", "3", "--max-moves", "30",
            "--resampling", f"{path}:backwards"]
    assert main(argv) == 0
    assert "greedy + particle" in capsys.readouterr().out
    assert log.read_text() == "ran\n"  # three games, one module each: the file ran once
