"""The rigid-body algorithms of a serial chain, written once over any number type (eqs. 1–2 for any robot).

One core, several backends (as adam's): the same code runs on CasADi SX scalars (what ``tdcsym.terms`` compiles),
on exact rationals (``fractions.Fraction``: the instance-level proofs), on dual numbers over the rationals (exact
time derivatives, for Ḋ) and on floats. Matrices are numpy object arrays, so only +, −, × of the number type are
used; cos q_i and sin q_i come in as inputs (c_i, s_i), so no backend needs trigonometry.

For body k (centre of mass x_k, mass m_k, world inertia I_k = R_k I_k⁰ R_kᵀ) with point Jacobian Jv_k and
angular Jacobian Jw_k (columns j ≤ k: z_j × (x − a_j), z_j for a revolute joint j with world axis z_j through a_j;
z_j, 0 for a prismatic one):

    D     = Σ_k m_k Jv_kᵀ Jv_k + Jw_kᵀ I_k Jw_k  (+ the armature on the diagonal), computed as the
            composite-rigid-body algorithm does (subtree spatial inertias; ``_composite_inertia``)
    C     = by the recursive Newton–Euler passes at q̈ = 0, g = 0 (O(n))
    q̈     = D⁻¹(τ − C − G) by the articulated-body algorithm (``articulated_body``, O(n), in the bodies' own
            frames: the plant of every chain, ``terms.ABA_FROM``)
    C_mat = Σ_k m_k Jv_kᵀ J̇v_k + Jw_kᵀ (I_k J̇w_k + [ω_k]× I_k Jw_k)      (Ḋ − 2 C_mat is skew; C = C_mat q̇),
            formed in O(n²) by composites as D is (``_coriolis_matrix``)
    G     = −Σ_k m_k Jv_kᵀ g,    V = −Σ_k m_k gᵀ x_k

J̇ is formed from ż_j = ω × z_j and the point velocities, so nothing is differentiated symbolically. This C_mat
is the Jacobian factorisation (Pinocchio's ``computeCoriolisMatrix``); the 3-link arm's ``tdcsym.model`` uses the
Christoffel one. Both give the same C and the skew property; they may differ as matrices.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache

import numpy as np

from .robot import Robot

__all__ = ["Constants", "constants", "terms", "articulated_body", "Dual", "torus_point", "TASKS", "DEFAULT_TASK"]

TASKS = ("position", "pose")
DEFAULT_TASK = "position"
"""The task of every command and API when none is given (simulate, stability, codegen, prove --urdf, sweeps): one
default, so that what is exported is what was simulated."""


@dataclass(frozen=True, eq=False)
class Constants:
    """A robot's numbers in one number type: per joint the origin (R, p), axis, mass, com, inertia; the tool
    frame and gravity; ``revolute`` flags."""

    R0: tuple
    """Per joint, its frame's rotation in the parent body's frame."""
    p0: tuple
    """Per joint, its frame's origin in the parent's frame."""
    axis: tuple
    """Per joint, its axis."""
    mass: tuple
    """Per body, its mass."""
    com: tuple
    """Per body, its centre of mass."""
    inertia: tuple
    """Per body, its inertia about the com."""
    tool_R: np.ndarray
    """The tool frame's rotation in the last body's frame."""
    tool_p: np.ndarray
    """The tool point in the last body's frame."""
    gravity: np.ndarray
    """Gravity (world frame)."""
    revolute: tuple
    """Per joint, revolute (True) or prismatic."""
    armature: tuple
    """Per joint, the reflected rotor inertia."""


def _rational(x: float) -> Fraction:
    """The rational a float stands for: one with a denominator ≤ 10⁶ that rounds to it (m l²/12 = 5/24 for
    Table 1's link 1), else the decimal it prints as (0.089159); 0.3 → 3/10 either way, as ``tdcsym.model``
    reads Table 1. Both round back to x exactly, so the exact and the float models are the same robot."""
    x = float(x)
    simple = Fraction(x).limit_denominator(10**6)
    return simple if float(simple) == x else Fraction(repr(x))


