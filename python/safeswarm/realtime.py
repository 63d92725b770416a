"""Real time for an agent written in Python.

``world stress --rt`` starts every agent, a program of the user's too, with
``--rt`` and the CPUs the world placed it on (``--rt-cpus 1,3``;
docs/runtime.md §13). A Python agent then asks for what the world's own
agent asks for (``os/src/rt.rs``), once connected: the CPUs first, then
locked memory, then ``SCHED_FIFO`` at the agents' priority, below the
world's so that the world's deadline handling preempts an agent's compute.
Each is asked for; a refusal is a warning (the run goes on at the normal
policy), never an error. The request is the Rust one (``safeswarm._native``).
"""

from . import _native

#: ``SCHED_FIFO`` priority of an agent (``AGENT_PRIORITY`` of os/src/rt.rs).
AGENT_PRIORITY: int = _native.AGENT_PRIORITY


def parse_cpus(text: str) -> list[int]:
    """``--rt-cpus``: a comma-separated list of CPU numbers, e.g. ``1,3``."""
    try:
        cpus = [int(c) for c in text.split(",") if c.strip()]
    except ValueError:
        raise ValueError(f"--rt-cpus {text!r}: must be CPU numbers separated by commas, e.g. 1,3") from None
    if any(c < 0 for c in cpus):
        raise ValueError(f"--rt-cpus {text!r}: a CPU number is at least 0")
    return cpus


def request(cpus: list[int]) -> list[str]:
    """Asks, for the calling process, for ``cpus`` (none: unchanged),
    locked memory and ``SCHED_FIFO`` at :data:`AGENT_PRIORITY`, as the
    world's own agent does (the same Rust code); one line per refusal."""
    return list(_native.request_real_time(cpus))
