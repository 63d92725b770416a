"""An agent process written in Python (docs/runtime.md §1, the agent contract).

``world run`` starts an agent program as ``PROGRAM --run-name=NAME --id=I
--key-from-stdin`` and writes the process's 16-byte key on its stdin. An
:class:`Agent` does what the Rust agent does around the control: it opens
the run's namespace and agent i's services over iceoryx2 (the ``iceoryx2``
package, the same 0.10 as the world), reads the run's static data and
rebuilds its scenario, greets the world, then hands each sealed sensing
sample to the caller as a :class:`Tick` and sends the sealed command back.
Stop samples end the loop; echo samples are answered by the loop itself;
samples not sealed by the world are answered as rejected.

Exit codes (as the Rust agent's): 0 the world stopped the run (or SIGINT,
SIGTERM, SIGHUP), 1 the world died or iceoryx2 failed, 2 a bad command
line or no credentials.
"""

import argparse
import ctypes
import os
import select
import signal
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _native, realtime
from ._native import AgentFilter, Scenario
from .wire import COMMAND_STATUS, HELLO_TICK, KEY_LEN, SENSING_KIND, Command, RunInfo, Sensing, is_sealed, seal

#: How long an agent waits for its key on stdin [s].
KEY_TIMEOUT_S = 5.0
#: How long it waits for the world's static data at start [s].
STARTUP_TIMEOUT_S = 10.0
#: Longest single wait [s]: the world's liveness is checked this often.
POLL_S = 0.1


class AgentStartError(Exception):
    """The agent cannot start; ``code`` is its exit code (2: bad input)."""

    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code


def read_key(timeout_s: float = KEY_TIMEOUT_S) -> bytes:
    """Reads the key the world wrote on stdin, waiting at most ``timeout_s``."""
    fd = sys.stdin.fileno()
    if os.isatty(fd):
        raise AgentStartError("not started by a world: no credentials (stdin is a terminal)", 2)
    key = b""
    deadline = time.monotonic() + timeout_s
    while len(key) < KEY_LEN:
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([fd], [], [], left)[0]:
            raise AgentStartError(f"no key on stdin within {timeout_s} s", 2)
        chunk = os.read(fd, KEY_LEN - len(key))
        if not chunk:
            raise AgentStartError(f"the key on stdin has {len(key)} bytes, expected {KEY_LEN}", 2)
        key += chunk
    return key


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The contract's command line (exit 2 on anything else)."""
    p = argparse.ArgumentParser(description="A safeswarm agent written in Python")
    p.add_argument("--run-name", required=True, help="the run to join")
    p.add_argument("--id", type=int, required=True, help="the agent's id, 0-based in scenario order")
    p.add_argument("--key-from-stdin", action="store_true", help="read the key the world hands over on stdin")
    p.add_argument("--rt", action="store_true", help="real time (world stress --rt): SCHED_FIFO, locked memory")
    p.add_argument("--rt-cpus", type=_cpus, default=[], help="with --rt: the CPUs to run on, e.g. 1,3")
    args = p.parse_args(argv)
    if args.rt_cpus and not args.rt:
        p.error("--rt-cpus needs --rt")
    return args


def _cpus(text: str) -> list[int]:
    try:
        return realtime.parse_cpus(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


@dataclass
class Tick:
    """One sensing sample as numpy arrays (units: m, m/s)."""

    #: Tick k.
    tick: int
    #: Simulated time t = k dt [s].
    t: float
    #: Own position p_i [m], shape (dim,).
    position: np.ndarray
    #: Own velocity q_i [m/s], shape (dim,).
    velocity: np.ndarray
    #: Indices (in V_o: agents, then obstacles) of what the agent senses.
    neighbor_indices: list[int]
    #: Their positions (K, dim) [m].
    neighbor_positions: np.ndarray
    #: Their velocities (K, dim) [m/s].
    neighbor_velocities: np.ndarray
    #: The leader's position and velocity, when sensed.
    leader_position: np.ndarray | None
    leader_velocity: np.ndarray | None
    #: When the sample was taken in [ns, CLOCK_MONOTONIC].
    received_ns: int


def tick_of(s: Sensing, dim: int, dt: float, received_ns: int) -> Tick:
    """A sensing sample's contents as numpy arrays of ``dim`` columns (t = k dt, as the Rust agent's)."""
    n = min(s.n_neighbors, len(s.neighbors))
    entries = [s.neighbors[k] for k in range(n)]
    pos = np.array([e.body.p[:dim] for e in entries], dtype=np.float64).reshape(n, dim)
    vel = np.array([e.body.q[:dim] for e in entries], dtype=np.float64).reshape(n, dim)
    leader = s.has_leader != 0
    return Tick(
        tick=s.tick,
        t=s.tick * dt,
        position=np.array(s.own.p[:dim]),
        velocity=np.array(s.own.q[:dim]),
        neighbor_indices=[e.index for e in entries],
        neighbor_positions=pos,
        neighbor_velocities=vel,
        leader_position=np.array(s.leader.p[:dim]) if leader else None,
        leader_velocity=np.array(s.leader.q[:dim]) if leader else None,
        received_ns=received_ns,
    )


def _stop_on_signals() -> list[int]:
    """SIGINT, SIGTERM and SIGHUP end the loop (exit 0), as for the Rust agent."""
    caught: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, lambda s, _frame: caught.append(s))
    return caught


