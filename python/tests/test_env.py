"""safeswarm.env (docs/learning.md): PettingZoo's and Gymnasium's own API
checkers pass; random actions on the stress ring never collide through the
shield and do collide without it; the vectorised step is the single step,
E times, bit for bit; bad arguments are refused by name."""

import math

import numpy as np
import pytest

from conftest import scenario
from test_examples import needs

STRESS = scenario("stress.toml")
SWAP = scenario("swap.toml")
#: The stress ring's size and the episodes of the shield test (issue 32).
RING_N = 32
EPISODES = 50
#: Steps per episode: 200 steps of 0.05 s, 10 s of random pushes.
EPISODE_STEPS = 200


@pytest.fixture(autouse=True)
def rl_extra() -> None:
    needs("gymnasium")
    needs("pettingzoo")


def random_collisions(safety: str) -> tuple[int, int]:
    """Collision agent-steps and steps of EPISODES episodes of uniform random
    actions on the stress ring of RING_N agents."""
    from safeswarm.env import parallel_env

    env = parallel_env(STRESS, n_agents=RING_N, safety=safety, max_steps=EPISODE_STEPS)
    hits = steps = 0
    for episode in range(EPISODES):
        env.reset(seed=episode)
        while env.agents:
            _, _, _, _, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
            hits += sum(info["collision"] for info in infos.values())
            steps += 1
    return hits, steps


def test_pettingzoo_parallel_api_test_passes() -> None:
    from pettingzoo.test import parallel_api_test

    from safeswarm.env import parallel_env

    parallel_api_test(parallel_env(STRESS, n_agents=8, max_steps=50), num_cycles=60)


def test_gymnasium_check_env_passes() -> None:
    from gymnasium.utils.env_checker import check_env

    from safeswarm.env import gym_env

    check_env(gym_env(SWAP, render_mode="rgb_array", max_steps=50), skip_render_check=False)


def test_random_actions_never_collide_through_the_shield() -> None:
    shielded, steps = random_collisions("guarded")
    unshielded, _ = random_collisions("none")
    print(f"\n{EPISODES} episodes x {EPISODE_STEPS} steps, N = {RING_N}, random actions: "
          f"collision agent-steps guarded {shielded}, none {unshielded}")
    assert steps == EPISODES * EPISODE_STEPS
    assert shielded == 0
    assert unshielded > 0


def test_the_vectorised_step_is_the_single_step_bit_for_bit() -> None:
    from safeswarm import EnvCore

    core = EnvCore(str(STRESS), 8, "guarded", 0.05)
    rng = np.random.default_rng(3)
    p0, q0 = core.initial()
    p = np.stack([p0 + rng.normal(0, 0.05, p0.shape) for _ in range(3)])
    q = np.stack([q0 + rng.normal(0, 0.2, q0.shape) for _ in range(3)])
    u = rng.uniform(-2, 2, p.shape)
    t = np.array([0.0, 0.5, 1.0])
    batch = core.step(p, q, u, t)
    for e in range(3):
        one = core.step(p[e], q[e], u[e], t[e])
        for name in ("positions", "velocities", "observations", "delta_norm", "barrier", "collision"):
            assert np.array_equal(getattr(batch, name)[e], getattr(one, name)), name


def test_a_pair_within_r_is_a_collision_and_the_observation_sees_it() -> None:
    from safeswarm import EnvCore

    core = EnvCore(str(SWAP), None, "none", 0.05, k=2)
    p, q = core.initial()
    p[1] = p[0] + np.array([0.2, 0.0])
    obs, hit = core.observe(p, q, 0.0)
    assert hit[0] and hit[1] and not hit[2:].any()
    d = core.dim
    first = obs[0, 3 * d: 5 * d + 1]
    assert np.allclose(first[:d], [0.2, 0.0]) and first[2 * d] == 1.0


