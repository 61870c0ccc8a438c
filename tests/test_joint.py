"""Joint inference: exact-joint against brute force, the joint particle filter against it."""

from __future__ import annotations

import functools
import itertools

import numpy as np
import pytest

from ghostbusters.board import load_layout
from ghostbusters.cli import main
from ghostbusters.errors import GhostbustersError
from ghostbusters.evidence import NO_READING, Evidence
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import Hunter, Listener, Watcher, play_game
from ghostbusters.inference.exact import ExactInference
from ghostbusters.inference.exact_joint import MAX_STATES, ExactJointInference
from ghostbusters.inference.joint import JointParticleFilter
from ghostbusters.inference.spec import make_inference
from ghostbusters.models.ghosts import make_ghost_model
from ghostbusters.models.sensors import make_sensor
from ghostbusters.world import World


def _hunt(board, sensor, turn, pacman, readings):
    """A turn of the hunt; ``None`` marks a captured ghost."""
    return Evidence.hunt(board, sensor, turn, pacman,
                         [NO_READING if r is None else r for r in readings],
                         [r is None for r in readings])


class Recorder(Listener):
    def __init__(self) -> None:
        self.evidences: list[Evidence] = []
        self.beliefs: list[np.ndarray] = []

    def on_turn(self, event) -> None:
        self.evidences.append(event.evidence)
        self.beliefs.append(np.array(event.beliefs))


def joint_moves(board, models, state, pacman):
    """Every joint successor of ``state`` with its probability, straight from the models.

    A ghost on Pacman's cell before it moves is caught by his move; one that moves onto it is
    caught by its own (-1 either way, and a caught ghost stays caught).
    """
    g_all = len(models)
    before = [-1 if x == pacman else x for x in state]
    options = []
    for g in range(g_all):
        if before[g] < 0:
            options.append([(1.0, -1)])
            continue
        others = np.array([[before[k] for k in range(g_all) if k != g]])
        probs = models[g].move_probs(board, np.array([before[g]]), pacman, others)[0]
        options.append([(float(probs[m]), -1 if board.neighbours[before[g], m] == pacman
                         else int(board.neighbours[before[g], m]))
                        for m in range(5) if probs[m] > 0])
    for combo in itertools.product(*options):
        yield float(np.prod([q for q, _ in combo])), tuple(cell for _, cell in combo)


def brute_force(board, models, sensor, evidences):
    """Marginals after each evidence, by naive enumeration of joint states (-1 = caught)."""
    n, g_all = board.n, len(models)
    belief = {s: 1.0 / n**g_all for s in itertools.product(range(n), repeat=g_all)}
    out = []
    for t, obs in enumerate(evidences):
        c = obs.pacman
        if t > 0:
            nxt: dict = {}
            for s, p in belief.items():
                for q, key in joint_moves(board, models, s, c):
                    nxt[key] = nxt.get(key, 0.0) + p * q
            belief = nxt
        post = {}
        for s, p in belief.items():
            q = p
            for g in range(g_all):
                r = obs.reading(g)
                if r is None:
                    q *= s[g] == -1
                elif s[g] == -1:
                    q = 0.0
                else:
                    # The sensor, and no living ghost on Pacman's cell.
                    q *= sensor.likelihood(board, r, c)[s[g]] * (s[g] != c)
            post[s] = q
        total = sum(post.values())
        belief = {s: q / total for s, q in post.items()}
        marg = np.zeros((g_all, n))
        for s, p in belief.items():
            for g in range(g_all):
                if s[g] >= 0 and obs.reading(g) is not None:
                    marg[g, s[g]] += p
        out.append(marg)
    return out


@pytest.mark.parametrize("layout, ghosts, seed", [("open:3x3:2", 2, 3), ("open:3x2:3", 3, 1)])
def test_exact_joint_equals_brute_force_with_dispersing_ghosts(layout, ghosts, seed):
    board = load_layout(layout)
    models = [make_ghost_model("dispersing:p=0.8")] * ghosts
    sensor = make_sensor("sonar:width=1")
    rec = Recorder()
    play_game(World(board, tuple(models), sensor, 4),
              Hunter(ExactJointInference(), make_agent("greedy")), seed=seed, listeners=[rec])
    assert len(rec.evidences) >= 3
    expected = brute_force(board, models, sensor, rec.evidences)
    for got, want in zip(rec.beliefs, expected):
        assert np.abs(got - want).max() <= 1e-12