def _rational_rotation(R: np.ndarray) -> np.ndarray:
    """An exactly orthogonal rational rotation within rounding of R: from R's quaternion, rationalised
    (R(w, x, y, z)/|q|² is orthogonal for any rational q)."""
    R = np.asarray(R, dtype=float)
    if np.array_equal(R, np.round(R)):  # a signed permutation, e.g. the identity: already exact
        return np.array([[Fraction(int(v)) for v in row] for row in R], dtype=object)
    t = np.trace(R)
    if t > 0:
        w = np.sqrt(1 + t) / 2
        x, y, z = (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        v = np.zeros(3)
        v[i] = np.sqrt(max(1 + R[i, i] - R[j, j] - R[k, k], 0.0)) / 2
        w = (R[k, j] - R[j, k]) / (4 * v[i])
        v[j] = (R[j, i] + R[i, j]) / (4 * v[i])
        v[k] = (R[k, i] + R[i, k]) / (4 * v[i])
        x, y, z = v
    w, x, y, z = (_rational(a) for a in (w, x, y, z))
    n = w * w + x * x + y * y + z * z
    return np.array([[w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]], dtype=object) / n


def _rational_unit(u: np.ndarray) -> np.ndarray:
    """An exactly unit rational vector within rounding of u (inverse stereographic projection)."""
    u = np.asarray(u, dtype=float)
    if np.count_nonzero(u) == 1:
        return np.array([Fraction(int(np.sign(v))) for v in u], dtype=object)
    sign = 1 if u[2] >= 0 else -1  # project from the pole opposite u
    X, Y = _rational(u[0] / (1 + sign * u[2])), _rational(u[1] / (1 + sign * u[2]))
    r = X * X + Y * Y
    return np.array([2 * X / (1 + r), 2 * Y / (1 + r), sign * (1 - r) / (1 + r)], dtype=object)


def _float_rotation(R) -> np.ndarray:
    """R as floats, entries below one rounding unit of 1 (2⁻⁵³) made 0: cos(π/2) in floating point is 6.1e-17, not
    0, and a zero that stays a number costs a multiplication wherever the rotation is applied (the bodies'
    rotations are then products of constants and sparse joint rotations that fold)."""
    A = np.asarray(R, dtype=float)
    return np.where(np.abs(A) < 2.0 ** -53, 0.0, A).astype(object)


@lru_cache(maxsize=64)
def constants(robot: Robot, exact: bool) -> Constants:
    """The robot's numbers as floats, or (``exact``) as rationals with exactly orthogonal rotations and exactly
    unit axes (so the exact checks hold without rounding residue)."""
    if exact:
        num, rot, unit = _rational, _rational_rotation, _rational_unit
    else:
        num, rot, unit = float, _float_rotation, (lambda u: np.asarray(u, dtype=float).astype(object))

    def vec(v):
        return np.array([num(x) for x in v], dtype=object)

    def mat(M):
        return np.array([[num(x) for x in row] for row in M], dtype=object)

    js = robot.joints
    return Constants(
        R0=tuple(rot(j.origin_rotation) for j in js), p0=tuple(vec(j.origin_translation) for j in js),
        axis=tuple(unit(j.axis) for j in js), mass=tuple(num(j.body.mass) for j in js),
        com=tuple(vec(j.body.com) for j in js), inertia=tuple(mat(j.body.inertia) for j in js),
        tool_R=rot(robot.tool_rotation), tool_p=vec(robot.tool_translation), gravity=vec(robot.gravity),
        revolute=tuple(j.type == "revolute" for j in js), armature=tuple(num(j.armature) for j in js))


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]], dtype=object)


def _skew(w):
    z = w[0] * 0
    return np.array([[z, -w[2], w[1]], [w[2], z, -w[0]], [-w[1], w[0], z]], dtype=object)


def _axis_rotation(u, c, s):
    """Rotation by the angle (cos c, sin s) about the unit axis u: c I + s [u]× + (1 − c) u uᵀ."""
    one = c * 0 + 1
    return c * np.eye(3, dtype=object) * one + s * _skew(u) + (one - c) * np.outer(u, u)


