"""The single-agent Gymnasium view of :func:`safeswarm.env.gym_env`: one
agent learned, every other one driven by the scenario's nominal controller
(all of them through the same shield)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ._parallel import RENDER_FPS, RENDER_MODES, canvas_of, check_render_mode, render
from ._sim import Config, Sim


class SwarmGymEnv(gym.Env):
    """Agent ``agent`` of the scenario learned; the swarm's others nominal."""

    metadata = {"render_modes": RENDER_MODES, "render_fps": RENDER_FPS}

    def __init__(self, config: Config, agent: int = 0, render_mode: str | None = None) -> None:
        check_render_mode(render_mode)
        self.render_mode = render_mode
        core = config.core(learned=[agent])
        self.agent = agent
        self.sim = Sim(core, config.max_steps)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(core.obs_dim,), dtype=np.float32)
        b = self.sim.bound[agent]
        self.action_space = spaces.Box(-b, b, shape=(core.dim,), dtype=np.float32)
        self.canvas = canvas_of(self.sim)
        self._u = np.zeros((core.n_agents, core.dim))

    def _obs(self) -> np.ndarray:
        return self.sim.obs[self.agent].astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.sim.reset()
        return self._obs(), {}

    def step(self, action: np.ndarray):
        self._u[self.agent] = action
        reward, info = self.sim.step(self._u)
        i = self.agent
        out = {k: v[i].item() for k, v in info.items()}
        out["collisions"] = int(np.count_nonzero(info["collision"]))
        return self._obs(), float(reward[i]), False, bool(self.sim.truncated()), out

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        return render(self.sim, self.canvas)
