"""ctypes mirrors of safeswarm's wire messages (docs/runtime.md §4).

Each structure has the field order, types and ``type_name`` of its
``#[repr(C)]`` Rust twin in ``wire/src/messages.rs``, so iceoryx2
matches them (type name, size and alignment). :func:`layout_mismatches`
compares them with the layout the Rust side reports. Sealing and checking
the per-run MAC is done by the extension (the same SipHash-2-4 code as the
world), never in Python.
"""

import ctypes
from typing import Any

from . import _native

Vec3 = ctypes.c_double * 3
MAX_NEIGHBORS: int = _native.MAX_NEIGHBORS
PATH_CAPACITY: int = _native.PATH_CAPACITY
KEY_LEN: int = _native.KEY_LEN
#: Command statuses by name (Ok, Hello, ControlError, Rejected, Echo).
COMMAND_STATUS: dict[str, int] = dict(_native.COMMAND_STATUS)
#: Sensing kinds by name (Tick, Stop, Echo).
SENSING_KIND: dict[str, int] = dict(_native.SENSING_KIND)
#: The tick of a greeting (u64::MAX).
HELLO_TICK = 2**64 - 1


class Body(ctypes.Structure):
    """A position p [m] and velocity q [m/s] (2-D: z = 0)."""

    _fields_ = [("p", Vec3), ("q", Vec3)]

    @staticmethod
    def type_name() -> str:
        return "safeswarm.Body.v1"


class Sensed(ctypes.Structure):
    """One sensed agent or obstacle: its index in V_o and its state."""

    _fields_ = [("index", ctypes.c_uint32), ("reserved", ctypes.c_uint32), ("body", Body)]

    @staticmethod
    def type_name() -> str:
        return "safeswarm.Sensed.v1"


class Sensing(ctypes.Structure):
    """World → agent i, every tick: its state, what it senses, sealed."""

    _fields_ = [
        ("tick", ctypes.c_uint64),
        ("hash", ctypes.c_uint64),
        ("sent_ns", ctypes.c_uint64),
        ("kind", ctypes.c_uint32),
        ("n_neighbors", ctypes.c_uint32),
        ("has_leader", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("own", Body),
        ("leader", Body),
        ("neighbors", Sensed * MAX_NEIGHBORS),
        ("mac", ctypes.c_uint64 * 2),
    ]

    @staticmethod
    def type_name() -> str:
        return "safeswarm.Sensing.v2"


class Command(ctypes.Structure):
    """Agent i → world: u_i = û_i + δ_i (5) [m/s²] and its diagnostics, sealed."""

    _fields_ = [
        ("tick", ctypes.c_uint64),
        ("hash", ctypes.c_uint64),
        ("received_ns", ctypes.c_uint64),
        ("sent_ns", ctypes.c_uint64),
        ("compute_ns", ctypes.c_uint64),
        ("status", ctypes.c_uint32),
        ("active", ctypes.c_uint32),
        ("pid", ctypes.c_uint32),
        ("lost_links", ctypes.c_uint32),
        ("u", Vec3),
        ("u_nominal", Vec3),
        ("delta", Vec3),
        ("barrier", ctypes.c_double),
        ("a", ctypes.c_double),
        ("b", Vec3),
        ("c", ctypes.c_double),
        ("h0", ctypes.c_double),
        ("mac", ctypes.c_uint64 * 2),
    ]

    @staticmethod
    def type_name() -> str:
        return "safeswarm.Command.v2"


class RunInfo(ctypes.Structure):
    """The run's static data, published once by the world (history 1)."""

    _fields_ = [
        ("hash", ctypes.c_uint64),
        ("world_pid", ctypes.c_uint32),
        ("n_agents", ctypes.c_uint32),
        ("n_obstacles", ctypes.c_uint32),
        ("mode", ctypes.c_uint32),
        ("safety", ctypes.c_uint32),
        ("agents_override", ctypes.c_uint32),
        ("duration", ctypes.c_double),
        ("dt", ctypes.c_double),
        ("rate_hz", ctypes.c_double),
        ("delay_us", ctypes.c_double),
        ("jitter_us", ctypes.c_double),
        ("jitter", ctypes.c_uint32),
        ("path_len", ctypes.c_uint32),
        ("seed", ctypes.c_uint64),
        ("path", ctypes.c_uint8 * PATH_CAPACITY),
    ]

    @staticmethod
    def type_name() -> str:
        return "safeswarm.RunInfo.v1"

    def safety_applied(self) -> bool:
        """Whether δ_i is applied: bit 0 of ``safety`` (the other bits carry
        the ``--safety`` override and the wake path, run_info.rs)."""
        return bool(self.safety & 1)


class TruthHeader(ctypes.Structure):
    """Header of a truth sample (world → monitors)."""

    _fields_ = [
        ("tick", ctypes.c_uint64),
        ("t", ctypes.c_double),
        ("hash", ctypes.c_uint64),
        ("sent_ns", ctypes.c_uint64),
        ("round_trip_ns", ctypes.c_uint64),
        ("kind", ctypes.c_uint32),
        ("n_agents", ctypes.c_uint32),
        ("n_obstacles", ctypes.c_uint32),
        ("has_leader", ctypes.c_uint32),
        ("leader", Body),
    ]

    @staticmethod
    def type_name() -> str:
        return "safeswarm.TruthHeader.v1"


class TruthEntry(ctypes.Structure):
    """One body of a truth sample."""

    _fields_ = [
        ("body", Body),
        ("u", Vec3),
        ("u_nominal", Vec3),
        ("barrier", ctypes.c_double),
        ("flags", ctypes.c_uint32),
        ("misses", ctypes.c_uint32),
        ("active", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "safeswarm.TruthEntry.v1"


MIRRORS: dict[str, Any] = {
    "Body": Body,
    "Sensed": Sensed,
    "Sensing": Sensing,
    "Command": Command,
    "RunInfo": RunInfo,
    "TruthHeader": TruthHeader,
    "TruthEntry": TruthEntry,
}


def layout_mismatches() -> list[str]:
    """Every difference between a mirror and its Rust type (name, size,
    alignment, field offsets); empty when they match."""
    problems = []
    for name, rust in _native.layouts().items():
        mirror = MIRRORS[name]
        python = {
            "type_name": mirror.type_name(),
            "size": ctypes.sizeof(mirror),
            "align": ctypes.alignment(mirror),
            "offsets": {f: getattr(mirror, f).offset for f, _ in mirror._fields_},
        }
        for key in ("type_name", "size", "align", "offsets"):
            if python[key] != rust[key]:
                problems.append(f"{name}.{key}: Python {python[key]!r}, Rust {rust[key]!r}")
    return problems


def seal(command: Command, key: bytes) -> Command:
    """Sets ``command.mac`` to its MAC under ``key`` (its other fields final)."""
    h1, h2 = _native.command_mac(key, bytes(command))
    command.mac[0], command.mac[1] = h1, h2
    return command


def is_sealed(sensing: Sensing, key: bytes) -> bool:
    """Whether the world sealed ``sensing`` with ``key`` (and nobody altered it)."""
    return bool(_native.sensing_is_sealed(key, bytes(sensing)))