def terms(K: Constants, c, s, q, qd, task: str = "position") -> dict[str, np.ndarray]:
    """D, C_mat, C, G, potential, fk, orientation, J, Jdot of the chain at (c, s, q, q̇) — c_i, s_i the cosine
    and sine of revolute joint i (ignored for prismatic joints), q_i the joint values (used by prismatic joints
    only), all in one number type. ``task`` "position" (J: 3×n, the tool point) or "pose" (J: 6×n, the tool
    point's velocity stacked on the angular velocity, the geometric Jacobian in the world frame).

    Args:
        K: the robot's numbers (``Constants``) in the number type used.
        c: cos q_i.
        s: sin q_i.
        q: the joint values.
        qd: q̇ (the velocity terms C, C_mat, J̇).
        task: ``"position"`` or ``"pose"``.
    """
    if task not in TASKS:
        raise ValueError(f"task must be one of {TASKS}, got {task!r}")
    n = len(K.mass)
    zero = qd[0] * 0
    R = np.eye(3, dtype=object) * (zero + 1)
    p = np.array([zero] * 3, dtype=object)
    w = np.array([zero] * 3, dtype=object)  # angular velocity of the current body
    z_axes, anchors, anchor_vel, omegas, bodies = [], [], [], [], []
    v = np.array([zero] * 3, dtype=object)  # velocity of the current frame's origin
    a = np.array([zero] * 3, dtype=object)  # its acceleration at q̈ = 0 (for C by Newton–Euler)
    wd = np.array([zero] * 3, dtype=object)  # ω̇ of the current body at q̈ = 0
    newton_euler = []  # per body: (com, force m a, moment I ω̇ + ω × Iω)
    for k in range(n):
        p_new = p + R @ K.p0[k]
        r = p_new - p
        v = v + _cross(w, r)
        a = a + _cross(wd, r) + _cross(w, _cross(w, r))
        p = p_new
        R = R @ K.R0[k]
        z = R @ K.axis[k]
        z_axes.append(z)
        anchors.append(p)
        anchor_vel.append(v)
        if K.revolute[k]:
            R = R @ _axis_rotation(K.axis[k], c[k], s[k])
            wd = wd + _cross(w, z) * qd[k]  # ż = ω_parent × z
            w = w + z * qd[k]
        else:  # the new origin, as a point of the parent body, moves with it; and slides along z
            zd = _cross(w, z)
            a = a + (_cross(wd, z) + _cross(w, zd)) * q[k] + 2 * zd * qd[k]
            v = v + zd * q[k] + z * qd[k]
            p = p + z * q[k]
        omegas.append(w)
        x = p + R @ K.com[k]
        I_world = R @ K.inertia[k] @ R.T
        bodies.append((x, v + _cross(w, x - p), I_world))
        rx = x - p
        a_x = a + _cross(wd, rx) + _cross(w, _cross(w, rx))
        newton_euler.append((x, K.mass[k] * a_x, I_world @ wd + _cross(w, I_world @ w)))
    tip = p + R @ K.tool_p
    tip_vel = v + _cross(w, tip - p)

    def point_jacobian(k: int, x, xdot):
        """Jv and J̇v of a point x (velocity ẋ) on body k: columns j ≤ k."""
        Jv = np.empty((3, n), dtype=object)
        Jvd = np.empty((3, n), dtype=object)
        for j in range(n):
            if j > k:
                Jv[:, j], Jvd[:, j] = zero, zero
            elif K.revolute[j]:
                zd = _cross(omegas[j], z_axes[j])
                Jv[:, j] = _cross(z_axes[j], x - anchors[j])
                Jvd[:, j] = _cross(zd, x - anchors[j]) + _cross(z_axes[j], xdot - anchor_vel[j])
            else:
                Jv[:, j], Jvd[:, j] = z_axes[j], _cross(omegas[j], z_axes[j])
        return Jv, Jvd

    def angular_jacobian(k: int):
        Jw = np.empty((3, n), dtype=object)
        Jwd = np.empty((3, n), dtype=object)
        for j in range(n):
            if j <= k and K.revolute[j]:
                Jw[:, j], Jwd[:, j] = z_axes[j], _cross(omegas[j], z_axes[j])
            else:
                Jw[:, j], Jwd[:, j] = zero, zero
        return Jw, Jwd

    # C by the backward Newton–Euler pass (O(n)): the force and moment each joint transmits, projected on its
    # axis; an independent route from C_mat q̇ (the exact checks compare them)
    C = np.full(n, zero, dtype=object)
    force = np.array([zero] * 3, dtype=object)
    moment = np.array([zero] * 3, dtype=object)  # about the anchor of the joint below
    for k in range(n - 1, -1, -1):
        x, f_k, n_k = newton_euler[k]
        if k + 1 < n:
            moment = moment + _cross(anchors[k + 1] - anchors[k], force)
        force = force + f_k
        moment = moment + n_k + _cross(x - anchors[k], f_k)
        C[k] = z_axes[k] @ (moment if K.revolute[k] else force)
    # the joints' world twists and the subtree inertias, once for D and C_mat
    xi = [_twist(z, a, rev, zero) for z, a, rev in zip(z_axes, anchors, K.revolute)]
    composites = _composite_inertias(K, bodies)
    D = _composite_inertia(K, composites, xi, zero)
    C_mat = _coriolis_matrix(K, bodies, composites, xi, anchors, anchor_vel, omegas, z_axes, zero)
    G = np.full(n, zero, dtype=object)
    V = zero
    for k, (x, xdot, _) in enumerate(bodies):
        Jv, _ = point_jacobian(k, x, xdot)
        G = G - K.mass[k] * (Jv.T @ K.gravity)
        V = V - K.mass[k] * (K.gravity @ x)
    Jt, Jtd = point_jacobian(n - 1, tip, tip_vel)
    if task == "pose":
        Jw, Jwd = angular_jacobian(n - 1)
        Jt, Jtd = np.vstack([Jt, Jw]), np.vstack([Jtd, Jwd])
    return {"D": D, "C_mat": C_mat, "C": C, "G": G, "potential": V,
            "fk": tip, "orientation": R @ K.tool_R, "J": Jt, "Jdot": Jtd, "anchors": anchors}


