"""Cold compile of ``numeric(robot)``'s object: one translation unit (the baseline) against the functions split
into parallel translation units (``build._groups``, one compiler process per core), #24 aim 2.

In one process: each robot's functions are generated once (CasADi SX → C), then compiled cold into empty cache
folders, baseline and split alternately, ``--rounds`` times each (min and median, ratio); the two objects are
loaded and compared at random states (every output of every function, bit for bit). The whole ``numeric(robot)``
cold in a fresh process (URDF read, SX derivation, C generation, compile) is printed beside it.

Run: ``python benchmarks/compile.py [--rounds 2]``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from tdcsym import Robot, build
from tdcsym.compiled import robot_functions

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from oracle import robots_dir  # noqa: E402  (example-robot-data's URDFs)

ROBOTS = {"ur5": ("ur_description/urdf/ur5_robot.urdf", None, "pose"),
          "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp", "position")}

COLD = """
import sys, time
t0 = time.perf_counter()
import tdcsym
robot = tdcsym.Robot.from_urdf(sys.argv[1], tip=sys.argv[2] or None)
tdcsym.numeric(robot, sys.argv[3])
print(f"{time.perf_counter() - t0:.2f}")
"""


FOLDERS: list[str] = []  # the cold caches, removed at the end


def cold_compile(functions: dict, jobs: int) -> tuple[float, Path]:
    """Seconds to compile ``functions`` cold with ``jobs`` translation units at most, and the object."""
    folder = tempfile.mkdtemp()
    FOLDERS.append(folder)
    os.environ["TDCSYM_CACHE_DIR"] = folder
    saved = build._jobs
    build._jobs = lambda: jobs
    try:
        t0 = time.perf_counter()
        so = build.compile_shared(lambda: functions, "bench", "k", build.compiler(), announce=False)
        return time.perf_counter() - t0, so
    finally:
        build._jobs = saved


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=2)
    a = ap.parse_args()
    home = os.environ.get("TDCSYM_CACHE_DIR")
    for label, (path, tip, task) in ROBOTS.items():
        robot = Robot.from_urdf(robots_dir() / path, tip=tip)
        functions = robot_functions(robot, task)
        size = sum(f.n_instructions() for f in functions.values())
        times: dict[int, list[float]] = {1: [], build._jobs(): []}
        objects = {}
        for _ in range(a.rounds):
            for jobs in times:
                t, so = cold_compile(functions, jobs)
                times[jobs].append(t)
                objects[jobs] = so
        # the same numbers from both objects
        rng = np.random.default_rng(0)
        worst = 0.0
        for name, f in functions.items():
            one, split = (ca.external(name, str(objects[j])) for j in times)
            for _ in range(5):
                args = [rng.uniform(-1, 1, f.size_in(i)) for i in range(f.n_in())]
                for x, y in zip(one.call(args), split.call(args)):
                    x, y = np.asarray(x), np.asarray(y)
                    worst = max(worst, float(np.nanmax(np.abs(x - y))) if x.size else 0.0)
        base, par = times[1], times[build._jobs()]
        print(f"{label} ({robot.n} joints, {task}; {len(functions)} functions, {size} operations):")
        print(f"  one translation unit   {min(base):6.2f} / {statistics.median(base):6.2f} s")
        print(f"  {build._jobs()} in parallel          {min(par):6.2f} / {statistics.median(par):6.2f} s   "
              f"ratio {min(par) / min(base):.2f} (min), {statistics.median(par) / statistics.median(base):.2f} "
              f"(median); largest output difference {worst:.1e}")
        with tempfile.TemporaryDirectory() as cold:
            out = subprocess.run([sys.executable, "-c", COLD, str(robots_dir() / path), tip or "", task],
                                 env={**os.environ, "TDCSYM_CACHE_DIR": cold}, capture_output=True, text=True,
                                 check=True)
            print(f"  numeric(robot) cold in a fresh process: {out.stdout.strip()} s")
    for folder in FOLDERS:
        shutil.rmtree(folder, ignore_errors=True)
    if home is not None:
        os.environ["TDCSYM_CACHE_DIR"] = home


if __name__ == "__main__":
    main()
