"""Per-call and batch timings of the compiled dynamics, side by side with their baselines, as ratios.

Baselines in the same process: ``sympy.lambdify`` (numpy, cse) of the same expressions, and
Pinocchio's crba + rnea on the same arm; the floor is the exported C called from C (no Python).
Run: ``python benchmarks/numeric.py``.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np
import sympy as sp

import tdcsym
from tdcsym.codegen import export

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))


def per_call(f, *args, n: int = 20000) -> float:
    f(*args)
    return min(timeit.repeat(lambda: f(*args), number=n, repeat=5)) / n * 1e6  # µs


def interleaved(fns: dict, rounds: int = 7, n: int = 20000) -> dict:
    """µs per call of each function, in rounds that alternate their order: {name: (min, median)}."""
    times = {k: [] for k in fns}
    for f in fns.values():
        f()
    for r in range(rounds):
        for k in (list(fns) if r % 2 == 0 else list(fns)[::-1]):
            times[k].append(timeit.timeit(fns[k], number=n) / n * 1e6)
    return {k: (min(v), float(np.median(v))) for k, v in times.items()}


def rounds(fns: dict, n: int = 7) -> dict:
    """Seconds per call of each function, in rounds alternating their order: {name: (min, median)}."""
    times = {k: [] for k in fns}
    for f in fns.values():
        f()
    for r in range(n):
        for k in (list(fns) if r % 2 == 0 else list(fns)[::-1]):
            t0 = time.perf_counter()
            fns[k]()
            times[k].append(time.perf_counter() - t0)
    return {k: (min(v), float(np.median(v))) for k, v in times.items()}


def ratio(ours: float, base: float) -> str:
    """ours / base with two decimals and the word for it (never rounded to parity)."""
    r = ours / base
    return f"{r:.2f}x ({'slower' if r > 1 else 'faster'})"


def main() -> None:
    arm = tdcsym.numeric()
    sym = tdcsym.derive()
    args = [*sym.q, *sym.qd]
    lamb = {k: sp.lambdify(args, getattr(sym, k), modules="numpy", cse=True) for k in ("D", "C", "G")}
    q, qd = np.array([0.7, 0.7, -1.5]), np.array([0.3, -0.2, 0.5])
    rows = []
    for name, ours, base in [("D", lambda: arm.D(q), lambda: lamb["D"](*q, *qd)),
                             ("C", lambda: arm.C(q, qd), lambda: lamb["C"](*q, *qd)),
                             ("G", lambda: arm.G(q), lambda: lamb["G"](*q, *qd))]:
        rows.append((name, per_call(ours), per_call(base)))
    print("per call (µs)      tdcsym   lambdify   ratio")
    for name, a, b in rows:
        print(f"  {name:16s} {a:7.2f}   {b:8.2f}   {b / a:5.1f}x")
    try:
        import pinocchio as pin
        from oracle import pinocchio_arm

        model, data, _ = pinocchio_arm(tdcsym.ArmParameters())
        zero = np.zeros(3)
        t = interleaved({"pin crba": lambda: pin.crba(model, data, q),
                         "pin nonLinearEffects": lambda: pin.nonLinearEffects(model, data, q, qd),
                         "pin crba+rnea": lambda: (pin.crba(model, data, q), pin.rnea(model, data, q, qd, zero)),
                         "D": lambda: arm.D(q), "C + G": lambda: (arm.C(q, qd), arm.G(q)),
                         "D, C, G": lambda: (arm.D(q), arm.C(q, qd), arm.G(q)),
                         "dynamics": lambda: arm.dynamics(q, qd)})
        print("against Pinocchio, 7 interleaved rounds, µs per call (min / median), ratio of medians ours / pin:")
        for ours, base in (("D", "pin crba"), ("C + G", "pin nonLinearEffects"), ("D, C, G", "pin crba+rnea"),
                           ("dynamics", "pin crba+rnea")):
            print(f"  {ours:9s} {t[ours][0]:.2f} / {t[ours][1]:.2f}  vs {base:21s} {t[base][0]:.2f} / {t[base][1]:.2f}"
                  f"  → {ratio(t[ours][1], t[base][1])}")
    except ImportError:
        print("  (pinocchio not installed: no Pinocchio baseline)")
    Q = np.random.default_rng(0).uniform(-1, 1, (100_000, 3))
    t_batch = min(timeit.repeat(lambda: arm.D(Q), number=1, repeat=3))
    t_loop = min(timeit.repeat(lambda: [arm.D(x) for x in Q[:20000]], number=1, repeat=2)) * 5
    # lambdify's Matrix output does not broadcast (constant zero entries), so its batch is a loop too
    t_lamb = min(timeit.repeat(lambda: [lamb["D"](*x, 0, 0, 0) for x in Q[:20000]], number=1, repeat=2)) * 5
    print(f"batch of 1e5 D: map {t_batch * 1e3:.1f} ms; loop of single calls {t_loop * 1e3:.0f} ms "
          f"({t_loop / t_batch:.1f}x); loop of lambdify {t_lamb * 1e3:.0f} ms ({t_lamb / t_batch:.1f}x)")
    cc = shutil.which("cc")
    if cc:
        with tempfile.TemporaryDirectory() as tmp:
            export(Path(tmp))
            exe = Path(tmp, "bench")
            subprocess.run([cc, "-O3", "-I", tmp, str(Path(__file__).parent / "c" / "bench_dynamics.c"),
                            str(Path(tmp, "tdcsym_arm.c")), "-o", str(exe), "-lm"], check=True)
            d, c, g, _ = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
            print(f"floor, compiled C called from C: D {d} ns, C {c} ns, G {g} ns per call; "
                  f"Python wrapper overhead on D: {rows[0][1] * 1e3 / float(d):.0f}x the floor")


if __name__ == "__main__":
    main()