def _composite_inertias(K: Constants, bodies: list) -> list:
    """The subtree sums M^c_i = Σ_{l ≥ i} M_l of the bodies' spatial inertias at the world origin
    (``_spatial_inertia``), which the CRBA's D and the composite C_mat both read."""
    out, Mc = [None] * len(bodies), None
    for i in range(len(bodies) - 1, -1, -1):
        x, _, I = bodies[i]
        M = _spatial_inertia(K.mass[i], x, I)
        Mc = out[i] = M if Mc is None else Mc + M
    return out


def _composite_inertia(K: Constants, composites: list, xi: list, zero) -> np.ndarray:
    """D by the composite-rigid-body algorithm, in the world frame at its origin: body l's spatial inertia
    M_l = [[I − m[x]×², m[x]×], [−m[x]×, m 1]] (twists (ω, v_O)), the subtree sums M^c_i = Σ_{l ≥ i} M_l
    (``composites``), joint twists ξ_j = (z_j, a_j × z_j) (revolute) or (0, z_j) (prismatic),
    D_ij = ξ_iᵀ M^c_max(i,j) ξ_j (+ armature)."""
    n = len(xi)
    D = np.full((n, n), zero, dtype=object)
    for i in range(n - 1, -1, -1):
        F = composites[i] @ xi[i]
        for j in range(i + 1):
            D[i, j] = D[j, i] = xi[j] @ F
        D[i, i] = D[i, i] + K.armature[i]
    return D


