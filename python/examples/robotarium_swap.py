#!/usr/bin/env python3
"""The swap experiment the way a Robotarium user writes it: numpy arrays,
a nominal controller, a safety filter each tick — with safeswarm as the
filter (the paper's closed form, computed by the Rust control crate).

    python python/examples/robotarium_swap.py                 # 8 robots
    python python/examples/robotarium_swap.py --sizes 8,32,100 --qp
    python python/examples/robotarium_swap.py --sizes 8,32,100 --qp --k1 0.0004 --k2 0.04

N robots start at rest on a circle (spacing as in scenarios/swap.toml:
radius 1.6 m for 8) and swap with their antipodes under the swap's nominal
control (43), û = −k1 (p − p*) − k2 q, as double integrators (41)
integrated by explicit Euler. The gains default to the paper's (k1 = k2 =
1); a large ring needs the slow ones of scenarios/stress.toml
(``--k1 0.0004 --k2 0.04``): with the paper's, 32 or more robots reach the
centre at several m/s and the swarm leaves the safe set (the
minimum distance printed shows it). It prints, per N, the median and 99th
percentile time of one tick of the filter called from Python (every
agent's u at once) and the minimum distance between robots (must stay
above r = 0.3 m).

``--qp`` also times, on the same states, a QP barrier certificate in the
Robotarium's single-integrator formulation: minimise ‖u − û‖² subject to
one constraint per pair, −2 (p_i − p_j)ᵀ(u_i − u_j) ≤ γ h_ij³ with
h_ij = ‖p_i − p_j‖² − r², γ = 100, solved by cvxopt (the Robotarium's own
solver). It is this script's re-implementation of that formulation for
timing, not the Robotarium's code, and it is a single-integrator filter
(velocity commands), not the same controller. When the Robotarium
simulator (``rps``) is importable, its own
``create_single_integrator_barrier_certificate`` is timed as well.
"""

import argparse
import time

import numpy as np

import safeswarm

SPACING = 2 * 1.6 * np.sin(np.pi / 8)  # m, neighbour distance on the swap's circle


def circle(n: int) -> np.ndarray:
    """n positions at rest on a circle with the swap's spacing (radius ≥ 1.6 m),
    each angle moved by up to ±1° (seeded): an exactly symmetric swap meets
    in a symmetric standstill at the centre, which no filter breaks."""
    radius = max(1.6, SPACING / (2 * np.sin(np.pi / n)))
    angle = 2 * np.pi * np.arange(n) / n + np.radians(np.random.default_rng(n).uniform(-1.0, 1.0, n))
    return radius * np.column_stack([np.cos(angle), np.sin(angle)])


def min_distance(p: np.ndarray) -> float:
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
    return float(np.min(d[np.triu_indices(len(p), 1)]))


def swap(n: int, gains: tuple[float, float], duration: float, dt: float, qp_every: int, qp, mode: str) -> dict:
    """Runs the swap of n robots; returns the filter's tick times [µs] and the QP's."""
    k1, k2 = gains
    p = circle(n)
    goal = -p.copy()
    v = np.zeros_like(p)
    swarm = safeswarm.Swarm(n, 2, r=0.3, r0=1.0, sensing_range=2.0, gamma=0.1, kappa=8.0, mode=mode, dt=dt)
    ticks, closest = int(round(duration / dt)), min_distance(p)
    times, qp_times, qp_failed = [], [], 0
    for k in range(ticks):
        u_hat = -(p - goal) * k1 - v * k2
        start = time.perf_counter_ns()
        u = swarm.filter(p, v, u_hat).u
        times.append((time.perf_counter_ns() - start) / 1e3)
        if qp is not None and k % qp_every == 0:
            start = time.perf_counter_ns()
            solved = qp(u_hat, p)
            qp_times.append((time.perf_counter_ns() - start) / 1e3)
            qp_failed += solved is None
        v = v + u * dt
        p = p + v * dt
        closest = min(closest, min_distance(p))
    return {"times": np.array(times), "qp": np.array(qp_times), "qp_failed": qp_failed, "min_d": closest, "goal_error": float(np.max(np.linalg.norm(p - goal, axis=1)))}


