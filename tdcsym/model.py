"""Symbolic 3-link dynamics by the Euler–Lagrange equations, and the Cartesian terms of eqs. (1)–(4).

``derive(params)`` builds, from kinetic and potential energy only,

    D(q) q̈ + C(q, q̇) + G(q) = τ                                   (eq. 1, without τ_u, τ_dis)
    Ẋ = J(q) q̇                                                      (eq. 2)
    D* = J⁻ᵀ D J⁻¹,  C* = −J⁻ᵀ D J⁻¹ J̇ J⁻¹ Ẋ + J⁻ᵀ C,  G* = J⁻ᵀ G     (eq. 3)
    H* = C* + G*                                                    (eq. 4)

J⁻¹ is formed as adj(J)/det(J), and J⁻¹Ẋ = q̇ is used in C*, so every Cartesian term is a ratio
with a power of det J as its denominator. The singular set is det J = −l2 l3 sin(q3) r(q) = 0, with
r = l2 cos q2 + l3 cos(q2+q3) the horizontal reach: the arm stretched or folded (q3 ∈ {0, π}) or
the wrist on the base axis (r = 0).

Derivations are cached on disk (``tdcsym.cache``) keyed by the parameters and package version.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from pathlib import Path

import numpy as np
import sympy as sp

from . import cache
from . import ring as rg
from .errors import SingularConfigurationError
from .params import ArmParameters
from .ring import TO_Q, Mat, f_c, f_v, g, l, m, q, qd, qdd, to_ring
from .robot import Robot
from .serial import decode_matrices, encode_matrices

__all__ = ["SymbolicArm", "derive", "parameter_symbols", "trig_reduce", "SINGULAR_TOL"]

SINGULAR_TOL = 1e-9

_CARTESIAN = ("D_star", "C_star", "G_star", "H_star")
_FIELDS = ("D", "C", "C_mat", "G", "potential", "friction", "fk", "J", "Jdot", "det_J", "adj_J") + _CARTESIAN


def parameter_symbols() -> dict[str, sp.Symbol]:
    """The symbols of the symbolic model, by name: m1..m3, l1..l3, g, f_c, f_v."""
    syms = [*m, *l, g, f_c, f_v]
    return {s.name: s for s in syms}


def _rot_z(i: int) -> Mat:
    return [[rg.C[i], -rg.S[i], rg.ZERO], [rg.S[i], rg.C[i], rg.ZERO], [rg.ZERO, rg.ZERO, rg.ONE]]


def _rot_pitch(i: int) -> Mat:
    """Rotation about the link frame's y axis by −q_i, so that a positive joint angle raises the link."""
    return [[rg.C[i], rg.ZERO, -rg.S[i]], [rg.ZERO, rg.ONE, rg.ZERO], [rg.S[i], rg.ZERO, rg.C[i]]]


def _links(mass_model: str):
    """(rotation, centre-of-mass position, body inertia, mass) of each link, and the tip position."""
    R1 = _rot_z(0)
    R2 = rg.reduced(rg.mul(R1, _rot_pitch(1)))
    R3 = rg.reduced(rg.mul(R2, _rot_pitch(2)))
    shoulder = rg.col(0, 0, rg.L[0])
    elbow = rg.add(shoulder, rg.mul(R2, rg.col(rg.L[1], 0, 0)))
    tip = rg.reduced(rg.add(elbow, rg.mul(R3, rg.col(rg.L[2], 0, 0))))
    if mass_model == "rod":
        # slender rods: link 1 along its z axis, links 2 and 3 along their x axes
        com = [rg.col(0, 0, rg.L[0] / 2), rg.add(shoulder, rg.mul(R2, rg.col(rg.L[1] / 2, 0, 0))),
               rg.add(elbow, rg.mul(R3, rg.col(rg.L[2] / 2, 0, 0)))]
        inertia = [rg.diag(rg.M[0] * rg.L[0] ** 2 / 12, rg.M[0] * rg.L[0] ** 2 / 12, 0),
                   rg.diag(0, rg.M[1] * rg.L[1] ** 2 / 12, rg.M[1] * rg.L[1] ** 2 / 12),
                   rg.diag(0, rg.M[2] * rg.L[2] ** 2 / 12, rg.M[2] * rg.L[2] ** 2 / 12)]
    else:
        com = [shoulder, elbow, tip]
        inertia = [rg.diag(0, 0, 0)] * 3
    return list(zip((R1, R2, R3), com, inertia, rg.M)), tip


