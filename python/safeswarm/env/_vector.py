"""The vectorised form of :func:`safeswarm.env.vector_env`: E copies of a
scenario's swarm stepped by one Rust call (rayon threads, the GIL released),
numpy arrays with a leading E axis in and out, no dictionaries."""

from __future__ import annotations

import numpy as np

from ._sim import Config, Sim


class SwarmVectorEnv:
    """E environments of N agents: observations (E, N, obs_dim), actions
    (E, N, dim) [m/s²], rewards and diagnostics (E, N). An environment that
    reaches ``max_steps`` is reset in the same step (its ``truncated`` true;
    the observation returned is the new episode's first)."""

    def __init__(self, config: Config, n_envs: int) -> None:
        if not (isinstance(n_envs, int) and n_envs >= 1):
            raise ValueError(f"n_envs = {n_envs!r}: must be an integer >= 1")
        self.sim = Sim(config.core(), config.max_steps, batch=n_envs)
        self.n_envs = n_envs
        self.n_agents = self.sim.core.n_agents
        self.dim = self.sim.core.dim
        self.obs_dim = self.sim.core.obs_dim
        self.action_bound = self.sim.bound

    def reset(self) -> np.ndarray:
        self.sim.reset()
        return self.sim.obs

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """``(observations, rewards, truncated (E,), info)``."""
        reward, info = self.sim.step(actions)
        truncated = self.sim.truncated()
        if truncated.any():
            self.sim.reset(truncated)
        return self.sim.obs, reward, truncated, info
