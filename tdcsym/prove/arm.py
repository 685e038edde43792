"""The checks of eqs. (1)–(4) for the actual 3-link arm, proved symbolically (masses, lengths, g as symbols).

``derivations/arm.py`` says which claims the paper's derivation makes about the arm (data); these are the
checks that decide them (``CHECKS``: the same claims with their functions).

Every term is a polynomial in c_i = cos q_i, s_i = sin q_i (over the parameter symbols), or such a
polynomial over a power of det J. Two trig polynomials are equal as functions iff their normal
forms modulo c_i² + s_i² − 1 agree (a Gröbner basis), so each check below is a proof, not a test.
Each check also has a mutant (a sign flipped, a transpose dropped) that must be refuted.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from tdcsym import ArmParameters, derive
from tdcsym.derivations.arm import ARM_EVIDENCE, CLAIMS
from tdcsym.ring import TO_CS, d_dt, mul, normal_form, reduced, ring_matrix, to_ring, transpose


def _mul(A, B):
    """Matrix product with every entry reduced at once (smaller operands for the next product)."""
    return reduced(mul(A, B))


def _zero(A) -> bool:
    return all(normal_form(e) == 0 for row in A for e in row)


def _lin(*pairs):
    """Σ coefficient·matrix for (coefficient, matrix) pairs of equal shape."""
    rows, cols = len(pairs[0][1]), len(pairs[0][1][0])
    return [[sum((c * M[i][j] for c, M in pairs), 0 * pairs[0][1][0][0]) for j in range(cols)]
            for i in range(rows)]


def _model(mass_model: str, symbolic: bool = True):
    return derive(ArmParameters(mass_model=mass_model), symbolic=symbolic)


def skew_symmetry(mass_model: str = "rod", mutant: bool = False) -> bool:
    """Ḋ − 2C_mat is skew-symmetric (mutant: Ḋ − C_mat; C_matᵀ would not do, Ḋ − 2C_matᵀ is skew too).

    Args:
        mass_model: ``"rod"`` or ``"point"`` (the mass model).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    arm = _model(mass_model)
    D = ring_matrix(arm.cs["D"])
    Cm = ring_matrix(arm.cs["C_mat"])
    Ddot = [[d_dt(e) for e in row] for row in D]
    N = _lin((1, Ddot), (-1 if mutant else -2, Cm))
    return _zero(_lin((1, N), (1, transpose(N))))


def coriolis_matrix(mass_model: str = "rod", mutant: bool = False) -> bool:
    """C = C_mat q̇ (mutant: C_matᵀ q̇).

    Args:
        mass_model: ``"rod"`` or ``"point"`` (the mass model).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    arm = _model(mass_model)
    Cm = arm.cs["C_mat"].T if mutant else arm.cs["C_mat"]
    return _zero(ring_matrix(arm.cs["C"] - Cm * arm.qd))


def inertia_symmetric(mass_model: str = "rod", mutant: bool = False) -> bool:
    """D = Dᵀ (mutant: D compared with D with its first column negated).

    Args:
        mass_model: ``"rod"`` or ``"point"`` (the mass model).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    arm = _model(mass_model)
    D = arm.cs["D"]
    other = D.copy()
    if mutant:
        other[:, 0] = -other[:, 0]
    return _zero(ring_matrix(D - other.T))


def inertia_positive_definite(mass_model: str = "rod", mutant: bool = False, n: int = 2000) -> bool:
    """D ≻ 0 at n random non-singular states (numeric, vectorised; mutant: −D).

    Args:
        mass_model: ``"rod"`` or ``"point"`` (the mass model).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
        n: random states.
    """
    arm = derive(ArmParameters(mass_model=mass_model))
    q = sp.symbols("q1:4", real=True)
    entries = sp.lambdify(q, list(arm.D) + [arm.det_J], modules="numpy")
    Q = np.random.default_rng(3).uniform(-np.pi, np.pi, (n, 3))
    values = [np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in entries(*Q.T)]
    D = np.stack(values[:9], axis=-1).reshape(n, 3, 3) * (-1 if mutant else 1)
    regular = np.abs(values[9]) > 1e-3
    return bool(np.all(np.linalg.eigvalsh(D[regular])[:, 0] > 0))


