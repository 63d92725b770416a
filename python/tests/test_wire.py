"""The ctypes mirror is the Rust wire: names, sizes, alignments, offsets;
and the MAC is the extension's (the world's) SipHash."""

import ctypes

import pytest

from safeswarm import _native, wire


def test_mirrors_match_the_rust_types() -> None:
    assert set(wire.MIRRORS) == set(_native.layouts())
    assert wire.layout_mismatches() == []
    assert ctypes.sizeof(wire.Command) == 200  # the documented size


def test_a_wrong_mirror_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    class Short(ctypes.Structure):
        _fields_ = [f for f in wire.Command._fields_ if f[0] != "h0"]

        @staticmethod
        def type_name() -> str:
            return "safeswarm.Command.v2"

    monkeypatch.setitem(wire.MIRRORS, "Command", Short)
    problems = wire.layout_mismatches()
    assert any(p.startswith("Command.size: Python 192, Rust 200") for p in problems), problems


def key(b: int) -> bytes:
    return bytes((b + i) % 256 for i in range(wire.KEY_LEN))


def test_a_sealed_command_changes_its_mac_with_any_field() -> None:
    c = wire.Command(tick=41, hash=0xFEED, status=wire.COMMAND_STATUS["Ok"], pid=4242)
    c.u[0] = 1.5
    wire.seal(c, key(1))
    sealed = (c.mac[0], c.mac[1])
    assert sealed == _native.command_mac(key(1), bytes(c))
    c.u[1] = 1e-300
    assert _native.command_mac(key(1), bytes(c)) != sealed
    assert _native.command_mac(key(2), bytes(c)) != _native.command_mac(key(1), bytes(c))


def test_a_sensing_sample_is_sealed_by_its_agents_key() -> None:
    s = wire.Sensing(tick=9, hash=0xFEED, n_neighbors=1)
    s.neighbors[0].index = 2
    s.neighbors[0].body.p[0] = 1.0
    s.mac[0], s.mac[1] = _native.sensing_mac(key(5), bytes(s))
    assert wire.is_sealed(s, key(5))
    assert not wire.is_sealed(s, key(6)), "another agent's key"
    moved = wire.Sensing.from_buffer_copy(s)
    moved.neighbors[0].body.p[1] = 0.1
    assert not wire.is_sealed(moved, key(5)), "a moved neighbour"
    unused = wire.Sensing.from_buffer_copy(s)
    unused.neighbors[5].index = 77
    assert wire.is_sealed(unused, key(5)), "unused entries are not covered"


def test_wrong_lengths_are_refused() -> None:
    with pytest.raises(ValueError, match="key: 3 bytes, expected 16"):
        _native.command_mac(b"abc", bytes(wire.Command()))
    with pytest.raises(ValueError, match="command: 10 bytes, expected 200"):
        _native.command_mac(key(1), b"0123456789")


@pytest.mark.parametrize(
    ("word", "applied"),
    [(0, False), (1, True), (8, False), (9, True), (2 | 8, False), (1 | 4 | 8, True)],
)
def test_safety_is_bit_0_whatever_the_override_and_the_wake_path(word: int, applied: bool) -> None:
    # 8: the futex wake bit of a run that mixes Python and Rust agents;
    # 2, 4: a --safety override. Only bit 0 says whether δ is applied.
    info = wire.RunInfo()
    info.safety = word
    assert info.safety_applied() is applied
