"""A UR5 (α*, k_T) map on the SIMD lanes against the 2-core scalar rate of ``simulate`` (#24, aim 4).

The same runs, interleaved rounds (min and median): ``simulate_lanes`` on one core (LANES runs in lockstep per
compiled call), the lanes in 2 worker processes (half the runs each, metrics only: what a sweep does),
``simulate_batch`` on 2 threads (the scalar loop, one run per core: the 2-core rate of ``simulate``) and
``simulate`` one run after the other. Every run's
results are compared between the lanes and the scalar loop (libmvec's vector sin/cos are not libm's to the
last bit, so they agree to rounding, amplified in chattering runs).

Run: ``python benchmarks/robot_sweep.py [--grid 8] [--seconds 2] [--rounds 5]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from tdcsym import Robot, SimConfig, simulate
from tdcsym.simulator import LANES, simulate_batch, simulate_lanes
from tdcsym.trajectory import Circle

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from oracle import robots_dir  # noqa: E402  (example-robot-data's URDFs)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grid", type=int, default=8, help="α* values × k_T values (grid²runs)")
    ap.add_argument("--seconds", type=float, default=2.0, help="each run's length (s)")
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    ur5 = Robot.from_urdf(robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf")
    scale = np.geomspace(0.3, 2.0, a.grid)
    configs = [SimConfig(robot=ur5, task="pose", controller="tdc", T=0.001, t_end=a.seconds,
                         trajectory=Circle(radius=0.1, period=4.0),
                         alpha=tuple(float(s) * x for x in (1.0, 1.0, 1.0, 0.01, 0.01, 0.01)), kT=float(k))
               for s in scale for k in np.geomspace(0.5, 2.0, a.grid)]
    # compile outside the timing, and check that the two paths give the same runs
    lanes, scalar = simulate_lanes(configs), simulate_batch(configs, threads=2)
    # libmvec's vector sin/cos differ from libm's in the last bits: the runs agree to rounding, not bit for bit
    rel = [abs(x.rms - y.rms) / y.rms if x.stable and y.stable else np.nan for x, y in zip(lanes, scalar)]
    k = int(np.nanargmax(rel))
    print(f"{len(configs)} UR5 pose-task runs of {a.seconds:g} s at T = 1 ms ({LANES} lanes); "
          f"{sum(r.stable for r in lanes)} of {len(lanes)} stable (the same runs: "
          f"{[x.stable for x in lanes] == [y.stable for y in scalar]}); lanes vs scalar rms: median relative "
          f"difference {np.nanmedian(rel):.1e}, largest {rel[k]:.1e} (that run's chatter {scalar[k].chatter:.3f}, "
          f"verdict {scalar[k].verdict})")
    pool = Pool(2)
    halves = [configs[0::2], configs[1::2]]
    pool.map(_lanes_metrics, halves)  # each worker loads the compiled lanes once, outside the timing
    runners = {"lanes, 1 core": lambda: simulate_lanes(configs),
               "lanes, 2 processes": lambda: pool.map(_lanes_metrics, halves),
               "scalar, 2 threads": lambda: simulate_batch(configs, threads=2),
               "simulate(), one by one": lambda: [simulate(c) for c in configs]}
    times: dict[str, list[float]] = {k: [] for k in runners}
    for _ in range(a.rounds):
        for name, f in runners.items():
            t0 = time.perf_counter()
            f()
            times[name].append(time.perf_counter() - t0)
    n = len(configs)
    for name, t in times.items():
        print(f"  {name:24s} {min(t):7.3f} / {statistics.median(t):7.3f} s  ({n / min(t):7.1f} runs/s at the min)")
    pool.close()
    for name in ("lanes, 1 core", "lanes, 2 processes"):
        print(f"  {name} / scalar (2 threads): {min(times['scalar, 2 threads']) / min(times[name]):.2f}x the rate "
              f"(min), {statistics.median(times['scalar, 2 threads']) / statistics.median(times[name]):.2f}x (median)")


def _lanes_metrics(configs: list) -> list:
    return simulate_lanes(configs, metrics_only=True)


if __name__ == "__main__":
    main()
