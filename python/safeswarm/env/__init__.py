"""Learning environments whose step goes through safeswarm's safety filter
as a shield (docs/learning.md): each agent's action is its nominal control
û [m/s²]; the scenario's safety mode turns it into the applied u = û + δ
and the control crate's RK4 integrates it, in Rust, one call per step.

- :func:`parallel_env` — a PettingZoo ``ParallelEnv``, every agent learned.
- :func:`gym_env` — a Gymnasium ``Env``, one agent learned, the others
  the scenario's nominal controllers.
- :func:`vector_env` — E environments in one call, arrays in and out.

Needs the ``[rl]`` extra: ``pip install './python[rl]'``.
"""

from __future__ import annotations

import os

from ._sim import (
    BREACH_COST,
    COLLISION_COST,
    DEFAULT_ACTION_BOUND,
    DEFAULT_DT,
    SHIELD_COST,
    Config,
)

__all__ = [
    "BREACH_COST",
    "COLLISION_COST",
    "DEFAULT_ACTION_BOUND",
    "DEFAULT_DT",
    "SHIELD_COST",
    "gym_env",
    "parallel_env",
    "vector_env",
]

Path = str | os.PathLike[str]


def parallel_env(
    scenario: Path,
    n_agents: int | None = None,
    safety: str = "guarded",
    render_mode: str | None = None,
    max_steps: int = 200,
    dt: float | None = DEFAULT_DT,
    k: int = 8,
):
    """A PettingZoo ParallelEnv of the scenario file ``scenario`` (scaled to
    ``n_agents`` if given, as ``world stress --agents N``), its agents
    ``agent_0`` … stepped with tick ``dt`` [s] (None: the scenario's) for
    ``max_steps`` steps under ``safety`` ("guarded", "paper", "sampled", or
    "none": the unshielded baseline); observations carry the ``k`` nearest
    sensed bodies."""
    from ._parallel import SwarmParallelEnv

    return SwarmParallelEnv(Config(scenario, n_agents, safety, dt, k, max_steps), render_mode)


def gym_env(
    scenario: Path,
    n_agents: int | None = None,
    safety: str = "guarded",
    render_mode: str | None = None,
    max_steps: int = 200,
    dt: float | None = DEFAULT_DT,
    k: int = 8,
    agent: int = 0,
):
    """A Gymnasium Env: agent ``agent`` learned, the others the scenario's
    nominal controllers; the other arguments as :func:`parallel_env`'s."""
    from ._gym import SwarmGymEnv

    return SwarmGymEnv(Config(scenario, n_agents, safety, dt, k, max_steps), agent, render_mode)


def vector_env(
    scenario: Path,
    n_envs: int,
    n_agents: int | None = None,
    safety: str = "guarded",
    max_steps: int = 200,
    dt: float | None = DEFAULT_DT,
    k: int = 8,
):
    """``n_envs`` environments of :func:`parallel_env`'s kind stepped in one
    Rust call each step; arrays with a leading E axis in and out."""
    from ._vector import SwarmVectorEnv

    return SwarmVectorEnv(Config(scenario, n_agents, safety, dt, k, max_steps), n_envs)
