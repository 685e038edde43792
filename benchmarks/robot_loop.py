"""A robot's 10 s run, simulate() against the same loop hand-written in C++ on Pinocchio (#24, aim 3).

``benchmarks/c/pinocchio_loop.cpp`` is tests/oracle.py's ``pinocchio_tdc_loop`` (the loop the tests hold
simulate() to) written in C++ on Pinocchio's headers, -O3 -march=native: frame Jacobian, CRBA and LDLᵀ for the
null space and the bound (41), Eigen's closed-form 3×3 eigenvalues, the manipulability, the halt checks, RK4 of
``aba``. Each case (UR5 position and pose task, Panda position task; TDC, T = 1 ms, a 0.1 m circle) runs in
interleaved rounds: simulate() end to end (Python included) and one C++ run (its own clock: the loop only). Ratios
of the minima and of the medians; q and τ of the two compared sample by sample.

Run: ``python benchmarks/robot_loop.py [--rounds 7] [--seconds 10]`` (about three minutes of g++ first).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import tdcsym
from tdcsym.simulator import trajectory
from tdcsym.trajectory import Circle

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
from forward_dynamics import build_pinocchio, model_text  # noqa: E402
from oracle import robots_dir  # noqa: E402


def run_text(cfg: tdcsym.SimConfig) -> str:
    """``cfg`` in the format ``pinocchio_loop.cpp`` reads."""
    robot = cfg.robot
    n, m = robot.n, 6 if cfg.task == "pose" else 3
    t = np.arange(cfg.samples) * cfg.T
    refs = np.hstack(trajectory(cfg, t))
    head = f"{n} {m} {cfg.samples} {cfg.substeps} " + " ".join(
        repr(float(x)) for x in (cfg.T, cfg.plant_dt, cfg.Kp, cfg.Kd, cfg.K_null, cfg.k_q))
    rows = [cfg.alpha_vector, cfg.kT_vector, cfg.tau_max_vector, [j.coulomb for j in robot.joints],
            [j.viscous for j in robot.joints], robot.q0, np.ravel(robot.tool_rotation), robot.tool_translation,
            *refs]
    return "\n".join([head, *(" ".join(repr(float(x)) for x in row) for row in rows)]) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--exe", type=Path, help="a pinocchio_loop built before (skips the three minutes of g++)")
    a = ap.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="tdcsym_loop_"))
    exe = a.exe or build_pinocchio(HERE / "c" / "pinocchio_loop.cpp", folder / "pinocchio_loop")
    erd = robots_dir()
    ur5 = tdcsym.Robot.from_urdf(erd / "ur_description/urdf/ur5_robot.urdf")
    panda = tdcsym.Robot.from_urdf(erd / "panda_description/urdf/panda.urdf", tip="panda_hand_tcp")
    cases = (("UR5, position task", ur5, "position", 2.0), ("UR5, pose task", ur5, "pose", (1.0,) * 3 + (0.01,) * 3),
             ("Panda, position task", panda, "position", 0.5))
    print(f"a {a.seconds:g} s TDC run at T = 1 ms, {a.rounds} interleaved rounds, min / median:")
    for label, robot, task, alpha in cases:
        cfg = tdcsym.SimConfig(robot=robot, task=task, controller="tdc", T=0.001, alpha=alpha,
                               trajectory=Circle(radius=0.1, period=10.0), t_end=a.seconds)
        model, run, out = folder / "model.txt", folder / "run.txt", folder / "out.txt"
        model.write_text(model_text(robot))
        run.write_text(run_text(cfg))
        res = tdcsym.simulate(cfg)
        ours, theirs = [], []
        for _ in range(a.rounds):
            t0 = time.perf_counter()
            res = tdcsym.simulate(cfg)
            ours.append(time.perf_counter() - t0)
            line = subprocess.run([str(exe), str(model), str(run), "1", str(out)], capture_output=True, text=True,
                                  check=True).stdout.split()
            theirs.append(float(line[0]) / 1e3)
        ref = np.loadtxt(out)
        n = robot.n
        dq = np.abs(res.q - ref[:, :n]).max()
        dtau = np.abs(res.tau - ref[:, n:]).max() / np.abs(ref[:, n:]).max()
        print(f"  {label:22s} simulate() {min(ours) * 1e3:6.1f} / {statistics.median(ours) * 1e3:6.1f} ms, "
              f"C++ Pinocchio loop {min(theirs) * 1e3:6.1f} / {statistics.median(theirs) * 1e3:6.1f} ms: "
              f"{min(ours) / min(theirs):.2f}× / {statistics.median(ours) / statistics.median(theirs):.2f}×; "
              f"{res.verdict}; max |Δq| {dq:.1e} rad, max |Δτ| {dtau:.1e} (relative)", flush=True)


if __name__ == "__main__":
    main()
