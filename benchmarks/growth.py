"""How the cold compile of ``numeric(robot)`` grows with the joint count: DH chains of n joints, one translation
unit (the baseline) against the parallel units of ``build._groups``, in one process (#24, aim 2).

Each chain's functions are generated once (SX → C is not timed), then compiled cold into empty cache folders with
each setting in turn; the growth exponent is the least-squares slope of log(seconds) against log(n) over the
chains with n ≥ 6. Run: ``python benchmarks/growth.py [--joints 6 9 12 16]`` (one round; the largest take minutes).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import tempfile
import time

import numpy as np

from tdcsym import DHLink, Robot, build
from tdcsym.compiled import robot_functions


def chain(n: int) -> Robot:
    """A DH chain of n revolute joints, alternating twists, each link 0.2 m with a rod's inertia."""
    rows = [DHLink(a=0.2, d=0.05 * (i % 2), alpha=(math.pi / 2) * (1 if i % 2 else -1), mass=1.0,
                   com=(-0.1, 0.0, 0.0), inertia=np.diag([0.001, 0.004, 0.004])) for i in range(n)]
    return Robot.from_dh(rows, name=f"chain{n}")


def cold(functions: dict, jobs: int) -> float:
    folder = tempfile.mkdtemp()
    saved_dir, saved_jobs = os.environ.get("TDCSYM_CACHE_DIR"), build._jobs
    os.environ["TDCSYM_CACHE_DIR"] = folder
    build._jobs = lambda: jobs
    try:
        t0 = time.perf_counter()
        build.compile_shared(lambda: functions, "growth", "k", build.compiler(), announce=False)
        return time.perf_counter() - t0
    finally:
        build._jobs = saved_jobs
        if saved_dir is None:
            os.environ.pop("TDCSYM_CACHE_DIR", None)
        else:
            os.environ["TDCSYM_CACHE_DIR"] = saved_dir
        shutil.rmtree(folder, ignore_errors=True)


def slope(ns: list[int], ts: list[float]) -> float:
    keep = [(math.log(n), math.log(t)) for n, t in zip(ns, ts) if n >= 6]
    x, y = np.array(keep).T
    return float(np.polyfit(x, y, 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--joints", type=int, nargs="+", default=[6, 9, 12, 16])
    a = ap.parse_args()
    jobs = build._jobs()
    one, par = [], []
    print(f"{'n':>3} {'operations':>10} {'one unit (s)':>13} {f'{jobs} units (s)':>12} {'ratio':>6}")
    for n in a.joints:
        functions = robot_functions(chain(n), "position")
        ops = sum(f.n_instructions() for f in functions.values())
        t1, t2 = cold(functions, 1), cold(functions, jobs)
        one.append(t1)
        par.append(t2)
        print(f"{n:3d} {ops:10d} {t1:13.2f} {t2:12.2f} {t2 / t1:6.2f}", flush=True)
    if sum(n >= 6 for n in a.joints) >= 2:
        print(f"growth exponent over {min(n for n in a.joints if n >= 6)} ≤ n ≤ {max(a.joints)}: one unit "
              f"n^{slope(a.joints, one):.2f}, {jobs} units n^{slope(a.joints, par):.2f}")


if __name__ == "__main__":
    main()
