"""Closed forms for 3 × 3 matrices as CasADi SX: the eigenvalues of a symmetric matrix and the spectral radius of
any (the bound (41) along a run, and numeric's stability function)."""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["sym_eig3", "spectral_radius3"]


def sym_eig3(M: ca.SX) -> list[ca.SX]:
    """The eigenvalues of a symmetric 3×3 SX matrix ``M`` in closed form (trigonometric method), ascending."""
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
    big = ca.if_else(p > 0, qm + 2 * p * cos_phi, qm)
    small = ca.if_else(p > 0, qm - p * (cos_phi + np.sqrt(3) * sin_phi), qm)
    return [small, 3 * qm - big - small, big]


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
