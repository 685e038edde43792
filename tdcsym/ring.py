"""The variables of the 3-link model and the polynomial ring its derivation runs in.

Every term of the model is a polynomial in c_i = cos q_i, s_i = sin q_i, q̇, q̈ and the parameters
m, l, g (over QQ), or such a polynomial over a power of det J. ``RING`` is QQ[s, c, q̇, q̈, m, l, g]
(sympy.polys.rings: exact, dict-based arithmetic, ~10× faster than Expr trees); ``normal_form``
reduces modulo c_i² + s_i² − 1, a Gröbner basis in lex order s > c, so two trig polynomials are
equal as functions iff their normal forms are. Matrices are lists of rows of ring elements.
"""

from __future__ import annotations

from math import comb

import sympy as sp
from sympy.polys.rings import ring

# The model's symbols, shared by every derivation so cached expressions compare equal.
q = sp.Matrix(sp.symbols("q1:4", real=True))
qd = sp.Matrix(sp.symbols("qd1:4", real=True))
qdd = sp.Matrix(sp.symbols("qdd1:4", real=True))
m = sp.symbols("m1:4", positive=True)
l = sp.symbols("l1:4", positive=True)
g = sp.Symbol("g", positive=True)
f_c, f_v = sp.symbols("f_c f_v", nonnegative=True)
# c_i = cos q_i, s_i = sin q_i: the model is built as polynomials in these (see normal_form)
c = sp.symbols("c1:4", real=True)
s = sp.symbols("s1:4", real=True)
TO_Q = {**{c[i]: sp.cos(q[i]) for i in range(3)}, **{s[i]: sp.sin(q[i]) for i in range(3)}}
TO_CS = {v: k for k, v in TO_Q.items()}


RING, *_GENS = ring([*s, *c, *qd, *qdd, *m, *l, g], sp.QQ, sp.lex)
S, C, QD, QDD = _GENS[0:3], _GENS[3:6], _GENS[6:9], _GENS[9:12]
M, L, G = _GENS[12:15], _GENS[15:18], _GENS[18]
ZERO, ONE = RING(0), RING(1)

Mat = list  # a matrix is a list of rows of ring elements


def mul(A: Mat, B: Mat) -> Mat:
    """The matrix product AB of nested lists over the trig-polynomial ring.

    Args:
        A: the left factor.
        B: the right factor.
    """
    return [[sum((A[i][k] * B[k][j] for k in range(len(B))), ZERO) for j in range(len(B[0]))]
            for i in range(len(A))]


def transpose(A: Mat) -> Mat:
    """Aᵀ of a nested-list matrix.

    Args:
        A: the matrix.
    """
    return [list(r) for r in zip(*A)]


def mapm(f, A: Mat) -> Mat:
    """``f`` applied to every entry of A."""
    return [[f(e) for e in row] for row in A]


def add(A: Mat, B: Mat) -> Mat:
    """A + B, entrywise."""
    return [[a + b for a, b in zip(ra, rb)] for ra, rb in zip(A, B)]


def normal_form(p):
    """Normal form modulo s_i² + c_i² − 1 (canonical: see the module docstring).

    One pass suffices: each monomial s_i^(2a+b)·… (b ∈ {0, 1}) becomes s_i^b (1 − c_i²)^a …, and
    that creates no new power of any s. (sympy's generic ``rem`` is quadratic in the term count.)

    Args:
        p: a ring element.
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
                    expanded.append((m2, cf * comb(a, k) * (-1) ** k))
            terms = expanded
        for mon, cf in terms:
            key = tuple(mon)
            out[key] = out.get(key, 0) + cf
    return RING.from_dict({k: v for k, v in out.items() if v != 0})


def reduced(A: Mat) -> Mat:
    """Every entry in normal form.

    Args:
        A: a matrix of ring elements.
    """
    return mapm(normal_form, A)


def d_dq(p, i: int):
    """∂/∂q_i by the chain rule: ∂c_i/∂q_i = −s_i, ∂s_i/∂q_i = c_i.

    Args:
        p: a ring element.
        i: the joint.
    """
    return -S[i] * p.diff(C[i]) + C[i] * p.diff(S[i])


def d_dt(p):
    """d/dt of a polynomial in c, s, q̇ (q̈ appears where q̇ does).

    Args:
        p: a ring element.
    """
    return sum((d_dq(p, j) * QD[j] + p.diff(QD[j]) * QDD[j] for j in range(3)), ZERO)


def col(*xs) -> Mat:
    """A column vector of ring elements from ``xs``."""
    return [[RING(x)] for x in xs]


def diag(*xs) -> Mat:
    """The 3×3 diagonal matrix diag(``xs``) over the ring."""
    return [[RING(xs[i]) if i == j else ZERO for j in range(3)] for i in range(3)]


def to_ring(expr: sp.Expr):
    """A polynomial expression in c, s, q̇, q̈ and the parameter symbols as a ring element.

    Args:
        expr: the SymPy expression.
    """
    expr = sp.sympify(expr)
    extra = expr.free_symbols - set(RING.symbols)
    if extra:
        raise ValueError(f"not a polynomial of the model's ring: unknown symbols {sorted(map(str, extra))}")
    try:
        return RING.from_expr(expr)
    except ValueError:
        raise ValueError(f"not a polynomial in c, s, q̇, q̈ and the parameters: {expr}") from None


def ring_matrix(A: sp.Matrix) -> Mat:
    """A SymPy matrix of such polynomials as a ring matrix."""
    return [[to_ring(A[i, j]) for j in range(A.shape[1])] for i in range(A.shape[0])]
