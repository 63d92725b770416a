"""The simulation behind every environment of :mod:`safeswarm.env`: the
states of one (or E) swarms, stepped by :class:`safeswarm._native.EnvCore`
(filter + RK4 in Rust, one call per step), and the reward of docs/learning.md.

Reward of agent i per step (all weights dimensionless per unit shown):

    r_i = (‖g_i − p_i‖ before − after)          progress to the goal [m]
          − SHIELD_COST · ‖u_i − û_i‖ · dt       what the shield had to change
          − COLLISION_COST · collision_i         another body at d ≤ r
          − BREACH_COST · breach_i               c_i < 0 (out of its constraint)
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from .._native import EnvCore

#: Weight of the shield's intervention ‖u − û‖ dt [1/(m/s)], default 0.1.
SHIELD_COST = 0.1
#: Penalty of a step ending in collision (per agent, per step), default 1.
COLLISION_COST = 1.0
#: Penalty of a step ending outside the agent's constraint set, default 1.
BREACH_COST = 1.0
#: Bound of each action component [m/s²] of an agent without u_max, default 2.
DEFAULT_ACTION_BOUND = 2.0
#: The environment's tick [s] when none is given, default 0.05 (the
#: scenario's own dt is the runtime's 1 kHz loop, short for learning).
DEFAULT_DT = 0.05


@dataclass(frozen=True)
class Config:
    """What an environment is built from (see :func:`safeswarm.env.parallel_env`)."""

    scenario: str | os.PathLike[str]
    n_agents: int | None = None
    safety: str = "guarded"
    dt: float | None = DEFAULT_DT
    k: int = 8
    max_steps: int = 200

    def core(self, learned: list[int] | None = None) -> EnvCore:
        if not (isinstance(self.max_steps, int) and self.max_steps >= 1):
            raise ValueError(f"max_steps = {self.max_steps!r}: must be an integer >= 1")
        return EnvCore(os.fspath(self.scenario), self.n_agents, self.safety, self.dt, self.k, learned)


def action_bounds(core: EnvCore) -> np.ndarray:
    """Per agent: the bound of each action component [m/s²], u_max when set."""
    return np.array([DEFAULT_ACTION_BOUND if u is None else u for u in core.u_max], dtype=np.float64)


class Sim:
    """States of E swarms (``batch=None``: one, arrays without the E axis)."""

    def __init__(self, core: EnvCore, max_steps: int, batch: int | None = None) -> None:
        self.core = core
        self.max_steps = max_steps
        self.batch = batch
        self.bound = action_bounds(core)
        p0, q0 = core.initial()
        lead = () if batch is None else (batch,)
        self.p = np.broadcast_to(p0, lead + p0.shape).copy()
        self.q = np.broadcast_to(q0, lead + q0.shape).copy()
        self.steps = np.zeros(lead, dtype=np.int64)
        self.goals = core.goals(0.0)
        self.obs, self.collision = core.observe(self.p, self.q, self.times())

    def times(self) -> np.ndarray:
        """Each environment's time t = steps · dt [s]."""
        return self.steps * self.core.dt

    def reset(self, which: np.ndarray | None = None) -> None:
        """Back to the scenario's initial states (every environment, or the
        ones where ``which`` is true)."""
        p0, q0 = self.core.initial()
        if which is None:
            self.p[...] = p0
            self.q[...] = q0
            self.steps[...] = 0
        else:
            self.p[which] = p0
            self.q[which] = q0
            self.steps[which] = 0
        self.obs, self.collision = self.core.observe(self.p, self.q, self.times())

    def clip(self, actions: np.ndarray) -> np.ndarray:
        """Each action component into [−bound, bound] of its agent."""
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != self.p.shape:
            raise ValueError(f"actions: shape {a.shape}, expected {self.p.shape} (one û per agent)")
        b = self.bound[:, None]
        return np.clip(a, -b, b)

    def distance_to_goal(self) -> np.ndarray:
        return np.linalg.norm(self.goals_now() - self.p, axis=-1)

    def goals_now(self) -> np.ndarray:
        """Every agent's goal now (…, N, dim) [m]: a swap's targets are
        fixed, a leader's position moves (one look-up per environment)."""
        if self.batch is None:
            return self.core.goals(float(self.times()))
        if self.core.goals_move:
            return np.stack([self.core.goals(float(t)) for t in self.times()])
        return self.goals

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """One step under ``actions`` (…, N, dim) [m/s²]: the rewards (…, N)
        and the per-agent diagnostics (…, N)."""
        before = self.distance_to_goal()
        out = self.core.step(self.p, self.q, self.clip(actions), self.times())
        self.p, self.q = out.positions, out.velocities
        self.steps += 1
        self.obs, self.collision = out.observations, out.collision
        progress = before - self.distance_to_goal()
        reward = (
            progress
            - SHIELD_COST * out.delta_norm * self.core.dt
            - COLLISION_COST * out.collision
            - BREACH_COST * out.constraint_breach
        )
        info = {
            "delta_norm": out.delta_norm,
            "B": out.barrier,
            "collision": out.collision,
            "constraint_breach": out.constraint_breach,
        }
        return reward, info

    def truncated(self) -> np.ndarray:
        return self.steps >= self.max_steps
