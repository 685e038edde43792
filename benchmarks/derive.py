"""derive() cold (empty cache) and warm, side by side with the naive route, in one process.

The naive route is what a user would write: the same Lagrangian energies with sin/cos, SymPy's
``simplify`` on every entry of D, C, G, and D* = J⁻ᵀDJ⁻¹ by ``Matrix.inv()`` then ``simplify``.
Run: ``python benchmarks/derive.py`` (the naive route takes a minute or more).
"""

from __future__ import annotations

import os
import tempfile
import time

import sympy as sp


def naive(budget_s: float) -> tuple[float, dict, bool]:
    """The naive derivation; returns (seconds, count_ops per term, finished within budget)."""
    q = sp.Matrix(sp.symbols("q1:4", real=True))
    qd = sp.Matrix(sp.symbols("qd1:4", real=True))
    m2, m3 = 3, 3  # link 1 (10 kg) spins about its own axis: no kinetic energy, constant potential
    l1, l2, l3 = sp.Rational(1, 2), sp.Rational(3, 10), sp.Rational(3, 10)
    g = sp.Rational(981, 100)
    t0 = time.perf_counter()
    c, s = sp.cos, sp.sin
    r2 = l2 * c(q[1]) / 2
    r3 = l2 * c(q[1]) + l3 * c(q[1] + q[2]) / 2
    p2 = sp.Matrix([r2 * c(q[0]), r2 * s(q[0]), l1 + l2 * s(q[1]) / 2])
    p3 = sp.Matrix([r3 * c(q[0]), r3 * s(q[0]), l1 + l2 * s(q[1]) + l3 * s(q[1] + q[2]) / 2])
    v2, v3 = p2.jacobian(q) * qd, p3.jacobian(q) * qd
    # rod rotational energy: ½ m l²/12 (q̇1² cos²θ + θ̇²)
    T = (m2 * (v2.T * v2)[0] + m3 * (v3.T * v3)[0]) / 2
    T += m2 * l2**2 / 24 * (qd[0] ** 2 * c(q[1]) ** 2 + qd[1] ** 2)
    T += m3 * l3**2 / 24 * (qd[0] ** 2 * c(q[1] + q[2]) ** 2 + (qd[1] + qd[2]) ** 2)
    V = g * (m2 * p2[2] + m3 * p3[2])
    D = sp.hessian(T, qd)
    G = sp.Matrix([sp.diff(V, x) for x in q])
    C = sp.Matrix([sum(sp.diff(D[k, j], q[i]) * qd[i] * qd[j] - sp.diff(D[i, j], q[k]) * qd[i] * qd[j] / 2
                       for i in range(3) for j in range(3)) for k in range(3)])
    out = {}
    for name, M in (("D", D), ("C", C), ("G", G)):
        out[name] = M.applyfunc(sp.simplify)
        if time.perf_counter() - t0 > budget_s:
            return time.perf_counter() - t0, {k: sp.count_ops(v) for k, v in out.items()}, False
    fk = sp.Matrix([(l2 * c(q[1]) + l3 * c(q[1] + q[2])) * c(q[0]), (l2 * c(q[1]) + l3 * c(q[1] + q[2])) * s(q[0]),
                    l1 + l2 * s(q[1]) + l3 * s(q[1] + q[2])])
    Jinv = fk.jacobian(q).inv()
    Dstar = Jinv.T * out["D"] * Jinv
    out["D_star (unsimplified)"] = Dstar
    entries = []
    for e in Dstar:
        entries.append(sp.simplify(e))
        if time.perf_counter() - t0 > budget_s:
            return time.perf_counter() - t0, {k: sp.count_ops(v) for k, v in out.items()}, False
    out["D_star"] = sp.Matrix(3, 3, entries)
    return time.perf_counter() - t0, {k: sp.count_ops(v) for k, v in out.items()}, True


def ours() -> tuple[float, float, dict]:
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["TDCSYM_CACHE_DIR"] = tmp
        import tdcsym

        t0 = time.perf_counter()
        arm = tdcsym.derive()
        cold = time.perf_counter() - t0
        from tdcsym import model

        model._derive.cache_clear()  # warm = from the disk cache, not the in-process memo
        t0 = time.perf_counter()
        tdcsym.derive()
        warm = time.perf_counter() - t0
        sizes = {}
        for k in ("D", "C", "G", "D_star", "H_star"):
            expr = getattr(arm, k)
            reps, reduced = sp.cse(list(expr))
            sizes[k] = (sp.count_ops(expr), sp.count_ops([r for _, r in reps]) + sp.count_ops(reduced))
        return cold, warm, sizes


def main() -> None:
    cold, warm, sizes = ours()
    print(f"tdcsym.derive(): cold {cold:.2f} s, warm {warm * 1000:.1f} ms (disk cache)")
    print("count_ops (expression / after CSE):", {k: f"{a}/{b}" for k, (a, b) in sizes.items()})
    budget = 240.0
    t_naive, naive_sizes, finished = naive(budget)
    label = "" if finished else f" (stopped at the {budget:.0f} s budget: a lower bound)"
    print(f"naive simplify route: {t_naive:.1f} s{label}; count_ops {naive_sizes}")
    print(f"ratio naive / tdcsym cold: {t_naive / cold:.0f}x{'+' if not finished else ''}; "
          f"naive / warm: {t_naive / warm:.0f}x")


if __name__ == "__main__":
    main()