def jacobian(mass_model: str = "rod", mutant: bool = False) -> bool:
    """J = ∂fk/∂q, differentiated here in q by SymPy, independently of the ring derivation.

    Args:
        mass_model: ``"rod"`` or ``"point"`` (the mass model).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    arm = _model(mass_model)
    Jq = arm.fk.jacobian(arm.q)
    if mutant:
        Jq = Jq.T
    return _zero(ring_matrix((Jq - arm.J).xreplace(TO_CS)))


def cartesian_dynamics(mass_model: str = "rod", mutant: bool = False, symbolic: bool = False) -> bool:
    """Eq. (3) from (1), (2): D*Ẍ + C* + G* = J⁻ᵀ(Dq̈ + C + G) with Ẍ = Jq̈ + J̇q̇, C* as printed.

    With J⁻¹ = adj/δ (δ = det J), both sides times δ³ are trig polynomials; their difference is
    reduced to 0. The mutant flips the sign of the Coriolis term −J⁻ᵀDJ⁻¹J̇J⁻¹Ẋ in C*.

    Args:
        mass_model: ``"rod"`` or ``"point"`` (the mass model).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
        symbolic: with masses, lengths and g as symbols.
    """
    arm = _model(mass_model)
    R = {k: ring_matrix(arm.cs[k]) for k in ("D", "C", "G", "J", "Jdot", "adj_J")}
    delta = to_ring(arm.cs["det_J"][0])
    qd = [[to_ring(x)] for x in arm.qd]
    qdd = [[to_ring(x)] for x in arm.qdd]
    adjT = transpose(R["adj_J"])
    Xd = _mul(R["J"], qd)
    Xdd = _lin((1, _mul(R["J"], qdd)), (1, _mul(R["Jdot"], qd)))
    # δ³·D*Ẍ = δ·adjᵀ D adj Ẍ;  δ³·C* = ∓ adjᵀ D adj J̇ adj Ẋ + δ² adjᵀ C;  δ³·G* = δ² adjᵀ G
    DA = _mul(_mul(adjT, R["D"]), R["adj_J"])
    sign = 1 if mutant else -1
    lhs = _lin((delta, _mul(DA, Xdd)), (sign, _mul(_mul(_mul(DA, R["Jdot"]), R["adj_J"]), Xd)),
               (delta**2, _mul(adjT, R["C"])), (delta**2, _mul(adjT, R["G"])))
    rhs = _mul(adjT, _lin((1, _mul(R["D"], qdd)), (1, R["C"]), (1, R["G"])))
    return _zero(_lin((1, lhs), (-delta**2, rhs)))


def stored_cartesian_terms(mass_model: str = "rod", mutant: bool = False, symbolic: bool = False) -> bool:
    """The model's D*, C*, G* (built with J⁻¹Ẋ = q̇) equal eq. (3)'s literal forms (times δ³).

    Mutant: C* compared with the literal form without its J⁻ᵀC term.

    Args:
        mass_model: ``"rod"`` or ``"point"`` (the mass model).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
        symbolic: with masses, lengths and g as symbols.
    """
    arm = _model(mass_model, symbolic)
    R = {k: ring_matrix(arm.cs[k]) for k in ("D", "C", "G", "J", "Jdot", "adj_J")}
    delta_e = arm.cs["det_J"][0]
    delta = to_ring(delta_e)
    qd = [[to_ring(x)] for x in arm.qd]
    adjT = transpose(R["adj_J"])
    DA = _mul(_mul(adjT, R["D"]), R["adj_J"])
    Cstar_lit = _lin((-1, _mul(_mul(_mul(DA, R["Jdot"]), R["adj_J"]), _mul(R["J"], qd))),
                     (0 if mutant else delta**2, _mul(adjT, R["C"])))
    stored = {k: ring_matrix(arm.cs[k] * delta_e**p) for k, p in
              (("D_star", 2), ("C_star", 3), ("G_star", 1))}
    return (_zero(_lin((1, stored["D_star"]), (-1, DA))) and _zero(_lin((1, stored["C_star"]), (-1, Cstar_lit)))
            and _zero(_lin((1, stored["G_star"]), (-1, _mul(adjT, R["G"])))))


def determinant(mass_model: str = "rod", mutant: bool = False) -> bool:
    """det J = −l2 l3 sin q3 (l2 cos q2 + l3 cos(q2+q3)), from J by cofactors (mutant: + sign).

    Args:
        mass_model: ``"rod"`` or ``"point"`` (the mass model).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    arm = _model(mass_model)
    _, l2, l3 = sp.symbols("l1:4", positive=True)
    c2, c3 = sp.symbols("c2 c3", real=True)
    s2, s3 = sp.symbols("s2 s3", real=True)
    claim = (1 if mutant else -1) * l2 * l3 * s3 * (l2 * c2 + l3 * (c2 * c3 - s2 * s3))
    return normal_form(to_ring(arm.cs["J"].det(method="berkowitz") - claim)) == 0


