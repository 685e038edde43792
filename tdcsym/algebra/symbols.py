"""Typed symbols for matrix identities: every symbol carries its shape; no global registry.

A ``Letter`` is a noncommutative SymPy symbol with ``rows``/``cols`` (dimension labels such as
``"n"``, ``"m"`` or the integer 1) and a ``symmetric`` flag. Scalars are ordinary commutative
symbols; the identity is ``I`` (= 1, i.e. 1·I wherever it meets a square matrix). ``inv`` and
``transpose`` build inverses and transposes with their algebra (inv(AB) = inv(B)inv(A) for square
factors, transpose an anti-automorphism, (A⁻¹)ᵀ = (Aᵀ)⁻¹, Dᵀ = D for a symmetric D). ``shape``
checks every sum, product, power and inverse and raises ``ShapeError`` naming the offending term.
User text is never parsed: a string where an expression is expected is a ``TypeError``.
"""

from __future__ import annotations

from fractions import Fraction

import sympy as sp

__all__ = ["I", "Letter", "ShapeError", "as_expr", "inv", "is_square", "matrices", "scalars", "shape",
           "shape_of", "transpose", "vectors", "check_equal_shapes"]

I = sp.S.One
SCALAR = None  # the shape of a commutative expression: a scalar, or c·I next to square matrices


class ShapeError(ValueError):
    """An ill-typed expression: a product, sum, inverse or equation whose shapes do not fit."""


class Letter(sp.Symbol):
    """A noncommutative symbol with a shape (rows × cols) and, for square matrices, symmetry."""

    def __new__(cls, name: str, rows: str | int = "n", cols: str | int = "n", symmetric: bool = False,
                transpose_of: Letter | None = None):
        if symmetric and rows != cols:
            raise ShapeError(f"{name}: only a square matrix can be symmetric, not {rows}×{cols}")
        obj = sp.Symbol.__xnew__(cls, name, commutative=False)
        obj.rows, obj.cols, obj.symmetric, obj.transpose_of = rows, cols, symmetric, transpose_of
        return obj

    def _hashable_content(self):
        # the shape is part of the identity: a vector C and a matrix C are different symbols
        # (strings only: SymPy orders terms by comparing this tuple)
        t = self.transpose_of
        link = "" if t is None else f"{t.name}|{t.rows}|{t.cols}"
        return super()._hashable_content() + (str(self.rows), str(self.cols), str(int(self.symmetric)), link)

    def __getnewargs_ex__(self):
        return (self.name, self.rows, self.cols, self.symmetric, self.transpose_of), {}

    @property
    def shape(self) -> tuple:
        return (self.rows, self.cols)


def _declare(names: str, rows, cols, symmetric: bool = False) -> tuple[Letter, ...]:
    if not isinstance(names, str):
        raise TypeError(f"names must be a string of symbol names, got {names!r}")
    return tuple(Letter(n, rows, cols, symmetric) for n in names.replace(",", " ").split())


def matrices(names: str, symmetric: bool = False, shape: tuple = ("n", "n")) -> tuple[Letter, ...]:
    """Generic matrices, e.g. ``matrices("D Db")``.

    Args:
        names: space-separated names.
        symmetric: declare them symmetric.
        shape: (rows, cols), labels or sizes; default n×n.
    """
    return _declare(names, shape[0], shape[1], symmetric)


def vectors(names: str, rows: str | int = "n") -> tuple[Letter, ...]:
    """Generic column vectors (signals), e.g. ``V, X_dd = vectors("V X_dd")``.

    Args:
        names: space-separated names.
        rows: their dimension label or size.
    """
    return _declare(names, rows, 1)


def scalars(names: str) -> tuple[sp.Symbol, ...]:
    """Real scalars (commutative symbols), e.g. ``alpha, k_T = scalars("alpha k_T")``.

    Args:
        names: space-separated names.

    Raises:
        TypeError: ``names`` is not a string.
    """
    if not isinstance(names, str):
        raise TypeError(f"names must be a string of symbol names, got {names!r}")
    return tuple(sp.symbols(names, real=True, seq=True))


def as_expr(x) -> sp.Expr:
    """``x`` as an expression: a SymPy object or an exact number; strings (and floats) are refused.

    Raises:
        TypeError: a string, a boolean or a float.
    """
    if isinstance(x, str):
        raise TypeError(f"strings are not parsed (no sympify of user text): {x!r}; build expressions "
                        "from matrices(), vectors(), scalars()")
    if isinstance(x, bool):
        raise TypeError(f"a boolean is not an expression: {x!r}")
    if isinstance(x, int):
        return sp.Integer(x)
    if isinstance(x, Fraction):
        return sp.Rational(x.numerator, x.denominator)
    if isinstance(x, float):
        raise TypeError(f"inexact number {x!r}: use an integer or sympy.Rational")
    if isinstance(x, sp.Basic):
        if x.has(sp.transpose):  # SymPy's own transpose(A) of our letters: the same as ours
            x = x.replace(lambda e: isinstance(e, sp.transpose), lambda e: transpose(e.args[0]))
        return x
    raise TypeError(f"not an expression: {x!r}")


def shape_of(x: sp.Symbol) -> str:
    """``"scalar"``, ``"vector"`` (k×1) or ``"matrix"`` (anything else): the kind of the symbol ``x``."""
    if x.is_commutative:
        return "scalar"
    if not isinstance(x, Letter):
        raise ShapeError(f"{x} is a noncommutative symbol not declared by matrices() or vectors()")
    return "vector" if x.cols == 1 and x.rows != 1 else "matrix"


