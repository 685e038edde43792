"""Closed forms for 3 × 3 matrices as CasADi SX: the eigenvalues of a symmetric matrix and the spectral radius of
any (the bound (41) along a run, and numeric's stability function)."""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["sym_eig3", "spectral_radius3"]


def _cross(u: list, v: list) -> list:
    return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]


def _dot(u: list, v: list) -> ca.SX:
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def sym_eig3(M: ca.SX) -> list[ca.SX]:
    """The eigenvalues of a symmetric 3×3 SX matrix ``M`` in closed form, ascending, accurate to rounding also at a
    repeated eigenvalue.

    The trigonometric method alone loses √ε there (the cubic's roots are ill-conditioned at a double root: 6e-9 for
    eigenvalues (1/3, 1/3, 1)). So it only locates the isolated eigenvalue (the largest if r ≥ 0, else the smallest),
    whose eigenvector v comes from the cross product of two rows of M − λI; the isolated eigenvalue is then vᵀMv,
    and the other two are those of the 2×2 that M leaves on v's orthogonal complement, whose discriminant is a sum
    of squares (no cancellation).
    """
    p1 = M[0, 1] ** 2 + M[0, 2] ** 2 + M[1, 2] ** 2
    qm = (M[0, 0] + M[1, 1] + M[2, 2]) / 3
    p2 = (M[0, 0] - qm) ** 2 + (M[1, 1] - qm) ** 2 + (M[2, 2] - qm) ** 2 + 2 * p1
    p = ca.sqrt(p2 / 6)
    safe_p = ca.if_else(p > 0, p, 1)  # p = 0: M = qm·I, all eigenvalues qm
    # det B for B = (M − qm I)/p: the determinant of the shifted matrix over p³ (one division, not nine)
    a, b, c = M[0, 0] - qm, M[1, 1] - qm, M[2, 2] - qm
    det_shifted = a * b * c + 2 * M[0, 1] * M[1, 2] * M[0, 2] - a * M[1, 2] ** 2 - b * M[0, 2] ** 2 - c * M[0, 1] ** 2
    r = ca.fmin(1, ca.fmax(-1, det_shifted / (2 * safe_p**3)))
    phi = ca.acos(r) / 3
    # cos(φ + 2π/3) = −cos φ/2 − (√3/2) sin φ: sin and cos of one angle, which the C compiler fuses into sincos
    cos_phi, sin_phi = ca.cos(phi), ca.sin(phi)
    isolated = ca.if_else(r >= 0, qm + 2 * p * cos_phi, qm - p * (cos_phi + np.sqrt(3) * sin_phi))
    rows = [[M[i, j] - (isolated if i == j else 0) for j in range(3)] for i in range(3)]
    cands = [_cross(rows[0], rows[1]), _cross(rows[0], rows[2]), _cross(rows[1], rows[2])]
    norms = [_dot(x, x) for x in cands]
    pick01 = norms[0] >= norms[1]
    best = [ca.if_else(pick01, x, y) for x, y in zip(cands[0], cands[1])]
    n_best = ca.fmax(norms[0], norms[1])
    best = [ca.if_else(n_best >= norms[2], x, y) for x, y in zip(best, cands[2])]
    n_best = ca.fmax(n_best, norms[2])
    inv = 1 / ca.sqrt(ca.if_else(n_best > 0, n_best, 1))
    v = [x * inv for x in best]
    # u ⟂ v from the coordinate axis least aligned with v (|v0| < 0.7 or else |v1| ≤ 0.72), w = v × u
    axis = ca.fabs(v[0]) < 0.7
    u = _cross(v, [ca.if_else(axis, 1, 0), ca.if_else(axis, 0, 1), 0])
    inv_u = 1 / ca.sqrt(_dot(u, u))
    u = [x * inv_u for x in u]
    w = _cross(v, u)

    def quad(x, y):
        return _dot(x, [_dot([M[i, 0], M[i, 1], M[i, 2]], y) for i in range(3)])

    lam_v, a2, b2, d2 = quad(v, v), quad(u, u), quad(u, w), quad(w, w)
    half, dev = (a2 + d2) / 2, ca.sqrt(((a2 - d2) / 2) ** 2 + b2**2)
    lo, hi = ca.fmin(lam_v, half - dev), ca.fmax(lam_v, half + dev)
    mid = lam_v + 2 * half - lo - hi
    exact = ca.logic_and(p > 0, n_best > 0)
    return [ca.if_else(exact, lo, qm), ca.if_else(exact, mid, qm), ca.if_else(exact, hi, qm)]


def spectral_radius3(A: ca.SX) -> ca.SX:
    """max |eigenvalue| of a real 3×3 SX matrix, from its characteristic cubic in closed form.

    λ³ + aλ² + bλ + c with a = −tr A, b = Σ principal 2×2 minors, c = −det A; with λ = t − a/3,
    t³ + pt + q = 0. Three real roots (4p³ + 27q² ≤ 0): the trigonometric form. Otherwise one real
    root r (Cardano) and a complex pair of modulus √(−c/r), since the product of the roots is −c.
    """
    a = -(A[0, 0] + A[1, 1] + A[2, 2])
    b = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0] + A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]
         + A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1])
    c = -ca.det(A)
    p = b - a**2 / 3
    q = 2 * a**3 / 27 - a * b / 3 + c
    disc = 4 * p**3 + 27 * q**2
    # three real roots (p < 0 there)
    m = 2 * ca.sqrt(ca.fmax(-p / 3, 0))
    safe_p = ca.if_else(p < 0, p, -1)
    arg = ca.fmin(1, ca.fmax(-1, 3 * q / (2 * safe_p) * ca.sqrt(-3 / safe_p)))
    th = ca.acos(arg) / 3
    real3 = [ca.fabs(m * ca.cos(th - 2 * np.pi * k / 3) - a / 3) for k in range(3)]
    rho_real = ca.fmax(ca.fmax(real3[0], real3[1]), real3[2])
    # one real root and a complex pair
    root = ca.sqrt(ca.fmax(q**2 / 4 + p**3 / 27, 0))

    def cbrt(x):
        return ca.sign(x) * ca.fabs(x) ** (1.0 / 3)

    r = cbrt(-q / 2 + root) + cbrt(-q / 2 - root) - a / 3
    pair = ca.sqrt(ca.fabs(ca.if_else(r != 0, -c / r, 0)))
    rho_complex = ca.fmax(ca.fabs(r), pair)
    return ca.if_else(disc <= 0, rho_real, rho_complex)
