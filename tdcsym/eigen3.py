"""Closed forms for 3 × 3 matrices as CasADi SX: the eigenvalues of a symmetric matrix and the spectral radius of
any (the bound (41) along a run, and numeric's stability function)."""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.polynomial import Chebyshev, Polynomial

__all__ = ["sym_eig3", "spectral_radius3", "has_block"]


def _cross(u: list, v: list) -> list:
    return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]


def _dot(u: list, v: list) -> ca.SX:
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


# cos(arccos(s)/3) on 0 ≤ s ≤ 1: the largest root x of 4x³ − 3x = s (the Chebyshev cube), smooth there (its branch
# point is at s = −1), so its interpolant of degree 10 is within 4e-11 — and sym_eig3 only takes an eigenvector
# from it, whose error enters the eigenvalues squared (measured: degree 6 gives 2e-14, 8 and more rounding)
_COS_THIRD = Chebyshev.interpolate(lambda s: np.cos(np.arccos(s) / 3), 10, domain=[0, 1]).convert(kind=Polynomial).coef


def _estrin(coef, s):
    """Σ coef_k s^k by Estrin's scheme: pairs at each power s, s², s⁴, … (a few levels, not one per degree)."""
    terms, power = list(coef), s
    while len(terms) > 1:
        terms = [terms[i] + terms[i + 1] * power if i + 1 < len(terms) else terms[i] for i in range(0, len(terms), 2)]
        power = power * power
    return terms[0]


def _isolated(M: ca.SX) -> int | None:
    """The first index of a 3×3 SX matrix whose two off-diagonal entries in its row are structural zeros, or None."""
    return next((i for i in range(3) if all(M[i, j].is_zero() for j in range(3) if j != i)), None)


def has_block(M: ca.SX) -> bool:
    """Whether the symmetric 3×3 SX matrix ``M`` is 1 + 2×2 block diagonal by structural zeros, so that
    ``sym_eig3`` takes its eigenvalues with one square root and no cubic.

    Args:
        M: the matrix.
    """
    return _isolated(M) is not None


def _block(M: ca.SX) -> list[ca.SX] | None:
    """The ascending eigenvalues of a symmetric 3×3 ``M`` that is 1 + 2×2 block diagonal by structural zeros (the
    isolated entry and (a + d)/2 ± √(((a − d)/2)² + b²) of the block), or None."""
    i = _isolated(M)
    if i is not None:
        j, k = (x for x in range(3) if x != i)
        half, dev = (M[j, j] + M[k, k]) / 2, ca.sqrt(((M[j, j] - M[k, k]) / 2) ** 2 + M[j, k] ** 2)
        lo, hi = ca.fmin(M[i, i], half - dev), ca.fmax(M[i, i], half + dev)
        return [lo, M[i, i] + 2 * half - lo - hi, hi]
    return None


def sym_eig3(M: ca.SX) -> list[ca.SX]:
    """The eigenvalues of a symmetric 3×3 SX matrix ``M`` in closed form, ascending, accurate to rounding also at a
    repeated eigenvalue; no transcendental function (the bound (41) takes it at every sample).

    With q = tr M/3 and p² = ‖M − qI‖²_F/6, B = (M − qI)/p has the eigenvalues 2cos(φ + 2πk/3), cos 3φ = det B/2
    (the trigonometric method). That method alone loses √ε at a repeated eigenvalue (the cubic's roots are
    ill-conditioned at a double root: 6e-9 for eigenvalues (1/3, 1/3, 1)). So it only locates the isolated
    eigenvalue β of B (the largest if det B ≥ 0, else the smallest: β = ±2x with 4x³ − 3x = |det B|/2, x ≥ √3/2,
    well conditioned, by a polynomial); its eigenvector v is the largest cross product of two rows of B − βI, the
    eigenvalue itself the Rayleigh quotient vᵀBv/vᵀv, and the other two are those of the 2×2 that B leaves on v's
    orthogonal complement (spanned by u = v × e and w = v × u, |w|² = |v|²|u|²), whose discriminant is a sum of
    squares (no cancellation). B's entries are of order one, so nothing over- or underflows.

    Where an index's two off-diagonal entries are structural zeros (``is_zero``: the paper's arm's mobility in its
    first joint's frame, ``terms.turned_mobility``), M is a 1 + 2×2 block matrix and its eigenvalues are the
    isolated diagonal entry and the 2×2 block's closed form: one square root, no cubic.
    """
    block = _block(M)
    if block is not None:
        return block
    qm = (M[0, 0] + M[1, 1] + M[2, 2]) / 3
    a, b, c = M[0, 0] - qm, M[1, 1] - qm, M[2, 2] - qm
    p = ca.sqrt((a**2 + b**2 + c**2 + 2 * (M[0, 1] ** 2 + M[0, 2] ** 2 + M[1, 2] ** 2)) * (1 / 6))
    ip = 1 / ca.if_else(p > 0, p, 1)  # p = 0: M = qI, all eigenvalues q
    shifted = [[a, M[0, 1], M[0, 2]], [M[0, 1], b, M[1, 2]], [M[0, 2], M[1, 2], c]]
    B = [[x * ip for x in row] for row in shifted]
    # det B from B's entries, of order one (det(M − qI)/p³ would overflow where M's entries reach 1e103)
    det_B = (B[0][0] * B[1][1] * B[2][2] + 2 * B[0][1] * B[1][2] * B[0][2]
             - B[0][0] * B[1][2] ** 2 - B[1][1] * B[0][2] ** 2 - B[2][2] * B[0][1] ** 2)
    r = ca.fmin(1, ca.fmax(-1, det_B / 2))
    beta = ca.if_else(r >= 0, 2, -2) * _estrin(_COS_THIRD, ca.fabs(r))
    rows = [[B[i][j] - (beta if i == j else 0) for j in range(3)] for i in range(3)]
    cands = [_cross(rows[0], rows[1]), _cross(rows[0], rows[2]), _cross(rows[1], rows[2])]
    norms = [_dot(x, x) for x in cands]
    pick01 = norms[0] >= norms[1]
    best = [ca.if_else(pick01, x, y) for x, y in zip(cands[0], cands[1])]
    n01 = ca.fmax(norms[0], norms[1])
    v = [ca.if_else(n01 >= norms[2], x, y) for x, y in zip(best, cands[2])]
    nv = ca.fmax(n01, norms[2])
    # u ⟂ v from the coordinate axis least aligned with v (v0² < 0.49|v|², or else v1² ≤ 0.51|v|²), w = v × u
    axis = v[0] ** 2 < 0.49 * nv
    u = _cross(v, [ca.if_else(axis, 1, 0), ca.if_else(axis, 0, 1), 0])
    w = _cross(v, u)
    inv_v, inv_u = 1 / ca.if_else(nv > 0, nv, 1), 1 / _dot(u, u)
    Bv, Bu, Bw = ([_dot(B[i], x) for i in range(3)] for x in (v, u, w))
    lam_v, a2, d2 = _dot(v, Bv) * inv_v, _dot(u, Bu) * inv_u, _dot(w, Bw) * (inv_u * inv_v)
    b2_sq = _dot(u, Bw) ** 2 * (inv_u * inv_u * inv_v)
    half, dev = (a2 + d2) / 2, ca.sqrt(((a2 - d2) / 2) ** 2 + b2_sq)
    lo, hi = ca.fmin(lam_v, half - dev), ca.fmax(lam_v, half + dev)
    mid = lam_v + 2 * half - lo - hi
    exact = ca.logic_and(p > 0, nv > 0)
    return [ca.if_else(exact, qm + p * x, qm) for x in (lo, mid, hi)]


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
