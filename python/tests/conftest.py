"""Shared fixtures: the repository, the `world` binary, unique run names."""

import json
import os
import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def target_dir() -> Path:
    """Cargo's target folder, as cargo itself places it: $CARGO_TARGET_DIR,
    else `cargo metadata`'s (which also reads .cargo/config.toml's
    build.target-dir), else the repository's target/."""
    if os.environ.get("CARGO_TARGET_DIR"):
        return Path(os.environ["CARGO_TARGET_DIR"])
    try:
        out = subprocess.run(
            ["cargo", "metadata", "--format-version", "1", "--no-deps", "--offline"],
            cwd=REPO, capture_output=True, text=True, timeout=60, check=True,
        ).stdout
        return Path(json.loads(out)["target_directory"])
    except (OSError, subprocess.SubprocessError, ValueError, KeyError):
        return REPO / "target"


def world_binary() -> Path:
    """The `world` binary: $SAFESWARM_WORLD, else the release folder of cargo's target folder."""
    if os.environ.get("SAFESWARM_WORLD"):
        return Path(os.environ["SAFESWARM_WORLD"])
    return target_dir() / "release" / "world"


@pytest.fixture(scope="session")
def world() -> Path:
    path = world_binary()
    if not os.access(path, os.X_OK):
        pytest.fail(f"{path}: no world binary (run `cargo build --release --bin world` in the repository first, or set SAFESWARM_WORLD to its path)")
    return path


@pytest.fixture
def run_name(request: pytest.FixtureRequest) -> str:
    """A run name no other test or test process uses (at most 64 characters)."""
    test = re.sub(r"[^A-Za-z0-9_-]", "_", request.node.name)
    return f"py{os.getpid()}-{test}"[:64]


def scenario(name: str) -> Path:
    """A scenario of the repository."""
    return REPO / "scenarios" / name
