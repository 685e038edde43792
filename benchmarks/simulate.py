"""One 10 s TDC run at T = 0.001 s (10⁵ RK4 steps): tdcsym.simulate against plain-C floors and Python loops.

1. ``simulate(cfg)`` end to end (Python included) against the same closed loop written by hand in plain C,
   ``benchmarks/c/arm_floor.c`` (the dynamics and the bound's closed form derived from the arm's geometry: nothing
   generated), built here with the same compiler flags and called in this process: interleaved rounds, min and
   median, the ratio ours / floor, the floor's agreement with simulate() (X, τ, ‖A‖₂, ρ(A), λ_min(D*), det J) and
   the bound's cost per sample, ours and the floor's (the run with the bound minus the run without it).
2. First-call costs in fresh processes with a warm disk cache: a new T, a new duration, a new
   controller; and with an empty cache (compile).
3. Linearity: a 100 s run against the 10 s run.
4. Python loops with the same controller, RK4 and hold: (a) ``sympy.lambdify``'d dynamics, (b) Pinocchio's
   ``aba`` as the plant; they run the first ``--baseline-seconds`` (default 2 s) and are scaled to 10 s
   (they are linear in the run length; the printout says so).
5. Any robot (UR5 pose task, Panda position task): simulate() against the Python + Pinocchio-aba loop.

Run: ``python benchmarks/simulate.py [--rounds 7]``.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sympy as sp

import tdcsym
from tdcsym.build import compile_flags, compiler
from tdcsym.simulator import trajectory
from tdcsym.simulator.inputs import _inputs

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))


_DP = ctypes.POINTER(ctypes.c_double)
_GAINS = [ctypes.c_long, ctypes.c_long] + [ctypes.c_double] * 7  # n, n_sub, h, T, α*, k_T, K_P, K_D, τ_max


def _floor_library(source: Path, folder: Path, name: str) -> ctypes.CDLL:
    so = folder / f"{name}.so"
    subprocess.run([compiler(), *compile_flags(compiler()), str(source), "-o", str(so), "-lm"], check=True)
    return ctypes.CDLL(str(so))


def _gains(cfg: tdcsym.SimConfig) -> tuple:
    return (cfg.samples, cfg.substeps, cfg.plant_dt, cfg.T, cfg.alpha, float(cfg.kT), cfg.Kp, cfg.Kd,
            cfg.params.tau_max)


def build_hand_floor(params: tdcsym.ArmParameters, folder: Path):
    """The hand-written floor (``arm_floor.c``, slender rods): ``run(cfg, refs, out, bound=True)`` → out (samples,
    20); ``bound=False`` leaves the bound out (to measure its cost)."""
    assert params.mass_model == "rod", "the hand-written floor is the rods' dynamics"
    f = _floor_library(HERE / "c" / "arm_floor.c", folder, "hand_floor").floor_run
    f.argtypes, f.restype = [_DP, _DP, _DP, *_GAINS, ctypes.c_int, _DP], ctypes.c_long
    arm = np.array([params.masses[1], params.masses[2], *params.lengths, params.gravity, params.viscous,
                    params.coulomb])

    def run(cfg: tdcsym.SimConfig, refs: np.ndarray, out: np.ndarray, bound: bool = True) -> np.ndarray:
        q0 = np.asarray(cfg.params.q0, dtype=float)
        f(arm.ctypes.data_as(_DP), q0.ctypes.data_as(_DP), refs.ctypes.data_as(_DP), *_gains(cfg), int(bound),
          out.ctypes.data_as(_DP))
        return out

    return run


def agreement(out: np.ndarray, res) -> str:
    """How a floor's outputs differ from simulate()'s: X, τ, ‖A‖₂, ρ(A), λ_min(D*), det J (max abs)."""
    b = res.bound
    pairs = (("X", out[:, 0:3], res.X), ("τ", out[:, 9:12], res.tau), ("‖A‖₂", out[:, 15], b["norm2"]),
             ("ρ(A)", out[:, 16], b["spectral_radius"]), ("λ_min(D*)", out[:, 17], b["lambda_min_D_star"]),
             ("det J", out[:, 18], b["det_J"]))
    return ", ".join(f"{k} {np.abs(np.asarray(a) - np.asarray(r)).max():.1e}" for k, a, r in pairs)


def bound_cost(rounds: int) -> None:
    """The bound's cost per sample, ours and the hand floor's: a 100 s run with one RK4 step per sample
    (plant_dt = T = 1 ms, 10⁵ samples), where the bound is a larger share than in the 10 s run, with and without
    it, interleaved; the difference of the minima over the samples (and the median of the paired differences)."""
    base = dict(controller="tdc", T=0.001, plant_dt=0.001, alpha=1.1, kT=1.0, period=100.0)
    cfg, off = tdcsym.SimConfig(**base), tdcsym.SimConfig(**base, bound=False)
    tdcsym.simulate(cfg), tdcsym.simulate(off)
    with tempfile.TemporaryDirectory() as tmp:
        hand = build_hand_floor(cfg.params, Path(tmp))
        refs, buf = np.ascontiguousarray(_inputs(cfg)[2]), np.empty((cfg.samples, 20))
        t = interleaved({"ours": lambda: tdcsym.simulate(cfg), "ours, no bound": lambda: tdcsym.simulate(off),
                         "hand": lambda: hand(cfg, refs, buf), "hand, no bound": lambda: hand(cfg, refs, buf, False)},
                        rounds)
    print(f"   the bound (41) per sample, from a 100 s run at one RK4 step per sample ({cfg.samples} samples):")
    for label, key in (("simulate()", "ours"), ("hand-written floor", "hand")):
        on, no = t[key], t[f"{key}, no bound"]
        per = [(w - o) / cfg.samples * 1e6 for w, o in zip(on, no)]
        print(f"     {label:20s} {(min(on) - min(no)) / cfg.samples * 1e6:.3f} µs (min − min; median of the paired "
              f"differences {statistics.median(per):.3f}); runs {min(on) * 1e3:.1f} / {min(no) * 1e3:.1f} ms")


def interleaved(fns: dict, rounds: int) -> dict:
    times = {k: [] for k in fns}
    for r in range(rounds):
        for k in (list(fns) if r % 2 == 0 else list(fns)[::-1]):
            t0 = time.perf_counter()
            fns[k]()
            times[k].append(time.perf_counter() - t0)
    return times


FIRST_CALL = """
import json, sys, time
t0 = time.perf_counter()
import tdcsym
cfg = tdcsym.SimConfig(**json.loads(sys.argv[1]))
t1 = time.perf_counter()
tdcsym.simulate(cfg)
t2 = time.perf_counter()
print(f"{t1 - t0:.3f} {t2 - t1:.3f}")
"""


def first_call(kwargs: dict, cache: str) -> tuple[float, float]:
    out = subprocess.run([sys.executable, "-c", FIRST_CALL, json.dumps(kwargs)], capture_output=True, text=True,
                         env={**os.environ, "TDCSYM_CACHE_DIR": cache}, check=True)
    imp, run = map(float, out.stdout.split())
    return imp, run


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
    ap.add_argument("--rounds", type=int, default=7)
    a = ap.parse_args()
    cfg = tdcsym.SimConfig(controller="tdc", T=0.001, alpha=1.1, kT=1.0, period=10.0)
    res = tdcsym.simulate(cfg)  # compile (cached) outside the timing
    steps = cfg.samples * cfg.substeps

    with tempfile.TemporaryDirectory() as tmp:
        hand = build_hand_floor(cfg.params, Path(tmp))
        refs = np.ascontiguousarray(_inputs(cfg)[2])
        buf = np.empty((cfg.samples, 20))
        print(f"hand-written floor vs simulate(), max |Δ|: {agreement(hand(cfg, refs, buf), res)}")
        no_bound = tdcsym.SimConfig(controller="tdc", T=0.001, alpha=1.1, kT=1.0, period=10.0, bound=False)
        tdcsym.simulate(no_bound)
        t = interleaved({"simulate()": lambda: tdcsym.simulate(cfg), "hand": lambda: hand(cfg, refs, buf),
                         "bound=False": lambda: tdcsym.simulate(no_bound),
                         "hand, no bound": lambda: hand(cfg, refs, buf, bound=False)}, a.rounds)
    ours, nb = t["simulate()"], t["bound=False"]
    print(f"\n1. 10 s at T = 1 ms, {a.rounds} interleaved rounds (min / median):")
    print(f"   simulate() end to end    {min(ours) * 1e3:6.1f} / {statistics.median(ours) * 1e3:6.1f} ms "
          f"({min(ours) / steps * 1e9:.0f} ns per RK4 step)")
    fl = t["hand"]
    print(f"   hand-written C floor     {min(fl) * 1e3:6.1f} / {statistics.median(fl) * 1e3:6.1f} ms; ours / it "
          f"{min(ours) / min(fl):.2f}x (min) / {statistics.median(ours) / statistics.median(fl):.2f}x (median)")
    print(f"   simulate(bound=False)    {min(nb) * 1e3:6.1f} / {statistics.median(nb) * 1e3:6.1f} ms")
    bound_cost(a.rounds)

    print("\n2. first calls (seconds; the run itself is in the times: 10 s of circle ≈ 30 ms):")
    for label, kw in (("new T (0.002 s), same process", dict(T=0.002)),
                      ("new duration (30 s), same process", dict(period=30.0)),
                      ("new gains (α* = 0.7, k_T = 2)", dict(alpha=0.7, kT=2.0))):
        c2 = tdcsym.SimConfig(**{**dict(controller="tdc", T=0.001, alpha=1.1, period=10.0), **kw})
        t0 = time.perf_counter()
        tdcsym.simulate(c2)
        print(f"   {label:40s} {time.perf_counter() - t0:.3f}")
    with tempfile.TemporaryDirectory() as cold:
        base = dict(controller="tdc", T=0.001, alpha=1.1, period=10.0)
        for label, kw in (("fresh process, empty cache (compile)", base),
                          ("fresh process, warm cache", base),
                          ("fresh process, new controller (compile)", {**base, "controller": "dob_nonmodel"}),
                          ("fresh process, that controller warm", {**base, "controller": "dob_nonmodel"})):
            imp, run = first_call(kw, cold)
            print(f"   {label:40s} {run:.3f} (after {imp:.2f} s of import)")

    long_cfg = tdcsym.SimConfig(controller="tdc", T=0.001, alpha=1.1, period=100.0)
    tdcsym.simulate(long_cfg)
    t = interleaved({"10 s": lambda: tdcsym.simulate(cfg), "100 s": lambda: tdcsym.simulate(long_cfg)}, 3)
    print(f"\n3. linearity: 100 s run / 10 s run = {min(t['100 s']) / min(t['10 s']):.2f} (min of 3 interleaved)")

    sym = tdcsym.derive(cfg.params)
    args = [*sym.q, *sym.qd]
    fD = sp.lambdify(args, sym.D, modules="numpy", cse=True)
    fh = sp.lambdify(args, sym.C + sym.G + sym.friction, modules="numpy", cse=True)

    def lamb_plant(q, qd, tau):
        return np.linalg.solve(np.asarray(fD(*q, *qd), dtype=float), tau - np.asarray(fh(*q, *qd), float).ravel())

    scale = cfg.duration / a.baseline_seconds
    best = min(ours)
    print(f"\n4. Python loops (ran {a.baseline_seconds:g} s of the circle, scaled × {scale:g}):")
    t_lamb, X_lamb = python_loop(cfg, a.baseline_seconds, lamb_plant)
    n = len(X_lamb)
    print(f"   (a) lambdify plant: {t_lamb * scale:.1f} s for 10 s; ratio {t_lamb * scale / best:.0f}x; "
          f"max |X − X_tdcsym| = {np.abs(X_lamb - res.X[:n]).max():.1e} m")
    try:
        import pinocchio as pin
        from oracle import pinocchio_arm

        model, data, _ = pinocchio_arm(cfg.params)

        def pin_plant(q, qd, tau):
            fric = cfg.params.coulomb * np.sign(qd) + cfg.params.viscous * qd
            return pin.aba(model, data, q, qd, tau - fric)

        t_pin, X_pin = python_loop(cfg, a.baseline_seconds, pin_plant)
        print(f"   (b) Pinocchio aba plant: {t_pin * scale:.1f} s for 10 s; ratio {t_pin * scale / best:.0f}x; "
              f"max |X − X_tdcsym| = {np.abs(X_pin - res.X[:n]).max():.1e} m")
    except ImportError:
        print("   (b) pinocchio not installed")
    robots(a.rounds, a.baseline_seconds)


def robots(rounds: int, baseline_seconds: float) -> None:
    """5. Any robot: a 10 s TDC run at T = 1 ms for the UR5 (pose task) and the Panda (position task,
    redundant) against the same loop in Python with Pinocchio's aba as the plant (tests/oracle.py, which the
    tests hold to 1e-9 of simulate()), run for ``baseline_seconds`` and scaled (it is linear in the run)."""
    from oracle import pinocchio_tdc_loop, robots_dir

    from tdcsym.trajectory import Circle

    erd = robots_dir()
    cases = (("UR5, pose task", erd / "ur_description/urdf/ur5_robot.urdf", None, "pose", (1.0,) * 3 + (0.01,) * 3),
             ("Panda, position task", erd / "panda_description/urdf/panda.urdf", "panda_hand_tcp", "position", 0.5))
    print(f"\n5. any robot, 10 s at T = 1 ms ({rounds} interleaved rounds of simulate(); the Python + Pinocchio "
          f"loop ran {baseline_seconds:g} s, scaled × {10 / baseline_seconds:g}):")
    for label, urdf, tip, task, alpha in cases:
        robot = tdcsym.Robot.from_urdf(urdf, tip=tip)
        cfg = tdcsym.SimConfig(robot=robot, task=task, controller="tdc", T=0.001, alpha=alpha,
                               trajectory=Circle(radius=0.1, period=10.0))
        t0 = time.perf_counter()
        res = tdcsym.simulate(cfg)
        first = time.perf_counter() - t0
        ours = interleaved({"ours": lambda: tdcsym.simulate(cfg)}, rounds)["ours"]  # noqa: B023
        t0 = time.perf_counter()
        q_ref, _ = pinocchio_tdc_loop(cfg, urdf, baseline_seconds)
        t_pin = (time.perf_counter() - t0) * 10 / baseline_seconds
        agree = np.abs(res.q[:len(q_ref)] - q_ref).max()
        print(f"   {label:22s} simulate() {min(ours) * 1e3:6.1f} / {statistics.median(ours) * 1e3:6.1f} ms "
              f"(first call {first:.2f} s; {res.verdict}); Python + Pinocchio aba {t_pin:6.1f} s → "
              f"{t_pin / min(ours):.0f}x; max |Δq| = {agree:.1e} rad")
    print("   (no hand-written floor for these robots: the arm's floor is its hand-derived closed form; their C++ "
          "baseline is the same loop on Pinocchio's headers, benchmarks/robot_loop.py)")


if __name__ == "__main__":
    main()