def _coriolis_matrix(K: Constants, bodies: list, composites: list, xi: list, anchors: list, anchor_vel: list,
                     omegas: list, z_axes: list, zero) -> np.ndarray:
    """C_mat = Σ_k m_k Jv_kᵀ J̇v_k + Jw_kᵀ(I_k J̇w_k + [ω_k]× I_k Jw_k) (the Jacobian factorisation) in O(n²), by
    composites as the CRBA forms D: with the world twists ξ_j (``_twist``), their rates ξ̇_j and, per body, its
    spatial inertia M_k at the origin and B_k = [[[ω_k]× I_k − m_k [x_k]×[ẋ_k]×, 0], [−m_k [ẋ_k]×, 0]] (so that
    body k's term is J_kᵀ(M_k J̇_k + B_k J_k)), C_ij = ξ_iᵀ(M^c_l ξ̇_j + B^c_l ξ_j) with l = max(i, j) and M^c_l
    (``composites``), B^c_l the sums over the bodies l and beyond. The same matrix as the sum over bodies (exactly,
    over the rationals)."""
    n = len(bodies)
    xi_dot = []
    for z, a, a_dot, w, rev in zip(z_axes, anchors, anchor_vel, omegas, K.revolute):
        z_dot = _cross(w, z)  # z is fixed in the parent, which turns at ω (ω × z: the joint's own spin adds 0)
        xi_dot.append(np.concatenate([z_dot, _cross(a_dot, z) + _cross(a, z_dot)]) if rev else
                      np.concatenate([np.array([zero] * 3, dtype=object), z_dot]))
    C = np.full((n, n), zero, dtype=object)
    Bc = None
    for l in range(n - 1, -1, -1):
        x, x_dot, I = bodies[l]
        m = K.mass[l]
        X, Xd = _skew(x), _skew(x_dot)
        Z = np.full((3, 3), zero, dtype=object)
        B = np.block([[_skew(omegas[l]) @ I - m * (X @ Xd), Z], [-m * Xd, Z]])
        Bc, Mc = B if Bc is None else Bc + B, composites[l]
        F = Mc @ xi_dot[l] + Bc @ xi[l]
        for i in range(l + 1):  # column l, rows i ≤ l
            C[i, l] = xi[i] @ F
        a, b = Mc.T @ xi[l], Bc.T @ xi[l]
        for j in range(l):  # row l, columns j < l
            C[l, j] = a @ xi_dot[j] + b @ xi[j]
    return C


def _twist(z, a, revolute: bool, zero) -> np.ndarray:
    """A joint's unit twist (ω, v_O) in the world frame: (z, a × z) for a revolute joint with axis z through a,
    (0, z) for a prismatic one."""
    if revolute:
        return np.concatenate([z, _cross(a, z)])
    return np.concatenate([np.array([zero] * 3, dtype=object), z])


def _spatial_inertia(m, x, I) -> np.ndarray:
    """The spatial inertia at the world origin of a body of mass m, centre of mass x and world inertia I about it
    (twists (ω, v_O), wrenches (n_O, f)): [[I − m[x]×², m[x]×], [−m[x]×, m 1]]."""
    X = _skew(x)
    return np.block([[I - m * (X @ X), m * X], [-m * X, m * np.eye(3, dtype=int).astype(object)]])


def _upper(M: np.ndarray) -> np.ndarray:
    """M's upper triangle, mirrored: a symmetric matrix with one expression per pair of entries (the lower ones of
    M are left unused, so an expression graph drops them)."""
    A = M.copy()
    for i in range(M.shape[0]):
        for j in range(i + 1, M.shape[0]):
            A[j, i] = A[i, j]
    return A


def _motion_cross(v, u):
    """v ×ₘ u of two twists (ω, v_O)."""
    return np.concatenate([_cross(v[:3], u[:3]), _cross(v[:3], u[3:]) + _cross(v[3:], u[:3])])


def _force_cross(v, f):
    """v ×* f of a twist and a wrench (n_O, f)."""
    return np.concatenate([_cross(v[:3], f[:3]) + _cross(v[3:], f[3:]), _cross(v[:3], f[3:])])


def _is_signed_permutation(R) -> bool:
    """Every row of R one ±1 and zeros (a rotation that only permutes axes and flips signs: free to apply)."""
    return all(sorted(abs(x) for x in row) == [0, 0, 1] for row in R)


