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
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from math import comb as _BINOMIAL
from pathlib import Path

import numpy as np
import sympy as sp
from sympy.polys.rings import ring

from . import cache
from .errors import SingularConfigurationError
from .params import ArmParameters

__all__ = ["SymbolicArm", "derive", "parameter_symbols", "trig_reduce", "SINGULAR_TOL"]

SINGULAR_TOL = 1e-9

# The model's symbols, shared by every derivation so cached expressions compare equal.
q = sp.Matrix(sp.symbols("q1:4", real=True))
qd = sp.Matrix(sp.symbols("qd1:4", real=True))
qdd = sp.Matrix(sp.symbols("qdd1:4", real=True))
m = sp.symbols("m1:4", positive=True)
l = sp.symbols("l1:4", positive=True)
g = sp.Symbol("g", positive=True)
f_c, f_v = sp.symbols("f_c f_v", nonnegative=True)
# c_i = cos q_i, s_i = sin q_i: the model is built as polynomials in these (see trig_reduce)
c = sp.symbols("c1:4", real=True)
s = sp.symbols("s1:4", real=True)
TO_Q = {**{c[i]: sp.cos(q[i]) for i in range(3)}, **{s[i]: sp.sin(q[i]) for i in range(3)}}
TO_CS = {v: k for k, v in TO_Q.items()}

_CARTESIAN = ("D_star", "C_star", "G_star", "H_star")
_FIELDS = ("D", "C", "C_mat", "G", "potential", "friction", "fk", "J", "Jdot", "det_J", "adj_J") + _CARTESIAN


def parameter_symbols() -> dict[str, sp.Symbol]:
    """The symbols of the symbolic model, by name: m1..m3, l1..l3, g, f_c, f_v."""
    syms = [*m, *l, g, f_c, f_v]
    return {s.name: s for s in syms}


# The derivation runs in the polynomial ring QQ[s, c, q̇, q̈, m, l, g] (sympy.polys.rings): exact,
# dict-based arithmetic that is ~10× faster than Expr trees; terms become SymPy matrices at the end.
_RING, *_GENS = ring([*s, *c, *qd, *qdd, *m, *l, g], sp.QQ, sp.lex)
_S, _C, _QD, _QDD = _GENS[0:3], _GENS[3:6], _GENS[6:9], _GENS[9:12]
_M, _L, _G = _GENS[12:15], _GENS[15:18], _GENS[18]
_ZERO, _ONE = _RING(0), _RING(1)

Mat = list  # a matrix is a list of rows of ring elements


def _mul(A: Mat, B: Mat) -> Mat:
    return [[sum((A[i][k] * B[k][j] for k in range(len(B))), _ZERO) for j in range(len(B[0]))]
            for i in range(len(A))]


def _transpose(A: Mat) -> Mat:
    return [list(r) for r in zip(*A)]


def _map(f, A: Mat) -> Mat:
    return [[f(e) for e in row] for row in A]


def _add(A: Mat, B: Mat) -> Mat:
    return [[a + b for a, b in zip(ra, rb)] for ra, rb in zip(A, B)]


def _reduce(p):
    """Normal form modulo s_i² + c_i² − 1 (a Gröbner basis in lex order s > c: canonical).

    One pass suffices: each monomial s_i^(2a+b)·… (b ∈ {0, 1}) becomes s_i^b (1 − c_i²)^a …, and
    that creates no new power of any s. (sympy's generic ``rem`` is quadratic in the term count.)
    """
    out: dict[tuple, object] = {}
    for monom, coeff in p.items():
        terms = [(list(monom), coeff)]
        for i in range(3):
            a, b = divmod(monom[i], 2)
            if a == 0:
                continue
            expanded = []
            for mon, cf in terms:
                for k in range(a + 1):
                    m2 = list(mon)
                    m2[i] = b
                    m2[3 + i] += 2 * k
                    expanded.append((m2, cf * _BINOMIAL(a, k) * (-1) ** k))
            terms = expanded
        for mon, cf in terms:
            key = tuple(mon)
            out[key] = out.get(key, 0) + cf
    return _RING.from_dict({k: v for k, v in out.items() if v != 0})


def _d_dq(p, i: int):
    """∂/∂q_i by the chain rule: ∂c_i/∂q_i = −s_i, ∂s_i/∂q_i = c_i."""
    return -_S[i] * p.diff(_C[i]) + _C[i] * p.diff(_S[i])


def _d_dt(p):
    """d/dt of a polynomial in c, s, q̇ (q̈ appears where q̇ does)."""
    return sum((_d_dq(p, j) * _QD[j] + p.diff(_QD[j]) * _QDD[j] for j in range(3)), _ZERO)


