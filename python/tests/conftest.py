"""Shared fixtures: the repository, the `world` binary, unique run names."""

import os
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def world_binary() -> Path:
    """The `world` binary: $SAFESWARM_WORLD, else cargo's release folder."""
    if os.environ.get("SAFESWARM_WORLD"):
        return Path(os.environ["SAFESWARM_WORLD"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "release" / "world"


@pytest.fixture(scope="session")
def world() -> Path:
    path = world_binary()
    if not os.access(path, os.X_OK):
        pytest.fail(f"{path}: no world binary (run `cargo build --release` first, or set SAFESWARM_WORLD)")
    return path


@pytest.fixture
def run_name(request: pytest.FixtureRequest) -> str:
    """A run name no other test or test process uses (at most 64 characters)."""
    test = re.sub(r"[^A-Za-z0-9_-]", "_", request.node.name)
    return f"py{os.getpid()}-{test}"[:64]


def scenario(name: str) -> Path:
    """A scenario of the repository."""
    return REPO / "scenarios" / name
