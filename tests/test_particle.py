"""The particle filter: agreement with exact inference, its options, its errors and the CLI."""

from __future__ import annotations

import numpy as np
import pytest

from ghostbusters.board import load_layout
from ghostbusters.cli import main
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import NO_READING, Evidence
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import Hunter, Listener, Watcher, play_game
from ghostbusters.inference.base import PerGhost
from ghostbusters.inference.exact import ExactInference
from ghostbusters.inference.joint import JointParticleFilter
from ghostbusters.inference.particle import (
    ParticleFilter,
    ParticleGhostInference,
    alias_tables,
    move_table,
    spread,
    stratified_cells,
)
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.world import World


def _hunt(board, sensor, turn, pacman, readings):
    """A turn of the hunt; ``None`` marks a captured ghost."""
    return Evidence.hunt(board, sensor, turn, pacman,
                         [NO_READING if r is None else r for r in readings],
                         [r is None for r in readings])


def _tv(a: np.ndarray, b: np.ndarray) -> float:
    rows = b.sum(axis=1) > 0
    return float(0.5 * np.abs(a[rows] - b[rows]).sum(axis=1).mean())


class TvMeter(Listener):
    def __init__(self, reference: Watcher, others: dict) -> None:
        self.reference, self.others = reference, others
        self.tv = {k: [] for k in others}

    def on_turn(self, event) -> None:
        if self.reference.beliefs.sum() == 0:
            return
        for k, w in self.others.items():
            self.tv[k].append(_tv(w.beliefs, self.reference.beliefs))


def mean_tv(layout, models, sensor, modules: dict, seeds, max_moves=40, agent="stop"):
    board = load_layout(layout)
    tv = {k: [] for k in modules}
    for seed in seeds:
        ref = Watcher(ExactInference(), 0)
        watchers = {k: Watcher(make(), i + 1) for i, (k, make) in enumerate(modules.items())}
        meter = TvMeter(ref, watchers)
        play_game(World(board, tuple(models), sensor, max_moves),
                  Hunter(ExactInference(), make_agent(agent)),
                  seed=seed, listeners=[ref, *watchers.values(), meter])
        for k in tv:
            tv[k] += meter.tv[k]
    return {k: float(np.mean(v)) for k, v in tv.items()}


@pytest.mark.parametrize("n,m,exclude", [(59, 100, None), (313, 100, None), (7, 7, None),
                                         (7, 30, (0, 6)), (1000, 3, 5), (4, 9, (0, 1, 2, 3))])
