"""Every array a filter is given is checked the same way, whichever entry
point takes it: a NaN or an infinity anywhere raises ``FilterError`` naming
the argument and the index (issue 27 item 4: ``Swarm.filter`` once dropped
a non-finite obstacle silently, u = û)."""

import re
from collections.abc import Callable

import numpy as np
import pytest

import safeswarm

BAD = [np.nan, np.inf, -np.inf]


def swarm() -> safeswarm.Swarm:
    """Two agents and one obstacle in 2-D, from parameters."""
    return safeswarm.Swarm(2, n_obstacles=1)


def zeros(*shape: int) -> np.ndarray:
    return np.zeros(shape)


# Each entry point: how to call it, and every array argument it takes (finite values).
ENTRIES: dict[str, tuple[Callable[..., object], Callable[[], dict[str, np.ndarray]]]] = {
    "Swarm.filter": (
        lambda **a: swarm().filter(**a),
        lambda: {
            "positions": np.array([[0.0, 0.0], [1.5, 0.0]]),
            "velocities": zeros(2, 2),
            "u_nominal": zeros(2, 2),
            "obstacle_positions": np.array([[0.0, 1.5]]),
            "obstacle_velocities": zeros(1, 2),
            "leader_position": zeros(2),
            "leader_velocity": zeros(2),
        },
    ),
    "Swarm.filter_agent": (
        lambda **a: swarm().filter_agent(0, neighbor_indices=[1, 2], **a),
        lambda: {
            "position": zeros(2),
            "velocity": zeros(2),
            "u_nominal": zeros(2),
            "neighbor_positions": np.array([[1.5, 0.0], [0.0, 1.5]]),
            "neighbor_velocities": zeros(2, 2),
            "leader_position": zeros(2),
            "leader_velocity": zeros(2),
        },
    ),
    "Swarm.certificate": (
        lambda **a: swarm().certificate(**a),
        lambda: {
            "positions": np.array([[0.0, 0.0], [1.5, 0.0]]),
            "velocities": zeros(2, 2),
            "u": zeros(2, 2),
            "obstacle_positions": np.array([[0.0, 1.5]]),
            "obstacle_velocities": zeros(1, 2),
        },
    ),
    "safety_filter": (
        lambda **a: safeswarm.safety_filter(others=1, **a),
        lambda: {"own": zeros(4), "sensed": np.array([[1.5, 0.0, 0.0, 0.0]]), "u_nominal": zeros(2)},
    ),
}


def index_text(index: tuple[int, ...]) -> str:
    return "[" + ", ".join(str(k) for k in index) + "]"


@pytest.mark.parametrize("entry", list(ENTRIES))
def test_the_finite_arguments_pass(entry: str) -> None:
    call, args = ENTRIES[entry]
    call(**args())


@pytest.mark.parametrize("entry", list(ENTRIES))
def test_a_non_finite_entry_of_any_array_is_a_filter_error_naming_it(entry: str) -> None:
    call, args = ENTRIES[entry]
    checked = 0
    for name, array in args().items():
        for index in np.ndindex(array.shape):
            for bad in BAD:
                given = args()
                given[name] = array.copy()
                given[name][index] = bad
                where = f"{name}{index_text(index)}"
                with pytest.raises(safeswarm.FilterError, match=re.escape(where) + r" = (NaN|inf|-inf): must be finite"):
                    call(**given)
                checked += 1
    assert checked > 0