class _PlaneRotation:
    """Rot(±e_k, q): [[c, −s], [s, c]] in the coordinate plane (i, j) = (k + 1, k + 2) mod 3, the identity on e_k.
    Its congruence R X Rᵀ in 2 × 2 terms: X's trace and skew part there stay, its symmetric traceless part turns by
    2q — with cos 2q / 2 and sin 2q / 2 formed once per joint, about half the products of R X Rᵀ as matrices."""

    __slots__ = ("i", "j", "c", "s", "half", "c2h", "s2h", "c2", "s2")

    def __init__(self, k: int, c, s, half, turned: tuple | None = None):
        self.i, self.j, self.c, self.s, self.half = (k + 1) % 3, (k + 2) % 3, c, s, half
        if turned is None:
            c2h, s2h = (c * c - s * s) * half, c * s
            turned = c2h, s2h, c2h + c2h, s2h + s2h
        self.c2h, self.s2h, self.c2, self.s2 = turned

    @property
    def T(self) -> _PlaneRotation:
        """The inverse: the rotation by −q."""
        return _PlaneRotation((self.i + 2) % 3, self.c, -self.s, self.half, (self.c2h, -self.s2h, self.c2, -self.s2))

    def __matmul__(self, x):
        """R x for a vector or a matrix x (its rows i and j mixed)."""
        y = np.array(x, dtype=object)
        y[self.i], y[self.j] = self.c * x[self.i] - self.s * x[self.j], self.s * x[self.i] + self.c * x[self.j]
        return y

    def congruent(self, X, symmetric: bool):
        """R X Rᵀ of a 3×3 X (with ``symmetric``, X = Xᵀ read from its upper triangle, and the result one
        expression per pair)."""
        i, j, c, s, c2h, s2h = self.i, self.j, self.c, self.s, self.c2h, self.s2h
        k = 3 - i - j
        a, b, d, e = X[i, i], X[min(i, j), max(i, j)] if symmetric else X[i, j], X[j, i], X[j, j]
        diff, mean = a - e, (a + e) * self.half
        Y = np.array(X, dtype=object)  # X_kk stays; the third column and row turn as vectors
        Y[i, k], Y[j, k] = c * X[i, k] - s * X[j, k], s * X[i, k] + c * X[j, k]
        if symmetric:
            m, n = diff * c2h - b * self.s2, diff * s2h + b * self.c2
            Y[i, i], Y[j, j], Y[i, j], Y[j, i], Y[k, i], Y[k, j] = mean + m, mean - m, n, n, Y[i, k], Y[j, k]
            return Y
        Y[k, i], Y[k, j] = c * X[k, i] - s * X[k, j], s * X[k, i] + c * X[k, j]
        turn = b + d
        m, n, w = diff * c2h - turn * s2h, diff * s2h + turn * c2h, (b - d) * self.half
        Y[i, i], Y[j, j], Y[i, j], Y[j, i] = mean + m, mean - m, n + w, n - w
        return Y


def _is_coordinate_axis(u) -> bool:
    return sorted(abs(x) for x in u) == [0, 0, 1]


def _joint_rotation(K: Constants, k: int, c, s) -> tuple:
    """Body k's orientation in its parent's frame, R0_k·Rot(axis_k, q_k), as the factors to apply, the last first:
    R0_k on its own where it is a signed permutation (a product with it then costs nothing), else multiplied into
    the joint's rotation (a prismatic joint has none); about a coordinate axis the joint's rotation is a
    ``_PlaneRotation``."""
    permutes = _is_signed_permutation(K.R0[k])
    if not K.revolute[k]:
        return (K.R0[k],)
    u = K.axis[k]
    if permutes and _is_coordinate_axis(u):
        axis = next(i for i in range(3) if u[i] != 0)
        one = c[k] * 0 + 1
        E = _PlaneRotation(axis, c[k], s[k] if u[axis] > 0 else -s[k], one / 2)
    else:
        E = _axis_rotation(u, c[k], s[k])
    return (K.R0[k], E) if permutes else (K.R0[k] @ E,)


