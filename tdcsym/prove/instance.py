"""The instance level: a derivation's instance model at exact rational points, each step evaluated there where
its hypotheses hold; and the engine-independent equivalence checks used to recognise equivalent mutants."""

from __future__ import annotations

import random
import time
from dataclasses import dataclass

import sympy as sp

from ..algebra import Letter, Rule, evaluate, normal, random_value
from ..algebra.models import solve_jointly
from ..derivation import Derivation
from .report import StepResult
from .steps import _cited, _paper, rules_for

# --- instance level -------------------------------------------------------------------------------

@dataclass
class ArmPoint:
    """Exact values of a derivation's symbols at one point of its instance model (for the paper: the 3-link
    arm's terms at two rational states, t and t − T)."""

    values: dict


InstancePoint = ArmPoint


def instance_points(derivation: Derivation, n_points: int = 3, seed: int = 7) -> list[ArmPoint]:
    """``n_points`` exact points of the derivation's instance model (random values for what it leaves free).

    Args:
        derivation: its instance model gives the values.
        n_points: how many points.
        seed: the random seed.
    """
    model = derivation.instance
    if model is None:
        return []
    rng = random.Random(seed)
    points = []
    for _ in range(n_points):
        free = {x: _random_value(x, rng, derivation) for x in derivation.symbols.declared}
        points.append(ArmPoint({**free, **model.values(rng, free)}))
    return points


def arm_points(n_points: int = 3, seed: int = 7) -> list[ArmPoint]:
    """Exact-rational values of D*, H*, J, … of the Table 1 arm (rods) at random states (the paper's model).

    Args:
        n_points: how many states.
        seed: the random seed.
    """
    return instance_points(_paper(), n_points, seed)


def _random_value(x: sp.Symbol, rng: random.Random, derivation: Derivation):
    """As ``algebra.random_value`` at the derivation's size, unless the derivation samples ``x`` itself."""
    sampler = derivation.symbols.samplers.get(x)
    return sampler(rng) if sampler is not None else random_value(x, derivation.n, rng)


def _value_under(rules: list[Rule], values: dict, expr: sp.Expr, n: int | dict = 3) -> sp.Matrix:
    """Exact value of ``expr`` where every rule holds: eliminated atoms are computed from their rules (in dependency
    order) instead of taking their free values; the rules left over — a cycle of citations (ε → H → q̈ → ε), or a
    second rule on an atom that another already defines — are solved as one linear system (``solve_jointly``), a
    second rule on an atom freeing a letter of what the two rules equate. ``n``: the size, or {dimension label: size}.

    Raises:
        ValueError: the rules cannot all hold at these values (the message names them).
    """
    dims = n if isinstance(n, dict) else {}
    size = n if isinstance(n, int) else max(n.values())  # of a lone scalar: any square size will do

    def known(x) -> bool:  # a transposed letter is known with its letter
        return x in vals or (isinstance(x, Letter) and x.transpose_of in vals)

    first: dict = {}
    for r in rules:
        first.setdefault(r.atom, r)
    again = [r for r in rules if first[r.atom] is not r]
    freed = _freed(again, first)
    vals = {k: v for k, v in values.items() if k not in first and k not in freed}
    pending = {r.atom: r.expr for r in first.values()}
    for _ in range(len(pending) + 1):  # each round settles at least one, until only a cycle is left
        for atom, rhs in list(pending.items()):
            if all(known(x) for x in normal(rhs).free_symbols):
                rows, cols = ((dims.get(a, size) if not isinstance(a, int) else a) for a in atom.shape) \
                    if isinstance(atom, Letter) else (size, size)
                vals[atom] = sp.zeros(rows, cols) if rhs == 0 else evaluate(normal(rhs), vals, size)
                del pending[atom]
    if pending or again:
        left = [normal(a - e) for a, e in pending.items()] + [normal(first[r.atom].expr - r.expr) for r in again]
        unknowns = [*pending, *(x for x in freed if not known(x))]
        joint = solve_jointly(left, unknowns, vals, dims or dict.fromkeys(_labels(left), size), random.Random(3))
        if joint is None:
            names = sorted({*map(str, pending), *(f"{first[r.atom].label} and {r.label} on {r.atom}" for r in again)})
            raise ValueError(f"the rules do not resolve {names}")
        vals.update(joint)
    return evaluate(expr, vals, size)