def _rot_z(i: int) -> Mat:
    return [[_C[i], -_S[i], _ZERO], [_S[i], _C[i], _ZERO], [_ZERO, _ZERO, _ONE]]


def _rot_pitch(i: int) -> Mat:
    """Rotation about the link frame's y axis by −q_i, so that a positive joint angle raises the link."""
    return [[_C[i], _ZERO, -_S[i]], [_ZERO, _ONE, _ZERO], [_S[i], _ZERO, _C[i]]]


def _col(*xs) -> Mat:
    return [[_RING(x)] for x in xs]


def _diag(*xs) -> Mat:
    return [[_RING(xs[i]) if i == j else _ZERO for j in range(3)] for i in range(3)]


def _links(mass_model: str):
    """(rotation, centre-of-mass position, body inertia, mass) of each link, and the tip position."""
    R1 = _rot_z(0)
    R2 = _map(_reduce, _mul(R1, _rot_pitch(1)))
    R3 = _map(_reduce, _mul(R2, _rot_pitch(2)))
    shoulder = _col(0, 0, _L[0])
    elbow = _add(shoulder, _mul(R2, _col(_L[1], 0, 0)))
    tip = _map(_reduce, _add(elbow, _mul(R3, _col(_L[2], 0, 0))))
    if mass_model == "rod":
        # slender rods: link 1 along its z axis, links 2 and 3 along their x axes
        com = [_col(0, 0, _L[0] / 2), _add(shoulder, _mul(R2, _col(_L[1] / 2, 0, 0))),
               _add(elbow, _mul(R3, _col(_L[2] / 2, 0, 0)))]
        inertia = [_diag(_M[0] * _L[0] ** 2 / 12, _M[0] * _L[0] ** 2 / 12, 0),
                   _diag(0, _M[1] * _L[1] ** 2 / 12, _M[1] * _L[1] ** 2 / 12),
                   _diag(0, _M[2] * _L[2] ** 2 / 12, _M[2] * _L[2] ** 2 / 12)]
    else:
        com = [shoulder, elbow, tip]
        inertia = [_diag(0, 0, 0)] * 3
    return list(zip((R1, R2, R3), com, inertia, _M)), tip