def is_square(s) -> bool:
    """Whether shape ``s`` is square (a scalar counts as 1×1)."""
    return s is SCALAR or s[0] == s[1]


def shape(e) -> tuple | None:
    """The shape (rows, cols) of ``e``; ``None`` for a scalar. Raises ``ShapeError`` if ill-typed."""
    e = as_expr(e)
    if e.is_commutative:
        for f in e.atoms(sp.Symbol):
            if not f.is_commutative:  # pragma: no cover - SymPy keeps nc symbols out of commutative exprs
                raise ShapeError(f"{e}: noncommutative symbol inside a scalar")
        return SCALAR
    if isinstance(e, sp.Symbol):
        if not isinstance(e, Letter):
            raise ShapeError(f"{e} is a noncommutative symbol not declared by matrices() or vectors()")
        return e.shape
    if isinstance(e, sp.Add):
        shapes = {shape(a) for a in e.args}
        nonscalar = shapes - {SCALAR}
        if len(nonscalar) > 1:
            raise ShapeError(f"adding terms of different shapes {sorted(map(str, nonscalar))} in {e}")
        (s,) = nonscalar
        if SCALAR in shapes and not is_square(s):
            raise ShapeError(f"adding a scalar (a multiple of I) to a {s[0]}×{s[1]} term in {e}")
        return s
    if isinstance(e, sp.Mul):
        out = SCALAR
        for a in e.args:
            s = shape(a)
            if s is SCALAR:
                continue
            if out is not SCALAR and out[1] != s[0]:
                raise ShapeError(f"product of a {out[0]}×{out[1]} and a {s[0]}×{s[1]} factor ({a}) in {e}")
            out = s if out is SCALAR else (out[0], s[1])
        return out
    if isinstance(e, sp.Pow):
        if not (e.exp.is_Integer and e.exp != 0):
            raise ShapeError(f"{e}: only nonzero integer powers of matrices")
        s = shape(e.base)
        if not is_square(s):
            raise ShapeError(f"{e}: power or inverse of a non-square {s[0]}×{s[1]} term {e.base}")
        return s
    raise ShapeError(f"{e!r}: not a matrix expression")


def check_equal_shapes(lhs: sp.Expr, rhs: sp.Expr, what: str) -> tuple | None:
    """The common shape of an equation's sides ``lhs`` and ``rhs``; 0 fits any shape, a scalar any square one.

    Raises:
        ShapeError: the shapes differ (the message starts with ``what``, e.g. the entry's name).
    """
    sl, sr = shape(lhs), shape(rhs)
    if sl is SCALAR or sr is SCALAR:
        other, scalar_side = (sr, lhs) if sl is SCALAR else (sl, rhs)
        # a scalar next to a square matrix is that multiple of I: Eq(Db, a*I) is D̄* = α*I (I is 1, so a*I
        # and a are the same expression); only a non-square side cannot equal a scalar
        if other is SCALAR or scalar_side == 0 or is_square(other):
            return other
        raise ShapeError(f"{what}: a scalar {scalar_side} equated to a {other[0]}×{other[1]} term")
    if sl != sr:
        raise ShapeError(f"{what}: sides of shapes {sl[0]}×{sl[1]} and {sr[0]}×{sr[1]}")
    return sl


def inv(x) -> sp.Expr:
    """The two-sided inverse of ``x``: inv(A*B) = inv(B)*inv(A) for square factors; scalars invert as scalars.

    The inverse of a sum (or of a product with non-square factors) stays one symbol-like term whose relations
    S·S⁻¹ = S⁻¹·S = I the engine adds.
    """
    x = as_expr(x)
    if x.is_commutative:
        if x == 0:
            raise ZeroDivisionError("inv(0)")
        return 1 / x
    s = shape(x)
    if not is_square(s):
        raise ShapeError(f"inv({x}): a {s[0]}×{s[1]} term has no inverse")
    if isinstance(x, sp.Mul):
        c, nc = x.args_cnc()
        if all(is_square(shape(f)) for f in nc):
            return sp.Mul(*[1 / f for f in c]) * sp.Mul(*[inv(f) for f in reversed(nc)])
    if isinstance(x, sp.Pow) and x.exp.is_Integer:
        return sp.Pow(x.base, -x.exp)
    return sp.Pow(x, -1)


def transpose(x) -> sp.Expr:
    """The transpose of ``x``, an anti-automorphism: (AB)ᵀ = BᵀAᵀ, (A⁻¹)ᵀ = (Aᵀ)⁻¹, Dᵀ = D if symmetric."""
    x = as_expr(x)
    if x.is_commutative:
        return x
    if isinstance(x, Letter):
        if x.symmetric:
            return x
        if x.transpose_of is not None:
            return x.transpose_of
        return Letter(x.name + "^T", x.cols, x.rows, False, x)
    if isinstance(x, sp.Add):
        return sp.Add(*[transpose(a) for a in x.args])
    if isinstance(x, sp.Mul):
        c, nc = x.args_cnc()
        return sp.Mul(*c) * sp.Mul(*[transpose(f) for f in reversed(nc)])
    if isinstance(x, sp.Pow) and x.exp.is_Integer:
        base = transpose(x.base)
        return inv(base) ** (-x.exp) if x.exp < 0 else base ** x.exp
    shape(x)  # raises for anything that is not a matrix expression
    raise ShapeError(f"transpose({x!r}): not a matrix expression")  # pragma: no cover
