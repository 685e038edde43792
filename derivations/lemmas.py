"""The mathematics behind (41) and (42), checked mechanically.

Each check returns ``(holds, method, detail)``; each has a mutated claim that must be refuted
(``mutant=True``), so that none of them can pass vacuously.
"""

from __future__ import annotations

import numpy as np
import sympy as sp


def norm_bound_lemma(mutant: bool = False) -> tuple[bool, str, str]:
    """If ‖A(k)‖ ≤ γ < 1 for all k, then ‖ζ(k)‖ ≤ γᵏ‖ζ(0)‖ + Σ_{j<k} γʲ‖r(k−j)‖.

    Induction: ‖ζ(k)‖ ≤ ‖A(k)‖‖ζ(k−1)‖ + ‖r(k)‖ ≤ γ B(k−1) + ‖r(k)‖, so it suffices that
    B(k) = γ B(k−1) + ‖r(k)‖, B(0) = ‖ζ(0)‖ — checked exactly for k = 1..12 with symbolic γ, ρ_i —
    and the bound is tested on 200 random sequences with random A(k) scaled to ‖A(k)‖₂ = γ.
    The mutant drops the forcing term (the claim ‖ζ(k)‖ ≤ γᵏ‖ζ(0)‖, as if r = 0).
    """
    gamma, b0 = sp.symbols("gamma b0", positive=True)
    rho = sp.symbols("rho1:13", nonnegative=True)

    def B(k: int) -> sp.Expr:
        forcing = 0 if mutant else sum(gamma**j * rho[k - j - 1] for j in range(k))
        return gamma**k * b0 + forcing

    recursion = all(sp.expand(B(k) - gamma * B(k - 1) - rho[k - 1]) == 0 for k in range(1, 13))
    rng = np.random.default_rng(0)
    n = 200  # sequences, run side by side
    g = rng.uniform(0.1, 0.99, n)
    z = rng.normal(size=(n, 3))
    bound = np.linalg.norm(z, axis=1)
    worst = -np.inf
    for _k in range(30):
        A = rng.normal(size=(n, 3, 3))
        A *= (g / np.linalg.norm(A, 2, axis=(1, 2)))[:, None, None]
        rk = rng.normal(size=(n, 3)) * rng.uniform(0, 1, (n, 1))
        z = np.einsum("nij,nj->ni", A, z) + rk
        bound = g * bound + (0 if mutant else np.linalg.norm(rk, axis=1))
        worst = max(worst, float(np.max(np.linalg.norm(z, axis=1) - bound)))
    holds = bool(recursion and worst <= 1e-12)
    return holds, "exact recursion k ≤ 12 + 6000 random steps", f"max(‖ζ‖ − bound) = {worst:.3g}"


def spd_lemma(mutant: bool = False) -> tuple[bool, str, str]:
    """For D* = D*ᵀ ≻ 0 and D̄* = αI: ‖I − αD*⁻¹‖₂ < 1 ⇔ 0 < α < 2λ_min(D*).

    I − αD*⁻¹ = Q(I − αΛ⁻¹)Qᵀ is symmetric, so its 2-norm is max_i |1 − α/λ_i|; SymPy solves
    |1 − α/λ| < 1 for λ > 0 (giving 0 < α < 2λ), and the intersection over i is 0 < α < 2λ_min.
    Then 2000 random SPD matrices and α's are compared with numpy's 2-norm. The mutant claims
    0 < α < λ_min.
    """
    a = sp.Symbol("alpha", real=True)
    lam = sp.Symbol("lambda", positive=True)
    sol = sp.solve_univariate_inequality(sp.Abs(1 - a / lam) < 1, a, relational=False)
    factor = 1 if mutant else 2
    symbolic = sol == sp.Interval.open(0, 2 * lam) if not mutant else sol == sp.Interval.open(0, lam)
    rng = np.random.default_rng(1)
    n = 2000
    Q = np.linalg.qr(rng.normal(size=(n, 3, 3)))[0]
    lams = rng.uniform(0.2, 5, (n, 3))
    Dm = Q @ (lams[:, :, None] * np.transpose(Q, (0, 2, 1)))
    alpha = rng.uniform(0, 3 * lams.min(axis=1))
    A = np.eye(3) - alpha[:, None, None] * np.linalg.inv(Dm)
    lhs = np.linalg.norm(A, 2, axis=(1, 2)) < 1
    rhs = (0 < alpha) & (alpha < factor * lams.min(axis=1))
    disagreements = int(np.sum(lhs != rhs))
    return bool(symbolic and disagreements == 0), "SymPy inequality + 2000 random SPD", \
        f"solution set {sol}; {disagreements} disagreements"


