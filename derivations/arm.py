"""What the paper's derivation claims about the actual 3-link arm (eqs. (1)–(4)), and its instance model.

``CLAIMS`` are data: each claim, the entry it is about, the name of the check in ``tdcsym.prove.arm`` that decides
it (symbolically: every term a trig polynomial over the parameter symbols, equal as functions iff their normal
forms modulo c_i² + s_i² − 1 agree) and the method. ``instance_values`` gives the exact-rational values of the arm
that the instance rows of ``python -m tdcsym.prove`` substitute.
"""

from __future__ import annotations

import random

import sympy as sp

from tdcsym import ArmParameters, derive

CLAIMS = {
    "1: D symmetric": ("1", "inertia_symmetric", "symbolic (trig-polynomial normal form)"),
    "1: D positive definite": ("1", "inertia_positive_definite", "numeric, 2000 random states"),
    "1: C = C_mat q̇": ("1", "coriolis_matrix", "symbolic (trig-polynomial normal form)"),
    "1: Ḋ − 2C_mat skew-symmetric": ("1", "skew_symmetry", "symbolic (trig-polynomial normal form)"),
    "2: J = ∂fk/∂q": ("2", "jacobian", "symbolic (SymPy diff vs ring derivation)"),
    "2: det J = −l2 l3 s3 r (singular set)": ("2", "determinant", "symbolic (trig-polynomial normal form)"),
    "2: fk(q0) = (3/10, 3/10, 1/2)": ("2", "initial_position", "exact"),
    "3: D*Ẍ + C* + G* = J⁻ᵀ(Dq̈ + C + G)": ("3", "cartesian_dynamics", "symbolic (trig-polynomial normal form)"),
    "3: stored D*, C*, G* = printed (3)": ("3", "stored_cartesian_terms", "symbolic (trig-polynomial normal form)"),
    "3Λ: Λ = D*, μ + p = H*, J̄ = J⁻¹ (Euler–Lagrange D*, H* vs the any-robot core)":
        ("3Λ", "operational_space", "exact (rational points of the torus)"),
}
# what each claim's check is evidence of (tdcsym.prove's status words); the rest are symbolic or exact
# identities, "proved"
ARM_EVIDENCE = {"1: D positive definite": "checked numerically",
                "3Λ: Λ = D*, μ + p = H*, J̄ = J⁻¹ (Euler–Lagrange D*, H* vs the any-robot core)": "checked exactly"}


def _rational_angle(rng: random.Random) -> tuple[sp.Rational, sp.Rational]:
    u = sp.Rational(rng.randint(-9, 9), rng.randint(10, 19))
    return (1 - u**2) / (1 + u**2), 2 * u / (1 + u**2)  # (cos, sin) exactly on the unit circle


def instance_values(rng: random.Random, free: dict) -> dict:
    """The instance model of the paper's derivation: exact-rational D*, H*, J, … of the Table 1 arm (rods) at
    two random states (t and t − T) where J is invertible, D̂* = D*, D̄* = α*I, K_P = 100I, K_D = 20I.

    Args:
        rng: the random source of the state.
        free: random exact values of every declared symbol (the gains are read from it).
    """
    from tdcsym.ring import c, qd, s

    from . import base as b

    arm = derive(ArmParameters())
    vals: dict = {}
    # physical signs: α* > 0, k_T > 0 (the identities hold for any sign; the instance is the arm's)
    vals[b.alpha], vals[b.k_T] = abs(free[b.alpha]), abs(free[b.k_T])
    for key_D, key_H, key_M, key_Dh, key_Hh in ((b.D_star, b.H_star, b.M_KT, b.D_hat, b.H_hat),
                                                (b.D_star_prev, b.H_star_prev, b.M_KT_prev, b.D_hat_prev,
                                                 b.H_hat_prev)):
        sub = {}
        while True:
            for i in range(3):
                sub[c[i]], sub[s[i]] = _rational_angle(rng)
                sub[qd[i]] = sp.Rational(rng.randint(-20, 20), 10)
            if arm.cs["det_J"][0].xreplace(sub) != 0:
                break
        Dst, Hst, J = (arm.cs[k].xreplace(sub) for k in ("D_star", "H_star", "J"))
        vals[key_D], vals[key_H], vals[key_Dh], vals[key_Hh] = Dst, Hst, Dst, Hst
        vals[key_M] = J.T.inv() * free[b.K_T] * J.T
        if key_D is b.D_star:
            vals[b.J], vals[b.J_T], vals[b.J_dot] = J, J.T, arm.cs["Jdot"].xreplace(sub)
            vals[b.D] = arm.cs["D"].xreplace(sub)
    vals[b.D_bar] = vals[b.alpha] * sp.eye(3)
    vals[b.K_P], vals[b.K_D] = 100 * sp.eye(3), 20 * sp.eye(3)
    return vals