def test_exact_joint_handles_captures_like_brute_force():
    board = load_layout("open:3x3:2")
    models = [make_ghost_model("dispersing:p=0.9")] * 2
    sensor = make_sensor("sonar:width=1")
    for seed in range(40):
        rec = Recorder()
        play_game(World(board, tuple(models), sensor, 6),
                  Hunter(ExactJointInference(), make_agent("greedy")), seed=seed,
                  listeners=[rec])
        if any(None in o.reading_list() for o in rec.evidences):
            break
    else:
        pytest.fail("no game with a capture")
    expected = brute_force(board, models, sensor, rec.evidences)
    for got, want in zip(rec.beliefs, expected):
        assert np.abs(got - want).max() <= 1e-12


def _tv(a: np.ndarray, b: np.ndarray) -> float:
    """Mean over living ghosts of the total-variation distance between belief rows."""
    rows = b.sum(axis=1) > 0
    return float(0.5 * np.abs(a[rows] - b[rows]).sum(axis=1).mean())


class TvMeter(Listener):
    """TV of several watchers' beliefs to a reference, per turn."""

    def __init__(self, reference: Watcher, others: dict[str, Watcher]) -> None:
        self.reference, self.others = reference, others
        self.tv: dict[str, list[float]] = {k: [] for k in others}

    def on_turn(self, event) -> None:
        ref = self.reference.beliefs
        if ref.sum() == 0:
            return
        for k, w in self.others.items():
            self.tv[k].append(_tv(w.beliefs, ref))


def seeds_of(base, stream: int) -> list[int]:
    """The test's own seeds for stream 0, disjoint seeds for the calibration's streams."""
    return list(base) if stream == 0 else [100_000 * stream + s for s in base]


def tracking_tv(stream: int = 0) -> tuple[float, float]:
    """Mean TV to exact-joint of ``joint:10000`` and of independent exact filters, dispersing
    ghosts on open:6x6:2, three games."""
    board = load_layout("open:6x6:2")
    models = [make_ghost_model("dispersing:p=0.9")] * 2
    sensor = make_sensor("sonar:width=2")
    tv: dict[str, list[float]] = {"joint": [], "exact": []}
    for seed in seeds_of(range(3), stream):
        reference = Watcher(ExactJointInference(), 0)
        others = {"joint": Watcher(JointParticleFilter(particles=10_000), 1),
                  "exact": Watcher(ExactInference(), 2)}
        meter = TvMeter(reference, others)
        play_game(World(board, tuple(models), sensor, 25),
                  Hunter(ExactInference(), make_agent("stop")),
                  seed=seed, listeners=[reference, *others.values(), meter])
        for k in tv:
            tv[k] += meter.tv[k]
    return float(np.mean(tv["joint"])), float(np.mean(tv["exact"]))


def test_joint_filter_tracks_exact_joint_and_independent_exact_does_not():
    """Calibrated over 80 disjoint seed triples (``tests/calibrate.py
    tracking-joint,tracking-independent 80``): joint's mean TV 0.037 (sd 0.019, max 0.108;
    1e-4 points: log-normal 0.18, exponential tail 0.215) -> at most 0.22; independent
    exact's 0.47 (sd 0.18, min 0.123; exponential lower tail 0.108) -> at least 0.1; their
    ratio 0.086 (sd 0.038, max 0.21; 1e-4 points 0.26-0.41) -> at most 0.5. Each bound lies
    beyond its fits' one-sided 1e-4 point."""
    joint, independent = tracking_tv()
    assert joint <= TRACKING_JOINT_MAX
    assert independent >= TRACKING_INDEPENDENT_MIN and independent >= 2 * joint


TRACKING_JOINT_MAX, TRACKING_INDEPENDENT_MIN = 0.22, 0.1


