"""The Python filter is the Rust filter: `Swarm` equals `world eval` at
random states (to 1e-12), whichever way û is given."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

import safeswarm
from conftest import scenario

TOL = 1e-12
SCENARIOS = ["swap.toml", "flock.toml", "crossing.toml", "two-agents.toml"]


def random_state(sc: safeswarm.Scenario, rng: np.random.Generator, t: float) -> dict:
    """A state near the scenario's start: positions jittered by ±0.15 m,
    velocities uniform in ±0.5 m/s; obstacles and leader at time t."""
    p = sc.initial_positions + rng.uniform(-0.15, 0.15, sc.initial_positions.shape)
    q = rng.uniform(-0.5, 0.5, p.shape)
    op, oq = sc.obstacles_at(t)
    leader = sc.leader_at(t)
    return {"t": t, "p": p, "q": q, "op": op, "oq": oq, "leader": leader}


def world_eval(world: Path, path: Path, state: dict, tmp_path: Path) -> dict:
    doc = {
        "t": state["t"],
        "agents": [{"p": list(p), "q": list(q)} for p, q in zip(state["p"], state["q"])],
        "obstacles": [{"p": list(p), "q": list(q)} for p, q in zip(state["op"], state["oq"])],
    }
    if state["leader"] is not None:
        doc["leader"] = {"p": list(state["leader"][0]), "q": list(state["leader"][1])}
    f = tmp_path / "state.json"
    f.write_text(json.dumps(doc))
    out = subprocess.run([world, "eval", path, "--state", f], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def leader_args(state: dict) -> dict:
    if state["leader"] is None:
        return {}
    return {"leader_position": state["leader"][0], "leader_velocity": state["leader"][1]}


def close(a, b) -> bool:
    return np.max(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float)), initial=0.0) <= TOL


@pytest.mark.parametrize("name", SCENARIOS)
def test_swarm_filter_equals_world_eval(world: Path, tmp_path: Path, name: str) -> None:
    sc = safeswarm.Scenario.load(scenario(name))
    swarm = safeswarm.Swarm.from_scenario(sc)
    rng = np.random.default_rng(14)
    compared = 0
    for k in range(4):
        state = random_state(sc, rng, t=0.5 * k)
        ev = world_eval(world, scenario(name), state, tmp_path)
        f = swarm.filter(state["p"], state["q"], None, state["op"], state["oq"], **leader_args(state), t=state["t"])
        for i, a in enumerate(ev["agents"]):
            assert "error" not in a, a
            assert close(f.u[i], a["u"]) and close(f.delta[i], a["delta"]), (name, k, i)
            assert close(f.u_nominal[i], a["u_nominal"]) and close(f.b[i], a["b"]), (name, k, i)
            assert abs(f.barrier[i] - a["B"]) <= TOL * max(1.0, abs(a["B"])) and abs(f.a[i] - a["a"]) <= TOL * max(1.0, abs(a["a"]))
            compared += 1
        cert = swarm.certificate(state["p"], state["q"], f.u, state["op"], state["oq"])
        assert (cert.ln_h is None) == (ev["ln_H"] is None)
        if ev["ln_H"] is not None:
            assert abs(cert.ln_h - ev["ln_H"]) <= TOL and abs(cert.margin - ev["certificate_margin"]) <= TOL * max(1.0, abs(ev["certificate_margin"]))
    assert compared == 4 * sc.n_agents


def test_python_nominal_through_filter_agent_equals_world_eval(world: Path, tmp_path: Path) -> None:
    """A swap's û computed in numpy, filtered agent by agent from the
    neighbours `world eval` says each senses, gives eval's u."""
    sc = safeswarm.Scenario.load(scenario("swap.toml"))
    swarm = safeswarm.Swarm.from_scenario(sc)
    rng = np.random.default_rng(7)
    state = random_state(sc, rng, 0.0)
    ev = world_eval(world, scenario("swap.toml"), state, tmp_path)
    bodies_p = np.vstack([state["p"], state["op"]])
    bodies_q = np.vstack([state["q"], state["oq"]])
    deltas = []
    for i, a in enumerate(ev["agents"]):
        g = sc.nominal(i)
        u_hat = -(state["p"][i] - g["target"]) * g["k1"] - state["q"][i] * g["k2"]
        idx = a["neighbors"]
        out = swarm.filter_agent(i, state["p"][i], state["q"][i], u_hat, idx, bodies_p[idx].reshape(-1, 2), bodies_q[idx].reshape(-1, 2))
        assert close(out.u, a["u"]) and close(out.delta, a["delta"]) and close(out.u_nominal, a["u_nominal"]), i
        deltas.append(np.linalg.norm(out.delta))
    assert max(deltas) > 0.0, "the states chosen never engage the safety term: the test would not see δ"


