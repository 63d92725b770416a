#!/usr/bin/env python3
"""A safeswarm agent in Python: its own nominal control, safeswarm's filter.

Run by the world as any agent program (the agent contract):

    world run scenarios/swap.toml --agent-bin python/examples/agent.py

(with the virtual environment that has ``pip install ./python[agents]``
first on PATH). Each tick it receives its sensing sample, computes the
swap's nominal control (43) in numpy, û = −k1 (p − p*) − k2 q, and filters
it with ``safeswarm`` (δ_i of (21) from the Rust control crate). For a
scenario whose nominal controller is not a swap it uses the scenario's own
(flocking, formation) from the same crate.
"""

import sys

import numpy as np

import safeswarm
from safeswarm.agent import Agent, Tick, main


class SwapAgent:
    """The per-agent state: the filter and the nominal controller's gains."""

    def __init__(self) -> None:
        self.swarm: safeswarm.Swarm | None = None
        self.gains: dict | None = None

    def nominal(self, tick: Tick) -> np.ndarray | None:
        """û = −k1 (p − p*) − k2 q [m/s²] (43), or None: the scenario's own."""
        g = self.gains
        if g is None or g["kind"] != "swap":
            return None
        return -(tick.position - g["target"]) * g["k1"] - tick.velocity * g["k2"]

    def __call__(self, agent: Agent, tick: Tick) -> safeswarm.AgentFilter:
        if self.swarm is None:
            self.swarm = safeswarm.Swarm.from_scenario(agent.scenario)
            self.gains = agent.scenario.nominal(agent.id)
        return self.swarm.filter_agent(
            agent.id,
            tick.position,
            tick.velocity,
            self.nominal(tick),
            tick.neighbor_indices,
            tick.neighbor_positions,
            tick.neighbor_velocities,
            tick.leader_position,
            tick.leader_velocity,
            safety=agent.safety,
            t=tick.t,
        )


if __name__ == "__main__":
    sys.exit(main(SwapAgent()))