@pytest.mark.parametrize("proposal", ["bootstrap", "optimal"])
def test_joint_filter_pins_captures_and_keeps_beliefs_valid(proposal):
    board = load_layout("smallHunt")
    models = [make_ghost_model("clockwise")] * 4
    sensor = make_sensor("sonar")
    world = World(board, tuple(models), sensor)
    result = play_game(world,
                       Hunter(JointParticleFilter(particles=2000, proposal=proposal),
                              make_agent("greedy")), seed=0)
    assert result.captured >= 1
    module = JointParticleFilter(particles=500, proposal=proposal)
    rec = Recorder()
    play_game(world, Hunter(module, make_agent("greedy")), seed=1, listeners=[rec])
    for obs, b in zip(rec.evidences, rec.beliefs):
        for g, r in enumerate(obs.reading_list()):
            assert b[g].sum() == pytest.approx(0.0 if r is None else 1.0)
    caught = [g for g, r in enumerate(rec.evidences[-1].reading_list()) if r is None]
    assert (module.particles[:, caught] == -1).all()
    assert module.particles.shape == (500, 4)


def test_exact_joint_refuses_too_many_states():
    board = load_layout("bigHunt")
    with pytest.raises(GhostbustersError, match="limit of 2,000,000"):
        ExactJointInference().initialize(World(board, (make_ghost_model("random"),) * 3,
                                               make_sensor("sonar")), np.random.default_rng(0))
    assert board.n**3 > MAX_STATES


def test_cli_joint_and_exact_joint(capsys):
    assert main(["run", "--layout", "smallHunt", "--inference", "joint", "--particles", "1000",
                 "--games", "2"]) == 0
    out = capsys.readouterr().out
    assert "greedy + joint" in out and "wins" in out
    assert main(["run", "--layout", "open:5x5:2", "--ghosts", "dispersing",
                 "--inference", "exact-joint", "--max-moves", "30"]) == 0
    assert main(["run", "--layout", "bigHunt", "--inference", "exact-joint"]) == 2
    err = capsys.readouterr().err
    assert "exact-joint" in err and "2,000,000" in err and "Traceback" not in err


def test_joint_options_are_checked():
    for spec in ("joint:0", "joint:resampling=nope", "joint:ess=2", "joint:init=x",
                 "joint:proposal=best"):
        with pytest.raises(GhostbustersError):
            make_inference(spec)


def test_exact_joint_with_one_ghost_is_exact_inference():
    board = load_layout("oneHunt")
    models = [make_ghost_model("clockwise")]
    sensor = make_sensor("sonar")
    joint, ex = Watcher(ExactJointInference(), 0), Watcher(ExactInference(), 1)
    rec = Recorder()
    play_game(World(board, tuple(models), sensor, 30),
              Hunter(ExactInference(), make_agent("greedy")), seed=2,
              listeners=[joint, ex, rec])
    assert np.abs(joint.beliefs - ex.beliefs).max() <= 1e-12


def test_impossible_readings_reset_joint_filters_and_are_counted():
    board = load_layout("open:4x4:2")
    models = [make_ghost_model("random")] * 2
    sensor = make_sensor("sonar:width=0")  # exact distances: reading 0 is Pacman's own cell
    for module in (JointParticleFilter(particles=400, ess=0.5),
                   JointParticleFilter(particles=400, ess=0.5, proposal="optimal"),
                   JointParticleFilter(particles=400, proposal="optimal"), ExactJointInference()):
        module.initialize(World(board, tuple(models), sensor), np.random.default_rng(0))
        c = board.pacman_start
        module.observe(_hunt(board, sensor, 0, c, (2, 3)))
        assert module.resets == 0
        module.elapse(_hunt(board, sensor, 1, c, (0, 3)))
        module.observe(_hunt(board, sensor, 1, c, (0, 3)))
        assert module.resets == 1 and module.stats()["resets"] == 1
        b = module.beliefs
        assert np.allclose(b.sum(axis=1), 1.0) and np.isfinite(b).all()
        assert (b[:, c] == 0).all()


def test_exact_joint_capture_without_a_move_sums_the_ghost_out():
    board = load_layout("open:3x3:2")
    module = ExactJointInference()
    sensor = make_sensor("sonar:width=1")
    module.initialize(World(board, (make_ghost_model("dispersing"),) * 2, sensor),
                      np.random.default_rng(0))
    module.observe(_hunt(board, sensor, 0, board.pacman_start, (2, None)))
    b = module.beliefs
    assert b[1].sum() == 0.0 and b[0].sum() == pytest.approx(1.0)
    assert module.joint_belief.shape == (board.n,)