def test_a_swarm_from_parameters_equals_the_scenarios() -> None:
    """`Swarm(...)` with the swap's parameters is the swap's filter (for a given û)."""
    sc = safeswarm.Scenario.load(scenario("swap.toml"))
    mine = safeswarm.Swarm(
        8, 2, r=0.3, r0=1.0, sensing_range=2.0, gamma=0.1, kappa=8.0, disc_radius=2.0, n_obstacles=3, mode="paper"
    )
    theirs = safeswarm.Swarm.from_scenario(sc)
    rng = np.random.default_rng(3)
    p = sc.initial_positions * 0.6 + rng.uniform(-0.1, 0.1, (8, 2))
    q = rng.uniform(-0.5, 0.5, (8, 2))
    u_hat = rng.uniform(-1, 1, (8, 2))
    op, oq = sc.obstacles_at(0.0)
    a = mine.filter(p, q, u_hat, op, oq)
    b = theirs.filter(p, q, u_hat, op, oq)
    assert np.array_equal(a.u, b.u) and np.array_equal(a.barrier, b.barrier)
    assert np.any(a.delta != 0.0)


def test_a_swarm_is_bounded_by_memory_not_by_the_wire() -> None:
    """In process, more agents than one run over the wire carries (1024)."""
    n = 2000
    swarm = safeswarm.Swarm(n)
    side = int(np.ceil(np.sqrt(n)))
    p = np.array([[1.5 * (i % side), 1.5 * (i // side)] for i in range(n)], dtype=float)
    out = swarm.filter(p, np.zeros((n, 2)), np.ones((n, 2)))
    assert out.u.shape == (n, 2) and np.all(np.isfinite(out.u))
    with pytest.raises(ValueError, match="n_agents"):
        safeswarm.Swarm(1_000_001)


def test_bad_input_names_the_argument() -> None:
    sc = safeswarm.Scenario.load(scenario("swap.toml"))
    swarm = safeswarm.Swarm.from_scenario(sc)
    op, oq = sc.obstacles_at(0.0)
    with pytest.raises(ValueError, match=r"positions: shape \[7, 2\], expected \(8, 2\)"):
        swarm.filter(sc.initial_positions[:7], sc.initial_velocities[:7], None, op, oq)
    with pytest.raises(ValueError, match="obstacle_positions and obstacle_velocities: both required"):
        swarm.filter(sc.initial_positions, sc.initial_velocities)
    with pytest.raises(ValueError, match="u_nominal: required"):
        safeswarm.Swarm(2).filter([[0, 0], [1.5, 0]], [[0, 0], [0, 0]])
    with pytest.raises(ValueError, match="r0: must satisfy r < r0 < sensing_range"):
        safeswarm.Swarm(2, r0=3.0)
    with pytest.raises(safeswarm.FilterError, match=r"positions\[0, 0\] = NaN: must be finite"):
        safeswarm.Swarm(2).filter([[np.nan, 0], [1.5, 0]], [[0, 0], [0, 0]], [[0, 0], [0, 0]])
    with pytest.raises(IndexError, match="agent 9"):
        swarm.filter_agent(9, [0, 0], [0, 0])


def test_a_bad_scenario_file_is_a_scenario_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text((scenario("swap.toml")).read_text().replace("kappa = 8.0", "kappa = -1.0"))
    with pytest.raises(safeswarm.ScenarioError, match="barrier.kappa"):
        safeswarm.Scenario.load(bad)


def test_the_plain_safety_filter_is_the_swarms() -> None:
    """`safety_filter` (the control crate's plain function) equals
    `Swarm.filter_agent` for the same agent, to the bit."""
    sc = safeswarm.Scenario.load(scenario("swap.toml"))
    swarm = safeswarm.Swarm(8, 2, disc_radius=2.0, n_obstacles=3, mode="paper")
    rng = np.random.default_rng(11)
    p = sc.initial_positions * 0.5 + rng.uniform(-0.1, 0.1, (8, 2))
    q = rng.uniform(-0.5, 0.5, (8, 2))
    u_hat = rng.uniform(-1, 1, (8, 2))
    op, oq = sc.obstacles_at(0.0)
    bodies = np.hstack([np.vstack([p, op]), np.vstack([q, oq])])
    acted = 0
    for i in range(8):
        near = [j for j in range(11) if j != i and np.linalg.norm(bodies[j, :2] - p[i]) < 2.0]
        mine = swarm.filter_agent(i, p[i], q[i], u_hat[i], near, bodies[near, :2], bodies[near, 2:])
        u, delta, barrier, a, b = safeswarm.safety_filter(
            np.concatenate([p[i], q[i]]),
            bodies[near].reshape(-1, 4),
            u_hat[i],
            others=10,
            disc_radius=2.0,
            mode="paper",
        )
        assert np.array_equal(u, mine.u) and np.array_equal(delta, mine.delta) and np.array_equal(b, mine.b)
        assert (barrier, a) == (mine.barrier, mine.a)
        acted += int(np.any(delta != 0.0))
    assert acted > 0, "no agent's δ acted: the comparison would not see the safety term"
    with pytest.raises(ValueError, match=r"own: length 3, expected 4 or 6"):
        safeswarm.safety_filter([0.0, 0.0, 0.0], np.empty((0, 4)), [0.0, 0.0], others=0)


def test_the_guarded_mode_is_the_default_and_holds_back_a_push() -> None:
    """`Swarm(...)` and `safety_filter` run the guarded mode unless told
    otherwise (docs/design.md §21), and agree to the bit: a hard push of
    one agent at another is held back to a command that keeps the pair's
    stopping segments apart."""
    swarm = safeswarm.Swarm(2, 2, disc_radius=3.0, u_max=8.0)
    p = np.array([[-0.4, 0.0], [0.4, 0.0]])
    q = np.array([[1.0, 0.0], [-1.0, 0.0]])
    push = np.array([[40.0, 0.0], [-40.0, 0.0]])
    out = swarm.filter(p, q, push)
    assert np.all(np.linalg.norm(out.u, axis=1) <= 8.0 + 1e-12), out.u
    assert out.u[0, 0] < 0.0 < out.u[1, 0], f"both brake: {out.u}"
    paper = safeswarm.Swarm(2, 2, disc_radius=3.0, u_max=8.0, mode="paper").filter(p, q, push)
    assert not np.array_equal(paper.u, out.u), "the paper's δ is another law"
    u, delta, _, _, _ = safeswarm.safety_filter(
        np.concatenate([p[0], q[0]]), np.concatenate([p[1], q[1]])[None, :], push[0], others=1, disc_radius=3.0, u_max=8.0
    )
    assert np.array_equal(u, out.u[0]) and np.array_equal(delta, out.u[0] - push[0])
    with pytest.raises(ValueError, match="mode"):
        safeswarm.Swarm(2, mode="continuous")
    with pytest.raises(ValueError, match="brake_accel"):
        safeswarm.safety_filter([0.0, 0.0, 0.0, 0.0], np.empty((0, 4)), [0.0, 0.0], others=0, brake_accel=0.0)
    with pytest.raises(ValueError, match="sensed_obstacles"):
        safeswarm.safety_filter([0.0, 0.0, 0.0, 0.0], np.empty((0, 4)), [0.0, 0.0], others=0, sensed_obstacles=1)