def test_the_stratified_start_gives_each_cell_its_share(n, m, exclude):
    """Every allowed cell ``m // k`` or one more times, ``m % k`` of them once more, none on
    an excluded cell (unless that leaves none), and over draws every cell equally often."""
    rng = np.random.default_rng(1)
    left_out = [] if exclude is None or len(np.atleast_1d(exclude)) >= n else np.atleast_1d(exclude)
    k = n - len(left_out)
    total = np.zeros(n, dtype=np.int64)
    for _ in range(50):
        counts = np.bincount(stratified_cells(n, m, rng, exclude), minlength=n)
        allowed = np.delete(counts, left_out)
        assert counts.sum() == m and not counts[left_out].any()
        assert set(allowed.tolist()) <= {m // k, m // k + 1}
        assert (allowed == m // k + 1).sum() == m % k
        total += counts
    if m % k and k > 1:
        assert len(set(np.delete(total, left_out).tolist())) > 1  # the extra cells are drawn


def turn0_bias(spec: str, runs: int = 200, stream: int = 0) -> float:
    """TV between the exact turn-0 belief of smallHunt's game 0 and the mean over ``runs``
    filter streams of ``spec``'s turn-0 belief: how far the start is from unbiased."""
    import gymnasium as gym

    import ghostbusters.envs  # noqa: F401

    env = gym.make("ghostbusters/Hunt-v0", layout="smallHunt")
    env.reset(seed=0)
    world, evidence = env.unwrapped.game.world, env.unwrapped.game.evidence
    exact = make_inference("exact")
    exact.initialize(world, np.random.default_rng(0))
    exact.update(evidence)
    mean = np.zeros(exact.beliefs.shape)
    for run in range(runs):
        module = make_inference(spec)
        module.initialize(world, np.random.default_rng([stream, run, 21]))
        module.update(evidence)
        mean += module.beliefs
    return _tv(mean / runs, exact.beliefs)


def test_the_default_start_is_unbiased_at_turn_0():
    """100 particles on smallHunt's 59 cells, turn 0: the mean belief over 200 filter streams
    against the exact belief. The even spread (``init=uniform``) puts two particles on cells
    0-40 and one on the rest in every game: TV 0.128. The default stratified draw is unbiased
    (what is left is the sampling noise of 200 streams): calibrated over 400 independent sets
    of 200 streams (``tests/calibrate.py turn0 400``), TV mean 0.0113, sd 0.00082, max 0.0142;
    the 1e-4 points of the normal, log-normal and exponential-tail fits are at most 0.0150,
    so the bound is 0.016, far below the even spread's 0.128."""
    assert turn0_bias("particle:100") < 0.016
    assert turn0_bias("particle:100,init=uniform", runs=20) > 0.1


def test_the_joint_filter_starts_each_ghost_from_the_stratified_draw():
    world = World.from_spec("smallHunt")
    module = JointParticleFilter(particles=100)
    module.initialize(world, np.random.default_rng(0))
    for g in range(world.num_ghosts):
        counts = np.bincount(module.particles[:, g], minlength=world.n)
        assert sorted(set(counts.tolist())) == [1, 2] and (counts == 2).sum() == 100 - world.n
    columns = {tuple(module.particles[:, g]) for g in range(world.num_ghosts)}
    assert len(columns) == world.num_ghosts  # each ghost's column drawn on its own


def seeds_of(base, stream: int) -> list[int]:
    """The test's own seeds for stream 0, disjoint seeds for the calibration's streams."""
    return list(base) if stream == 0 else [100_000 * stream + s for s in base]


SIZES = [100, 300, 1000, 3000, 10_000]


def tv_by_size(stream: int = 0) -> np.ndarray:
    """Mean TV to exact at each of :data:`SIZES` particles, three smallHunt games."""
    tv = mean_tv("smallHunt", [make_ghost_model("clockwise")] * 2, make_sensor("sonar"),
                 {n: (lambda n=n: ParticleFilter(particles=n)) for n in SIZES},
                 seeds=seeds_of(range(3), stream))
    return np.array([tv[n] for n in SIZES])


def size_slope(values: np.ndarray) -> float:
    return float(np.polyfit(np.log(SIZES), np.log(values), 1)[0])


def test_tv_to_exact_falls_as_one_over_root_n():
    """Calibrated over 200 disjoint seed triples (``tests/calibrate.py
    slope,slope-monotone 200``): the slope has mean -0.501, sd 0.020, range -0.551 to -0.426,
    and the fits' 1e-4 points are -0.596 and -0.384, inside -0.75..-0.3; the largest step
    from one size to the next has mean -0.0121, sd 0.0020, max -0.0072 and 1e-4 point
    -0.0048 < 0. A filter whose error stopped falling (as the unshuffled even prior did)
    fails both."""
    values = tv_by_size()
    slope = size_slope(values)
    print("TV by N", dict(zip(SIZES, values.round(4))), "slope", round(slope, 3))
    assert SLOPE_RANGE[0] <= slope <= SLOPE_RANGE[1], (slope, values)
    assert np.all(np.diff(values) < 0)


SLOPE_RANGE = (-0.75, -0.3)


def optimal_ratio(stream: int = 0) -> float:
    """Mean TV to exact of the optimal proposal over the bootstrap's, N = 300, 18 games of
    random-walk ghosts and a sharp sensor (where the proposal matters most)."""
    tv = mean_tv("smallHunt", [make_ghost_model("random")] * 2, make_sensor("sonar:width=2"),
                 {"bootstrap": lambda: ParticleFilter(particles=300),
                  "optimal": lambda: ParticleFilter(particles=300, proposal="optimal")},
                 seeds=seeds_of(range(18), stream))
    return tv["optimal"] / tv["bootstrap"]


def test_optimal_proposal_is_closer_to_exact_than_bootstrap():
    """The optimal proposal's mean TV over the bootstrap's on 18 games (0.70 on seeds 0-17;
    the README quotes seeds 0-5, checked by tests/test_readme_figures.py). Calibrated over
    150 disjoint sets of 18 games (``tests/calibrate.py particle-ratio 150``): mean 0.714, sd
    0.042, max 0.813; the normal, log-normal and exponential-tail 1e-4 points are at most
    0.886, so the bound is 0.9, and equal filters (1.0) fail it. (Six games, as before, had
    sd 0.062 and max 0.91 over 200 sets: the old bound 0.75 failed on about 30% of them.)"""
    assert optimal_ratio() < OPTIMAL_RATIO_MAX


OPTIMAL_RATIO_MAX = 0.9


def scheme_tvs(resampling: str, stream: int = 0) -> dict[str, float]:
    """Mean TV to exact of four filters with ``resampling``, one 25-move smallHunt game."""
    return mean_tv("smallHunt", [make_ghost_model("clockwise")] * 2, make_sensor("sonar"),
                   {"pf": lambda: ParticleFilter(particles=3000, resampling=resampling),
                    "ess": lambda: ParticleFilter(particles=3000, resampling=resampling, ess=0.5),
                    "ghost": lambda: make_inference(f"particle-ghost:3000,resampling={resampling}"),
                    "opt": lambda: ParticleFilter(particles=3000, proposal="optimal", ess=0.5,
                                                  init="random")},
                   seeds=seeds_of([5], stream), max_moves=25)


@pytest.mark.parametrize("resampling", ["multinomial", "stratified", "residual"])
def test_every_scheme_and_ess_tracks_exact(resampling):
    """Each scheme's worst filter (plain, ESS-triggered, one-ghost, optimal) against exact on
    one 25-move game, calibrated over 300 other games (``tests/calibrate.py
    scheme-multinomial,scheme-stratified,scheme-residual 300``): mean TV 0.046 / 0.034 /
    0.039, sd 0.012 / 0.010 / 0.010, max 0.162 / 0.137 / 0.129; the heaviest 1e-4 point
    (exponential tail of the top 5%) is 0.186 / 0.149 / 0.151, so the bound is 0.2. A filter
    that lost the ghosts is off by 0.5 or more."""
    tv = scheme_tvs(resampling)
    assert max(tv.values()) < SCHEME_TV_MAX, tv


SCHEME_TV_MAX = 0.2


def test_weights_are_exact_for_a_stationary_ghost_without_resampling():
    """Stationary ghosts and an even prior: the weighted histogram is the exact belief."""
    board = load_layout("oneHunt")
    models = [make_ghost_model("stationary")]
    sensor = make_sensor("sonar:width=2")
    pf = ParticleFilter(particles=3 * board.n, ess=1e-9)  # never resample
    ex = ExactInference()
    rng = np.random.default_rng(0)
    for m in (pf, ex):
        m.initialize(World(board, tuple(models), sensor), rng)
    assert np.allclose(pf.beliefs, 1.0 / board.n)
    path = [board.pacman_start, *board.neighbours[board.pacman_start, 1:3].tolist()]
    for t, cell in enumerate(path):
        obs = _hunt(board, sensor, t, int(cell), (4,))
        for m in (pf, ex):
            if t:
                m.elapse(obs)
            m.observe(obs)
        assert np.abs(pf.beliefs - ex.beliefs).max() < 1e-12
        assert pf.beliefs[0, int(cell)] == 0.0


def test_even_prior_and_alias_tables():
    assert spread(5, 12).tolist() == [0, 1, 2, 3, 4, 0, 1, 2, 3, 4, 0, 1]
    assert spread(10, 4).tolist() == [0, 2, 5, 7]
    assert 3 not in spread(5, 20, exclude=3).tolist()
    rng = np.random.default_rng(2)
    p = rng.random((200, 5)) * (rng.random((200, 5)) < 0.6)
    p[p.sum(axis=1) == 0, 0] = 1.0
    p /= p.sum(axis=1, keepdims=True)
    thr, alias = alias_tables(p)
    rebuilt = np.zeros_like(p)
    rows = np.arange(200)
    for k in range(5):
        rebuilt[rows, k] += thr[:, k] / 5
        np.add.at(rebuilt, (rows, alias[:, k]), (1 - thr[:, k]) / 5)
    assert np.abs(rebuilt - p).max() < 1e-12
    assert not rebuilt[p == 0].any()


def test_sampled_moves_follow_the_model():
    board = load_layout("open:5x5")
    model = make_ghost_model("clockwise:p=0.7")
    table = move_table(board, model)
    cell = board.index(3, 2)  # no wall around it: five distinct successors
    from ghostbusters.inference.particle import sample_successors

    nxt = sample_successors(table, np.full(200_000, cell), np.random.default_rng(4))
    freq = np.bincount(nxt, minlength=board.n)[table.succ[cell]]
    probs = model.table(board).probs[cell]
    # 5 standard errors of a binomial proportion at 200,000 draws: beyond them on either side
    # has probability 5.7e-7 per move, below 3e-6 over the five (normal approximation,
    # union bound).
    assert np.all(np.abs(freq / 200_000 - probs) <= 5 * np.sqrt(probs * (1 - probs) / 2e5) + 1e-9)


def test_impossible_reading_reinitialises_and_is_counted():
    board = load_layout("oneHunt")
    sensor = make_sensor("sonar:width=0")  # exact distances
    for proposal in ("bootstrap", "optimal"):
        pf = ParticleFilter(particles=500, proposal=proposal)
        pf.initialize(World(board, (make_ghost_model("random"),), sensor),
                      np.random.default_rng(0))
        pacman = board.pacman_start
        pf.observe(_hunt(board, sensor, 0, pacman, (2,)))
        assert pf.resets == 0
        # Distance 0 is Pacman's own cell, where no living ghost can be: impossible.
        pf.elapse(_hunt(board, sensor, 1, pacman, (0,)))
        pf.observe(_hunt(board, sensor, 1, pacman, (0,)))
        assert pf.resets == 1 and pf.stats()["resets"] == 1
        b = pf.beliefs[0]
        assert b.sum() == pytest.approx(1.0) and b[pacman] == 0.0 and np.isfinite(b).all()
        assert (b > 0).sum() == board.n - 1
        pf.observe(_hunt(board, sensor, 1, pacman, (10**6,)))  # a reading the sensor never gives
        assert pf.resets == 2
    ghost = make_inference("particle-ghost:200")
    assert isinstance(ghost, PerGhost)
    ghost.initialize(World(board, (make_ghost_model("random"),), sensor),
                     np.random.default_rng(1))
    ghost.observe(_hunt(board, sensor, 0, board.pacman_start, (0,)))
    assert ghost.resets == 1 and ghost.stats() == {"resets": 1}


def test_captured_ghost_row_is_zero():
    board = load_layout("smallHunt")
    pf = ParticleFilter(particles=100)
    sensor = make_sensor("sonar")
    pf.initialize(World(board, (make_ghost_model("clockwise"),) * 2, sensor),
                  np.random.default_rng(0))
    pf.observe(_hunt(board, sensor, 0, board.pacman_start, (5, 6)))
    pf.elapse(_hunt(board, sensor, 1, board.pacman_start, (None, 6)))
    pf.observe(_hunt(board, sensor, 1, board.pacman_start, (None, 6)))
    b = pf.beliefs
    assert b[0].sum() == 0.0 and b[1].sum() == pytest.approx(1.0)


def test_greedy_with_300_particles_wins_on_small_hunt():
    board = load_layout("smallHunt")
    models = [make_ghost_model("clockwise")] * len(board.ghost_starts)
    world = World(board, tuple(models), make_sensor("sonar"))
    results = [play_game(world, Hunter(ParticleFilter(particles=300), make_agent("greedy")),
                         seed=s)
               for s in range(8)]
    assert sum(r.won for r in results) >= 6
    assert np.mean([r.score for r in results]) > 300


def test_cli_particle_stratified(capsys):
    code = main(["run", "--layout", "smallHunt", "--inference", "particle", "--particles",
                 "5000", "--resampling", "stratified", "--games", "2"])
    assert code == 0
    out = capsys.readouterr().out
    assert "greedy + particle" in out and "games" in out and "belief resets" in out
    assert main(["run", "--inference", "particle:300,proposal=optimal,ess=0.5"]) == 0
    assert "resamples" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--inference", "particle:resampling=nope"], "unknown resampling scheme 'nope'"),
    (["--inference", "particle:0"], "particles must be a whole number 1.."),
    (["--inference", "particle:inf"], "'inf' must be a finite number"),
    (["--inference", "particle:1e9"], "particles must be a whole number 1.."),
    (["--inference", "joint:particles=1.5"], "particles must be a whole number 1.."),
    (["--inference", "particle:proposal=best"], "unknown proposal 'best'"),
    (["--inference", "particle:ess=1.5"], "ess must be a fraction"),
])
def test_cli_errors_exit_2(capsys, argv, message):
    assert main(["run", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_cli_unknown_resampling_flag_exits_2(capsys):
    # --resampling is checked by argparse (its choices): usage, then the one error line.
    with pytest.raises(SystemExit) as exc:
        main(["run", "--inference", "particle", "--resampling", "nope"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'nope'" in err and "Traceback" not in err


def test_cli_zero_particles_flag_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "--inference", "particle", "--particles", "0"])
    assert exc.value.code == 2
    assert "must be at least 1" in capsys.readouterr().err


def test_particle_ghost_is_registered():
    module = make_inference("particle-ghost:50")
    assert isinstance(module, PerGhost)
    assert isinstance(module.factory(), ParticleGhostInference)
    with pytest.raises(GhostbustersError):
        make_inference("particle-ghost:resampling=bad")


@pytest.mark.parametrize("make", [
    lambda n: ParticleFilter(particles=n),
    lambda n: JointParticleFilter(particles=n),
], ids=["particle", "joint"])
def test_systematic_resampling_uses_all_particles_after_one_reading(make):
    """The even prior in cell order made systematic resampling act on n particles, not N
    (TV 0.18 at N = 400 and at 40,000 alike). Multinomial resampling's expected TV at
    N = 40,000 on these 40 cells is at most 0.5 sqrt(2 / pi) sqrt(n / N) ~ 0.013 (measured
    about 0.01, systematic now about 0.006). Calibrated over 200 filter streams
    (``tests/calibrate.py one-reading-particle,one-reading-joint 200``, the two agree): mean
    0.0056, sd 0.00065, max 0.0071, the fits' 1e-4 points at most 0.0086; 0.03 is far above
    them and far below the degenerate 0.18."""
    assert one_reading_tv(make) < 0.03


def one_reading_tv(make, stream: int = 0) -> float:
    """TV to exact of ``make(40_000)`` after one reading on oneHunt (filter stream ``stream``)."""
    board = load_layout("oneHunt")
    models, sensor = [make_ghost_model("clockwise")], make_sensor("sonar")
    obs = _hunt(board, sensor, 0, board.pacman_start, (5,))
    world = World(board, tuple(models), sensor)
    exact = ExactInference()
    exact.initialize(world, np.random.default_rng(0))
    exact.observe(obs)
    module = make(40_000)
    module.initialize(world, np.random.default_rng(stream))
    module.observe(obs)
    assert getattr(module, "scheme_name", "systematic") == "systematic"
    return _tv(module.beliefs, exact.beliefs)


def test_even_prior_is_each_cell_equally_often_in_a_random_order():
    board = load_layout("smallHunt")  # two ghosts need two ghost starts
    pf = ParticleFilter(particles=10 * board.n)
    pf.initialize(World(board, (make_ghost_model("clockwise"),) * 2, make_sensor("sonar")),
                  np.random.default_rng(3))
    for row in pf.particles:
        assert np.bincount(row, minlength=board.n).tolist() == [10] * board.n
        assert not np.array_equal(row, spread(board.n, row.size))
    assert not np.array_equal(pf.particles[0], pf.particles[1])