def path_marginals(board, models, pacman_cells):
    """Each ghost's marginal after each elapse, by enumerating every joint path (initial
    state and moves; -1 = captured) without merging, conditioned on the ghost being alive."""
    n, g_all = board.n, len(models)
    paths = [(1.0 / n**g_all, s) for s in itertools.product(range(n), repeat=g_all)]
    out = []
    for c in pacman_cells:
        longer = []
        for p, s in paths:
            longer += [(p * q, nxt) for q, nxt in joint_moves(board, models, s, c)]
        paths = longer
        marg = np.zeros((g_all, n))
        for p, s in paths:
            for g in range(g_all):
                if s[g] >= 0:
                    marg[g, s[g]] += p
        out.append(marg / marg.sum(axis=1, keepdims=True))
    return out


def test_exact_joint_elapse_only_predicts_like_path_enumeration():
    """Elapse-only calls (the grader's elapse cases) with the game's readings in each
    Evidence: the capture that a reading of None reports is conditioned on by the next
    observe, not by elapse, so every ghost's row stays a prediction summing to 1 (it used to
    be all zeros from the reported capture on, and the other ghost conditioned on it)."""
    board = load_layout("open:3x3:2")
    models = [make_ghost_model("dispersing:p=0.8")] * 2
    module = ExactJointInference()
    sensor = make_sensor("sonar:width=1")
    module.initialize(World(board, tuple(models), sensor), np.random.default_rng(0))
    path = [board.index(1, 1), board.index(1, 2), board.index(2, 2)]
    readings = [(2, 1), (None, 2), (None, 3)]  # ghost 0 reported caught from turn 2 on
    expected = path_marginals(board, models, path)
    for t, (cell, r) in enumerate(zip(path, readings), start=1):
        module.elapse(_hunt(board, sensor, t, cell, r))
        b = module.beliefs
        assert np.allclose(b.sum(axis=1), 1.0, atol=1e-12)
        assert np.abs(b - expected[t - 1]).max() <= 1e-12
    # The next reading takes the capture in: ghost 0's row is zero, ghost 1's sums to 1.
    module.observe(_hunt(board, sensor, 3, path[-1], (None, 3)))
    assert module.beliefs[0].sum() == 0.0 and module.beliefs[1].sum() == pytest.approx(1.0)
    assert module.resets == 0


def _joint_tv(modules: dict, layout: str, ghost: str, sensor: str, seeds) -> dict[str, float]:
    """Mean TV of joint filters to exact-joint on seeded games (a standing Pacman)."""
    board = load_layout(layout)
    models = [make_ghost_model(ghost)] * 2
    tv: dict[str, list[float]] = {k: [] for k in modules}
    for seed in seeds:
        reference = Watcher(ExactJointInference(), 0)
        others = {k: Watcher(make(), i + 1) for i, (k, make) in enumerate(modules.items())}
        meter = TvMeter(reference, others)
        play_game(World(board, tuple(models), make_sensor(sensor), 25),
                  Hunter(ExactInference(), make_agent("stop")),
                  seed=seed, listeners=[reference, *others.values(), meter])
        for k in tv:
            tv[k] += meter.tv[k]
    return {k: float(np.mean(v)) for k, v in tv.items()}


def optimal_ratio(stream: int = 0) -> float:
    """Mean TV to exact-joint of the optimal proposal over the bootstrap's, N = 500, ten
    games of two mostly random dispersing ghosts and a sharp sensor."""
    tv = _joint_tv({"bootstrap": lambda: JointParticleFilter(particles=500),
                    "optimal": lambda: JointParticleFilter(particles=500, proposal="optimal")},
                   "open:5x5:2", "dispersing:p=0.3", "sonar:width=1", seeds_of(range(10), stream))
    return tv["optimal"] / tv["bootstrap"]


def test_optimal_joint_proposal_is_closer_to_exact_joint_than_bootstrap():
    """Two mostly random dispersing ghosts and a sharp sensor, N = 500 each: the optimal
    proposal's mean TV over the bootstrap's, calibrated over 150 disjoint sets of ten games
    (``tests/calibrate.py joint-ratio 150``): mean 0.52, sd 0.053, max 0.64; the 1e-4 points
    of the normal, log-normal and exponential-tail fits are at most 0.76, so 0.85 fails
    on less than 1e-4 of streams, and equal filters (ratio 1) fail it."""
    assert optimal_ratio() < OPTIMAL_RATIO_MAX


OPTIMAL_RATIO_MAX = 0.85