def _rotate(rot: tuple, x, inverse: bool = False):
    """(Π rot) x, or (Π rot)ᵀ x with ``inverse``, for a vector or a matrix x (``_joint_rotation``'s factors)."""
    for m in (rot if inverse else reversed(rot)):
        x = (m.T if inverse else m) @ x
    return x


def _rotate_congruent(rot: tuple, A, symmetric: bool = False):
    """(Π rot) A (Π rot)ᵀ of a 3×3 A (``symmetric``: A = Aᵀ, and so the result)."""
    for m in reversed(rot):
        A = m.congruent(A, symmetric) if isinstance(m, _PlaneRotation) else m @ A @ m.T
    return A


def _motion_to_child(rot: tuple, r, v):
    """A twist (ω, v_O) in the parent's frame at its origin, in the child's frame at the child's origin r (in the
    parent's frame) and orientation ``rot``: (Eᵀω, Eᵀ(v_O − r × ω))."""
    w = v[:3]
    return np.concatenate([_rotate(rot, w, True), _rotate(rot, v[3:] - _cross(r, w), True)])


def _force_to_parent(rot: tuple, r, f):
    """A wrench (n, f) in the child's frame, in the parent's frame at its origin: (E n + r × E f, E f)."""
    force = _rotate(rot, f[3:])
    return np.concatenate([_rotate(rot, f[:3]) + _cross(r, force), force])


def _inertia_to_parent(rot: tuple, r, M):
    """Xᵀ M X of a symmetric spatial inertia M in the child's frame (X the twists' parent → child map): rotated
    blockwise, then moved by r: [[A, B], [Bᵀ, C]] → [[A + [r]×Bᵀ − T[r]×, T], [Tᵀ, C]], T = B + [r]×C."""
    A, B, C = (_upper(_rotate_congruent(rot, M[:3, :3], True)), _rotate_congruent(rot, M[:3, 3:]),
               _upper(_rotate_congruent(rot, M[3:, 3:], True)))
    rx = _skew(r)
    T = B + rx @ C
    return _upper(np.block([[_upper(A + rx @ B.T - T @ rx), T], [T.T, C]]))


def articulated_body(K: Constants, c, s, q, qd, tau, payload=None) -> np.ndarray:
    """q̈ of eq. (1), D q̈ + C + G = τ, by the articulated-body algorithm (Featherstone's ABA, O(n)) in the bodies'
    own frames (Pinocchio's convention): each body's spatial inertia a constant, each joint's motion subspace the
    constant S_i = (axis_i, 0) (revolute) or (0, axis_i) (prismatic), the articulated inertias I^A (symmetric: one
    expression per pair) and bias forces p^A carried inwards through the joint placements, the base accelerating
    at −g. Constants fold: a placement that only permutes axes costs nothing, and the joint's rotation is applied
    on its own — about a coordinate axis as a ``_PlaneRotation``, whose congruence carries an inertia in the
    double angle's terms (UR5 1231 → 1026 operations, 0.82× the time per call). Any number type (``terms``'
    conventions); exactly the q̈ of the linear solve over the rationals (tested).

    Args:
        K: the robot's numbers (``Constants``).
        c: cos q_i.
        s: sin q_i.
        q: the joint values (prismatic joints).
        qd: q̇.
        tau: the joint torque, friction already subtracted.
        payload: a point mass at the tool point (added to the last body), or None.
    """
    n = len(K.mass)
    zero = qd[0] * 0
    one = zero + 1
    none = np.array([zero] * 3, dtype=object)
    rots, places, S, bias_acc, IA, pA = [], [], [], [], [], []
    v = None
    for k in range(n):  # outwards: placements, twists, the bodies' bias accelerations and forces
        rot = _joint_rotation(K, k, c, s)
        r = K.p0[k] if K.revolute[k] else K.p0[k] + (K.R0[k] @ K.axis[k]) * q[k]
        S.append(np.concatenate([K.axis[k], none] if K.revolute[k] else [none, K.axis[k]]))
        v_joint = S[k] * qd[k]
        if v is None:  # the base is fixed: the first body's twist is its joint's, with no bias acceleration
            v = v_joint
            bias_acc.append(np.concatenate([none, none]))
        else:
            v = _motion_to_child(rot, r, v) + v_joint
            bias_acc.append(_motion_cross(v, v_joint))
        M = _spatial_inertia(K.mass[k], K.com[k], np.asarray(K.inertia[k], dtype=object))
        if k == n - 1 and payload is not None:
            M = M + _spatial_inertia(payload, K.tool_p, np.full((3, 3), zero, dtype=object))
        rots.append(rot)
        places.append(r)
        IA.append(_upper(M))
        pA.append(_force_cross(v, IA[k] @ v))
    U, D_inv, u = [None] * n, [None] * n, [None] * n
    for k in range(n - 1, -1, -1):  # inwards: the articulated inertias and bias forces
        U[k] = IA[k] @ S[k]
        D_inv[k] = one / (S[k] @ U[k] + K.armature[k])
        u[k] = tau[k] - S[k] @ pA[k]
        if k > 0:
            Ud = U[k] * D_inv[k]
            Ia = _upper(IA[k] - np.outer(U[k], Ud))
            IA[k - 1] = _upper(IA[k - 1] + _inertia_to_parent(rots[k], places[k], Ia))
            pA[k - 1] = pA[k - 1] + _force_to_parent(rots[k], places[k], pA[k] + Ia @ bias_acc[k] + Ud * u[k])
    a = np.concatenate([none, -K.gravity * one])
    qdd = np.empty(n, dtype=object)
    for k in range(n):  # outwards: the accelerations
        a = _motion_to_child(rots[k], places[k], a) + bias_acc[k]
        qdd[k] = (u[k] - U[k] @ a) * D_inv[k]
        a = a + S[k] * qdd[k]
    return qdd


