"""The Python examples run as their own usage lines print them (shortened in
simulated time only): the Robotarium comparison with its QP, at the sizes
where the paper's gains drive the robots to ~1e5 m/s² commands and cvxopt's
interior point breaks down (it must report that, not crash)."""

import importlib.util
import os
import subprocess
import sys

import pytest

from conftest import REPO

ROBOTARIUM = REPO / "python" / "examples" / "robotarium_swap.py"
RUN_TIMEOUT_S = 300


def needs(module: str) -> None:
    """Skips without `module`, or fails under CI (SAFESWARM_CI=1), where the
    `[examples]` extra is installed."""
    if importlib.util.find_spec(module) is None:
        message = f"{module} is not installed (pip install './python[examples]')"
        if os.environ.get("SAFESWARM_CI") == "1":
            pytest.fail(message)
        pytest.skip(message)


@pytest.mark.parametrize("gains", [[], ["--k1", "0.0004", "--k2", "0.04"]], ids=["paper-gains", "slow-gains"])
def test_robotarium_usage_lines_run_with_the_qp(gains: list[str]) -> None:
    needs("cvxopt")
    cmd = [sys.executable, str(ROBOTARIUM), "--sizes", "8,32", "--qp", "--duration", "3", *gains]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=RUN_TIMEOUT_S, check=False)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    for n in (8, 32):
        assert any(line.startswith(f"N = {n:4d}  QP barrier certificate") for line in lines), done.stdout
        assert any(line.startswith(f"N = {n:4d}  safeswarm filter") for line in lines), done.stdout