def _freed(again: list[Rule], first: dict) -> list[sp.Symbol]:
    """For each second rule on an atom, a letter of what it and the first rule equate that no rule defines (a vector
    first: the signal the two rules constrain together, not a gain), to be solved for with them."""
    out = []
    for r in again:
        letters = normal(first[r.atom].expr - r.expr).free_symbols - set(first) - set(out)
        ranked = sorted(letters, key=lambda x: (not (isinstance(x, Letter) and x.cols == 1), str(x)))
        if ranked:
            out.append(ranked[0])
    return out


def _labels(exprs: list[sp.Expr]) -> set:
    return {lab for e in exprs for x in e.free_symbols if isinstance(x, Letter) for lab in x.shape
            if not isinstance(lab, int)}


def _max_abs(M: sp.Matrix) -> sp.Rational:
    return max((abs(v) for v in M), default=sp.S.Zero)


def check_instance(eq, equations: dict, points: list[ArmPoint], derivation: Derivation | None = None
                   ) -> StepResult | None:
    """Both sides evaluated exactly with the instance model's values where the step's hypotheses hold.

    Args:
        eq: the entry.
        equations: the entries by number (its citations).
        points: the instance points.
        derivation: its derivation (default the paper).
    """
    d = derivation or _paper()
    if d.instance is None or not points or not eq.instance or eq.kind in ("definition", "condition") or not eq.uses:
        return None
    t0 = time.perf_counter()
    rules = rules_for(eq, equations, d)
    # lhs − rhs as written: evaluated with no symbolic cancellation first
    worst = max(_max_abs(_value_under(rules, p.values, eq.lhs - eq.rhs, d.instance.n)) for p in points)
    status = ("checked exactly under assumptions" if eq.kind == "approximation" else "checked exactly") \
        if worst == 0 else "failed"
    return StepResult(eq.number, eq.section, eq.kind, status, f"instance ({d.instance.name})",
                      f"checked exactly at {len(points)} random rational states (Schwartz–Zippel)",
                      time.perf_counter() - t0,
                      "" if worst == 0 else f"max |lhs − rhs| = {worst}" + _cited(eq))


def same_equation_numerically(a: sp.Eq, b: sp.Eq, n_points: int = 3, derivation: Derivation | None = None) -> bool:
    """Independent of the engine: a.lhs − a.rhs = ±(b.lhs − b.rhs) at random exact values (the same
    equation, e.g. with its sides swapped).

    Args:
        a: one equation.
        b: the other.
        n_points: random exact points.
        derivation: gives the symbols' sizes (default the paper).
    """
    d = derivation or _paper()
    rng = random.Random(13)
    da, db = a.lhs - a.rhs, b.lhs - b.rhs
    signs = {1, -1}
    for _ in range(n_points):
        values = {x: _random_value(x, rng, d) for x in d.symbols.declared}
        va, vb = (_value_under([], values, e, d.n) if e != 0 else sp.zeros(1) for e in (da, db))
        signs = {s for s in signs if va.shape == vb.shape and _max_abs(va - s * vb) == 0}
    return bool(signs)


def equivalent_numerically(lhs: sp.Expr, rhs: sp.Expr, rules: list[Rule], n_points: int = 3,
                           derivation: Derivation | None = None) -> bool:
    """Independent of the rewriting: lhs − rhs is 0 at random exact values where the rules hold.

    Args:
        lhs: one side.
        rhs: the other.
        rules: the hypotheses, solved for their atoms.
        n_points: random exact points.
        derivation: gives the symbols' sizes (default the paper).
    """
    d = derivation or _paper()
    rng = random.Random(11)
    for _ in range(n_points):
        values = {x: _random_value(x, rng, d) for x in d.symbols.declared}
        if _max_abs(_value_under(rules, values, lhs - rhs, d.n)) != 0:
            return False
    return True
