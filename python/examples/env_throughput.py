#!/usr/bin/env python3
"""Throughput of safeswarm.env's step (docs/learning.md): agent-steps per
second on the stress ring under uniform random actions, through the shield.

    python python/examples/env_throughput.py                     # N = 32, E = 16, guarded
    python python/examples/env_throughput.py --agents 32 --envs 16 --safety none

It prints four figures, each the best of ``--repeats`` timed runs of
``--steps`` steps (random actions drawn before the clock starts):
- ``core``: :class:`safeswarm.EnvCore`'s step on one environment, the Rust
  call a training loop makes (filter, RK4, observations, diagnostics), on
  one environment and on E in one call (rayon threads, the GIL released);
- ``parallel_env``: the PettingZoo ParallelEnv's step (dictionaries per
  agent, rewards and infos included);
- ``vector_env``: E environments stepped by one Rust call per step,
  rewards included. Agent-steps counts E · N per step.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from safeswarm import EnvCore
from safeswarm.env import parallel_env, vector_env

STRESS = Path(__file__).resolve().parents[2] / "scenarios" / "stress.toml"


def best(run, repeats: int) -> float:
    """The shortest wall time [s] of ``repeats`` calls of ``run``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def core_rate(a: argparse.Namespace, rng: np.random.Generator, envs: int | None) -> float:
    """The bare Rust step on one environment, or on ``envs`` in one call."""
    core = EnvCore(str(STRESS), a.agents, a.safety, 0.05)
    p0, q0 = core.initial()
    if envs is not None:
        p0, q0 = np.stack([p0] * envs), np.stack([q0] * envs)
    actions = rng.uniform(-2, 2, (a.steps, *p0.shape))

    def run() -> None:
        p, q = p0, q0
        for k in range(a.steps):
            out = core.step(p, q, actions[k], k * core.dt)
            p, q = out.positions, out.velocities

    return a.steps * (envs or 1) * a.agents / best(run, a.repeats)


def parallel_rate(a: argparse.Namespace, rng: np.random.Generator) -> float:
    env = parallel_env(STRESS, n_agents=a.agents, safety=a.safety, max_steps=a.steps)
    actions = rng.uniform(-2, 2, (a.steps, a.agents, 2)).astype(np.float32)
    names = env.possible_agents

    def run() -> None:
        env.reset(seed=0)
        for k in range(a.steps):
            env.step(dict(zip(names, actions[k])))

    return a.steps * a.agents / best(run, a.repeats)


def vector_rate(a: argparse.Namespace, rng: np.random.Generator) -> float:
    env = vector_env(STRESS, a.envs, n_agents=a.agents, safety=a.safety, max_steps=a.steps)
    actions = rng.uniform(-2, 2, (a.steps, a.envs, a.agents, 2))

    def run() -> None:
        env.reset()
        for k in range(a.steps):
            env.step(actions[k])

    return a.steps * a.envs * a.agents / best(run, a.repeats)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=32, help="N, the ring's size (even; default 32)")
    ap.add_argument("--envs", type=int, default=16, help="E of the vectorised form (default 16)")
    ap.add_argument("--steps", type=int, default=1000, help="steps per timed run (default 1000)")
    ap.add_argument("--repeats", type=int, default=5, help="timed runs, the best kept (default 5)")
    ap.add_argument("--safety", default="guarded", help="guarded, paper, sampled or none (default guarded)")
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    print(f"stress ring, N = {a.agents}, safety {a.safety}, dt = 0.05 s, {a.steps} steps, best of {a.repeats}")
    e = f"({a.envs} envs)"
    print(f"core          (1 env)   {core_rate(a, rng, None):12,.0f} agent-steps/s")
    print(f"core          {e:9s} {core_rate(a, rng, a.envs):12,.0f} agent-steps/s")
    print(f"parallel_env  (1 env)   {parallel_rate(a, rng):12,.0f} agent-steps/s")
    print(f"vector_env    {e:9s} {vector_rate(a, rng):12,.0f} agent-steps/s")


if __name__ == "__main__":
    main()
