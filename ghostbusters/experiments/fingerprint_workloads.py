"""The fixed workloads of ``ghostbusters fingerprint``, and the Python-API ones' bodies.

This file is run *against other checkouts*: :mod:`ghostbusters.experiments.fingerprint` loads
it by path (``runpy``) in a child whose ``sys.path`` starts with that checkout, so it must use
only the standard library at import time and only the package's public surface (the CLI, and
``gymnasium`` with ``ghostbusters.envs``) in its functions: whatever it imports is the other
checkout's code.

- :data:`WORKLOADS` -- every workload (one may read another's files, as ``replay`` reads a
  record: ``reads``); ``quick`` marks the reduced set of ``--quick``.
- :func:`vector_steps`, :func:`single_steps` -- 300 seeded random-action steps of the native
  vector env under ``VectorBeliefObservation``, and of one ``Hunt-v0`` under
  ``BeliefObservation``; each writes one SHA-256 line per step (observations with beliefs,
  rewards, terminated, truncated), so the file's digest covers every step.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Workload:
    """One workload: ``python -m ghostbusters *cli`` or one of this file's functions with
    ``call`` (name, then string arguments; the output file is appended), run in a fresh
    folder shared by all; ``outputs`` are the globs of the files it writes, relative to it,
    and ``reads`` names the workload whose files it reads (it runs after that one)."""

    name: str
    outputs: tuple[str, ...]
    cli: tuple[str, ...] = ()
    call: tuple[str, ...] = ()
    env: dict[str, str] = field(default_factory=dict)
    quick: bool = False
    reads: str = ""


def _run(name: str, *args: str, quick: bool = False, env: dict[str, str] | None = None) -> Workload:
    return Workload(name, (f"runs/{name}/*.json",),
                    cli=("run", *args, "--record", f"runs/{name}/game.json"), env=env or {},
                    quick=quick)


NO_NUMBA = {"GHOSTBUSTERS_NUMBA": "0"}

WORKLOADS: tuple[Workload, ...] = (
    # run --record: every built-in inference family, several maps, models, agents and sensors.
    _run("run-exact-small", "-l", "smallHunt", "-i", "exact", "-n", "2", "--seed", "0", quick=True),
    _run("run-exact-big-clockwise", "-l", "bigHunt", "-g", "clockwise", "-i", "exact", "-n", "2",
         "--seed", "10"),
    _run("run-exact-big-clockwise-nonumba", "-l", "bigHunt", "-g", "clockwise", "-i", "exact",
         "-n", "2", "--seed", "10", env=NO_NUMBA),
    _run("run-exact-ghost-colour", "-l", "room", "--sensor", "colour", "-i", "exact-ghost",
         "-a", "lookahead", "-n", "2", "--seed", "3"),
    _run("run-particle-small-random", "-l", "smallHunt", "-g", "random", "-i", "particle:300",
         "-n", "3", "--seed", "20"),
    _run("run-particle-big-stratified", "-l", "bigHunt", "-i", "particle:300,resampling=stratified",
         "-a", "planner", "-n", "2", "--seed", "5"),
    _run("run-particle-ghost-nonumba", "-l", "smallHunt", "-i", "particle-ghost:200", "-n", "2",
         "--seed", "7", env=NO_NUMBA),
    _run("run-joint-small", "-l", "smallHunt", "-k", "2", "-i", "joint:1000", "-n", "2",
         "--seed", "40"),
    _run("run-exact-joint-open-dispersing", "-l", "open:6x5:2", "-g", "dispersing",
         "-i", "exact-joint", "-n", "2", "--seed", "50"),
    _run("run-exact-open-stationary", "-l", "open:9x7:3", "-g", "stationary", "-i", "exact",
         "-a", "clairvoyant", "-n", "2", "--seed", "60", "--max-moves", "80"),
    _run("run-exact-mixed-models", "-l", "smallHunt", "-k", "3", "-g", "clockwise:p=0.9;random;gosouth",
         "-i", "exact", "-n", "2", "--seed", "70"),
    # compare --out: compare.json/.csv and the plots that do not show timings.
    Workload("compare-modules", ("compare-modules/compare.json", "compare-modules/compare.csv",
                                 "compare-modules/error_*.png"),
             cli=("compare", "-l", "smallHunt", "-n", "3", "-i", "exact", "particle:100",
                  "joint:500", "--out", "compare-modules", "-q")),
    Workload("compare-modules-workers", ("compare-modules-workers/compare.json",),
             cli=("compare", "-l", "smallHunt", "-n", "3", "-i", "exact", "particle:100",
                  "joint:500", "-w", "2", "--force-workers", "--out", "compare-modules-workers",
                  "-q")),
    Workload("compare-modules-big", ("compare-modules-big/compare.json",
                                     "compare-modules-big/compare.csv"),
             cli=("compare", "-l", "bigHunt", "-g", "random", "-n", "2", "-i", "particle:200",
                  "particle-ghost:200", "--seed", "11", "--out", "compare-modules-big", "-q")),
    Workload("compare-agents", ("compare-agents/agents.json", "compare-agents/agents.csv",
                                "compare-agents/agent_scores.png"),
             cli=("compare", "-l", "smallHunt", "-n", "3", "--agents", "greedy", "planner",
                  "lookahead", "clairvoyant", "--out", "compare-agents", "-q")),
    Workload("compare-bust", ("compare-bust/bust.json", "compare-bust/bust.csv"),
             cli=("compare", "--bust", "-l", "room", "--sensor", "colour", "-n", "3",
                  "--bust-at", "0.5", "0.8", "--out", "compare-bust", "-q"), quick=True),
    # replay --out/--beliefs: smoothing and Viterbi of the records above.
    Workload("replay-exact", ("replay-exact.json", "replay-exact-beliefs.json"),
             cli=("replay", "runs/run-exact-small/game-0.json", "--smooth", "--viterbi",
                  "--out", "replay-exact.json", "--beliefs", "replay-exact-beliefs.json"),
             quick=True, reads="run-exact-small"),
    Workload("replay-particle", ("replay-particle.json",),
             cli=("replay", "runs/run-particle-small-random/game-21.json", "-i", "particle:200",
                  "--smooth", "--viterbi", "--out", "replay-particle.json"),
             reads="run-particle-small-random"),
    # snapshot PNGs: a hunt, an open room, bust mode, the stationary view, a replayed record.
    Workload("snapshot-big", ("snapshot-big.png",),
             cli=("snapshot", "-l", "bigHunt", "--turn", "15", "--numbers", "--show-ghosts",
                  "snapshot-big.png"), quick=True),
    Workload("snapshot-open", ("snapshot-open.png",),
             cli=("snapshot", "-l", "open:12x8:3", "-g", "random", "-i", "particle:200",
                  "--palette", "okabe-ito", "--turn", "8", "snapshot-open.png")),
    Workload("snapshot-bust", ("snapshot-bust.png",),
             cli=("snapshot", "--mode", "bust", "-l", "room", "--sensor", "colour",
                  "--probe", "2,2", "--probe", "5,4", "snapshot-bust.png")),
    Workload("snapshot-stationary", ("snapshot-stationary.png",),
             cli=("snapshot", "--stationary", "-l", "smallHunt", "-g", "gosouth",
                  "snapshot-stationary.png")),
    Workload("snapshot-replay", ("snapshot-replay.png",),
             cli=("snapshot", "--replay", "runs/run-exact-small/game-0.json", "--smoothed",
                  "--viterbi", "--turn", "10", "snapshot-replay.png"),
             reads="run-exact-small"),
    # The Gymnasium API: 300 steps with beliefs.
    Workload("vector-small", ("vector-small.steps",),
             call=("vector_steps", "smallHunt", "clockwise", "8", "300", "0"), quick=True),
    Workload("vector-big-mixed", ("vector-big-mixed.steps",),
             call=("vector_steps", "bigHunt", "clockwise;random;gosouth;clockwise:p=0.6", "4", "300", "1")),
    Workload("vector-small-nonumba", ("vector-small-nonumba.steps",),
             call=("vector_steps", "smallHunt", "clockwise", "8", "300", "0"), env=NO_NUMBA),
    Workload("single-exact", ("single-exact.steps",),
             call=("single_steps", "smallHunt", "exact", "300", "2"), quick=True),
    Workload("single-particle", ("single-particle.steps",),
             call=("single_steps", "smallHunt", "particle:300", "300", "3")),
)


def _digest(obs: dict, *arrays) -> str:
    """SHA-256 of one step: each observation array (by key), then the other arrays, each with
    its dtype and shape so that a change of either counts."""
    import numpy as np

    h = hashlib.sha256()
    for part in [*(obs[key] for key in sorted(obs)), *arrays]:
        a = np.ascontiguousarray(part)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def vector_steps(layout: str, ghosts: str, num_envs: str, steps: str, seed: str, out: str) -> None:
    """``steps`` seeded random-action steps of the native vector env with beliefs."""
    import gymnasium as gym
    import numpy as np

    import ghostbusters.envs  # noqa: F401  (registers the ids)
    from ghostbusters.envs.wrappers import VectorBeliefObservation

    env = VectorBeliefObservation(gym.make_vec("ghostbusters/Hunt-v0", num_envs=int(num_envs),
                                               vectorization_mode="vector_entry_point",
                                               layout=layout, ghosts=ghosts))
    rng = np.random.default_rng(int(seed))
    obs, _ = env.reset(seed=int(seed))
    lines = [_digest(obs)]
    for _ in range(int(steps)):
        obs, reward, terminated, truncated, _ = env.step(rng.integers(0, 5, size=int(num_envs)))
        lines.append(_digest(obs, reward, terminated, truncated))
    env.close()
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")


def single_steps(layout: str, inference: str, steps: str, seed: str, out: str) -> None:
    """``steps`` seeded random-action steps of one ``Hunt-v0`` with beliefs from ``inference``;
    a finished game is followed by a reset with the next seed."""
    import gymnasium as gym
    import numpy as np

    import ghostbusters.envs  # noqa: F401  (registers the ids)
    from ghostbusters.envs.wrappers import BeliefObservation

    env = BeliefObservation(gym.make("ghostbusters/Hunt-v0", layout=layout), inference=inference)
    rng = np.random.default_rng(int(seed))
    game_seed = int(seed)
    obs, _ = env.reset(seed=game_seed)
    lines = [_digest(obs)]
    for _ in range(int(steps)):
        obs, reward, terminated, truncated, _ = env.step(int(rng.integers(0, 5)))
        lines.append(_digest(obs, np.float64(reward), np.bool_(terminated), np.bool_(truncated)))
        if terminated or truncated:
            game_seed += 1
            obs, _ = env.reset(seed=game_seed)
            lines.append(_digest(obs))
    env.close()
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")
