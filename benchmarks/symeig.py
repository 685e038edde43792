"""The bound (41)'s 6 × 6 eigenvalues: ``symeig.eigvalsh`` (C Jacobi, four matrices per pass) against numpy's
batched ``eigvalsh`` (LAPACK), on the three stacks a UR5 pose-task run asks for per sample, in interleaved rounds
(min and median, ratios), and the largest difference between the two.

Run: ``python benchmarks/symeig.py [--rounds 9] [--seconds 10]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from tdcsym import Robot, SimConfig, numeric, simulate
from tdcsym.control import NUMPY, recursion_matrix
from tdcsym.symeig import eigvalsh
from tdcsym.trajectory import Circle

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from oracle import robots_dir  # noqa: E402  (example-robot-data's URDFs)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--seconds", type=float, default=10.0)
    a = ap.parse_args()
    ur5 = Robot.from_urdf(robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf")
    alpha = (1.0, 1.0, 1.0, 0.01, 0.01, 0.01)
    cfg = SimConfig(robot=ur5, task="pose", controller="tdc", T=0.001, t_end=a.seconds,
                    trajectory=Circle(radius=0.1, period=4.0), alpha=alpha)
    res = simulate(cfg)
    # the run's J D⁻¹ Jᵀ and J D⁻¹ K_T Jᵀ, as the loop's outputs hold them
    num = numeric(ur5, "pose")
    J = num.J(res.q)
    M = J @ np.linalg.solve(num.dynamics(res.q, res.qd)[0], J.transpose(0, 2, 1))
    M = (M + M.transpose(0, 2, 1)) / 2
    B = cfg.kT_vector[0] * M
    A = recursion_matrix(B, np.diag(alpha), 6, NUMPY)
    root = np.sqrt(np.array(alpha))
    stacks = {"J D⁻¹ Jᵀ": M, "AᵀA": A.transpose(0, 2, 1) @ A, "D̄*½ B D̄*½": root[:, None] * B * root[None, :]}
    times: dict[str, list[float]] = {"symeig": [], "numpy": []}
    for _ in range(a.rounds):
        for name, f in (("symeig", eigvalsh), ("numpy", np.linalg.eigvalsh)):
            t0 = time.perf_counter()
            for S in stacks.values():
                f(S)
            times[name].append(time.perf_counter() - t0)
    n = sum(len(S) for S in stacks.values())
    print(f"{n} symmetric 6 × 6 matrices from a {a.seconds:g} s UR5 pose run (three per sample), "
          f"{a.rounds} interleaved rounds:")
    for name, t in times.items():
        print(f"  {name:7s} {1e3 * min(t):7.1f} / {1e3 * statistics.median(t):7.1f} ms  "
              f"({1e6 * min(t) / n:.2f} µs per matrix at the min)")
    print(f"  symeig / numpy: {min(times['symeig']) / min(times['numpy']):.2f}× (min), "
          f"{statistics.median(times['symeig']) / statistics.median(times['numpy']):.2f}× (median)")
    for name, S in stacks.items():
        err = np.abs(eigvalsh(S) - np.linalg.eigvalsh(S)).max() / np.abs(np.linalg.eigvalsh(S)).max()
        print(f"  {name}: largest difference {err:.1e} of the largest eigenvalue")


if __name__ == "__main__":
    main()
