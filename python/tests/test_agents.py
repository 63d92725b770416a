"""Python agents in a run of the world (the agent contract): a mixed
Rust/Python lockstep run records exactly what an all-Rust run records, and
a Python agent that raises is a faulty agent (fallback, exit 4), not a hung
world. Every run is bounded and leaves no files."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import safeswarm
from safeswarm import _native, realtime
from conftest import REPO, scenario

EXAMPLE = REPO / "python" / "examples" / "agent.py"
RAISING = Path(__file__).resolve().parent / "agents" / "raising.py"
RUN_TIMEOUT_S = 300
PYTHON_AGENTS = (1, 6)


def launcher(tmp_path: Path, script: Path) -> Path:
    """An executable that runs `script` with this interpreter (the venv's)."""
    exe = tmp_path / f"{script.stem}-agent"
    exe.write_text(f'#!/bin/sh\nexec "{sys.executable}" "{script}" "$@"\n')
    exe.chmod(0o755)
    return exe


def explicit_swap(tmp_path: Path, programs: dict[int, Path], name: str) -> Path:
    """The swap scenario with its agents listed one by one (the circle's
    positions, bit for bit), agent i run by `programs[i]` when given."""
    sc = safeswarm.Scenario.load(scenario("swap.toml"))
    text = scenario("swap.toml").read_text()
    head = text[: text.index("[placement]")]
    tail = text[text.index("[[obstacles]]") :]
    entries = []
    for i, p in enumerate(sc.initial_positions):
        e = f"[[agents]]\np = [{float(p[0])!r}, {float(p[1])!r}]\nswap_with = {(i + 4) % 8}\n"
        if i in programs:
            e += f'agent_bin = "{programs[i]}"\n'
        entries.append(e)
    path = tmp_path / f"{name}.toml"
    path.write_text(head + "\n".join(entries) + "\n" + tail)
    return path


def world_run(world: Path, path: Path, run: str, tmp_path: Path, *extra: str) -> tuple[subprocess.CompletedProcess, dict]:
    summary = tmp_path / f"{run}.json"
    args = [world, "run", path, "--run-name", run, "--summary", summary, *extra]
    try:
        out = subprocess.run(args, capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        _native.leave(run)  # the killed world's files, once its agents have left
        raise
    assert _native.leftovers(run) == [], f"run {run} left files"
    return out, json.loads(summary.read_text())


def test_a_mixed_run_records_what_an_all_rust_run_records(world: Path, tmp_path: Path, run_name: str) -> None:
    python_agent = launcher(tmp_path, EXAMPLE)
    rust = explicit_swap(tmp_path, {}, "rust")
    mixed = explicit_swap(tmp_path, {i: python_agent for i in PYTHON_AGENTS}, "mixed")
    common = ("--duration", "2", "--mode", "lockstep")
    a, sa = world_run(world, rust, run_name[:60] + "-r", tmp_path, "--record", str(tmp_path / "rust.csv"), *common)
    b, sb = world_run(world, mixed, run_name[:60] + "-m", tmp_path, "--record", str(tmp_path / "mixed.csv"), "--monitor", *common)
    assert a.returncode == 0, a.stderr
    assert b.returncode == 0, b.stderr
    assert sa["verdict"] == "safe" and sb["verdict"] == "safe"
    assert sb["faults"] == [] and sb["ticks"] == 2001
    rust_csv, mixed_csv = (tmp_path / "rust.csv").read_text(), (tmp_path / "mixed.csv").read_text()
    assert len(rust_csv.splitlines()) > 2001 * 8
    assert mixed_csv == rust_csv
    monitor = json.loads((tmp_path / f"{run_name[:60]}-m.monitor.json").read_text())
    assert monitor["verdict"] == "safe"


def test_a_python_agent_that_raises_is_a_faulty_agent(world: Path, tmp_path: Path, run_name: str) -> None:
    raising = launcher(tmp_path, RAISING)
    path = explicit_swap(tmp_path, {3: raising}, "raising")
    out, summary = world_run(world, path, run_name, tmp_path, "--duration", "1.5")
    assert out.returncode == 4, out.stderr
    assert "RuntimeError: agent 3: a deliberate failure at tick 300" in out.stderr, out.stderr
    faults = summary["faults"]
    assert [(f["kind"], f["agents"]) for f in faults] == [("agent_dead", [3])], faults
    assert faults[0]["tick"] >= 300, faults
    assert summary["ticks"] == 1501, "the world ran to the end"
    assert summary["safety_violations"] == 0, "the others stay safe under the fallback"


def test_the_example_agent_refuses_to_start_without_credentials() -> None:
    out = subprocess.run(
        [sys.executable, EXAMPLE, "--run-name", "nobody", "--id", "0"],
        capture_output=True, text=True, timeout=30, stdin=subprocess.DEVNULL,
    )
    assert out.returncode == 2, out.stderr
    assert "no credentials" in out.stderr


def test_the_example_agent_rejects_a_bad_command_line() -> None:
    out = subprocess.run([sys.executable, EXAMPLE, "--id", "zero"], capture_output=True, text=True, timeout=30)
    assert out.returncode == 2
    assert "--id" in out.stderr


def test_the_example_agent_takes_the_real_time_flags_and_refuses_bad_ones() -> None:
    from safeswarm.agent import parse_args

    args = parse_args(["--run-name", "r", "--id", "0", "--rt", "--rt-cpus=1,3"])
    assert (args.rt, args.rt_cpus) == (True, [1, 3])
    assert parse_args(["--run-name", "r", "--id", "0", "--rt"]).rt_cpus == []
    for bad in (["--rt-cpus", "1"], ["--rt", "--rt-cpus", "one"], ["--rt", "--rt-cpus", "-1"]):
        out = subprocess.run(
            [sys.executable, EXAMPLE, "--run-name", "r", "--id", "0", *bad],
            capture_output=True, text=True, timeout=30, stdin=subprocess.DEVNULL,
        )
        assert out.returncode == 2, (bad, out.stderr)
        assert "--rt" in out.stderr, (bad, out.stderr)


def test_a_python_agent_runs_under_world_stress_rt(world: Path, tmp_path: Path, run_name: str) -> None:
    """`world stress --rt` starts every agent with `--rt --rt-cpus LIST`:
    the Python agent takes them (it exited 2 on them before) and holds the
    agents' SCHED_FIFO priority on the CPU it was given."""
    text = scenario("two-agents.toml").read_text()
    program = launcher(tmp_path, EXAMPLE)
    path = tmp_path / "py-rt.toml"
    path.write_text(text.replace("[[agents]]", f'[[agents]]\nagent_bin = "{program}"', 1))
    args = [world, "stress", path, "--rt", "--rate-hz", "200", "--duration", "0.5", "--floor-s", "0"]
    try:
        out = subprocess.run([*args, "--run-name", run_name, "--json"], capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        _native.leave(run_name)
        raise
    assert _native.leftovers(run_name) == [], f"run {run_name} left files"
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["safety_held"] is True, report
    py, rust = report["rt"]["agents"][0], report["rt"]["agents"][1]
    assert len(py["cpus"]) == 1, py
    # Ranked as the world's own agent, below the bridge and the world.
    assert (py["policy"], py["priority"]) == (rust["policy"], rust["priority"]), report["rt"]
    if os.geteuid() == 0:
        assert (py["policy"], py["priority"]) == ("SCHED_FIFO", realtime.AGENT_PRIORITY), py
        assert py["locked_kib"] > 0, py
    else:
        assert "agent 0: warning: real time: SCHED_FIFO" in out.stderr, out.stderr
