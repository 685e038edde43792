"""How the cold compile grows with the joint count, on DH chains of n joints (#24, aim 2).

1. ``numeric(robot)``'s gcc alone: one translation unit (the baseline) against the parallel units of
   ``build._groups``, in one process. Each chain's functions are generated once (SX → C is not timed), then compiled
   cold into empty cache folders with each setting in turn.
2. ``--user``: what a user meets, each chain in a fresh process with an empty cache: ``numeric(robot)`` whole (the
   SX graph, C, gcc), then the first ``simulate()`` (the loop's object and the path check's), with the compilers'
   peak memory (the largest resident set among the child processes).

The growth exponent is the least-squares slope of log(seconds) against log(n) over the chains with n ≥ 6.
Run: ``python benchmarks/growth.py [--joints 6 9 12 16] [--user]`` (one round; the largest take minutes).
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


_USER = r"""
import json, resource, sys, time
sys.path.insert(0, sys.argv[2])
from dataclasses import replace
import tdcsym
from growth import chain
from tdcsym.trajectory import Circle
robot = chain(int(sys.argv[1]))
robot = replace(robot, joints=tuple(replace(j, effort=200.0) for j in robot.joints))
t0 = time.perf_counter()
tdcsym.numeric(robot)
t1 = time.perf_counter()
res = tdcsym.simulate(tdcsym.SimConfig(robot=robot, T=0.001, alpha=0.5, trajectory=Circle(radius=0.02, period=2.0),
                                       t_end=0.5))
t2 = time.perf_counter()
print(json.dumps({"numeric": t1 - t0, "simulate": t2 - t1, "verdict": res.verdict,
                  "peak_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}))
"""


def user(n: int) -> dict:
    """``numeric`` and the first ``simulate`` of chain(n) in a fresh process with an empty cache."""
    import json
    import subprocess
    import sys

    with tempfile.TemporaryDirectory() as folder:
        out = subprocess.run([sys.executable, "-c", _USER, str(n), os.path.dirname(os.path.abspath(__file__))],
                             capture_output=True, text=True, check=True, env={**os.environ, "TDCSYM_CACHE_DIR": folder})
    return json.loads(out.stdout.splitlines()[-1])


def slope(ns: list[int], ts: list[float]) -> float:
    keep = [(math.log(n), math.log(t)) for n, t in zip(ns, ts) if n >= 6]
    x, y = np.array(keep).T
    return float(np.polyfit(x, y, 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--joints", type=int, nargs="+", default=[6, 9, 12, 16])
    ap.add_argument("--user", action="store_true", help="the user's path instead: numeric + first simulate, cold")
    a = ap.parse_args()
    if a.user:
        rows = []
        print(f"{'n':>3} {'numeric cold (s)':>17} {'first simulate (s)':>19} {'compiler peak (MB)':>19}  verdict")
        for n in a.joints:
            r = user(n)
            rows.append(r)
            print(f"{n:3d} {r['numeric']:17.1f} {r['simulate']:19.1f} {r['peak_mb']:19.0f}  {r['verdict']}", flush=True)
        if sum(n >= 6 for n in a.joints) >= 2:
            print(f"growth over {min(n for n in a.joints if n >= 6)} ≤ n ≤ {max(a.joints)}: numeric "
                  f"n^{slope(a.joints, [r['numeric'] for r in rows]):.2f}, first simulate "
                  f"n^{slope(a.joints, [r['simulate'] for r in rows]):.2f}")
        return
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
