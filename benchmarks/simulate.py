"""One 10 s TDC run at T = 0.001 s (10⁵ RK4 steps): tdcsym's compiled loop against Python loops.

Baselines, in the same process, with the same controller (27), RK4 and zero-order hold:
(a) a Python loop over ``sympy.lambdify``'d dynamics; (b) a Python loop with Pinocchio's ``aba`` as
the plant. The baselines run the first ``--baseline-seconds`` (default 2 s) of the circle and are
scaled to 10 s (they are linear in the run length); the printed ratios say so.
Run: ``python benchmarks/simulate.py``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import sympy as sp

import tdcsym
from tdcsym.simulator import trajectory

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))


def python_loop(cfg: tdcsym.SimConfig, seconds: float, plant) -> tuple[float, np.ndarray]:
    """The same closed loop in plain Python; ``plant(q, qd, tau)`` returns q̈."""
    arm = tdcsym.numeric(cfg.params)
    n = round(seconds / cfg.T)
    t = np.arange(n) * cfg.T
    Xd, Xd_d, Xd_dd = trajectory(cfg, t)
    q, qd = np.array(cfg.params.q0), np.zeros(3)
    F_prev, Xdot_prev = np.zeros(3), np.zeros(3)
    h, sub = cfg.plant_dt, cfg.substeps
    X_log = np.zeros((n, 3))
    t0 = time.perf_counter()
    for k in range(n):
        J = arm.J(q)
        X, Xdot = arm.fk(q), J @ qd
        e, e_d = Xd[k] - X, Xd_d[k] - Xdot
        F = cfg.alpha * (Xd_dd[k] + cfg.Kd * e_d + cfg.Kp * e) + F_prev - cfg.alpha * (Xdot - Xdot_prev) / cfg.T
        tau = np.clip(cfg.kT * J.T @ F, -50, 50)
        F_prev, Xdot_prev, X_log[k] = F, Xdot, X
        for _ in range(sub):
            k1q, k1v = qd, plant(q, qd, tau)
            k2q, k2v = qd + h / 2 * k1v, plant(q + h / 2 * k1q, qd + h / 2 * k1v, tau)
            k3q, k3v = qd + h / 2 * k2v, plant(q + h / 2 * k2q, qd + h / 2 * k2v, tau)
            k4q, k4v = qd + h * k3v, plant(q + h * k3q, qd + h * k3v, tau)
            q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            qd = qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return time.perf_counter() - t0, X_log


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline-seconds", type=float, default=2.0)
    a = ap.parse_args()
    cfg = tdcsym.SimConfig(controller="tdc", T=0.001, alpha=1.1, kT=1.0, period=10.0)
    tdcsym.simulate(cfg)  # compile (cached) outside the timing
    runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        res = tdcsym.simulate(cfg)
        runs.append(time.perf_counter() - t0)
    ours = min(runs)
    steps = cfg.samples * cfg.substeps
    print(f"tdcsym.simulate: 10 s at T = 0.001 s: {ours * 1e3:.1f} ms ({ours / steps * 1e6:.2f} µs per RK4 step)")

    sym = tdcsym.derive(cfg.params)
    args = [*sym.q, *sym.qd]
    fD = sp.lambdify(args, sym.D, modules="numpy", cse=True)
    fh = sp.lambdify(args, sym.C + sym.G + sym.friction, modules="numpy", cse=True)

    def lamb_plant(q, qd, tau):
        return np.linalg.solve(np.asarray(fD(*q, *qd), dtype=float), tau - np.asarray(fh(*q, *qd), float).ravel())

    scale = cfg.duration / a.baseline_seconds
    t_lamb, X_lamb = python_loop(cfg, a.baseline_seconds, lamb_plant)
    n = len(X_lamb)
    agree = np.abs(X_lamb - res.X[:n]).max()
    print(f"(a) Python loop + lambdify: {t_lamb * scale:.1f} s for 10 s (ran {a.baseline_seconds:g} s × {scale:g}); "
          f"ratio {t_lamb * scale / ours:.0f}x; max |X − X_tdcsym| = {agree:.1e} m")
    try:
        import pinocchio as pin
        from oracle import pinocchio_arm

        model, data, _ = pinocchio_arm(cfg.params)

        def pin_plant(q, qd, tau):
            fric = cfg.params.coulomb * np.sign(qd) + cfg.params.viscous * qd
            return pin.aba(model, data, q, qd, tau - fric)

        t_pin, X_pin = python_loop(cfg, a.baseline_seconds, pin_plant)
        print(f"(b) Python loop + Pinocchio aba: {t_pin * scale:.1f} s for 10 s; ratio {t_pin * scale / ours:.0f}x; "
              f"max |X − X_tdcsym| = {np.abs(X_pin - res.X[:n]).max():.1e} m")
    except ImportError:
        print("(b) pinocchio not installed")


if __name__ == "__main__":
    main()