# --- exact evaluation: rational points of the torus, dual numbers for time derivatives ---------------------

def torus_point(t) -> tuple[list[Fraction], list[Fraction]]:
    """(c, s) with c_i = (1 − t_i²)/(1 + t_i²), s_i = 2 t_i/(1 + t_i²): rational, and exactly c² + s² = 1.

    Args:
        t: rationals, one per revolute joint.
    """
    t = [Fraction(x) for x in t]
    return [(1 - x * x) / (1 + x * x) for x in t], [2 * x / (1 + x * x) for x in t]


class Dual:
    """a + b ε with ε² = 0 over exact numbers: b carries the time derivative along q̇."""

    __slots__ = ("a", "b")

    def __init__(self, a, b=0):
        self.a, self.b = a, b

    def __add__(self, o):
        if isinstance(o, np.ndarray):
            return NotImplemented
        return Dual(self.a + o.a, self.b + o.b) if isinstance(o, Dual) else Dual(self.a + o, self.b)

    __radd__ = __add__

    def __neg__(self):
        return Dual(-self.a, -self.b)

    def __sub__(self, o):
        if isinstance(o, np.ndarray):
            return NotImplemented
        return self + (-o)

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        if isinstance(o, np.ndarray):
            return NotImplemented
        if isinstance(o, Dual):
            return Dual(self.a * o.a, self.a * o.b + self.b * o.a)
        return Dual(self.a * o, self.b * o)

    __rmul__ = __mul__

    def __truediv__(self, o):
        if isinstance(o, Dual):
            return Dual(self.a / o.a, (self.b * o.a - self.a * o.b) / (o.a * o.a))
        return Dual(self.a / o, self.b / o)


def dual_state(c, s, q, qd) -> tuple[list, list, list, list]:
    """c, s, q as dual numbers whose ε parts are their time derivatives along q̇ (ċ = −s q̇, ṡ = c q̇).

    Args:
        c: cos q_i.
        s: sin q_i.
        q: joint values.
        qd: q̇, the direction of the derivative.
    """
    return ([Dual(ci, -si * v) for ci, si, v in zip(c, s, qd)], [Dual(si, ci * v) for ci, si, v in zip(c, s, qd)],
            [Dual(qi, v) for qi, v in zip(q, qd)], [Dual(v) for v in qd])
