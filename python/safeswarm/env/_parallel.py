"""The PettingZoo ParallelEnv of :func:`safeswarm.env.parallel_env`."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ._render import Canvas
from ._sim import Config, Sim

RENDER_MODES = ["rgb_array"]
#: Frames per second a recorder plays rgb_array frames at (one per step).
RENDER_FPS = 20


def check_render_mode(render_mode: str | None) -> None:
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode = {render_mode!r}: must be None or 'rgb_array'")


def canvas_of(sim: Sim) -> Canvas:
    p0, _ = sim.core.initial()
    return Canvas(np.concatenate([p0, sim.goals, sim.core.obstacles_at(0.0).reshape(-1, p0.shape[1])]))


def render(sim: Sim, canvas: Canvas) -> np.ndarray:
    t = float(sim.times())
    return canvas.draw(sim.p, sim.goals_now(), sim.core.obstacles_at(t), sim.collision, sim.core.r)


class SwarmParallelEnv(ParallelEnv):
    """Every agent of a scenario learned at once, each action its nominal û."""

    metadata = {"render_modes": RENDER_MODES, "name": "safeswarm_v0", "render_fps": RENDER_FPS}

    def __init__(self, config: Config, render_mode: str | None = None) -> None:
        check_render_mode(render_mode)
        self.render_mode = render_mode
        self.config = config
        self.sim = Sim(config.core(), config.max_steps)
        core = self.sim.core
        self.possible_agents = [f"agent_{i}" for i in range(core.n_agents)]
        self.agents: list[str] = []
        obs = spaces.Box(-np.inf, np.inf, shape=(core.obs_dim,), dtype=np.float32)
        self._obs_spaces = {a: obs for a in self.possible_agents}
        self._act_spaces = {
            a: spaces.Box(-b, b, shape=(core.dim,), dtype=np.float32)
            for a, b in zip(self.possible_agents, self.sim.bound)
        }
        self.canvas = canvas_of(self.sim)

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_spaces[agent]

    def _observations(self) -> dict[str, np.ndarray]:
        obs = self.sim.obs.astype(np.float32)
        return {a: obs[i] for i, a in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            for i, a in enumerate(self.possible_agents):
                self._act_spaces[a].seed(seed + i)
        self.sim.reset()
        self.agents = list(self.possible_agents)
        return self._observations(), {a: {} for a in self.agents}

    def step(self, actions: dict[str, np.ndarray]):
        core = self.sim.core
        u = np.zeros((core.n_agents, core.dim))
        for i, a in enumerate(self.possible_agents):
            if a in actions:
                u[i] = actions[a]
        reward, info = self.sim.step(u)
        done = bool(self.sim.truncated())
        names = self.possible_agents
        obs = self._observations()
        rewards = {a: float(reward[i]) for i, a in enumerate(names)}
        infos = {a: {k: v[i].item() for k, v in info.items()} for i, a in enumerate(names)}
        terminations = {a: False for a in names}
        truncations = {a: done for a in names}
        self.agents = [] if done else list(names)
        return obs, rewards, terminations, truncations, infos

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        return render(self.sim, self.canvas)

    def close(self) -> None:
        pass

    def state(self) -> np.ndarray:
        """The global state: every agent's position and velocity, (N·2·dim,)."""
        return np.concatenate([self.sim.p.ravel(), self.sim.q.ravel()]).astype(np.float32)
