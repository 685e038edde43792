"""The lemmas behind (41) and (42), checked mechanically — starting from the entries themselves.

``derivations/lemmas.py`` says which lemmas the paper's derivation carries (data); these are their checks.

Each lemma takes the paper's entries (``eqs``, default ``EQUATIONS``) and reads the matrix of (41),
the recursion of (40) or the metric of (42) from them, so a wrong entry makes the lemma fail. Each
returns ``(holds, method, detail)`` and has a mutated claim that must be refuted (``mutant=True``),
so that none of them can pass vacuously.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from tdcsym.algebra import EXACT, Backend, evaluate, inv, matrices, prove, transpose
from tdcsym.derivations import EQUATIONS
from tdcsym.derivations.base import D_bar, D_star, zeta_prev
from tdcsym.derivations.lemmas import CLAIMS


class _Batch(Backend):
    """numpy on stacks of matrices (N, k, k): one evaluation of an entry for N random samples."""

    def shape(self, M) -> tuple[int, int]:
        return tuple(M.shape[-2:])


BATCH = _Batch(eye=np.eye, inv=np.linalg.inv, number=float, is_singular=lambda M: False)


def _A(eqs: dict) -> sp.Expr:
    """The matrix of (41), I − D*⁻¹D̄*, as entry 41 writes it."""
    return eqs["41"].lhs


def _random_spd(rng, n: int, lo: float = 0.2, hi: float = 5.0):
    Q = np.linalg.qr(rng.normal(size=(n, 3, 3)))[0]
    lams = rng.uniform(lo, hi, (n, 3))
    return Q @ (lams[:, :, None] * np.transpose(Q, (0, 2, 1))), lams


def recursion_matrix(eqs: dict | None = None, mutant: bool = False) -> tuple[bool, str, str]:
    """The matrix bounded in (41) is the one that multiplies ζ(k−1) in (40) (proved, any n).

    The coefficient of ζ(t−T) is read off (40)'s left side ζ − Aζ(t−T) = 0; the mutant compares it
    with D̄*⁻¹D* − I instead.

    Args:
        eqs: the entries by number (default the paper's; a mutated copy in the mutation tests).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    eqs = EQUATIONS if eqs is None else eqs
    lhs = eqs["40"].lhs
    coeff = -sp.Add(*[t.subs(zeta_prev, 1) for t in sp.Add.make_args(sp.expand(lhs)) if t.has(zeta_prev)])
    claim = sp.Pow(D_bar, -1) * D_star - 1 if mutant else _A(eqs)
    v = prove(coeff * zeta_prev, claim * zeta_prev)
    return v.holds is True, "free-algebra proof (certificate)", f"(40): coefficient of ζ(k−1) is {coeff}"


def norm_bound_lemma(eqs: dict | None = None, mutant: bool = False) -> tuple[bool, str, str]:
    """If ‖A(k)‖ ≤ γ_k, then ‖ζ(k)‖ ≤ B(k) with B(k) = γ_k B(k−1) + ‖r(k)‖, B(0) = ‖ζ(0)‖.

    Checked exactly for k = 1..12 with symbolic γ, ρ_i (the closed form γᵏb₀ + Σγʲρ), and on 200
    random sequences of 30 steps that run the recursion (37) *as entry 37 writes it*, with SPD D*(k)
    and D̄* = α*I. The mutant drops the forcing term (as if r = 0).

    Args:
        eqs: the entries by number (default the paper's; a mutated copy in the mutation tests).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    eqs = EQUATIONS if eqs is None else eqs
    gamma, b0 = sp.symbols("gamma b0", positive=True)
    rho = sp.symbols("rho1:13", nonnegative=True)

    def B(k: int) -> sp.Expr:
        forcing = 0 if mutant else sum(gamma**j * rho[k - j - 1] for j in range(k))
        return gamma**k * b0 + forcing

    recursion = all(sp.expand(B(k) - gamma * B(k - 1) - rho[k - 1]) == 0 for k in range(1, 13))
    from tdcsym.derivations.base import r as r_sym

    rng = np.random.default_rng(0)
    n = 200
    z = rng.normal(size=(n, 3, 1))
    bound = np.linalg.norm(z, axis=(1, 2))
    worst = -np.inf
    for _k in range(30):
        Dk, lams = _random_spd(rng, n)
        alpha = rng.uniform(0.05, 2 * lams.min(axis=1))[:, None, None] * np.eye(3)
        rk = rng.normal(size=(n, 3, 1)) * rng.uniform(0, 1, (n, 1, 1))
        A = evaluate(_A(eqs), {D_star: Dk, D_bar: alpha}, 3, BATCH)
        z = evaluate(eqs["37"].rhs, {D_star: Dk, D_bar: alpha, zeta_prev: z, r_sym: rk}, 3, BATCH)
        g = np.linalg.norm(A, 2, axis=(1, 2))
        bound = g * bound + (0 if mutant else np.linalg.norm(rk, axis=(1, 2)))
        worst = max(worst, float(np.max(np.linalg.norm(z, axis=(1, 2)) - bound)))
    holds = bool(recursion and worst <= 1e-12)
    return holds, "exact recursion k ≤ 12 + 6000 random steps of (37)", f"max(‖ζ‖ − bound) = {worst:.3g}"


def spd_lemma(eqs: dict | None = None, mutant: bool = False) -> tuple[bool, str, str]:
    """For D* = D*ᵀ ≻ 0 and D̄* = αI: ‖(41)‖₂ < 1 ⇔ 0 < α < 2λ_min(D*) (matrix and bound from entry 41).

    For 1×1 matrices entry 41 reads 1 − α/λ; SymPy solves |1 − α/λ| < 1 for λ > 0 (giving
    0 < α < 2λ); since the matrix is Q(I − αΛ⁻¹)Qᵀ the n×n case is the intersection over the
    eigenvalues, 0 < α < 2λ_min — compared with numpy's 2-norm of entry 41 at 2000 random SPD D*.
    The mutant claims 0 < α < λ_min.

    Args:
        eqs: the entries by number (default the paper's; a mutated copy in the mutation tests).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    eqs = EQUATIONS if eqs is None else eqs
    a = sp.Symbol("alpha", real=True)
    lam = sp.Symbol("lambda", positive=True)
    bound = eqs["41"].rhs  # the 1 of ‖·‖ < 1
    scalar_case = evaluate(_A(eqs), {D_star: sp.Matrix([[lam]]), D_bar: sp.Matrix([[a]])}, 1, EXACT)[0, 0]
    sol = sp.solve_univariate_inequality(sp.Abs(scalar_case) < bound, a, relational=False)
    factor = 1 if mutant else 2
    symbolic = sol == sp.Interval.open(0, factor * lam)
    rng = np.random.default_rng(1)
    Dm, lams = _random_spd(rng, 2000)
    alpha = rng.uniform(0, 3 * lams.min(axis=1))
    A = evaluate(_A(eqs), {D_star: Dm, D_bar: alpha[:, None, None] * np.eye(3)}, 3, BATCH)
    lhs = np.linalg.norm(A, 2, axis=(1, 2)) < float(bound)
    rhs = (0 < alpha) & (alpha < factor * lams.min(axis=1))
    disagreements = int(np.sum(lhs != rhs))
    return bool(symbolic and disagreements == 0), "SymPy inequality + 2000 random SPD", \
        f"1×1 case {scalar_case}; solution set {sol}; {disagreements} disagreements"


def symmetric_similarity(eqs: dict | None = None, mutant: bool = False) -> tuple[bool, str, str]:
    """For D̄* = R² with R = Rᵀ ≻ 0 and D* symmetric: R·A·R⁻¹ = I − R D*⁻¹ R, which is symmetric.

    So A(k) is similar to a symmetric matrix by the *constant* R: ρ(A(k)) = ‖R A(k) R⁻¹‖₂, and
    ρ(A(k)) ≤ γ for all k gives ‖A(k)…A(1)‖₂ ≤ κ(R) γᵏ — pointwise ρ suffices for SPD D̄*.
    Proved with the engine for every n. The mutant takes a non-symmetric R.

    Args:
        eqs: the entries by number (default the paper's; a mutated copy in the mutation tests).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    eqs = EQUATIONS if eqs is None else eqs
    (Ds,) = matrices("Ds", symmetric=True)
    (R,) = matrices("R_ns") if mutant else matrices("R", symmetric=True)
    A = _A(eqs).xreplace({D_star: Ds, D_bar: R * R})
    sym = 1 - R * sp.Pow(Ds, -1) * R
    similar = prove(R * A * sp.Pow(R, -1), sym).holds is True
    symmetric = prove(transpose(sym), sym).holds is True
    return similar and symmetric, "free-algebra proofs (certificates)", \
        f"R·(41)·R⁻¹ = I − R D*⁻¹ R: {similar}; symmetric: {symmetric}"


# D̄* non-symmetric, D*(1), D*(2) symmetric positive definite (found by a search, checked exactly here)
_DBAR_NS = sp.Matrix([[-1, 3], [-1, 2]])
_D1, _D2 = sp.Matrix([[5, 3], [3, 2]]), sp.Matrix([[1, -1], [-1, 2]])


def spectral_radius_counterexample(eqs: dict | None = None, mutant: bool = False) -> tuple[bool, str, str]:
    """Pointwise ρ(A(k)) < 1 is not sufficient for a non-symmetric D̄* (exact counterexample).

    With D̄* = [[−1, 3], [−1, 2]] and the SPD D*(1) = [[5, 3], [3, 2]], D*(2) = [[1, −1], [−1, 2]],
    entry 41 gives A₁, A₂ with ρ = 0, but ρ(A₂A₁) = 16: alternating, ζ grows like 16^m.
    The mutant claims the alternating product stays bounded.

    Args:
        eqs: the entries by number (default the paper's; a mutated copy in the mutation tests).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    eqs = EQUATIONS if eqs is None else eqs
    A1, A2 = (evaluate(_A(eqs), {D_star: Dk, D_bar: _DBAR_NS}, 2, EXACT) for Dk in (_D1, _D2))
    spd = all(all(v > 0 for v in Dk.eigenvals()) for Dk in (_D1, _D2))
    rho = [max(abs(v) for v in M.eigenvals()) for M in (A1, A2)]
    growth = max(abs(v) for v in (A2 * A1).eigenvals())
    grows = growth > 1
    holds = bool(spd and _DBAR_NS != _DBAR_NS.T and all(r < 1 for r in rho) and (grows if not mutant else not grows))
    return holds, "exact (SymPy)", f"ρ(A₁) = {rho[0]}, ρ(A₂) = {rho[1]}, ρ(A₂A₁) = {growth}"


def not_necessary_example(eqs: dict | None = None, mutant: bool = False) -> tuple[bool, str, str]:
    """(41) is sufficient, not necessary: with D* = I and D̄* = [[1/2, −4], [0, 1/2]], entry 41 gives
    A = [[1/2, 4], [0, 1/2]]: ‖A‖₂ > 1 yet Aᵏ → 0. The mutant claims Aᵏ does not tend to 0.

    Args:
        eqs: the entries by number (default the paper's; a mutated copy in the mutation tests).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    eqs = EQUATIONS if eqs is None else eqs
    half = sp.Rational(1, 2)
    A = evaluate(_A(eqs), {D_star: sp.eye(2), D_bar: sp.Matrix([[half, -4], [0, half]])}, 2, EXACT)
    norm2 = sp.sqrt(max((A.T * A).eigenvals()))
    k = sp.Symbol("k", positive=True, integer=True)
    Ak = A**k
    decays = all(sp.limit(e, k, sp.oo) == 0 for e in Ak)
    holds = bool(norm2 > 1 and (decays if not mutant else not decays))
    return holds, "exact (SymPy)", f"‖A‖₂ = {sp.nsimplify(norm2)} ≈ {float(norm2):.3f}, Aᵏ = {Ak.tolist()}"


def rms_without_mean(eqs: dict | None = None, mutant: bool = False) -> tuple[bool, str, str]:
    """(42) as entry 42 writes it has no 1/N: for a constant error ε over N samples it is ε√N, not ε.

    So on the same circle T = 0.001 s has 10× the samples of T = 0.01 s and its P_error is
    √10 ≈ 3.16× larger for the same tracking quality. The mutant claims P_error = ε.

    Args:
        eqs: the entries by number (default the paper's; a mutated copy in the mutation tests).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    eqs = EQUATIONS if eqs is None else eqs
    from tdcsym.derivations.performance import N, e_k

    eps = sp.Symbol("epsilon", positive=True)
    P = eqs["42"].rhs.xreplace({e_k: eps}).doit()
    claim = eps if mutant else eps * sp.sqrt(N)
    ratio = sp.simplify(P.subs(N, 10000) / P.subs(N, 1000))
    holds = bool(sp.simplify(P - claim) == 0)
    return holds, "exact (SymPy summation)", f"P_error = {P}; P(N=10⁴)/P(N=10³) = {ratio}"


def null_space(eqs: dict | None = None, mutant: bool = False) -> tuple[bool, str, str]:
    """For a wide J (m×n, m < n) and a symmetric D, J̄ and Λ as entry 3J̄ defines them: J D⁻¹(I − JᵀJ̄ᵀ) = 0,
    so a null-space torque (I − JᵀJ̄ᵀ)τ₀ leaves the task acceleration alone (proved, any m < n). The mutant
    drops D⁻¹ (J(I − JᵀJ̄ᵀ) = 0, true only for square J): refuted at unequal sizes.

    Args:
        eqs: the entries by number (default the paper's; a mutated copy in the mutation tests).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    from tdcsym.derivations.base import J_T, D, J
    from tdcsym.derivations.operational_space import J_bar, Lambda

    eqs = EQUATIONS if eqs is None else eqs
    defs = {a.atom: a.expr for a in eqs["3J̄"].design}
    (Ds,) = matrices("D_s", symmetric=True)
    (Jw,) = matrices("J_w", shape=("m", "n"))
    wide = {D: Ds, J: Jw, J_T: transpose(Jw)}
    # J̄ as the entry defines it; Λ formed anew for the wide J (the entry's (J D⁻¹ Jᵀ)⁻¹ is already split
    # into Jᵀ⁻¹ D J⁻¹, which exists only for a square J)
    Lam = inv(Jw * inv(Ds) * transpose(Jw))
    Jbar = defs[J_bar].xreplace({**wide, Lambda: Lam})
    projector = 1 - transpose(Jw) * transpose(Jbar)
    lhs = (Jw if mutant else Jw * sp.Pow(Ds, -1)) * projector
    v = prove(lhs, 0 * Jw)
    return v.holds is True, "free-algebra proof (certificate), m×n J", f"J̄ = {Jbar}: {v.reason}"


def lag_lower_limit(eqs: dict | None = None, mutant: bool = False) -> tuple[bool, str, str]:
    """The lower α* limit from the lag of entry 41L: α* > (K_P/K_D)·T·λ (the PD loop around the lag is Hurwitz).

    The lag's pole is read from 41L (its coefficient of Ẍ(t−T), with D* = λ, D̄* = α scalars); its continuous
    equivalent τ_e = T/(1 − pole); the closed loop's characteristic polynomial is derived, not typed: u(τ_e s + 1)
    = V, V = s²X_d + (K_D s + K_P)(X_d − X), u = s²X. Routh–Hurwitz for the cubic gives the condition exactly
    (SymPy); numpy's roots at 300 random parameter sets agree with it. The mutant swaps K_P and K_D.

    Args:
        eqs: the entries by number (default the paper's; a mutated copy in the mutation tests).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    eqs = EQUATIONS if eqs is None else eqs
    from tdcsym.derivations.base import V, X_dd, X_dd_prev

    lam, a, T, KP, KD, s = sp.symbols("lambda alpha T K_P K_D s", positive=True)
    rhs = sp.expand(eqs["41L"].rhs)
    pole = sp.Add(*[t.subs(X_dd_prev, 1) for t in sp.Add.make_args(rhs) if t.has(X_dd_prev)])
    gain = sp.Add(*[t.subs(V, 1) for t in sp.Add.make_args(rhs) if t.has(V)])
    scalar = {D_star: lam, D_bar: a}
    pole = sp.simplify(pole.xreplace(scalar).subs(sp.Symbol("I"), 1).doit())
    gain = sp.simplify(gain.xreplace(scalar).doit())
    if eqs["41L"].lhs != X_dd or sp.simplify(pole + gain - 1) != 0:  # a lag has unit DC gain
        return False, "exact (SymPy)", f"41L is not a unit-gain lag: pole {pole}, gain {gain}"
    tau_e = T / (1 - pole)
    X, Xd = sp.symbols("X X_d")
    u = s**2 * X
    Vs = s**2 * Xd + (KD * s + KP) * (Xd - X)
    sol = sp.solve(sp.Eq(u * (tau_e * s + 1), Vs), X)[0]
    p = sp.Poly(sp.denom(sp.together(sol / Xd)), s)
    a3, a2, a1, a0 = p.all_coeffs()
    hurwitz = sp.simplify((a2 * a1 - a3 * a0) / a2)  # > 0 with all coefficients > 0: Routh for a cubic
    limit = sp.solve(sp.Eq(hurwitz, 0), a)[0]
    claim = KD / KP * T * lam if mutant else KP / KD * T * lam
    exact = sp.simplify(limit - claim) == 0
    rng = np.random.default_rng(41)
    agree = 0
    for _ in range(300):
        vals = {lam: rng.uniform(0.2, 5), a: 10 ** rng.uniform(-3, 0.5), T: 10 ** rng.uniform(-3.5, -1.5),
                KP: rng.uniform(10, 400), KD: rng.uniform(5, 60)}
        roots = np.roots([float(c.subs(vals)) for c in (a3, a2, a1, a0)])
        agree += bool((roots.real < 0).all()) == bool(vals[a] > float(claim.subs(vals)))
    holds = bool(exact and agree == 300)
    return holds, "exact (SymPy Routh–Hurwitz) + numpy roots at 300 random points", (
        f"pole {pole}, τ_e = {sp.simplify(tau_e)}, p(s) = {p.as_expr()}; stable iff α* > {limit}; "
        f"numpy agrees at {agree}/300")


def delay_condition(eqs: dict | None = None, mutant: bool = False) -> tuple[bool, str, str]:
    """The one-sample delay's condition from entry 41d: stable iff 0 < α* < λ (per eigen-direction of D*).

    The characteristic polynomial is read from 41d (Ẍ(t−kT) ↦ z^(2−k), V = 0, D* = λ, D̄* = α scalars), not typed;
    the Schur–Cohn (Jury) conditions of a monic quadratic z² + a₁z + a₀, |a₀| < 1 and |a₁| < 1 + a₀, are solved
    exactly (SymPy) for α > 0, and numpy's roots at 300 random (α, λ) agree with the claim. The mutant claims the
    undelayed range α* < 2λ of (41).

    Args:
        eqs: the entries by number (default the paper's; a mutated copy in the mutation tests).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    eqs = EQUATIONS if eqs is None else eqs
    from tdcsym.derivations.base import V_prev, X_dd, X_dd_prev, X_dd_prev2

    lam, a, z = sp.symbols("lambda alpha z", positive=True)
    eq = eqs["41d"]
    if eq.lhs != X_dd:
        return False, "exact (SymPy)", f"41d's left side is {eq.lhs}, not Ẍ(t)"
    rhs = sp.expand(eq.rhs).xreplace({D_star: lam, D_bar: a, V_prev: 0, X_dd_prev: z, X_dd_prev2: 1})
    p = sp.Poly(sp.expand(z**2 - rhs), z)
    if p.degree() != 2 or p.LC() != 1:
        return False, "exact (SymPy)", f"41d gives p(z) = {p.as_expr()}, not a monic quadratic"
    _, a1, a0 = p.all_coeffs()
    region = sp.solve([sp.Abs(a0) < 1, sp.Abs(a1) < 1 + a0], a)  # α > 0, λ > 0 by the symbols' assumptions
    claim = a < (2 * lam if mutant else lam)
    exact = sp.simplify(region) == sp.simplify(claim)
    rng = np.random.default_rng(7)
    agree = 0
    for _ in range(300):
        vals = {lam: rng.uniform(0.2, 5), a: rng.uniform(0.01, 10)}
        roots = np.roots([float(c.subs(vals)) for c in p.all_coeffs()])
        agree += bool((np.abs(roots) < 1).all()) == bool(claim.subs(vals))
    holds = bool(exact and agree == 300)
    return holds, "exact (SymPy Schur–Cohn) + numpy roots at 300 random points", (
        f"p(z) = {p.as_expr()}; Schur stable iff {region}; numpy agrees at {agree}/300")


LEMMAS = {claim: globals()[check] for claim, check in CLAIMS.items()}
"""Each lemma of ``derivations.lemmas.CLAIMS`` with its check: ``check(eqs)`` → (holds, method, detail);
``mutant=True`` checks a deliberately wrong statement, which must come out False."""
