"""safeswarm from Python: the distributed safety filter and its certificate.

The math is safeswarm's Rust ``control`` crate (the extension
``safeswarm._native``); nothing is re-implemented here. Units: positions
[m], velocities [m/s], controls and accelerations [m/s²], times [s].

- :class:`Scenario` — a scenario file, validated as ``world run`` does.
- :class:`Swarm` — the filter u_i = û_i + δ_i (5), (21) for one agent
  (:meth:`Swarm.filter_agent`) or every agent at once (:meth:`Swarm.filter`),
  and the certificate ln H (23) with its margin (:meth:`Swarm.certificate`).
- :func:`safety_filter` — the control crate's plain one-agent filter
  from arrays (no scenario, no indices).
- :mod:`safeswarm.env` — Gymnasium and PettingZoo environments with the
  filter as a shield (the ``[rl]`` extra; :class:`EnvCore` steps them).
- :mod:`safeswarm.wire` — ctypes mirrors of the agents' wire messages.
- :mod:`safeswarm.agent` — an agent process written in Python.
"""

from ._native import (
    AgentFilter,
    Certificate,
    EnvCore,
    EnvStep,
    FilterError,
    Scenario,
    ScenarioError,
    Swarm,
    SwarmFilter,
    safety_filter,
)

__all__ = [
    "AgentFilter",
    "Certificate",
    "EnvCore",
    "EnvStep",
    "FilterError",
    "Scenario",
    "ScenarioError",
    "Swarm",
    "SwarmFilter",
    "safety_filter",
]