class Agent:
    """Agent ``id`` of run ``run_name``, connected to its world."""

    def __init__(self, run_name: str, agent_id: int, key: bytes) -> None:
        import iceoryx2 as iox2  # the agents' optional dependency (safeswarm[agents])

        self._iox2 = iox2
        self.run_name = run_name
        self.id = agent_id
        self._key = key
        self._signals = _stop_on_signals()
        self._node = self._create_node()
        self.info = self._static_data()
        #: The run's scenario, rebuilt from its static data (hash checked).
        self.scenario: Scenario = Scenario.from_run_info(bytes(self.info))
        if not 0 <= agent_id < self.scenario.n_agents:
            raise AgentStartError(f"agent {agent_id}: the run has agents 0..{self.scenario.n_agents} only", 1)
        #: Whether δ_i is applied (False under ``world run --no-safety``).
        self.safety = self.info.safety_applied()
        self.hash = self.info.hash
        self._open_ports()

    @classmethod
    def from_command_line(cls, argv: list[str] | None = None) -> "Agent":
        """Parses the contract's arguments, reads the key, connects."""
        args = parse_args(argv)
        if not args.key_from_stdin:
            raise AgentStartError("not started by a world: no credentials (only `world run` starts agents)", 2)
        agent = cls(args.run_name, args.id, read_key())
        # Once connected, as the world's own agent: hundreds of agents
        # starting at FIFO priority would run their start-ups one by one.
        if args.rt:
            for r in realtime.request(args.rt_cpus):
                print(f"agent {args.id}: warning: real time: {r}", file=sys.stderr)
        return agent

    def _service(self, name: str) -> Any:
        return self._iox2.ServiceName.new(_native.service_name(self.run_name, name))

    def _create_node(self) -> Any:
        iox2 = self._iox2
        iox2.set_log_level_from_env_or(iox2.LogLevel.Fatal)
        prefix, root = _native.run_namespace(self.run_name)
        cfg = iox2.config.default()
        cfg.global_cfg.prefix = iox2.FileName.new(prefix)
        cfg.global_cfg.root_path = iox2.Path.new(root + "/")
        builder = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(f"agent-{self.id}"))
            .config(cfg)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        )
        for attempt in range(20):
            os.makedirs(root, mode=0o700, exist_ok=True)
            try:
                return builder.create(iox2.ServiceType.Ipc)
            except Exception:
                if attempt == 19:
                    raise
                time.sleep(0.005)
        raise AssertionError("unreachable")

    def _until(self, what: str, attempt: Any) -> Any:
        """Retries ``attempt`` (None: not yet) until the startup timeout."""
        start = time.monotonic()
        while True:
            try:
                got = attempt()
            except Exception:
                got = None
            if got is not None:
                return got
            if self._signals:
                raise AgentStartError(f"agent {self.id}: interrupted while waiting for {what}", 0)
            if time.monotonic() - start > STARTUP_TIMEOUT_S:
                raise AgentStartError(f"agent {self.id}: no world is running run {self.run_name!r} (no {what})", 1)
            time.sleep(0.01)

    def _static_data(self) -> RunInfo:
        service = self._until("info service", lambda: self._node.service_builder(self._service("info")).publish_subscribe(RunInfo).open())
        subscriber = service.subscriber_builder().create()

        def receive() -> RunInfo | None:
            sample = subscriber.receive()
            return None if sample is None else RunInfo.from_buffer_copy(sample.payload().contents)

        info = self._until("static data", receive)
        subscriber.delete()
        return info

    def _open_ports(self) -> None:
        i, b = self.id, self._node.service_builder
        self._sensing = b(self._service(f"sensing/{i}")).publish_subscribe(Sensing).open().subscriber_builder().create()
        self._wake = b(self._service(f"sensing/{i}")).event().open().listener_builder().create()
        self._commands = b(self._service(f"command/{i}")).publish_subscribe(Command).open().publisher_builder().create()
        self._done = b(self._service(f"command/{i}")).event().open().notifier_builder().create()

    def _send(self, c: Command) -> int:
        c.pid = os.getpid()
        seal(c, self._key)
        n = self._commands.send_copy(c)
        self._done.notify()
        return int(n) if n is not None else 0

    def _answer(self, tick: int, status: str) -> int:
        c = Command(tick=tick, hash=self.hash, status=COMMAND_STATUS[status])
        return self._send(c)

    def _latest(self) -> Sensing | None:
        self._wake.timed_wait(self._iox2.Duration.from_millis(int(POLL_S * 1000)))
        latest = None
        while (sample := self._sensing.receive()) is not None:
            latest = Sensing.from_buffer_copy(sample.payload().contents)
            sample.delete()
        return latest

    def _world_alive(self) -> bool:
        """The world's process (its pid from the static data) still exists."""
        try:
            os.kill(self.info.world_pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True

    def _screen(self, s: Sensing) -> str:
        """What to do with a sample: "act", "answered", "stop"."""
        if not is_sealed(s, self._key):
            self._answer(s.tick, "Rejected")
            return "answered"
        if s.kind == SENSING_KIND["Stop"]:
            return "stop"
        if s.kind == SENSING_KIND["Echo"]:
            c = Command(tick=s.tick, hash=self.hash, status=COMMAND_STATUS["Echo"], received_ns=time.monotonic_ns())
            c.sent_ns = time.monotonic_ns()
            self._send(c)
            return "answered"
        own = list(s.own.p) + list(s.own.q)
        if s.kind != SENSING_KIND["Tick"] or s.hash != self.hash or not np.all(np.isfinite(own)):
            self._answer(s.tick, "Rejected")
            return "answered"
        return "act"

    def ticks(self) -> Iterator[Tick]:
        """The run's ticks, until the world stops it (then returns) or
        dies (then raises ``AgentStartError`` with code 1)."""
        greeted = self._answer(HELLO_TICK, "Hello") > 0
        dim = self.scenario.dim
        while not self._signals:
            s = self._latest()
            if s is None:
                if not greeted:
                    greeted = self._answer(HELLO_TICK, "Hello") > 0
                if not self._world_alive():
                    raise AgentStartError(f"agent {self.id}: the world of run {self.run_name} is gone", 1)
                continue
            greeted = True
            what = self._screen(s)
            if what == "stop":
                return
            if what == "act":
                yield tick_of(s, dim, self.scenario.dt, time.monotonic_ns())

    def reply(self, tick: Tick, out: AgentFilter, compute_ns: int = 0) -> None:
        """Sends u_i and its diagnostics for ``tick`` (sealed)."""
        dim = self.scenario.dim
        c = Command(tick=tick.tick, hash=self.hash, status=COMMAND_STATUS["Ok"])
        c.received_ns, c.compute_ns = tick.received_ns, compute_ns
        for field in ("u", "u_nominal", "delta", "b"):
            getattr(c, field)[:dim] = [float(v) for v in getattr(out, field)]
        c.barrier, c.a, c.c, c.h0 = out.barrier, out.a, out.c, out.h0
        c.active, c.lost_links = out.active, out.lost_links
        c.sent_ns = time.monotonic_ns()
        self._send(c)

    def reply_control_error(self, tick: Tick) -> None:
        """Tells the world the control of ``tick`` could not be computed."""
        self._answer(tick.tick, "ControlError")

    def close(self) -> None:
        """Drops every port and the node, then leaves the run as a Rust agent does."""
        for port in (self._sensing, self._wake, self._commands, self._done):
            port.delete()
        del self._node
        _native.leave(self.run_name)


def main(step: Any, argv: list[str] | None = None) -> int:
    """Runs an agent whose control is ``step(agent, tick) -> AgentFilter``;
    returns the exit code. An exception in ``step`` propagates: the process
    dies, and the world treats the agent as dead (its fault fallback)."""
    try:
        agent = Agent.from_command_line(argv)
    except AgentStartError as e:
        print(f"agent: error: {e}", file=sys.stderr)
        return e.code
    except _native.ScenarioError as e:
        print(f"agent: error: the run's scenario: {e}", file=sys.stderr)
        return 1
    try:
        for tick in agent.ticks():
            start = time.monotonic_ns()
            try:
                out = step(agent, tick)
            except _native.FilterError as e:
                print(f"agent {agent.id}: tick {tick.tick}: {e}", file=sys.stderr)
                agent.reply_control_error(tick)
                continue
            agent.reply(tick, out, time.monotonic_ns() - start)
    except AgentStartError as e:
        print(f"agent: error: {e}", file=sys.stderr)
        return e.code
    finally:
        agent.close()
    return 0
