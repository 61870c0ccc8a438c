"""Train a small policy on exact beliefs and compare it with the greedy hunter on the same seeds.

    python examples/train_belief_policy.py                 # 15-30 s on 2 cores
    python examples/train_belief_policy.py --iterations 3 --batch 16 --eval-games 4   # smoke

No RL library needed: the policy is a softmax over Pacman's five moves of a linear score of
three features of the belief observation (``VectorBeliefObservation`` over the native vector
env, ``(B, G, n)`` exact beliefs), trained by REINFORCE with a mean baseline on ``B`` games
stepped together:

- progress: how much the move shortens the expected maze distance to the ghosts, summed over
  the living ghosts under their beliefs;
- catch: the largest probability that a ghost is on the cell the move leads to;
- still: 1 for Stop and for a move into a wall (which is Stop).

The evaluation plays the learned policy (its most likely move) on seeds ``0..K-1`` and the
project's greedy hunter (``greedy`` + ``exact``) on the same seeds, and prints both mean
scores. With an RL library, train on the same observation instead (see docs/rl.md).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import ghostbusters.envs  # noqa: F401  (registers ghostbusters/Hunt-v0)
from ghostbusters.envs.hunt import gym
from ghostbusters.envs.wrappers import VectorBeliefObservation
from ghostbusters.game.agents import make_agent
from ghostbusters.game.loop import Hunter, play_game
from ghostbusters.inference.spec import make_inference

FEATURES = ("progress", "catch", "still")


def make_env(batch: int, layout: str, max_moves: int) -> VectorBeliefObservation:
    return VectorBeliefObservation(gym.make_vec(
        "ghostbusters/Hunt-v0", num_envs=batch, vectorization_mode="vector_entry_point",
        layout=layout, ghosts="random", max_moves=max_moves))


def features(env: VectorBeliefObservation, beliefs: np.ndarray) -> np.ndarray:
    """(B, 5, 3) the features of each move in each game (see the module docstring)."""
    hunt = env.unwrapped
    board = hunt.board
    pacman = hunt.pacman
    nxt = board.neighbours[pacman]  # (B, 5), -1 into a wall
    still = (nxt < 0) | (np.arange(5) == 0)[None, :]
    nxt = np.where(nxt < 0, pacman[:, None], nxt)
    maze = board.maze_rows(np.arange(board.n)).astype(np.float64)  # (n, n), cached per board
    mass = beliefs.sum(axis=1)  # (B, n): expected number of living ghosts per cell
    expected_now = (mass * maze[pacman]).sum(axis=1)  # (B,)
    expected_next = np.einsum("bj,baj->ba", mass, maze[nxt])  # (B, 5)
    progress = (expected_now[:, None] - expected_next) / max(board.n, 1) ** 0.5
    catch = np.take_along_axis(beliefs.max(axis=1), nxt, axis=1)  # (B, 5)
    return np.stack([progress, catch, still.astype(np.float64)], axis=-1)


def policy(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    logits = phi @ theta
    logits -= logits.max(axis=1, keepdims=True)
    p = np.exp(logits)
    return p / p.sum(axis=1, keepdims=True)


def train(iterations: int, batch: int, layout: str, max_moves: int, seed: int,
          learning_rate: float = 0.1) -> np.ndarray:
    """REINFORCE on ``batch`` games at once; each iteration plays each game to its end."""
    rng = np.random.default_rng(seed)
    theta = np.zeros(len(FEATURES))
    env = make_env(batch, layout, max_moves)
    for it in range(iterations):
        obs, _ = env.reset(seed=seed + 1_000_000 + it * batch)
        grads = np.zeros((batch, len(FEATURES)))
        returns = np.zeros(batch)
        alive = np.ones(batch, dtype=bool)
        while alive.any():
            phi = features(env, obs["beliefs"])
            p = policy(theta, phi)
            moves = (rng.random(batch)[:, None] > np.cumsum(p, axis=1)).sum(axis=1).clip(0, 4)
            # grad log pi(move) = phi(move) - E_pi[phi]
            g = phi[np.arange(batch), moves] - np.einsum("ba,baf->bf", p, phi)
            grads[alive] += g[alive]
            obs, reward, terminated, truncated, _ = env.step(moves)
            returns[alive] += reward[alive]
            alive &= ~(terminated | truncated)
        advantage = (returns - returns.mean()) / (returns.std() + 1e-9)
        theta += learning_rate * (advantage[:, None] * grads).mean(axis=0)
        print(f"iteration {it + 1:3d}  mean score {returns.mean():8.1f}  theta "
              + " ".join(f"{name}={v:+.2f}" for name, v in zip(FEATURES, theta)), flush=True)
    return theta


def evaluate(theta: np.ndarray, games: int, layout: str, max_moves: int) -> tuple[float, float]:
    """Mean score of the learned policy (most likely move) and of greedy + exact, seeds 0..K-1."""
    env = make_env(games, layout, max_moves)
    obs, _ = env.reset(seed=0)
    scores = np.zeros(games)
    alive = np.ones(games, dtype=bool)
    while alive.any():
        moves = np.argmax(features(env, obs["beliefs"]) @ theta, axis=1)
        obs, reward, terminated, truncated, _ = env.step(moves)
        scores[alive] += reward[alive]
        alive &= ~(terminated | truncated)
    hunt = env.unwrapped
    greedy = [play_game(hunt.world, Hunter(make_inference("exact"), make_agent("greedy")),
                        seed=s).score for s in range(games)]
    return float(scores.mean()), float(np.mean(greedy))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--layout", default="smallHunt")
    parser.add_argument("--iterations", type=int, default=30)
    parser.add_argument("--batch", type=int, default=64, help="games per iteration")
    parser.add_argument("--max-moves", type=int, default=200)
    parser.add_argument("--eval-games", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    theta = train(args.iterations, args.batch, args.layout, args.max_moves, args.seed)
    learned, greedy = evaluate(theta, args.eval_games, args.layout, args.max_moves)
    print(f"\n{args.layout}, {args.eval_games} games (seeds 0..{args.eval_games - 1}), "
          f"max {args.max_moves} moves")
    print(f"learned policy  mean score {learned:8.1f}")
    print(f"greedy hunter   mean score {greedy:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