def _lagrangian_dynamics(mass_model: str) -> dict[str, Mat]:
    """D, C, C_mat, G from T and V by d/dt ∂L/∂q̇ − ∂L/∂q = τ (eq. 1)."""
    T = rg.ZERO
    V = rg.ZERO
    for Rot, p, I_body, mass in _links(mass_model)[0]:
        v = rg.mapm(rg.d_dt, p)
        Rdot = rg.mapm(rg.d_dt, Rot)
        W = rg.mul(rg.transpose(Rot), Rdot)  # skew: body angular velocity
        w = [[W[2][1]], [W[0][2]], [W[1][0]]]
        T += (mass * rg.mul(rg.transpose(v), v)[0][0] + rg.mul(rg.mul(rg.transpose(w), I_body), w)[0][0]) / 2
        V += mass * rg.G * p[2][0]
    L = rg.normal_form(T - V)
    tau = [rg.normal_form(rg.d_dt(L.diff(rg.QD[i])) - rg.d_dq(L, i)) for i in range(3)]
    D = [[tau[i].diff(rg.QDD[j]) for j in range(3)] for i in range(3)]
    G = [[rg.normal_form(rg.d_dq(V, i))] for i in range(3)]
    # C = τ − D q̈ − G: the terms of τ free of q̈ and of gravity
    C = [[rg.normal_form(tau[i] - sum((D[i][j] * rg.QDD[j] for j in range(3)), rg.ZERO) - G[i][0])]
         for i in range(3)]
    # Coriolis matrix from the Christoffel symbols of D: C_mat[k][j] = Σ_i c_ijk q̇_i
    C_mat = [[rg.normal_form(sum(((rg.d_dq(D[k][j], i) + rg.d_dq(D[k][i], j) - rg.d_dq(D[i][j], k)) * rg.QD[i] / 2
                           for i in range(3)), rg.ZERO)) for j in range(3)] for k in range(3)]
    return {"D": D, "C": C, "C_mat": C_mat, "G": G, "potential": [[rg.normal_form(V)]]}


def _adjugate(A: Mat) -> Mat:
    def minor(i, j):
        r = [k for k in range(3) if k != i]
        cc = [k for k in range(3) if k != j]
        return A[r[0]][cc[0]] * A[r[1]][cc[1]] - A[r[0]][cc[1]] * A[r[1]][cc[0]]
    return [[(-1) ** (i + j) * minor(j, i) for j in range(3)] for i in range(3)]


def _derive_symbolic(mass_model: str) -> dict[str, sp.Matrix]:
    """Every term as a polynomial (or a ratio with a power of det J below) in c, s (see trig_reduce)."""
    ring_terms = _lagrangian_dynamics(mass_model)
    fk = _links(mass_model)[1]
    J = [[rg.normal_form(rg.d_dq(fk[i][0], j)) for j in range(3)] for i in range(3)]
    Jdot = rg.mapm(lambda e: rg.normal_form(rg.d_dt(e)), J)
    adj_J = rg.reduced(_adjugate(J))
    det_J = rg.normal_form(rg.mul(J, adj_J)[0][0])  # J adj J = det(J) I
    # det J = −l2 l3 s3 r with r = l2 c2 + l3 c23 the horizontal reach: the product form is checked
    reach = rg.L[1] * rg.C[1] + rg.L[2] * (rg.C[1] * rg.C[2] - rg.S[1] * rg.S[2])
    if rg.normal_form(det_J + rg.L[1] * rg.L[2] * rg.S[2] * reach) != 0:
        raise AssertionError("det J does not factor as -l2*l3*sin(q3)*r")
    D, C, G = ring_terms["D"], ring_terms["C"], ring_terms["G"]
    # J⁻¹ = adj/det; J⁻¹Ẋ = q̇, so C* = J⁻ᵀ(C − D J⁻¹ J̇ q̇): one det⁻¹ fewer than the literal form
    adjT = rg.transpose(adj_J)
    D_star_num = rg.reduced(rg.mul(rg.mul(adjT, D), adj_J))
    qd_col = [[x] for x in rg.QD]
    coriolis = rg.mul(rg.mul(rg.mul(D, adj_J), Jdot), qd_col)
    inner = rg.add(rg.mapm(lambda e: e * det_J, C), rg.mapm(lambda e: -e, coriolis))
    C_star_num = rg.reduced(rg.mul(adjT, inner))
    G_star_num = rg.reduced(rg.mul(adjT, G))

    def expr(M: Mat) -> sp.Matrix:
        return sp.Matrix([[(e).as_expr() for e in row] for row in M])

    det_e = sp.factor((rg.L[1] * rg.L[2] * rg.S[2] * reach).as_expr()) * -1
    out = {k: expr(v) for k, v in ring_terms.items()}
    out.update(
        fk=expr(fk), J=expr(J), Jdot=expr(Jdot), det_J=sp.Matrix([det_e]), adj_J=expr(adj_J),
        friction=sp.Matrix([f_c * sp.sign(qd[i]) + f_v * qd[i] for i in range(3)]),
        D_star=expr(D_star_num) / det_e**2,
        C_star=expr(C_star_num) / det_e**2,
        G_star=expr(G_star_num) / det_e,
    )
    out["H_star"] = out["C_star"] + out["G_star"]
    return out


