"""Type stubs of ``safeswarm._native``, the Rust extension (PyO3) over the
``control`` and ``wire`` crates. Units: positions [m], velocities
[m/s], controls and accelerations [m/s²], times [s], κ [1/s]."""

import os
from typing import Any

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
Array = npt.NDArray[np.float64]

class ScenarioError(ValueError):
    """A scenario file (or a run's static data) does not load; the message
    names the file, the field and the rule broken."""

class FilterError(ValueError):
    """A control could not be computed. A NaN or an infinity in any array
    argument of ``Swarm.filter``, ``Swarm.filter_agent``,
    ``Swarm.certificate`` or ``safety_filter`` is refused by one check
    before any math, the message naming the argument, the index and the
    value (``obstacle_positions[1, 0] = NaN: must be finite``); a control
    that comes out non-finite names the agent."""

class Scenario:
    """A scenario file, read and validated as ``world run`` does
    (docs/scenario-format.md)."""

    @staticmethod
    def load(path: str | os.PathLike[str]) -> Scenario:
        """Reads and validates a scenario file. Raises :class:`ScenarioError`."""
    @staticmethod
    def from_run_info(info: bytes) -> Scenario:
        """Rebuilds a run's scenario from the bytes of its ``safeswarm.RunInfo.v1``
        sample (overrides applied, hash checked). Raises :class:`ScenarioError`."""
    @property
    def name(self) -> str: ...
    @property
    def source(self) -> os.PathLike[str]: ...
    @property
    def n_agents(self) -> int:
        """N."""
    @property
    def n_obstacles(self) -> int:
        """N_o."""
    @property
    def dim(self) -> int:
        """Position dimension n (2 or 3)."""
    @property
    def dt(self) -> float:
        """Tick [s]."""
    @property
    def duration(self) -> float:
        """Duration [s]."""
    @property
    def ticks(self) -> int:
        """round(duration / dt)."""
    @property
    def hash(self) -> int:
        """The scenario hash every message carries."""
    @property
    def params(self) -> dict[str, float]:
        """Barrier parameters: eps, eps1, alpha, r [m], r0 [m], sensing_range R [m],
        r1 [m], gamma, kappa [1/s]."""
    @property
    def initial_positions(self) -> Array:
        """x_i(0) positions, (N, dim) [m]."""
    @property
    def initial_velocities(self) -> Array:
        """x_i(0) velocities, (N, dim) [m/s]."""
    def obstacles_at(self, t: float) -> tuple[Array, Array]:
        """Obstacle positions [m] and velocities [m/s] at time t [s], (N_o, dim) each."""
    def leader_at(self, t: float) -> tuple[Array, Array] | None:
        """The virtual leader's position [m] and velocity [m/s] at t [s] (44), if any."""
    def nominal(self, i: int) -> dict[str, Any]:
        """Agent i's nominal controller: ``kind`` ("swap", "flocking", "formation")
        and its gains (swap: k1 [1/s²], k2 [1/s], target [m])."""
    def target(self, i: int) -> Array | None:
        """Agent i's swap target [m], if it swaps."""

class AgentFilter:
    """One agent's control u_i = û_i + δ_i (5) and its diagnostics."""

    u: Array  #: u_i [m/s²], (dim,)
    u_nominal: Array  #: û_i [m/s²]
    delta: Array  #: δ_i (21) [m/s²]
    barrier: float  #: B_i (20)
    a: float  #: a_i (22b)
    b: Array  #: b_i (22a)
    lf_b: float  #: L_f B_i
    c: float  #: c_i(x_i) (4)
    h0: float  #: h_i⁰ (17)
    active: int  #: factors of B_i with non-zero gradient
    in_boundary: bool  #: some factor lies in the boundary set (15)
    outside: bool  #: some factor of B_i is ≤ 0
    lost_links: int  #: preserved links whose partner is not sensed

class SwarmFilter:
    """Every agent's control at once (one row per agent)."""

    u: Array  #: (N, dim) [m/s²]
    u_nominal: Array  #: (N, dim) [m/s²]
    delta: Array  #: (N, dim) [m/s²]
    barrier: Array  #: B_i, (N,)
    a: Array  #: a_i, (N,)
    b: Array  #: b_i, (N, dim)
    c: Array  #: c_i, (N,)
    h0: Array  #: h_i⁰, (N,)

class Certificate:
    """The certificate (23) at one instant."""

    ln_h: float | None  #: ln H; None when some factor is ≤ 0
    rate: float | None  #: d(ln H)/dt [1/s]
    margin: float | None  #: d(ln H)/dt + κN [1/s]; holds iff > 0
    broken: str | None  #: the first factor found ≤ 0, e.g. "z1[0,3]"
    near_pairs: int  #: pairs with d < r0

