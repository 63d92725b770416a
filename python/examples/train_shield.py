#!/usr/bin/env python3
"""Training a small policy with and without the shield, collisions during
training side by side (docs/learning.md).

    python python/examples/train_shield.py                   # 600 iterations per arm, a minute or two
    python python/examples/train_shield.py --iterations 20   # a quick look

The policy is linear and Gaussian, shared by every agent (parameter
sharing): û = W·[obs/OBS_SCALE, 1] + σ ε, trained by REINFORCE (the
reward-to-go, discounted, standardised per iteration as the advantage) with
Adam, in numpy: no learning library. Each iteration runs ``--envs``
episodes of ``--steps`` steps on the stress ring of ``--agents`` agents
(safeswarm.env's vector_env, one Rust call per step). The two arms, the
shield (``safety="guarded"``) and none, start from the same weights and
random numbers; the script prints, every ``--every`` iterations, each
arm's mean episode return per agent and the collision agent-steps of that
iteration, and at the end the total collision agent-steps of each arm.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from safeswarm.env import vector_env

STRESS = Path(__file__).resolve().parents[2] / "scenarios" / "stress.toml"
#: Divides the observation's entries (metres, metres per second), default 5.
OBS_SCALE = 5.0
#: σ of the Gaussian policy [m/s²], default 0.5.
SIGMA = 0.5
#: Discount of the reward-to-go per step, default 0.98.
GAMMA = 0.98
#: Adam's step size, default 0.01.
LEARNING_RATE = 0.01


class Adam:
    """Adam on one weight matrix (β1 = 0.9, β2 = 0.999)."""

    def __init__(self, shape: tuple[int, ...]) -> None:
        self.m, self.v, self.k = np.zeros(shape), np.zeros(shape), 0

    def step(self, w: np.ndarray, grad: np.ndarray) -> None:
        self.k += 1
        self.m = 0.9 * self.m + 0.1 * grad
        self.v = 0.999 * self.v + 0.001 * grad * grad
        m, v = self.m / (1 - 0.9**self.k), self.v / (1 - 0.999**self.k)
        w += LEARNING_RATE * m / (np.sqrt(v) + 1e-8)


def features(obs: np.ndarray) -> np.ndarray:
    return np.concatenate([obs / OBS_SCALE, np.ones(obs.shape[:-1] + (1,))], axis=-1)


def reward_to_go(rewards: np.ndarray) -> np.ndarray:
    g, out = np.zeros(rewards.shape[1:]), np.empty_like(rewards)
    for t in range(len(rewards) - 1, -1, -1):
        g = rewards[t] + GAMMA * g
        out[t] = g
    return out


class Arm:
    """One training run: an environment, the policy's weights, its optimiser."""

    def __init__(self, safety: str, a: argparse.Namespace, w0: np.ndarray) -> None:
        self.env = vector_env(STRESS, a.envs, n_agents=a.agents, safety=safety, max_steps=a.steps)
        self.w, self.opt, self.steps = w0.copy(), Adam(w0.shape), a.steps
        self.total_collisions = 0

    def iteration(self, rng: np.random.Generator) -> tuple[float, int]:
        """One batch of episodes and one update: (mean return per agent, collision agent-steps)."""
        obs = self.env.reset()
        xs, noises, rewards, hits = [], [], [], 0
        for _ in range(self.steps):
            x = features(obs)
            noise = rng.standard_normal(x.shape[:-1] + (self.w.shape[1],))
            obs, r, _, info = self.env.step(x @ self.w + SIGMA * noise)
            xs.append(x), noises.append(noise), rewards.append(r)
            hits += int(np.count_nonzero(info["collision"]))
        rewards = np.array(rewards)
        adv = reward_to_go(rewards)
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
        x, noise = np.array(xs), np.array(noises)
        d, m = x.shape[-1], noise.shape[-1]
        grad = (x.reshape(-1, d).T @ (noise.reshape(-1, m) / SIGMA * adv.reshape(-1, 1))) / adv.size
        self.opt.step(self.w, grad)
        self.total_collisions += hits
        return float(rewards.sum(axis=0).mean()), hits


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=600, help="updates per arm (default 600)")
    ap.add_argument("--agents", type=int, default=32, help="N of the stress ring (even; default 32)")
    ap.add_argument("--envs", type=int, default=8, help="episodes per update (default 8)")
    ap.add_argument("--steps", type=int, default=100, help="steps of 0.05 s per episode (default 100)")
    ap.add_argument("--every", type=int, default=10, help="print every this many iterations (default 10)")
    ap.add_argument("--seed", type=int, default=0, help="the random numbers' seed (default 0)")
    a = ap.parse_args()
    probe = vector_env(STRESS, 1, n_agents=a.agents, max_steps=a.steps)
    w0 = np.zeros((probe.obs_dim + 1, probe.dim))
    arms = {s: Arm(s, a, w0) for s in ("guarded", "none")}
    rngs = {s: np.random.default_rng(a.seed) for s in arms}
    start = time.perf_counter()
    print(f"stress ring N = {a.agents}, {a.envs} episodes x {a.steps} steps per iteration")
    print(f"{'iteration':>9}  {'return (guarded)':>16}  {'collisions':>10}  {'return (none)':>13}  {'collisions':>10}")
    for it in range(1, a.iterations + 1):
        (rg, cg), (rn, cn) = (arms[s].iteration(rngs[s]) for s in ("guarded", "none"))
        if it % a.every == 0 or it == 1:
            print(f"{it:9d}  {rg:16.3f}  {cg:10d}  {rn:13.3f}  {cn:10d}")
    g, n = arms["guarded"].total_collisions, arms["none"].total_collisions
    print(f"collision agent-steps during training: guarded {g}, none {n} "
          f"({time.perf_counter() - start:.0f} s for both arms)")


if __name__ == "__main__":
    main()