def _lagrangian_dynamics(mass_model: str) -> dict[str, Mat]:
    """D, C, C_mat, G from T and V by d/dt ∂L/∂q̇ − ∂L/∂q = τ (eq. 1)."""
    T = _ZERO
    V = _ZERO
    for R, p, I_body, mass in _links(mass_model)[0]:
        v = _map(_d_dt, p)
        Rdot = _map(_d_dt, R)
        W = _mul(_transpose(R), Rdot)  # skew: body angular velocity
        w = [[W[2][1]], [W[0][2]], [W[1][0]]]
        T += (mass * _mul(_transpose(v), v)[0][0] + _mul(_mul(_transpose(w), I_body), w)[0][0]) / 2
        V += mass * _G * p[2][0]
    L = _reduce(T - V)
    tau = [_reduce(_d_dt(L.diff(_QD[i])) - _d_dq(L, i)) for i in range(3)]
    D = [[tau[i].diff(_QDD[j]) for j in range(3)] for i in range(3)]
    G = [[_reduce(_d_dq(V, i))] for i in range(3)]
    # C = τ − D q̈ − G: the terms of τ free of q̈ and of gravity
    C = [[_reduce(tau[i] - sum((D[i][j] * _QDD[j] for j in range(3)), _ZERO) - G[i][0])]
         for i in range(3)]
    # Coriolis matrix from the Christoffel symbols of D: C_mat[k][j] = Σ_i c_ijk q̇_i
    C_mat = [[_reduce(sum(((_d_dq(D[k][j], i) + _d_dq(D[k][i], j) - _d_dq(D[i][j], k)) * _QD[i] / 2
                           for i in range(3)), _ZERO)) for j in range(3)] for k in range(3)]
    return {"D": D, "C": C, "C_mat": C_mat, "G": G, "potential": [[_reduce(V)]]}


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
    J = [[_reduce(_d_dq(fk[i][0], j)) for j in range(3)] for i in range(3)]
    Jdot = _map(lambda e: _reduce(_d_dt(e)), J)
    adj_J = _map(_reduce, _adjugate(J))
    det_J = _reduce(_mul(J, adj_J)[0][0])  # J adj J = det(J) I
    # det J = −l2 l3 s3 r with r = l2 c2 + l3 c23 the horizontal reach: the product form is checked
    reach = _L[1] * _C[1] + _L[2] * (_C[1] * _C[2] - _S[1] * _S[2])
    if _reduce(det_J + _L[1] * _L[2] * _S[2] * reach) != 0:
        raise AssertionError("det J does not factor as -l2*l3*sin(q3)*r")
    D, C, G = ring_terms["D"], ring_terms["C"], ring_terms["G"]
    # J⁻¹ = adj/det; J⁻¹Ẋ = q̇, so C* = J⁻ᵀ(C − D J⁻¹ J̇ q̇): one det⁻¹ fewer than the literal form
    adjT = _transpose(adj_J)
    D_star_num = _map(_reduce, _mul(_mul(adjT, D), adj_J))
    qd_col = [[x] for x in _QD]
    inner = _add(_map(lambda e: e * det_J, C), _map(lambda e: -e, _mul(_mul(_mul(D, adj_J), Jdot), qd_col)))
    C_star_num = _map(_reduce, _mul(adjT, inner))
    G_star_num = _map(_reduce, _mul(adjT, G))

    def expr(M: Mat) -> sp.Matrix:
        return sp.Matrix([[(e).as_expr() for e in row] for row in M])

    det_e = sp.factor((_L[1] * _L[2] * _S[2] * reach).as_expr()) * -1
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
    """
    return _reduce(to_ring(expr)).as_expr()


def _numeric_values(params: ArmParameters) -> dict[sp.Symbol, sp.Rational]:
    """Parameters as exact rationals (0.3 → 3/10), so fk(q0) is exact."""
    vals = [*params.masses, *params.lengths, params.gravity, params.coulomb, params.viscous]
    return {s: sp.Rational(repr(float(v))) for s, v in zip([*m, *l, g, f_c, f_v], vals)}


# the derivation code itself is part of every cache key, so an edited model never meets a stale entry
_CODE_HASH = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]


def _cache_key(params: ArmParameters, symbolic: bool) -> str:
    from . import __version__

    what = ("symbolic", params.mass_model) if symbolic else ("numeric", params.key())
    return cache.digest(__version__, sp.__version__, _CODE_HASH, *what)


@lru_cache(maxsize=16)
def _derive(params: ArmParameters, symbolic: bool) -> dict[str, sp.Matrix]:
    if symbolic:
        return cache.cached("derive", _cache_key(params, True), lambda: _derive_symbolic(params.mass_model))

    def build() -> dict[str, sp.Matrix]:
        vals = _numeric_values(params)
        return {k: v.xreplace(vals) for k, v in _derive(params, True).items()}

    return cache.cached("derive", _cache_key(params, False), build)


def derivation_digest(params: ArmParameters) -> str:
    """SHA-256 of the numeric derivation of ``params`` as stored (deriving it first if needed)."""
    _derive(params, False)
    path = cache.cache_dir() / f"derive-{_cache_key(params, False)}.pkl"
    if not path.exists():  # the cache directory was changed or emptied since: store it again
        cache.store(path, _derive(params, False))
    return hashlib.sha256(path.read_bytes()).hexdigest()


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
    symbolic: bool
    cs: dict = field(repr=False)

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


def derive(params: ArmParameters | None = None, symbolic: bool = False) -> SymbolicArm:
    """Derive the 3-link dynamics and Cartesian terms (eqs. 1–4) by Euler–Lagrange.

    ``params`` defaults to Table 1 (``ArmParameters()``). With ``symbolic=True`` masses, lengths,
    g and the friction coefficients stay symbols (``parameter_symbols()``); ``params`` then only
    selects the mass model. Results are cached on disk.
    """
    params = params if params is not None else ArmParameters()
    if not isinstance(params, ArmParameters):
        raise TypeError(f"params must be an ArmParameters, got {type(params).__name__}")
    return SymbolicArm(params, symbolic, _derive(params, symbolic))


def to_ring(expr: sp.Expr):
    """A polynomial expression in c, s, q̇, q̈ and the parameter symbols as an element of the
    derivation ring (fast exact arithmetic for proofs); ``reduce_ring`` gives its normal form."""
    expr = sp.sympify(expr)
    extra = expr.free_symbols - set(_RING.symbols)
    if extra:
        raise ValueError(f"not a polynomial of the model's ring: unknown symbols {sorted(map(str, extra))}")
    try:
        return _RING.from_expr(expr)
    except ValueError:
        raise ValueError(f"not a polynomial in c, s, q̇, q̈ and the parameters: {expr}") from None


def d_dt_ring(p):
    """d/dt of a ring element (the derivation's chain rule)."""
    return _d_dt(p)


def reduce_ring(p):
    """Normal form of a ring element modulo c_i² + s_i² − 1 (canonical, see ``trig_reduce``)."""
    return _reduce(p)