def trig_reduce(expr: sp.Expr) -> sp.Expr:
    """Normal form of a polynomial in c_i = cos q_i, s_i = sin q_i modulo c_i² + s_i² − 1.

    {s_i² + c_i² − 1} is a Gröbner basis in lex order s > c (leading terms s_i² are coprime), so the
    remainder is canonical: two trig polynomials are equal as functions iff their normal forms are.
    The expression may contain q̇, q̈ and the parameter symbols; it is reduced in the derivation ring.

    Args:
        expr: a polynomial in c_i, s_i (and other symbols).
    """
    return rg.normal_form(to_ring(expr)).as_expr()


def _numeric_values(params: ArmParameters) -> dict[sp.Symbol, sp.Rational]:
    """Parameters as exact rationals (0.3 → 3/10), so fk(q0) is exact."""
    vals = [*params.masses, *params.lengths, params.gravity, params.coulomb, params.viscous]
    return {s: sp.Rational(repr(float(v))) for s, v in zip([*m, *l, g, f_c, f_v], vals)}


# the derivation code (this module and the ring) is part of every cache key
_CODE_HASH = cache.source_hash(Path(__file__), Path(rg.__file__))


def _cache_key(params: ArmParameters, symbolic: bool) -> str:
    from . import __version__

    what = ("symbolic", params.mass_model) if symbolic else ("numeric", params.key())
    return cache.digest(__version__, sp.__version__, _CODE_HASH, *what)


@lru_cache(maxsize=16)
def _derive(params: ArmParameters, symbolic: bool) -> dict[str, sp.Matrix]:
    if symbolic:
        return cache.cached("derive", _cache_key(params, True), lambda: _derive_symbolic(params.mass_model),
                            encode_matrices, decode_matrices)

    def build() -> dict[str, sp.Matrix]:
        vals = _numeric_values(params)
        return {k: v.xreplace(vals) for k, v in _derive(params, True).items()}

    return cache.cached("derive", _cache_key(params, False), build, encode_matrices, decode_matrices)


@lru_cache(maxsize=16)
def derivation_digest(params: ArmParameters) -> str:
    """SHA-256 of the numeric derivation of ``params`` in its stored form (independent of the cache
    directory, so a compiled object is keyed by the expressions it was generated from)."""
    data = json.dumps(encode_matrices(_derive(params, False)), separators=(",", ":"), sort_keys=True)
    return hashlib.sha256(data.encode()).hexdigest()


