"""BASELINE for benchmarks/prove.py only: tdcsym's first prover (one-way rewriting, commit 252ce1e),
kept verbatim so the engine of tdcsym.algebra can be timed beside it. Not used by the package.

A sound prover for identities between n×n matrices, valid for every n (the free algebra).

Generic matrices and vectors are noncommutative SymPy symbols (``matrices("D Db")``,
``vectors("V X_dd")``); scalars are ordinary (commutative) symbols; the identity is ``I`` (= 1).
``inv(x)`` is an explicit two-sided inverse: ``inv(A*B) = inv(B)*inv(A)``, a scalar factor inverts
as a scalar, and the inverse of a sum is kept as an opaque atom.

A statement ``lhs = rhs`` *holds given* hypotheses if ``lhs − rhs`` rewrites to 0 when each
hypothesis is used as an oriented rule ``atom → expression`` (its eliminated atom chosen, or
solved for when it occurs as ``L·atom``) followed by ``expand`` and cancellation of ``x⁻¹x`` and
``x x⁻¹``. Substituting a rule everywhere in the *difference* is rewriting modulo the hypothesis:
if the result is 0 the statement lies in the two-sided ideal the hypotheses generate, so it holds
for all matrices satisfying them (sound). Reduced words in the letters and their inverses are a
basis of the free algebra with those inverses, so a nonzero residual free of opaque inverses is a
genuine non-identity; in every case a nonzero residual is put to a numeric test with random
exact-rational 3×3 matrices and vectors (any values of the remaining atoms extend to a model of
the hypotheses, the eliminated atoms being defined by their rules): a nonzero value is a
counterexample (``holds=False``), and if none is found the verdict is ``None`` (undecided), never
a wrong True. ``sympy.simplify`` is never called on noncommutative expressions (sympy #25572,
#28001: it can reorder factors).
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from fractions import Fraction

import sympy as sp

__all__ = [
    "I", "Rule", "Verdict", "inv", "matrices", "vectors", "scalars", "normal", "prove", "rewrite",
    "shape_of", "evaluate", "random_value", "counterexample",
]

I = sp.S.One
_SHAPES: dict[sp.Symbol, str] = {}


def _declare(names: str, shape: str) -> tuple[sp.Symbol, ...]:
    syms = sp.symbols(names, commutative=False, seq=True)
    for x in syms:
        _SHAPES[x] = shape
    return tuple(syms)


def matrices(names: str) -> tuple[sp.Symbol, ...]:
    """Generic n×n matrices (noncommutative symbols), e.g. ``D, Db = matrices("D Db")``."""
    return _declare(names, "matrix")


def vectors(names: str) -> tuple[sp.Symbol, ...]:
    """Generic n×1 signals (noncommutative symbols), e.g. ``V, X_dd = vectors("V X_dd")``."""
    return _declare(names, "vector")


def scalars(names: str) -> tuple[sp.Symbol, ...]:
    """Real scalars (commutative symbols), e.g. ``alpha, k_T = scalars("alpha k_T")``."""
    return tuple(sp.symbols(names, real=True, seq=True))


def shape_of(x: sp.Symbol) -> str:
    """``"matrix"``, ``"vector"`` or ``"scalar"``."""
    if x.is_commutative:
        return "scalar"
    try:
        return _SHAPES[x]
    except KeyError:
        raise ValueError(f"{x} is a noncommutative symbol not declared by matrices() or vectors()") from None


def inv(x: sp.Expr) -> sp.Expr:
    """The two-sided inverse: inv(A*B) = inv(B)*inv(A); scalars invert as scalars."""
    x = sp.sympify(x)
    if x.is_commutative:
        if x == 0:
            raise ZeroDivisionError("inv(0)")
        return 1 / x
    if isinstance(x, sp.Mul):
        return sp.Mul(*[inv(f) for f in reversed(x.args)])
    if isinstance(x, sp.Pow) and x.exp.is_Integer:
        return sp.Pow(x.base, -x.exp)
    if isinstance(x, sp.Symbol) and shape_of(x) == "vector":
        raise ValueError(f"inv({x}): {x} is a vector")
    return sp.Pow(x, -1)


def _canon(e: sp.Expr) -> sp.Expr:
    """Rebuild ``e`` bottom-up so every negative power is formed by ``inv`` (after substitutions)."""
    if not e.args:
        return e
    args = [_canon(a) for a in e.args]
    if isinstance(e, sp.Pow) and e.exp.is_Integer and e.exp < 0 and not e.base.is_commutative:
        return inv(args[0]) ** (-e.exp) if e.exp != -1 else inv(args[0])
    return e.func(*args)


def normal(e: sp.Expr) -> sp.Expr:
    """Expanded normal form: products distributed, x⁻¹x and x x⁻¹ cancelled (by Mul's flattening)."""
    e = _canon(sp.sympify(e))
    return sp.expand(e, power_base=False, power_exp=False, log=False, multinomial=True, mul=True)


@dataclass(frozen=True)
class Rule:
    """An oriented hypothesis: ``atom → expr``, i.e. the equation ``atom = expr``."""

    atom: sp.Symbol
    expr: sp.Expr
    label: str = ""

    @classmethod
    def solve(cls, eq: sp.Eq, atom: sp.Symbol, label: str = "") -> Rule:
        """Solve ``eq`` for ``atom`` occurring linearly as ``L·atom`` (L on the left): atom = L⁻¹·(…)."""
        diff = normal(eq.lhs - eq.rhs)
        coeff = sp.S.Zero
        rest = sp.S.Zero
        for term in sp.Add.make_args(diff):
            if not term.has(atom):
                rest += term
                continue
            c_part, nc_part = term.args_cnc()
            if not nc_part or nc_part[-1] != atom or sp.Mul(*nc_part[:-1]).has(atom):
                raise ValueError(f"cannot solve {eq} for {atom}: {atom} is not a right factor in {term}")
            coeff += sp.Mul(*c_part) * sp.Mul(*nc_part[:-1])
        if coeff == 0:
            raise ValueError(f"cannot solve {eq} for {atom}: it does not occur")
        return cls(atom, normal(-inv(coeff) * rest), label)


def _as_rule(h: sp.Eq | Rule) -> Rule:
    if isinstance(h, Rule):
        return h
    if not isinstance(h, sp.Equality):
        raise TypeError(f"a hypothesis must be an Eq or a Rule, got {h!r}")
    if isinstance(h.lhs, sp.Symbol):
        return Rule(h.lhs, h.rhs)
    if isinstance(h.rhs, sp.Symbol):
        return Rule(h.rhs, h.lhs)
    raise ValueError(f"hypothesis {h} has no single symbol on either side: give Rule.solve(eq, atom)")


def rewrite(e: sp.Expr, given: list, max_rounds: int = 50) -> sp.Expr:
    """Normal form of ``e`` after rewriting with every hypothesis until none applies."""
    rules = [_as_rule(h) for h in given]
    _check_acyclic(rules)
    e = normal(e)
    for _ in range(max_rounds):
        new = e
        for r in rules:
            if new.has(r.atom):
                new = normal(new.xreplace({r.atom: r.expr}))
        if new == e:
            return e
        e = new
    raise ValueError("the hypotheses do not terminate as rewrite rules (a cycle): " +
                     ", ".join(f"{r.atom} -> {r.expr}" for r in rules))


def _check_acyclic(rules: list[Rule]) -> None:
    """Rules atom → expr must not lead back to their atom (else rewriting never ends)."""
    deps = {r.atom: r.expr.free_symbols for r in rules}
    state: dict = {}

    def visit(atom, path):
        if state.get(atom) == "done":
            return
        if state.get(atom) == "open":
            raise ValueError("the hypotheses do not terminate as rewrite rules (a cycle): " +
                             " -> ".join(map(str, path + [atom])))
        state[atom] = "open"
        for nxt in deps.get(atom, ()):
            if nxt in deps:
                visit(nxt, path + [atom])
        state[atom] = "done"

    for atom in deps:
        visit(atom, [])


@dataclass
class Verdict:
    """``holds``: True (proved), False (refuted, with ``counterexample``), None (undecided)."""

    holds: bool | None
    residual: sp.Expr
    counterexample: dict | None = None
    margin: Fraction | None = None
    method: str = "free-algebra rewriting"
    notes: list[str] = field(default_factory=list)

    def __bool__(self) -> bool:
        return self.holds is True


def random_value(x: sp.Symbol, n: int, rng: random.Random) -> sp.Matrix | sp.Rational:
    """A random exact value for ``x``: a nonzero rational, an invertible n×n or an n×1 rational matrix."""
    shape = shape_of(x)
    if shape == "scalar":
        return sp.Rational(rng.randint(1, 9), rng.randint(1, 9)) * rng.choice((1, -1))
    rows = n
    cols = n if shape == "matrix" else 1
    while True:
        M = sp.Matrix(rows, cols, lambda i, j: sp.Rational(rng.randint(-9, 9), rng.randint(1, 4)))
        if shape == "vector" or M.det() != 0:
            return M


@dataclass(frozen=True)
class Backend:
    """How to evaluate a matrix expression: exact SymPy matrices (``EXACT``) or, e.g., CasADi SX."""

    eye: object
    inv: object
    number: object
    is_singular: object

    def shape(self, M) -> tuple[int, int]:
        return tuple(M.shape)


EXACT = Backend(eye=sp.eye, inv=lambda M: M.inv(), number=lambda x: x, is_singular=lambda M: M.det() == 0)


def evaluate(e: sp.Expr, values: dict, n: int, backend: Backend = EXACT):
    """Value of a matrix expression with its symbols replaced by ``values`` (opaque inverses too).

    With the default backend the result is exact (SymPy rationals); the laws the simulator runs
    are evaluated by the same function with a CasADi backend, so each equation is written once."""
    def ev(x: sp.Expr):
        if x.is_Number:
            return backend.eye(n) * backend.number(x)
        if isinstance(x, sp.Symbol):
            v = values[x]
            return backend.eye(n) * v if x.is_commutative else v
        if isinstance(x, sp.Add):
            parts = [ev(a) for a in x.args]
            if len({backend.shape(p) for p in parts}) > 1:
                raise ValueError(f"adding terms of different shapes in {x}")
            return sum(parts[1:], parts[0])
        if isinstance(x, sp.Mul):
            out = None
            for a in x.args:
                v = ev(a)
                if out is not None and backend.shape(out)[1] != backend.shape(v)[0]:
                    raise ValueError(f"shape mismatch in {x}")  # Mul puts scalars first: a real mismatch
                out = v if out is None else out @ v
            return out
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

    return ev(sp.sympify(e))


def counterexample(residual: sp.Expr, n: int = 3, tries: int = 4, seed: int = 1) -> tuple[dict, Fraction] | None:
    """Random exact-rational values at which ``residual`` is nonzero, and max |entry| there."""
    rng = random.Random(seed)
    syms = sorted((x for x in residual.free_symbols), key=str)
    for _ in range(tries):
        values = {x: random_value(x, n, rng) for x in syms}
        try:
            val = evaluate(residual, values, n)
        except ZeroDivisionError:
            continue
        margin = max((abs(v) for v in val), default=0)
        if margin != 0:
            return values, Fraction(int(sp.fraction(margin)[0]), int(sp.fraction(margin)[1]))
    return None


def prove(lhs: sp.Expr, rhs: sp.Expr, given: list | tuple = ()) -> Verdict:
    """Decide ``lhs = rhs`` given hypotheses (Eq or Rule), for n×n matrices of every n.

    True only if the rewritten difference is exactly 0. Otherwise a counterexample is sought with
    random exact rationals (n = 3): found → False; not found → None (undecided).
    """
    residual = rewrite(sp.sympify(lhs) - sp.sympify(rhs), list(given))
    if residual == 0:
        return Verdict(True, residual, notes=["holds for every n×n matrix, every n, where the inverses exist"])
    found = counterexample(residual)
    if found is None:
        return Verdict(None, residual, notes=["residual nonzero as written but vanished at random points"])
    values, margin = found
    return Verdict(False, residual, counterexample=values, margin=margin,
                   method="free-algebra rewriting + exact-rational counterexample")