class EnvStep:
    """One step of :class:`EnvCore` (leading E axis when batched)."""

    positions: Array  #: next positions (…, N, dim) [m]
    velocities: Array  #: next velocities (…, N, dim) [m/s]
    observations: Array  #: (…, N, obs_dim), layout in docs/learning.md
    delta_norm: Array  #: ‖u_i − û_i‖ (…, N) [m/s²]
    barrier: Array  #: B_i (20) at the sample (…, N)
    collision: npt.NDArray[np.bool_]  #: another body at d ≤ r after the step (…, N)
    constraint_breach: npt.NDArray[np.bool_]  #: c_i < 0 after the step (…, N)

class EnvCore:
    """The stepping core of ``safeswarm.env`` (docs/learning.md): the
    scenario's filter (or none) and RK4 for every agent in one call."""

    def __init__(
        self,
        scenario: str | os.PathLike[str],
        n_agents: int | None = None,
        safety: str = "guarded",
        dt: float | None = None,
        k: int = 8,
        learned: list[int] | None = None,
    ) -> None:
        """``scenario`` scaled to ``n_agents`` if given, tick ``dt`` [s]
        (None: the scenario's), ``safety`` "guarded", "paper", "sampled" or
        "none", ``k`` sensed bodies per observation, the ``learned``
        agents (default all; the others run the scenario's nominal)."""
    @property
    def n_agents(self) -> int: ...
    @property
    def dim(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def safety(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def r(self) -> float: ...
    @property
    def sensing_range(self) -> float: ...
    @property
    def goals_move(self) -> bool: ...
    @property
    def u_max(self) -> list[float | None]: ...
    def initial(self) -> tuple[Array, Array]: ...
    def goals(self, t: float) -> Array: ...
    def obstacles_at(self, t: float) -> Array: ...
    def observe(
        self, positions: ArrayLike, velocities: ArrayLike, t: ArrayLike
    ) -> tuple[Array, npt.NDArray[np.bool_]]: ...
    def step(self, positions: ArrayLike, velocities: ArrayLike, actions: ArrayLike, t: ArrayLike) -> EnvStep:
        """Every agent one tick: (N, dim) arrays, or (E, N, dim) for E
        environments (``t`` one for all or (E,))."""

class Swarm:
    """The safety filter of a swarm (paper eqs. (5), (17)–(22))."""

    def __init__(
        self,
        n_agents: int,
        dim: int = 2,
        *,
        r: float = 0.3,
        r0: float = 1.0,
        sensing_range: float = 2.0,
        gamma: float = 0.1,
        kappa: float = 8.0,
        eps: float = 1.0,
        eps1: float = 1.0,
        alpha: float = 1.0,
        disc_radius: float | None = None,
        n_obstacles: int = 0,
        mode: str = "guarded",
        dt: float = 0.001,
        brake_accel: float = 5.0,
        u_max: float | None = None,
    ) -> None:
        """``n_agents`` double integrators (41): minimum distance r [m], r0 [m]
        of (19a), sensing range R [m] (r < r0 < R), γ of (21), κ [1/s] of (16),
        ε, ε1, α of (15)–(19); ``disc_radius`` ρ [m] adds the constraint (42)
        ‖p‖ < ρ; ``n_obstacles`` static or moving obstacles. Defaults: the
        paper's §5.1. ``mode``: "guarded" (the default: safe for any nominal
        controller, docs/design.md §21, with its tick ``dt`` [s], braking
        deceleration ``brake_accel`` [m/s²] and actuator bound ``u_max``
        [m/s²]), "paper" (δ (21)) or "sampled". Raises ValueError naming a bad
        parameter."""
    @staticmethod
    def from_scenario(scenario: Scenario) -> Swarm:
        """A scenario's filter: its models, constraints, nominal controllers,
        obstacles, preserved links and leader."""
    @property
    def n_agents(self) -> int: ...
    @property
    def n_obstacles(self) -> int: ...
    @property
    def dim(self) -> int: ...
    @property
    def params(self) -> dict[str, float]: ...
    def filter(
        self,
        positions: ArrayLike,
        velocities: ArrayLike,
        u_nominal: ArrayLike | None = None,
        obstacle_positions: ArrayLike | None = None,
        obstacle_velocities: ArrayLike | None = None,
        leader_position: ArrayLike | None = None,
        leader_velocity: ArrayLike | None = None,
        safety: bool = True,
        t: float = 0.0,
    ) -> SwarmFilter:
        """Every agent's u_i from what it senses (bodies with d < R, at most the
        64 nearest, as in a run). positions [m] and velocities [m/s] (N, dim);
        u_nominal û (N, dim) [m/s²] (None: the scenario's own controllers);
        obstacles (N_o, dim); ``safety=False`` sets δ ≡ 0. Raises ValueError on
        a bad shape, FilterError on a non-finite entry of any array (naming it
        and its index) or when a control is not finite. t [s] is the
        time a time-varying nominal controller reads."""
    def filter_agent(
        self,
        i: int,
        position: ArrayLike,
        velocity: ArrayLike,
        u_nominal: ArrayLike | None = None,
        neighbor_indices: list[int] | None = None,
        neighbor_positions: ArrayLike | None = None,
        neighbor_velocities: ArrayLike | None = None,
        leader_position: ArrayLike | None = None,
        leader_velocity: ArrayLike | None = None,
        safety: bool = True,
        t: float = 0.0,
    ) -> AgentFilter:
        """Agent i's u_i from its own state (dim,) and the neighbours it senses:
        indices in V_o (agents 0..N, then obstacles) with their positions [m]
        and velocities [m/s], (K, dim); û (dim,) [m/s²] or None (the scenario's)."""
    def certificate(
        self,
        positions: ArrayLike,
        velocities: ArrayLike,
        u: ArrayLike,
        obstacle_positions: ArrayLike | None = None,
        obstacle_velocities: ArrayLike | None = None,
    ) -> Certificate:
        """ln H (23) and its margin d(ln H)/dt + κN [1/s] from ground truth, with
        the accelerations the controls u (N, dim) [m/s²] produce (obstacles at
        constant velocity)."""

def safety_filter(
    own: ArrayLike,
    sensed: ArrayLike,
    u_nominal: ArrayLike,
    *,
    others: int,
    r: float = 0.3,
    r0: float = 1.0,
    sensing_range: float = 2.0,
    gamma: float = 0.1,
    kappa: float = 8.0,
    eps: float = 1.0,
    eps1: float = 1.0,
    alpha: float = 1.0,
    disc_radius: float | None = None,
    mode: str = "guarded",
    dt: float = 0.001,
    brake_accel: float = 5.0,
    u_max: float | None = None,
    sensed_obstacles: int = 0,
) -> tuple[Array, Array, float, float, Array]:
    """The control crate's plain filter for one double integrator (41):
    ``own`` is [p, q] (2·dim,), ``sensed`` one row [p, q] per body within R,
    (K, 2·dim) (``np.empty((0, 4))`` for none; the last ``sensed_obstacles``
    rows are obstacles), ``u_nominal`` û (dim,) [m/s²]; ``others`` = N + N_o
    − 1, every other body of the problem, sensed or not. ``mode``: "guarded"
    (the default, docs/design.md §21: ``dt`` [s], ``brake_accel`` [m/s²],
    ``u_max`` [m/s²]) or "paper" (δ (21)). Returns (u [m/s²], δ = u − û
    [m/s²], B, a, b) of (5), (20), (22b), (22a). No preserved links (use
    :class:`Swarm`)."""

def command_mac(key: bytes, command: bytes) -> tuple[int, int]:
    """SipHash-2-4-128 MAC (h1, h2) of a ``safeswarm.Command.v2`` under a 16-byte key."""

def sensing_mac(key: bytes, sensing: bytes) -> tuple[int, int]:
    """The MAC the world seals a ``safeswarm.Sensing.v2`` with under ``key``."""

def sensing_is_sealed(key: bytes, sensing: bytes) -> bool:
    """The sample was sealed with ``key`` and not altered since."""

def run_namespace(name: str) -> tuple[str, str]:
    """A run's iceoryx2 shared-memory prefix and root directory (created, mode 0700)."""

def service_name(name: str, service: str) -> str:
    """``safeswarm/<run>/<service>``."""

def leave(name: str) -> bool:
    """Leaves a run as a Rust agent does: removes its files if no process of it is alive."""

def leftovers(name: str) -> list[str]:
    """The files a run left in /dev/shm and its root directory."""

def layouts() -> dict[str, dict[str, Any]]:
    """Every wire message's Rust ``type_name``, ``size``, ``align`` and field ``offsets`` [bytes]."""

COMMAND_STATUS: dict[str, int]
SENSING_KIND: dict[str, int]
MAX_NEIGHBORS: int
KEY_LEN: int
PATH_CAPACITY: int
SENSING_BUFFER: int
COMMAND_BUFFER: int
SENSING_LISTENERS: int
COMMAND_LISTENERS: int