def test_only_an_agent_that_senses_the_leader_observes_where_it_is() -> None:
    """The flock's leader is heard by agent 8 alone (the paper's informed
    agent, index 7): the others' goal slots are zeros, its own is the leader
    relative to it."""
    from safeswarm import EnvCore

    core = EnvCore(str(scenario("flock.toml")), None, "none", 0.05, k=2)
    p, q = core.initial()
    obs, _ = core.observe(p, q, 0.0)
    d = core.dim
    goal = obs[:, 2 * d : 3 * d]
    assert not goal[:7].any(), f"uninformed agents are told nothing of the leader: {goal[:7]}"
    assert np.allclose(goal[7], -p[7]), f"the informed agent sees the leader (at the origin at t = 0): {goal[7]}"
    assert core.goals(0.0).shape == p.shape, "the reward's goals stay the scenario's (the leader for all)"


def test_the_step_applies_the_filter_and_rk4() -> None:
    from safeswarm import EnvCore, Scenario, Swarm

    core = EnvCore(str(SWAP), None, "paper", 0.01)
    p, q = core.initial()
    u_hat = np.full(p.shape, 0.5)
    out = core.step(p, q, u_hat, 0.0)
    sc = Scenario.load(SWAP)
    op, oq = sc.obstacles_at(0.0)
    u = Swarm.from_scenario(sc).filter(p, q, u_nominal=u_hat, obstacle_positions=op, obstacle_velocities=oq).u
    dt = core.dt
    assert np.allclose(out.positions, p + q * dt + u * dt * dt / 2, atol=1e-12)
    assert np.allclose(out.velocities, q + u * dt, atol=1e-12)
    assert np.allclose(out.delta_norm, np.linalg.norm(u - u_hat, axis=1))


def test_rgb_array_draws_every_agent() -> None:
    from safeswarm.env import parallel_env

    env = parallel_env(SWAP, render_mode="rgb_array", max_steps=5)
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (480, 480, 3) and img.dtype == np.uint8
    blue = np.all(img == [40, 90, 200], axis=-1)
    assert blue.sum() > 0


@pytest.mark.parametrize(
    ("kwargs", "names"),
    [
        ({"safety": "shielded"}, "safety"),
        ({"n_agents": 7}, "--agents"),
        ({"k": 0}, "k = 0"),
        ({"max_steps": 0}, "max_steps"),
        ({"dt": -1.0}, "--dt"),
    ],
)
def test_bad_arguments_are_refused_by_name(kwargs: dict, names: str) -> None:
    from safeswarm.env import parallel_env

    with pytest.raises(ValueError, match=names):
        parallel_env(STRESS, **kwargs)


def test_bad_arrays_are_refused_by_name() -> None:
    from safeswarm import EnvCore, FilterError

    core = EnvCore(str(SWAP))
    p, q = core.initial()
    with pytest.raises(ValueError, match="actions: shape"):
        core.step(p, q, np.zeros((3, 2)), 0.0)
    bad = p.copy()
    bad[2, 1] = math.nan
    with pytest.raises(FilterError, match=r"positions\[2, 1\] = NaN"):
        core.step(bad, q, np.zeros(p.shape), 0.0)
    with pytest.raises(ValueError, match="learned: agent 99"):
        EnvCore(str(SWAP), learned=[99])


@pytest.mark.parametrize(
    ("script", "args", "last"),
    [
        ("env_throughput.py", ["--steps", "5", "--repeats", "1", "--envs", "2"], "vector_env"),
        ("train_shield.py", ["--iterations", "2", "--envs", "2", "--steps", "10"], "collision agent-steps during training: guarded 0,"),
    ],
)
def test_the_learning_examples_run_as_their_usage_lines_say(script: str, args: list[str], last: str) -> None:
    import subprocess
    import sys

    from conftest import REPO

    cmd = [sys.executable, str(REPO / "python" / "examples" / script), *args]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-1].startswith(last), done.stdout