@dataclass(frozen=True, eq=False)
class SymbolicArm:
    """Symbolic dynamics of the 3-link arm (eqs. 1–4) as SymPy matrices in q, q̇, q̈.

    Attributes: ``q, qd, qdd`` (3×1 symbols), ``D`` (3×3), ``C`` (3×1, eq. 1) and ``C_mat`` with
    ``C = C_mat·qd``, ``G``, ``potential`` (V, with G = ∂V/∂q), ``friction`` (Table 1), ``fk``,
    ``J``, ``Jdot``, ``det_J`` (scalar), ``adj_J``, and the Cartesian terms of eqs. (3)–(4):
    ``D_star``, ``C_star``, ``G_star``, ``H_star``. ``cs[name]`` is the same term as a polynomial
    (ratio) in ``c_i = cos q_i``, ``s_i = sin q_i``, the form the proofs reduce modulo
    c_i² + s_i² − 1. ``symbolic`` tells whether
    masses, lengths, g and friction are symbols (``parameter_symbols()``) or numbers.
    """

    params: ArmParameters
    """The arm's parameters (numbers, or symbols with ``symbolic``)."""
    symbolic: bool
    """Masses, lengths and g are symbols."""
    cs: dict = field(repr=False)
    """The symbols c_i = cos q_i, s_i = sin q_i the terms are polynomials in."""

    q = q
    qd = qd
    qdd = qdd
    singular_set = "det J = -l2*l3*sin(q3)*(l2*cos(q2) + l3*cos(q2 + q3)) = 0"

    @cached_property
    def _in_q(self) -> dict:
        return {k: v.xreplace(TO_Q) for k, v in self.cs.items()}

    def __getattr__(self, name: str):
        if name in _FIELDS:
            expr = self._in_q[name]
            return expr[0] if name in ("det_J", "potential") else expr
        raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")

    def subs_params(self, params: ArmParameters | None = None) -> SymbolicArm:
        """The same model with the numbers of ``params`` substituted for the parameter symbols."""
        params = params or self.params
        return SymbolicArm(params, False, _derive(params, symbolic=False))

    @cached_property
    def _functions(self) -> dict:
        args = [*q, *qd, *qdd]
        free = set().union(*(e.free_symbols for e in self._in_q.values())) - set(args)
        if free:
            raise ValueError(
                "cannot evaluate a model with symbolic parameters (free symbols "
                f"{sorted(map(str, free))}); use derive(params) or .subs_params()"
            )
        return {k: sp.lambdify(args, v, modules="numpy", cse=True) for k, v in self._in_q.items()}

    def evaluate(self, name: str, q_val, qd_val=None, qdd_val=None) -> np.ndarray:
        """Numeric value of term ``name`` (one of the attributes) at a state, as a numpy array.

        Cartesian terms (D_star, C_star, G_star, H_star) raise ``SingularConfigurationError`` where
        |det J| < SINGULAR_TOL instead of returning inf/NaN.

        Args:
            name: the term (an attribute's name).
            q_val: q (rad).
            qd_val: q̇, for the velocity terms.
            qdd_val: q̈, for the terms with accelerations.
        """
        if name not in _FIELDS:
            raise ValueError(f"unknown term {name!r}; known: {', '.join(_FIELDS)}")
        vals = [_vector(v, label) for v, label in ((q_val, "q"), (qd_val, "qd"), (qdd_val, "qdd"))]
        args = [*vals[0], *vals[1], *vals[2]]
        if name in _CARTESIAN:
            det = float(np.asarray(self._functions["det_J"](*args)).reshape(()))
            if abs(det) < SINGULAR_TOL:
                raise SingularConfigurationError(vals[0], det)
        out = np.asarray(self._functions[name](*args), dtype=float)
        if name in ("det_J", "potential"):
            return out.reshape(())
        return out.reshape(3) if out.shape[1] == 1 else out


def _vector(v, label: str) -> np.ndarray:
    if v is None:
        return np.zeros(3)
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{label} must be 3 finite numbers, got {v!r}")
    return a


def derive(params: ArmParameters | Robot | None = None, symbolic: bool = False, task: str = "position"):
    """Derive the dynamics and Cartesian terms (eqs. 1–4).

    ``params`` defaults to Table 1 (``ArmParameters()``): the 3-link arm by Euler–Lagrange, exactly, as trig
    polynomials (a ``SymbolicArm``). With ``symbolic=True`` masses, lengths, g and the friction coefficients stay
    symbols (``parameter_symbols()``); ``params`` then only selects the mass model. Results are cached on disk.

    ``params`` may be any ``tdcsym.Robot`` (URDF, DH, or ``Robot.from_params``): then the terms for ``task``
    ("position" or "pose"), with the operational-space Λ, μ + p and J̄, as a ``tdcsym.terms.RobotTerms``
    (CasADi SX, exact evaluation at rational points; for the paper's arm its ``.arm`` is the exact derivation).
    """
    if isinstance(params, Robot):
        if symbolic:
            raise ValueError("symbolic=True needs ArmParameters (the paper's arm); a Robot's numbers are fixed")
        from .terms import derive_robot

        return derive_robot(params, task)
    if task != "position":
        raise ValueError(f"the paper's arm (ArmParameters) has the position task only; for task={task!r} pass "
                         "Robot.from_params(params)")
    params = params if params is not None else ArmParameters()
    if not isinstance(params, ArmParameters):
        raise TypeError(f"params must be an ArmParameters or a Robot, got {type(params).__name__}")
    return SymbolicArm(params, symbolic, _derive(params, symbolic))
