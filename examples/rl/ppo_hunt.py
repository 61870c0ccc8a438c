"""PPO (Stable-Baselines3) on Hunt-v0 with three observations, beside the project's hunters.

    python examples/rl/ppo_hunt.py --steps 150000 --eval-games 200     # the measured table
    python examples/rl/ppo_hunt.py --steps 512 --eval-games 2          # a smoke run

The value of a belief, measured: one PPO learner (the same network, budget and seed) trained on

- ``raw``: Hunt-v0's own observation, Pacman's ``(x, y)`` and this turn's reading of each ghost;
- ``belief``: that plus exact beliefs, ``BeliefObservation(inference="exact")`` (``(G, n)``);
- ``full``: that plus the ghosts' true cells, ``FullyObservable`` (an upper bound: not the game);

then every policy (its most likely move) and the project's ``greedy``, ``planner`` and
``clairvoyant`` hunters (exact beliefs) play the same held-out seeds; the table gives each one's
win rate and mean score with 95% intervals. A policy is memoryless: with raw readings it sees
one noisy reading a turn, and the belief is the memory the hunt needs.

Each learner steps ``--envs`` Hunt-v0 games through Stable-Baselines3's ``DummyVecEnv`` (the
single env and its wrappers, with the same-step autoreset and terminal observation SB3's
rollouts expect; the native vector env resets on the next step, Gymnasium's convention).
Needs ``pip install torch stable-baselines3`` beside ``ghostbusters[gym]``; not part of CI
(its tests check ``--help``, a bad observation and the refusal without SB3; the smoke run
above is run by hand, where SB3 is installed).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import ghostbusters.envs  # noqa: F401  (registers ghostbusters/Hunt-v0)
from ghostbusters.envs import HUNT_ID
from ghostbusters.envs.hunt import gym
from ghostbusters.envs.wrappers import BeliefObservation, FullyObservable
from ghostbusters.experiments.agent_compare import mean_ci
from ghostbusters.experiments.sweep import wilson
from ghostbusters.game.agents import make_agent
from ghostbusters.game.batch import play_games
from ghostbusters.inference.spec import make_inference

OBSERVATIONS = ("raw", "belief", "full")
HUNTERS = ("greedy", "planner", "clairvoyant")
#: Held-out evaluation seeds start here (training draws its games from --seed).
EVAL_SEED = 1_000_000


def make_env(observation: str, layout: str, max_moves: int) -> gym.Env:
    env = gym.make(HUNT_ID, layout=layout, max_moves=max_moves)
    if observation in ("belief", "full"):
        env = BeliefObservation(env, inference="exact")
    if observation == "full":
        env = FullyObservable(env)
    # One vector: coordinates, readings and true cells one-hot, beliefs as they are.
    return gym.wrappers.FlattenObservation(env)


def train(observation: str, args: argparse.Namespace):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: make_env(observation, args.layout, args.max_moves)] * args.envs)
    venv.seed(args.seed)
    model = PPO("MlpPolicy", venv, n_steps=args.n_steps, batch_size=args.batch_size,
                learning_rate=3e-4, gamma=0.99, ent_coef=0.01, seed=args.seed, verbose=0,
                device="cpu")
    clock = time.process_time()
    model.learn(total_timesteps=args.steps)
    return model, time.process_time() - clock


def evaluate_policy(model, observation: str, args: argparse.Namespace) -> list[tuple[float, bool]]:
    """Each held-out game's (score, won) under the policy's most likely moves (the games
    stepped side by side, one forward pass a turn for all of them)."""
    envs = [make_env(observation, args.layout, args.max_moves) for _ in range(args.eval_games)]
    obs = [env.reset(seed=EVAL_SEED + k)[0] for k, env in enumerate(envs)]
    games = [(0.0, False)] * len(envs)
    alive = list(range(len(envs)))
    while alive:
        actions, _ = model.predict(np.stack([obs[k] for k in alive]), deterministic=True)
        still = []
        for k, action in zip(alive, actions):
            obs[k], reward, terminated, truncated, _ = envs[k].step(int(action))
            games[k] = (games[k][0] + reward, bool(terminated))
            if not (terminated or truncated):
                still.append(k)
        alive = still
    return games


def evaluate_hunter(agent: str, args: argparse.Namespace) -> list[tuple[float, bool]]:
    """The project's ``agent`` with exact beliefs on the same held-out games (``run``'s core)."""
    world = make_env("raw", args.layout, args.max_moves).unwrapped.world
    seeds = range(EVAL_SEED, EVAL_SEED + args.eval_games)
    return [(float(r.score), bool(r.won)) for r in play_games(
        world, lambda: make_inference("exact"), lambda: make_agent(agent, allow_truth=True), seeds)]


def summary(name: str, games: list[tuple[float, bool]], note: str) -> dict:
    mean, ci95, _ = mean_ci(np.asarray([score for score, _ in games], dtype=np.float64))
    wins = sum(won for _, won in games)
    low, high = wilson(wins, len(games))
    return {"hunter": name, "games": len(games), "wins": wins, "win_lo": round(low, 4),
            "win_hi": round(high, 4), "score_mean": round(mean, 2), "score_ci95": round(ci95, 2),
            "note": note}


def table(rows: list[dict]) -> str:
    from tabulate import tabulate

    return tabulate([[r["hunter"], r["games"],
                      f"{r['wins'] / r['games']:.0%} [{r['win_lo']:.0%}, {r['win_hi']:.0%}]",
                      f"{r['score_mean']:.1f} ± {r['score_ci95']:.1f}", r["note"]] for r in rows],
                    headers=["hunter", "games", "wins (95%)", "score (95%)", "trained"],
                    disable_numparse=True, tablefmt="github")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=150_000, help="PPO steps per learner")
    parser.add_argument("--observations", default=",".join(OBSERVATIONS),
                        help="which learners, of raw,belief,full (default all three)")
    parser.add_argument("--layout", default="smallHunt")
    parser.add_argument("--max-moves", type=int, default=300)
    parser.add_argument("--envs", type=int, default=8, help="games stepped per PPO rollout")
    parser.add_argument("--n-steps", type=int, default=256, help="PPO rollout length per env")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--eval-games", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None, help="also write the rows here")
    args = parser.parse_args(argv)
    chosen = [o.strip() for o in args.observations.split(",") if o.strip()]
    if not chosen or any(o not in OBSERVATIONS for o in chosen):
        parser.error(f"--observations: a comma list of {', '.join(OBSERVATIONS)}")
    if min(args.steps, args.envs, args.n_steps, args.batch_size, args.eval_games) < 1:
        parser.error("--steps, --envs, --n-steps, --batch-size and --eval-games are >= 1")
    try:
        import stable_baselines3  # noqa: F401
        import torch
    except ImportError:
        print("ppo_hunt.py: needs Stable-Baselines3: pip install torch stable-baselines3",
              file=sys.stderr)
        return 2
    torch.set_num_threads(1)  # small networks: one thread is fastest, and leaves the others

    rows = [summary(agent, evaluate_hunter(agent, args), "- (exact beliefs)")
            for agent in HUNTERS]
    for observation in chosen:
        model, cpu = train(observation, args)
        rows.append(summary(f"PPO {observation}", evaluate_policy(model, observation, args),
                            f"{args.steps:,} steps, {cpu / 60:.1f} CPU min"))
        print(f"trained PPO {observation}: {rows[-1]}", file=sys.stderr, flush=True)
    print(f"{args.layout}, max {args.max_moves} moves, {args.eval_games} held-out games "
          f"(seeds {EVAL_SEED}..{EVAL_SEED + args.eval_games - 1}), PPO seed {args.seed}")
    print(table(rows))
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
