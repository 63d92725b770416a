"""Real time for an agent written in Python.

``world stress --rt`` starts every agent, a program of the user's too, with
``--rt`` and the CPUs the world placed it on (``--rt-cpus 1,3``;
docs/runtime.md §13). A Python agent then asks for what the world's own
agent asks for (``os/src/rt.rs``), once connected: the CPUs first, then
locked memory, then ``SCHED_FIFO`` at the agents' priority, below the
world's so that the world's deadline handling preempts an agent's compute.
Each is asked for; a refusal is a warning (the run goes on at the normal
policy), never an error.
"""

import ctypes
import os
import resource

#: ``SCHED_FIFO`` priority of an agent: ``AGENT_PRIORITY`` of os/src/rt.rs
#: (tests/python_rt.rs checks the two agree).
AGENT_PRIORITY = 10
#: mlockall(2)'s flags (Linux).
MCL_CURRENT, MCL_FUTURE = 1, 2


def parse_cpus(text: str) -> list[int]:
    """``--rt-cpus``: a comma-separated list of CPU numbers, e.g. ``1,3``."""
    try:
        cpus = [int(c) for c in text.split(",") if c.strip()]
    except ValueError:
        raise ValueError(f"--rt-cpus {text!r}: must be CPU numbers separated by commas, e.g. 1,3") from None
    if any(c < 0 for c in cpus):
        raise ValueError(f"--rt-cpus {text!r}: a CPU number is at least 0")
    return cpus


def _lock_memory() -> str | None:
    """Locks the process's memory: its future mappings too only when the
    lock limit cannot make them fail (unlimited, or root); what was refused."""
    soft, _ = resource.getrlimit(resource.RLIMIT_MEMLOCK)
    unlimited = soft == resource.RLIM_INFINITY or os.geteuid() == 0
    flags = MCL_CURRENT | MCL_FUTURE if unlimited else MCL_CURRENT
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.mlockall(flags) != 0:
        return f"locked memory (mlockall): {os.strerror(ctypes.get_errno())} (see `ulimit -l`)"
    if not unlimited:
        return f"locking future mappings: the lock limit is {soft // 1024} KiB (`ulimit -l`); only current memory is locked"
    return None


def request(cpus: list[int], priority: int = AGENT_PRIORITY) -> list[str]:
    """Asks, for the calling process, for ``cpus`` (none: unchanged),
    locked memory and ``SCHED_FIFO`` at ``priority``; one line per refusal."""
    refused = []
    if cpus:
        try:
            os.sched_setaffinity(0, cpus)
        except OSError as e:
            refused.append(f"CPU affinity {', '.join(map(str, cpus))}: {e.strerror}")
    locked = _lock_memory()
    if locked:
        refused.append(locked)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as e:
        refused.append(f"SCHED_FIFO priority {priority}: {e.strerror} (needs CAP_SYS_NICE or `ulimit -r`)")
    return refused
