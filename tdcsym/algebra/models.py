"""Concrete models: evaluating matrix expressions, and counterexamples that satisfy the hypotheses.

Independent of the completion: values are exact SymPy matrices; every hypothesis residual is
evaluated at the chosen values and must be exactly 0 before a value of lhs − rhs ≠ 0 counts as a
counterexample. Free atoms are sampled (random exact rationals, invertible where square, symmetric
where declared); the atoms a hypothesis defines are solved for (x = −L⁻¹·rest for a hypothesis
L·x + rest = 0, or x = −rest·R⁻¹), in dependency order. Dimensions are tried at n = 3, then 4 (the
standard polynomial s₆ vanishes on 3×3 matrices but not on 4×4), then unequal labels (2, 3, … in every
order, then random).
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from fractions import Fraction
from itertools import islice, permutations

import sympy as sp

from .symbols import Letter, as_expr, shape_of, transpose

__all__ = ["Backend", "EXACT", "evaluate", "random_value", "find_model", "Model", "solve_jointly"]


@dataclass(frozen=True)
class Backend:
    """How to evaluate a matrix expression: exact SymPy matrices (``EXACT``) or, e.g., CasADi SX."""

    eye: object
    """``eye(n)``: the n×n identity."""
    inv: object
    """``inv(M)``: the inverse."""
    number: object
    """``number(x)``: a SymPy number in this backend."""
    is_singular: object
    """``is_singular(M)``: whether ``M`` has no inverse."""

    def shape(self, M) -> tuple[int, int]:
        """(rows, columns) of the matrix ``M`` of this backend."""
        return tuple(M.shape)


EXACT = Backend(eye=sp.eye, inv=lambda M: M.inv(), number=lambda x: x, is_singular=lambda M: M.det() == 0)


def evaluate(e: sp.Expr, values: dict, n: int, backend: Backend = EXACT):
    """The value of a matrix expression with its symbols replaced by values; scalars become c·I(n).

    A transposed letter takes the transpose of its letter's value. With the default backend the result is exact
    (SymPy rationals); the laws the simulator runs are evaluated by the same function with a CasADi backend, so each
    equation is written once.

    Args:
        e: the expression.
        values: symbol → value.
        n: the size of the identity a scalar multiplies.
        backend: how matrices are built and inverted (``EXACT`` or CasADi's).
    """
    def ev(x: sp.Expr):
        if x.is_Number:
            return backend.eye(n) * backend.number(x)
        if isinstance(x, sp.Symbol):
            if isinstance(x, Letter) and x not in values and x.transpose_of is not None:
                return values[x.transpose_of].T
            v = values[x]
            return backend.eye(n) * v if x.is_commutative else v
        if isinstance(x, sp.Add):
            parts = [ev(a) for a in x.args if not a.is_commutative]
            if not parts:  # a scalar sum: c·I
                return backend.eye(n) * _scalar(x)
            k = backend.shape(parts[0])[0]
            scalar = sp.Add(*[a for a in x.args if a.is_commutative])
            if scalar != 0:  # c·I of the size of the terms it is added to (I₁ next to a 1×1 term)
                parts.append(backend.eye(k) * backend.number(scalar.xreplace(values)))
            if len({backend.shape(p) for p in parts}) > 1:
                raise ValueError(f"adding terms of different shapes in {x}")
            return sum(parts[1:], parts[0])
        if isinstance(x, sp.Mul):
            c, nc = x.args_cnc()
            out = None
            for a in nc:
                v = ev(a)
                if out is not None and backend.shape(out)[1] != backend.shape(v)[0]:
                    raise ValueError(f"shape mismatch in {x}")
                out = v if out is None else out @ v
            scalar = sp.Mul(*c)
            if out is None:  # a scalar product (c·I)
                return backend.eye(n) * _scalar(scalar)
            return out if scalar == 1 else _scale(scalar, out)
        if isinstance(x, sp.Pow) and x.exp.is_Integer:
            b = ev(x.base)
            if x.exp < 0:
                if backend.is_singular(b):
                    raise ZeroDivisionError(str(x.base))
                b = backend.inv(b)
            out = b
            for _ in range(abs(int(x.exp)) - 1):
                out = out @ b
            return out
        if x.is_commutative and not x.free_symbols - set(values):
            return backend.eye(n) * backend.number(x.xreplace(values))
        raise ValueError(f"cannot evaluate {x!r} numerically")

    def _scale(scalar, M):
        return _scalar(scalar) * M

    def _scalar(x):
        """A scalar expression's value with Python arithmetic, so symbols may stand for backend
        values (a CasADi SX gain) as well as exact numbers."""
        if x.is_Number:
            return backend.number(x)
        if isinstance(x, sp.Symbol):
            return values[x]
        if isinstance(x, sp.Add):
            out = _scalar(x.args[0])
            for a in x.args[1:]:
                out = out + _scalar(a)
            return out
        if isinstance(x, sp.Mul):
            out = _scalar(x.args[0])
            for a in x.args[1:]:
                out = out * _scalar(a)
            return out
        if isinstance(x, sp.Pow) and x.exp.is_Integer:
            b = _scalar(x.base)
            return b ** int(x.exp) if x.exp > 0 else 1 / b ** int(-x.exp)
        if not x.free_symbols - set(values):
            return backend.number(x.xreplace(values))
        raise ValueError(f"cannot evaluate {x!r} numerically")

    return ev(as_expr(e))


def _dim(label, dims: dict) -> int:
    return label if isinstance(label, int) else dims[label]


def random_value(x: sp.Symbol, n: int | dict, rng: random.Random):
    """A random exact value for the symbol ``x``: a nonzero rational, or a rational matrix of its shape (invertible
    if
    square, symmetric if declared so).

    Args:
        x: the symbol.
        n: one size for every dimension label, or {label: size}.
        rng: the random source.
    """
    if shape_of(x) == "scalar":
        return sp.Rational(rng.randint(1, 9), rng.randint(1, 9)) * rng.choice((1, -1))
    dims = n if isinstance(n, dict) else {x.rows: n, x.cols: n}
    rows, cols = _dim(x.rows, dims), _dim(x.cols, dims)
    while True:
        M = sp.Matrix(rows, cols, lambda i, j: sp.Rational(rng.randint(-9, 9), rng.randint(1, 4)))
        if x.symmetric:
            M = M + M.T
        if rows != cols or M.det() != 0:
            return M


@dataclass
class Model:
    """Values of every atom (and the sizes used) at which all hypotheses hold exactly."""

    values: dict
    """Symbol → exact value."""
    dims: dict
    """The sizes used, by dimension label."""
    residual: object
    """The goal's value there (nonzero)."""
    margin: Fraction | float
    """The largest entry of ``residual`` in absolute value."""


def _exact_zero(M) -> bool:
    for v in M:
        v = sp.nsimplify(v) if v.atoms(sp.Float) else v
        if v != 0 and sp.simplify(v) != 0:
            return False
    return True


def _margin(M) -> Fraction | float:
    vals = [abs(v) for v in M]
    if all(v.is_Rational for v in vals):
        m = max(vals, default=sp.S.Zero)
        return Fraction(int(m.p), int(m.q))
    return max((float(sp.N(v, 30)) for v in vals), default=0.0)


def _solve_for(h: sp.Expr, x: sp.Symbol, values: dict, dims: dict):
    """Value of ``x`` from h = 0, with h = L·x + rest or x·R + rest; None if h has no such form."""
    n = max(dims.values(), default=3)
    if x.is_commutative:
        sub = {k: v for k, v in values.items() if k.is_commutative}
        sols = sp.solve(h.xreplace(sub), x) if h.is_commutative else []
        return sols[0] if len(sols) == 1 else None
    left, right, rest = [], [], []
    for term in sp.Add.make_args(sp.expand(h)):
        c, nc = term.args_cnc()
        hits = [i for i, f in enumerate(nc) if f == x]
        if not hits and not term.has(x):
            rest.append(term)
        elif len(hits) == 1 and not sp.Mul(*nc[:hits[0]], *nc[hits[0] + 1:]).has(x):
            i = hits[0]
            if i == len(nc) - 1:
                left.append(sp.Mul(*c, *nc[:-1]))
            elif i == 0:
                right.append(sp.Mul(*c, *nc[1:]))
            else:
                return None
        else:
            return None
    rest_v = evaluate(sp.Add(*rest), values, n) if rest else sp.zeros(_dim(x.rows, dims), _dim(x.cols, dims))
    if left and not right:
        L = evaluate(sp.Add(*left), values, n)
        return None if L.det() == 0 else -L.inv() * rest_v
    if right and not left:
        R = evaluate(sp.Add(*right), values, n)
        return None if R.det() == 0 else -rest_v * R.inv()
    return None


def solve_jointly(hypotheses: list[sp.Expr], unknowns: list[sp.Symbol], values: dict, dims: dict,
                  rng: random.Random) -> dict | None:
    """Exact values of ``unknowns`` at which every hypothesis (an expression = 0) holds, the other symbols at
    ``values``: the hypotheses as one linear system in the unknowns' entries (a cycle of definitions, ε = q̈ − u with
    q̈ = ε + u, or two hypotheses on one symbol). A free direction of the solution takes a random rational.

    Args:
        hypotheses: each an expression = 0.
        unknowns: the symbols to solve for (matrices, vectors or scalars).
        values: the other symbols' values.
        dims: the sizes by dimension label.
        rng: the random source for the free directions.

    Returns:
        {unknown: value}, or None where the system is not linear in the unknowns or has no solution.
    """
    n = max(dims.values(), default=3)
    entries, stand = [], {}
    for k, x in enumerate(unknowns):
        if shape_of(x) == "scalar":
            stand[x] = sp.Symbol(f"_u{k}")
            entries.append(stand[x])
        else:
            M = sp.Matrix(_dim(x.rows, dims), _dim(x.cols, dims), lambda i, j, k=k: sp.Symbol(f"_u{k}_{i}_{j}"))
            stand[x] = M
            entries += list(M)
    try:
        residuals = [v for h in hypotheses for v in sp.Matrix(evaluate(h, {**values, **stand}, n))]
        A, b = sp.linear_eq_to_matrix([sp.expand(v) for v in residuals], entries)
    except (ValueError, ZeroDivisionError, KeyError, sp.polys.polyerrors.PolynomialError):
        return None  # not linear in the unknowns (e.g. an unknown inverted or multiplied by another)
    solutions = sp.linsolve((A, b), entries)
    if not solutions:
        return None
    (sol,) = solutions
    params = sorted(set().union(*(v.free_symbols for v in sol)), key=str)
    pick = {p: sp.Rational(rng.randint(-9, 9), rng.randint(1, 4)) for p in params}
    sol = [v.xreplace(pick) for v in sol]
    by_entry = dict(zip(entries, sol))
    return {x: by_entry[v] if isinstance(v, sp.Symbol) else v.xreplace(by_entry) for x, v in stand.items()}


def _atoms(e: sp.Expr) -> set:
    """The symbols to give values to: a transposed letter counts as its letter."""
    return {_base(s) for s in e.free_symbols}


def _base(x):
    return x.transpose_of if isinstance(x, Letter) and x.transpose_of is not None else x


def find_model(goal: sp.Expr, hypotheses: list[sp.Expr], targets: list[list], tries: int = 3,
               seed: int = 1) -> Model | None:
    """Exact values at which every hypothesis holds and ``goal`` ≠ 0, or None: a counterexample.

    Args:
        goal: the expression that should be nonzero.
        hypotheses: each an expression = 0.
        targets: ``targets[k]`` the atoms hypothesis k may be solved for, in order of preference.
        tries: random draws per size.
        seed: the random seed.
    """
    atoms = set().union(*(_atoms(h) for h in hypotheses), _atoms(goal))
    labels = sorted({lab for a in atoms if isinstance(a, Letter) for lab in a.shape if not isinstance(lab, int)})
    configs = [dict.fromkeys(labels, 3), dict.fromkeys(labels, 4)]
    rng = random.Random(seed)
    if len(labels) > 1:
        # unequal sizes in every order (up to 6 of them): an identity of a wide J can hold for square J only
        configs += [dict(zip(labels, sizes)) for sizes in islice(permutations(range(2, 2 + len(labels))), 6)]
        configs.append({lab: rng.randint(2, 5) for lab in labels})
    # choose which atom each hypothesis defines (distinct atoms)
    chosen: dict = {}
    for k, h in enumerate(hypotheses):
        free = _atoms(h)
        for x in [*targets[k], *sorted(free, key=str)] if k < len(targets) else sorted(free, key=str):
            x = _base(x)
            if x in free and x not in chosen.values():
                chosen[k] = x
                break
    defined = set(chosen.values())
    for dims in configs:
        n = max(dims.values(), default=3)
        for _ in range(tries):
            # drawn in a fixed order: the same counterexample under any PYTHONHASHSEED
            values = {x: random_value(x, dims, rng) for x in sorted(atoms - defined, key=str)}
            values = _settle(hypotheses, chosen, values, dims, rng)
            if values is None:
                continue
            try:
                if not all(_exact_zero(evaluate(h, values, n)) for h in hypotheses if h != 0):
                    continue
                val = evaluate(goal, values, n)
            except (ZeroDivisionError, KeyError, ValueError):
                continue
            if not _exact_zero(val):
                return Model(values, dims, val, _margin(val))
    return None


def _settle(hypotheses, chosen, values, dims, rng):
    """Solve each hypothesis for its chosen atom once the atoms it needs are known. A cycle of
    definitions is broken by sampling one of its atoms instead (its hypothesis is then only checked)."""
    pending = dict(chosen)
    values = dict(values)
    while pending:
        progress = False
        for k, x in list(pending.items()):
            h = hypotheses[k]
            if not _atoms(h) - {x} <= set(values):
                continue
            try:
                tx = transpose(x)
                if tx != x and h.has(tx):  # h holds xᵀ: solve for xᵀ and transpose (not if it holds x too)
                    vt = None if h.has(x) else _solve_for(h, tx, values, dims)
                    v = None if vt is None else vt.T
                else:
                    v = _solve_for(h, x, values, dims)
            except (ZeroDivisionError, ValueError):
                v = None
            if v is None:
                return None
            values[x] = v
            del pending[k]
            progress = True
        if not progress:  # a cycle: its hypotheses as one linear system, or one of its atoms sampled
            cycle = [k for k, x in pending.items() if _atoms(hypotheses[k]) - set(pending.values()) <= set(values)]
            joint = solve_jointly([hypotheses[k] for k in cycle], [pending[k] for k in cycle], values, dims, rng) \
                if cycle else None
            if joint is not None:
                values.update(joint)
                for k in cycle:
                    del pending[k]
                continue
            k, x = next(iter(pending.items()))
            del pending[k]
            values[x] = random_value(x, dims, rng)
    return values