def initial_position(mass_model: str = "rod", mutant: bool = False) -> bool:
    """fk(q0) = (3/10, 3/10, 1/2) exactly, as the paper states (mutant: q0 with q3 = +π/2).

    Args:
        mass_model: ``"rod"`` or ``"point"`` (the mass model).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    arm = derive(ArmParameters(mass_model=mass_model))
    q0 = (sp.pi / 4, sp.pi / 4, sp.pi / 2 if mutant else -sp.pi / 2)
    X0 = sp.simplify(arm.fk.subs(dict(zip(arm.q, q0))))
    return X0 == sp.Matrix([sp.Rational(3, 10), sp.Rational(3, 10), sp.Rational(1, 2)])


def operational_space(mass_model: str = "rod", mutant: bool = False) -> bool:
    """Λ = D*, μ + p = H* and J̄ = J⁻¹ for the arm (entries 3Λ, 3μ, 3J̄), exactly at 3 rational states of the
    torus, with Λ, μ + p, J̄ from the any-robot core (tdcsym.terms) and D*, H* from the Euler–Lagrange model
    (mutant: J D⁻¹ Jᵀ, Λ's inverse, claimed equal to D*).

    Args:
        mass_model: ``"rod"`` or ``"point"`` (the mass model).
        mutant: check the deliberately wrong statement of the docstring instead (it must fail: the check can fail).
    """
    from fractions import Fraction

    from tdcsym.kinematics import torus_point
    from tdcsym.ring import c, qd, s
    from tdcsym.robot import Robot
    from tdcsym.terms import exact, solve_exact

    params = ArmParameters(mass_model=mass_model)
    arm = derive(params)
    robot = Robot.from_params(params)
    ok = True
    for t, v in (((1, 2), (2, 1)), ((-3, 4), (1, 3)), ((2, 5), (-4, 5))):
        tt = [Fraction(*t), Fraction(t[1], t[0]), Fraction(-t[0], t[1] + 2)]
        vv = [Fraction(*v), Fraction(-v[1], 2), Fraction(v[0], 3)]
        e = exact(robot, "position", tt, vv)
        cs, ss = torus_point(tt)
        subs = {**dict(zip(c, map(sp.Rational, cs))), **dict(zip(s, map(sp.Rational, ss))),
                **dict(zip(qd, map(sp.Rational, vv)))}
        D_star = np.array(arm.cs["D_star"].xreplace(subs), dtype=object)
        H_star = np.array(arm.cs["H_star"].xreplace(subs), dtype=object).reshape(-1)
        Lam = solve_exact(e["Lambda"], np.eye(3, dtype=int).astype(object)) if mutant else e["Lambda"]
        J_inv = solve_exact(e["J"], np.eye(3, dtype=int).astype(object))
        ok &= bool(np.all(Lam - D_star == 0) and np.all(e["task_bias"] - H_star == 0)
                   and np.all(e["J_bar"] == J_inv))
    return ok


CHECKS = {claim: (number, globals()[check], method) for claim, (number, check, method) in CLAIMS.items()}
"""Each claim of ``derivations.arm.CLAIMS`` as (entry, its check, method): the check returns True when the claim
holds (``mutant=True``: a deliberately wrong statement, which must come out False)."""

__all__ = ["ARM_EVIDENCE", "CHECKS", "cartesian_dynamics", "coriolis_matrix", "determinant", "initial_position",
           "inertia_positive_definite", "inertia_symmetric", "jacobian", "operational_space", "skew_symmetry",
           "stored_cartesian_terms"]