def spectral_radius_counterexample(mutant: bool = False) -> tuple[bool, str, str]:
    """ρ(A(k)) < 1 at every k is not sufficient for time-varying A(k) (exact counterexample).

    A₁ = [[0, 2], [0, 0]], A₂ = [[0, 0], [2, 0]] have ρ = 0, but (A₂A₁)^m = diag(0, 4^m): ζ grows.
    For the paper's case (D̄* = αI, D* symmetric) A(k) is symmetric and ρ = ‖·‖₂, so pointwise
    ρ < 1 does suffice there; the counterexample matters for a non-scalar D̄*. The mutant claims
    the alternating product is bounded (that ρ < 1 would suffice).
    """
    A1 = sp.Matrix([[0, 2], [0, 0]])
    A2 = sp.Matrix([[0, 0], [2, 0]])
    rho = [max(abs(v) for v in M.eigenvals()) for M in (A1, A2)]
    m = sp.Symbol("m", positive=True, integer=True)
    P = (A2 * A1) ** m
    grows = sp.limit(P[1, 1], m, sp.oo) == sp.oo
    holds = bool(rho == [0, 0] and (grows if not mutant else not grows))
    return holds, "exact (SymPy)", f"ρ(A₁) = ρ(A₂) = 0, (A₂A₁)^m = {P.tolist()}"


def not_necessary_example(mutant: bool = False) -> tuple[bool, str, str]:
    """(41) is sufficient, not necessary: A = [[1/2, 4], [0, 1/2]] has ‖A‖₂ > 1 yet Aᵏ → 0.

    The mutant claims ‖A‖₂ ≥ 1 forces instability (Aᵏ does not tend to 0).
    """
    A = sp.Matrix([[sp.Rational(1, 2), 4], [0, sp.Rational(1, 2)]])
    norm2 = sp.sqrt(max((A.T * A).eigenvals()))
    k = sp.Symbol("k", positive=True, integer=True)
    Ak = A**k
    decays = all(sp.limit(e, k, sp.oo) == 0 for e in Ak)
    holds = bool(norm2 > 1 and (decays if not mutant else not decays))
    return holds, "exact (SymPy)", f"‖A‖₂ = {sp.nsimplify(norm2)} ≈ {float(norm2):.3f}, Aᵏ = {Ak.tolist()}"


def rms_without_mean(mutant: bool = False) -> tuple[bool, str, str]:
    """(42) has no 1/N: for a constant error ε over N samples it gives ε√N, not the RMS ε.

    So on the same circle (same period) T = 0.001 s has 10× the samples of T = 0.01 s and its
    P_error is √10 ≈ 3.16× larger for the same tracking quality. The mutant claims P_error = ε.
    """
    eps = sp.Symbol("epsilon", positive=True)
    N = sp.Symbol("N", positive=True, integer=True)
    k = sp.Symbol("k", integer=True)
    P = sp.sqrt(sp.summation(eps**2, (k, 1, N)))
    claim = eps if mutant else eps * sp.sqrt(N)
    ratio = sp.simplify(P.subs(N, 10000) / P.subs(N, 1000))
    holds = bool(sp.simplify(P - claim) == 0)
    return holds, "exact (SymPy summation)", f"P_error = {P}; P(N=10⁴)/P(N=10³) = {ratio}"


LEMMAS = {
    "41: norm bound ⇒ bounded ζ": norm_bound_lemma,
    "41: ‖I − αD*⁻¹‖₂ < 1 ⇔ 0 < α < 2λ_min(D*)": spd_lemma,
    "41: pointwise ρ < 1 not sufficient": spectral_radius_counterexample,
    "41: (41) sufficient, not necessary": not_necessary_example,
    "42: P_error grows as √N": rms_without_mean,
}