def qp_certificate(gamma: float = 100.0, safety: float = 0.3):
    """The Robotarium's single-integrator barrier QP (see the module docstring), with cvxopt."""
    from cvxopt import matrix, solvers, sparse

    solvers.options["show_progress"] = False

    def solve(u_hat: np.ndarray, p: np.ndarray) -> np.ndarray | None:
        """The filtered velocities, or None when cvxopt fails on this state."""
        n = len(p)
        i, j = np.triu_indices(n, 1)
        e = p[i] - p[j]
        a = np.zeros((len(i), 2 * n))
        rows = np.arange(len(i))
        for k in range(2):
            a[rows, 2 * i + k] = -2 * e[:, k]
            a[rows, 2 * j + k] = 2 * e[:, k]
        b = gamma * (np.sum(e * e, axis=1) - safety**2) ** 3
        h = sparse(matrix(2 * np.identity(2 * n)))
        try:
            x = solvers.qp(h, matrix(-2 * u_hat.reshape(-1)), matrix(a), matrix(b))["x"]
        except (ArithmeticError, ValueError):
            # cvxopt's interior point breaks down (a singular KKT system) on
            # badly scaled inputs: with the paper's gains at N >= 32 the
            # robots reach several m/s, û is ~1e5 and the far pairs' h³ ~1e8.
            return None
        return np.reshape(np.array(x), (n, 2))

    return solve


def rps_certificate():
    """The Robotarium simulator's own certificate, if `rps` is importable."""
    try:
        from rps.utilities.barrier_certificates import create_single_integrator_barrier_certificate
    except ImportError:
        return None
    cert = create_single_integrator_barrier_certificate()
    return lambda u_hat, p: cert(u_hat.T.copy(), p.T.copy())


def stats(t: np.ndarray) -> str:
    return f"median {np.median(t):9.1f} µs  p99 {np.percentile(t, 99):9.1f} µs"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="8", help="comma-separated robot counts N (default 8)")
    ap.add_argument("--duration", type=float, default=15.0, help="simulated time [s] (default 15)")
    ap.add_argument("--dt", type=float, default=0.001, help="tick [s] (default 0.001, the swap scenario's)")
    ap.add_argument("--k1", type=float, default=1.0, help="k1 of (43) [1/s²] (default 1, the paper's)")
    ap.add_argument("--k2", type=float, default=1.0, help="k2 of (43) [1/s] (default 1, the paper's)")
    ap.add_argument(
        "--mode",
        default="paper",
        choices=["paper", "sampled", "guarded"],
        help="safeswarm's safety mode (default paper, the paper's δ, which the README's timing table measured;"
        " guarded is safe for any controller, docs/design.md §21)",
    )
    ap.add_argument("--qp", action="store_true", help="also time the QP barrier certificate (needs cvxopt)")
    ap.add_argument("--qp-ticks", type=int, default=20, help="ticks at which the QP is timed per N (default 20)")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    ticks = int(round(args.duration / args.dt))
    rps = rps_certificate()
    print("rps (Robotarium simulator):", "importable, its certificate is timed too" if rps else "not importable")
    for n in sizes:
        qp = qp_certificate() if args.qp else None
        r = swap(n, (args.k1, args.k2), args.duration, args.dt, max(1, ticks // args.qp_ticks), qp, args.mode)
        print(f"N = {n:4d}  safeswarm filter (from Python, all agents): {stats(r['times'])}  "
              f"min distance {r['min_d']:.4f} m (r = 0.3)  final goal error {r['goal_error']:.3f} m")
        if qp is not None:
            failed = f", cvxopt failed at {r['qp_failed']} of them" if r["qp_failed"] else ""
            print(f"N = {n:4d}  QP barrier certificate (Robotarium formulation, cvxopt): {stats(r['qp'])}  ({len(r['qp'])} ticks{failed})")
        if rps is not None:
            p, u = circle(n), -circle(n)
            t = []
            for _ in range(args.qp_ticks):
                start = time.perf_counter_ns()
                rps(u, p)
                t.append((time.perf_counter_ns() - start) / 1e3)
            print(f"N = {n:4d}  rps create_single_integrator_barrier_certificate: {stats(np.array(t))}")


if __name__ == "__main__":
    main()