def test_optimal_joint_elapse_only_and_observe_only_calls():
    """The optimal proposal defers each move to the next reading: elapse-only calls must
    still predict (against path enumeration), and observe-only calls (turn 0, the grader's
    observe cases) still reweight. The worst of the six TVs at N = 10,000, calibrated over
    300 filter streams (``tests/calibrate.py deferred 300``): mean 0.0137, sd 0.0040, max
    0.031; the fits' 1e-4 points are at most 0.038, so the bound is 0.04. A prediction that
    forgot the deferred move is off by far more (the ghosts move at every step)."""
    elapse_tv, observe_tv = deferred_tvs()
    assert max(elapse_tv) < DEFERRED_TV_MAX and max(observe_tv) < DEFERRED_TV_MAX


DEFERRED_TV_MAX = 0.04


@functools.lru_cache(maxsize=1)
def _deferred_expected() -> list[np.ndarray]:
    """The exact predictions of :func:`deferred_tvs`'s path (path enumeration, slow: once)."""
    board = load_layout("open:3x3:2")
    path = [board.index(1, 1), board.index(1, 2), board.index(2, 2)]
    return path_marginals(board, [make_ghost_model("dispersing:p=0.8")] * 2, path)


def deferred_tvs(stream: int = 0, particles: int = 10_000) -> tuple[list[float], list[float]]:
    """TV to exact of the optimal joint filter after each of three elapse-only calls and
    each of three observe-only calls (two filter streams: ``stream``'s)."""
    board = load_layout("open:3x3:2")
    models = [make_ghost_model("dispersing:p=0.8")] * 2
    sensor = make_sensor("sonar:width=1")
    module = JointParticleFilter(particles=particles, proposal="optimal")
    module.initialize(World(board, tuple(models), sensor), np.random.default_rng(2 * stream))
    path = [board.index(1, 1), board.index(1, 2), board.index(2, 2)]
    expected = _deferred_expected()
    elapse_tv, observe_tv = [], []
    for t, cell in enumerate(path, start=1):
        module.elapse(_hunt(board, sensor, t, cell, (2, 1)))
        assert np.allclose(module.beliefs.sum(axis=1), 1.0)
        elapse_tv.append(_tv(module.beliefs, expected[t - 1]))
    stationary = [make_ghost_model("stationary")] * 2
    exact, joint = ExactJointInference(), JointParticleFilter(particles, proposal="optimal")
    for m in (exact, joint):
        m.initialize(World(board, tuple(stationary), sensor), np.random.default_rng(2 * stream + 1))
    for t, (cell, r) in enumerate([(0, (2, 3)), (4, (1, 1)), (8, (2, 3))]):
        for m in (exact, joint):
            m.observe(_hunt(board, sensor, t, cell, r))
        observe_tv.append(_tv(joint.beliefs, exact.beliefs))
    return elapse_tv, observe_tv


@pytest.mark.parametrize("proposal", ["bootstrap", "optimal"])
def test_zero_weights_raise_no_numpy_warning(proposal):
    """Particles the evidence rules out get weight 0 (log weight -inf) without numpy's
    "divide by zero in log", on the resample-every-time and the ESS paths alike."""
    import warnings

    board = load_layout("oneHunt")
    sensor = make_sensor("sonar")
    world = World(board, (make_ghost_model("clockwise"),), sensor)
    for ess in (None, 0.01):
        module = JointParticleFilter(particles=200, ess=ess, proposal=proposal)
        module.initialize(world, np.random.default_rng(0))
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            module.observe(_hunt(board, sensor, 0, board.pacman_start, (2,)))
            module.elapse(_hunt(board, sensor, 1, board.pacman_start, (2,)))
            module.observe(_hunt(board, sensor, 1, board.pacman_start, (2,)))
        w = module.weights
        assert np.isclose(w.sum(), 1.0) and np.isfinite(module.beliefs).all()
        if proposal == "bootstrap":  # kept weights (ESS path): the ruled-out ones are 0
            assert (w == 0).any() == (ess is not None)


def test_exact_joint_move_cache_tells_nearby_parameters_apart():
    from ghostbusters.inference.exact_joint import joint_move_probs

    board = load_layout("open:3x3:2")
    a = [make_ghost_model("dispersing:p=0.5")] * 2
    b = [make_ghost_model("dispersing:p=0.5000001")] * 2
    assert not np.array_equal(joint_move_probs(board, a, [0, 1]), joint_move_probs(board, b, [0, 1]))
