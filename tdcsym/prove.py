"""``python -m tdcsym.prove``: every equation (1)–(42) of the paper checked, step by step.

Levels: ``generic`` — the step in the free algebra of n×n matrices (holds for every n, wherever
the inverses exist; ``tdcsym.algebra``); ``instance`` — the same step with the actual 3-link arm's
D*(q), H*(q, q̇) (Table 1, rods) at exact-rational states; ``arm`` — properties of the arm's
symbolic model (eqs. 1–4); ``lemma`` — the mathematics behind (41), (42).

Instance checks evaluate both sides exactly at 3 random rational points where every cited
hypothesis holds (the eliminated signals are computed from their rules). That is conclusive here
because the generic proof already covers every matrix: the instance check confirms the arm's
terms are well-typed and invertible where the step needs it, and, as a check on its own, a false
rational identity of degree d passes at a random point of a set of size S with probability
≤ d/S (Schwartz–Zippel), so at 3 points with S ~ 10³ a false pass is negligible.
"""

from __future__ import annotations

import json
import os
import random
import re
import sys
import time
from dataclasses import asdict, dataclass, field, replace

import sympy as sp

from .algebra import Letter, Rule, ShapeError, Verdict, evaluate, normal, prove, random_value, rewrite, shape, shape_of
from .algebra.symbols import check_equal_shapes
from .derivation import Derivation, load

STATUS_OK = ("definition", "proved", "proved under assumptions", "assumed", "condition checked", "checked exactly",
             "checked exactly under assumptions", "checked numerically")
# What each status word claims. "proved": a symbolic proof (a certificate re-checked by an independent checker, or
# an exact symbolic identity). "checked exactly": exact rational arithmetic at random points — by Schwartz–Zippel a
# nonzero polynomial of degree d vanishes at a uniformly random point of Sⁿ with probability ≤ d/|S|, so a false
# identity passes N independent points with probability ≤ (d/|S|)ᴺ; evidence, not a proof. "checked numerically":
# floating-point samples. "… under assumptions": the same, given the entry's named hypotheses.
EVIDENCE = ("proved", "checked exactly", "checked numerically")


@dataclass
class StepResult:
    number: str
    section: str
    kind: str
    status: str
    level: str
    method: str
    seconds: float
    detail: str = ""
    latex: str = ""
    counterexample: dict | None = None  # a refuted step: exact values (as text) where every citation holds


    @property
    def ok(self) -> bool:
        return self.status in STATUS_OK


@dataclass
class Report:
    results: list[StepResult] = field(default_factory=list)
    findings: list[dict] = field(default_factory=list)
    derivation: str = "jung-lee"

    @property
    def failed(self) -> list[StepResult]:
        return [r for r in self.results if not r.ok] + [
            StepResult(f["id"], "findings", "finding", "failed", "finding", f["method"], 0.0, f["text"])
            for f in self.findings if not f["confirmed"]]

    def tally(self) -> dict[str, str]:
        """Each equation's status: "failed" if any row failed; "definition" for a pure definition (one that
        something cites, so that a check can see it); "under assumptions" if a row holds only under the entry's
        hypotheses; otherwise the evidence: the strongest for the entry's own statement (its generic and instance
        rows: "proved" or "checked exactly"), lowered to the weakest of its further claims (the arm's checks and
        the lemmas: e.g. D ≻ 0 of eq. 1 is "checked numerically"). Never more than the evidence says."""
        rank = {word: k for k, word in enumerate(EVIDENCE)}
        rows: dict[str, list[StepResult]] = {}
        for r in self.results + self.failed:
            rows.setdefault(r.number, []).append(r)
        out: dict[str, str] = {}
        for number, rs in rows.items():
            if any(not r.ok for r in rs):
                out[number] = "failed"
            elif all(r.status == "definition" for r in rs):
                out[number] = "definition"
            elif any(r.status in ("proved under assumptions", "assumed", "checked exactly under assumptions")
                     for r in rs):
                out[number] = "under assumptions"
            else:
                words = [r.status for r in rs if r.status in EVIDENCE]
                own = [rank[r.status] for r in rs if r.status in EVIDENCE and r.level.startswith(("generic",
                                                                                                   "instance"))]
                claims = [rank[r.status] for r in rs if r.status in EVIDENCE and not r.level.startswith(
                    ("generic", "instance"))]
                out[number] = EVIDENCE[max([min(own, default=0), *claims])] if words else "proved"
        return out

    def summary(self) -> str:
        tally = list(self.tally().values())
        levels: dict[str, int] = {}
        for r in self.results:
            levels[r.level.split(" (")[0]] = levels.get(r.level.split(" (")[0], 0) + 1
        rows = ", ".join(f"{k} {v}" for k, v in levels.items())
        return (f"{len(tally)} equations (rows: {rows}): {tally.count('definition')} definitions; "
                f"{tally.count('proved')} proved, {tally.count('checked exactly')} checked exactly, "
                f"{tally.count('checked numerically')} checked numerically, {tally.count('under assumptions')} under "
                f"assumptions, {tally.count('failed')} failed")


def _paper():
    from tdcsym.derivations import PAPER

    return PAPER


# --- rules from citations -------------------------------------------------------------------------

def rules_for(eq, equations: dict, derivation: Derivation | None = None) -> list[Rule]:
    """The hypotheses a step may use: its citations, design choices and assumptions.

    A citation with ``solve_for`` becomes the rule atom = L⁻¹(…) (L the atom's left coefficient,
    invertible wherever the step is meant: D*, Jᵀ or 1 in the paper); the engine uses every rule as a
    two-sided relation atom − expr, with the atom as its elimination hint. ``derivation`` (default: the
    paper) says which signals have delayed twins."""
    delayed = (derivation or _paper()).delayed
    rules = []
    for use in eq.uses:
        if use.number not in equations:
            raise ValueError(f"entry ({eq.number}) cites ({use.number}), which is not an entry of the derivation")
        cited = equations[use.number]
        lhs, rhs = cited.lhs, cited.rhs
        if use.delayed:
            lhs, rhs = delayed(lhs), delayed(rhs)
        label = f"({use.number}){' delayed' if use.delayed else ''}"
        if use.solve_for is not None:
            rules.append(Rule.solve(sp.Eq(lhs, rhs, evaluate=False), use.solve_for, label))
        elif isinstance(lhs, sp.Symbol):
            rules.append(Rule(lhs, rhs, label))
        else:
            raise ValueError(f"equation {eq.number} cites ({use.number}) whose left side {lhs} is not a "
                             "symbol: give Use(..., solve_for=atom)")
    rules += [a.rule() for a in eq.design + eq.assumptions]
    return rules


def _inherited(eq, equations: dict) -> list[str]:
    """Approximations a step leans on through its citations (transitively)."""
    out, stack, seen = [], [u.number for u in eq.uses], set()
    while stack:
        n = stack.pop()
        if n in seen:
            continue
        seen.add(n)
        cited = equations[n]
        if cited.kind == "approximation":
            out.append(n)
        stack += [u.number for u in cited.uses]
    return sorted(out)


# --- generic level --------------------------------------------------------------------------------

def check_generic(eq, equations: dict, derivation: Derivation | None = None) -> tuple[StepResult, Verdict | None]:
    """The step in the free algebra (any n): its statement from its citations, design and assumptions."""
    d = derivation or _paper()
    t0 = time.perf_counter()
    base = dict(number=eq.number, section=eq.section, kind=eq.kind, level="generic (any n)", latex=eq.latex())
    if eq.kind == "definition":
        return StepResult(status="definition", method="by definition", seconds=0.0, detail=eq.note, **base), None
    if eq.kind == "condition" and any(name.split(":")[0] == eq.number for name in d.extra("lemmas")):
        return StepResult(status="condition checked", method=f"lemmas ({eq.number})", seconds=0.0, detail=eq.note,
                          **base), None
    if eq.kind == "condition":
        return check_condition(eq, equations, d, base, t0)
    if eq.kind == "approximation" and not eq.uses:
        # the statement must be what its assumptions say (so a mutated statement fails)
        verdict = prove(eq.lhs, eq.rhs, [a.rule() for a in eq.assumptions])
        trivial = prove(eq.lhs, eq.rhs).holds is True  # a tautology says nothing its assumptions say
        names = "; ".join(a.name for a in eq.assumptions)
        status = "assumed" if verdict.holds is True and not trivial else "failed"
        return StepResult(status=status, method="hypothesis (statement implied by its assumptions)",
                          seconds=time.perf_counter() - t0, detail=names, **base), verdict
    rules = rules_for(eq, equations, d)
    verdict = prove(eq.lhs, eq.rhs, rules)
    detail = []
    if eq.kind == "approximation":
        exact = rewrite(eq.lhs - eq.rhs, [r for r in rules if r.label not in {a.name for a in eq.assumptions}])
        detail.append("assumptions: " + "; ".join(a.name for a in eq.assumptions))
        detail.append(f"exact residual without them: {exact}")
    inherited = _inherited(eq, equations)
    if inherited and eq.kind == "identity":
        detail.append("exact given its citations; the paper reached them through the approximation " +
                      ", ".join(f"({n})" for n in inherited))
    if eq.design:
        detail.append("design: " + "; ".join(a.name for a in eq.design))
    if verdict.holds is True and verdict.certificate is not None and "inconsistent" in verdict.reason:
        status = "failed"  # it would hold vacuously: a step of the paper must not rest on that
        detail.append(verdict.reason)
    elif verdict.holds is True:
        status = "proved under assumptions" if eq.kind == "approximation" else "proved"
        detail.append(f"certificate: {len(verdict.certificate.terms)} cofactor terms")
    elif verdict.holds is False:
        status = "failed"
        detail.append(f"counterexample margin {verdict.margin}; residual lhs − rhs = {verdict.residual}"
                      + _cited(eq))
    else:
        status = "undecided"
        detail.append(f"{verdict.reason}; residual lhs − rhs = {verdict.residual}" + _cited(eq))
    return StepResult(status=status, method=verdict.method, seconds=time.perf_counter() - t0,
                      detail=" | ".join(detail), counterexample=_as_text(verdict.counterexample), **base), verdict


def _as_text(values: dict | None) -> dict | None:
    """A counterexample for people and JSON: each symbol's exact value as rows of rationals."""
    if not values:
        return None
    return {str(k): [[str(x) for x in row] for row in sp.Matrix(v).tolist()] if isinstance(v, sp.MatrixBase)
            else str(v) for k, v in sorted(values.items(), key=lambda kv: str(kv[0]))}


def _cited(eq) -> str:
    """What a failing step rested on, for the user to look at."""
    parts = [f"({u.number}){' delayed' if u.delayed else ''}" for u in eq.uses]
    parts += [a.name for a in eq.design + eq.assumptions]
    return f"; from {', '.join(parts)}" if parts else "; the entry cites nothing"


def check_condition(eq, equations: dict, derivation: Derivation, base: dict, t0: float) -> tuple[StepResult,
                                                                                                  Verdict | None]:
    """A condition ‖A‖ < 1 (a derivation without its own lemmas): A must be the transition matrix of the
    recursion it cites, x(t) = A x(t−T) + r(t) with r free of x(t−T) — proved in the free algebra. That
    ‖A‖ ≤ γ < 1 and a bounded r bound x (‖x(k)‖ ≤ γᵏ‖x(0)‖ + sup‖r‖/(1 − γ)) is the geometric series."""
    def failed(why: str, verdict: Verdict | None = None) -> tuple[StepResult, Verdict | None]:
        return StepResult(status="failed", method="condition", seconds=time.perf_counter() - t0, detail=why,
                          **base), verdict

    if eq.rhs != 1:
        return failed(f"the bound of a contraction condition ‖A‖ < 1 is 1, not {eq.rhs}")
    if not eq.uses:
        return failed("a condition must cite the recursion x(t) = A x(t−T) + r(t) whose matrix A it bounds")
    for use in eq.uses:
        rec = equations[use.number]
        x_prev = derivation.symbols.shift.get(rec.lhs)
        if x_prev is None:
            return failed(f"({use.number})'s left side {rec.lhs} is not a declared signal x(t) (Symbols.signal)")
        forcing = normal(rec.rhs).xreplace({x_prev: 0})
        verdict = prove(rec.rhs - forcing, eq.lhs * x_prev)
        if verdict.holds is not True:
            return failed(f"‖{eq.lhs}‖ is not the matrix of {x_prev} in ({use.number}): residual "
                          f"{verdict.residual}", verdict)
    return StepResult(status="proved", method="transition matrix identified (free-algebra proof)",
                      seconds=time.perf_counter() - t0,
                      detail=f"A multiplies the delayed state in ({', '.join(u.number for u in eq.uses)}); ‖A‖ ≤ γ < 1 "
                             "with r bounded ⇒ bounded (geometric series)" + (f" | {eq.note}" if eq.note else ""),
                      **base), verdict


# --- instance level -------------------------------------------------------------------------------

@dataclass
class ArmPoint:
    """Exact values of a derivation's symbols at one point of its instance model (for the paper: the 3-link
    arm's terms at two rational states, t and t − T)."""

    values: dict


InstancePoint = ArmPoint


def instance_points(derivation: Derivation, n_points: int = 3, seed: int = 7) -> list[ArmPoint]:
    """``n_points`` exact points of the derivation's instance model (random values for what it leaves free)."""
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
    """Exact-rational values of D*, H*, J, … of the Table 1 arm (rods) at random states (the paper's model)."""
    return instance_points(_paper(), n_points, seed)


def _random_value(x: sp.Symbol, rng: random.Random, derivation: Derivation):
    """As ``algebra.random_value`` at the derivation's size, unless the derivation samples ``x`` itself."""
    sampler = derivation.symbols.samplers.get(x)
    return sampler(rng) if sampler is not None else random_value(x, derivation.n, rng)


def _value_under(rules: list[Rule], values: dict, expr: sp.Expr, n: int | dict = 3) -> sp.Matrix:
    """Exact value of ``expr`` where every rule holds: eliminated atoms are computed from their rules
    (in dependency order) instead of taking their free values. ``n``: the size, or {dimension label: size}."""
    dims = n if isinstance(n, dict) else {}
    size = n if isinstance(n, int) else max(n.values())  # of a lone scalar: any square size will do

    def known(x) -> bool:  # a transposed letter is known with its letter
        return x in vals or (isinstance(x, Letter) and x.transpose_of in vals)

    vals = dict(values)
    pending = {r.atom: r.expr for r in rules}
    for atom in pending:
        vals.pop(atom, None)
    for _ in range(len(pending) + 1):  # rules are acyclic: each round settles at least one
        for atom, rhs in list(pending.items()):
            if all(known(x) for x in normal(rhs).free_symbols):
                rows, cols = ((dims.get(a, size) if not isinstance(a, int) else a) for a in atom.shape) \
                    if isinstance(atom, Letter) else (size, size)
                vals[atom] = sp.zeros(rows, cols) if rhs == 0 else evaluate(normal(rhs), vals, size)
                del pending[atom]
    if pending:
        raise ValueError(f"the rules do not resolve {sorted(map(str, pending))}")
    return evaluate(expr, vals, size)


def _max_abs(M: sp.Matrix) -> sp.Rational:
    return max((abs(v) for v in M), default=sp.S.Zero)


def check_instance(eq, equations: dict, points: list[ArmPoint], derivation: Derivation | None = None
                   ) -> StepResult | None:
    """Both sides evaluated exactly with the instance model's values where the step's hypotheses hold."""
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
    equation, e.g. with its sides swapped)."""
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
    """Independent of the rewriting: lhs − rhs is 0 at random exact values where the rules hold."""
    d = derivation or _paper()
    rng = random.Random(11)
    for _ in range(n_points):
        values = {x: _random_value(x, rng, d) for x in d.symbols.declared}
        if _max_abs(_value_under(rules, values, lhs - rhs, d.n)) != 0:
            return False
    return True


# --- mutants ---------------------------------------------------------------------------------------

def mutants(eq, derivation: Derivation | None = None) -> list[tuple[str, sp.Expr, sp.Expr]]:
    """Mutated statements (label, lhs, rhs): a sign flipped, a scalar changed (a term doubled), a term
    dropped, a factor order swapped, t and t−T swapped (the derivation's signals), a foreign term added (the
    first declared symbol of the side's shape it does not hold: so that an entry ``x = 0`` has a mutant that
    is not the same statement). Mutants identical to the original are skipped."""
    d = derivation or _paper()
    swap_t = d.symbols.swap_t
    # a condition ‖lhs‖ < rhs is mutated in its matrix (and, below, in its bound)
    side_is_rhs = eq.rhs != 0 and eq.kind != "condition"
    target = normal(eq.rhs if side_is_rhs else eq.lhs)
    terms = list(sp.Add.make_args(target))
    out = []

    def emit(label: str, new: sp.Expr) -> None:
        lhs, rhs = (eq.lhs, new) if side_is_rhs else (new, eq.rhs)
        try:
            shape(new) if eq.kind == "condition" else check_equal_shapes(lhs, rhs, label)
        except ShapeError:  # e.g. factors of non-square shapes swapped: not a statement at all
            return
        if normal(new - target) != 0:
            out.append((label, lhs, rhs))

    for i, t in enumerate(terms[:3]):
        emit(f"sign of term {i + 1} flipped", target - 2 * t)
        emit(f"scalar of term {i + 1} changed", target + t)
        if len(terms) > 1:
            emit(f"term {i + 1} dropped", target - t)
    for i, t in enumerate(terms):
        c_part, nc = t.args_cnc()
        for j in range(len(nc) - 1):
            a, b = nc[j], nc[j + 1]
            if a != b and all(_is_matrix(f) for f in (a, b)):
                swapped = nc[:j] + [b, a] + nc[j + 2:]
                emit(f"factor order swapped in term {i + 1}", target - t + sp.Mul(*c_part) * sp.Mul(*swapped))
                break
        else:
            continue
        break
    emit("t and t−T swapped", target.xreplace(swap_t))
    foreign = _foreign(target, eq.lhs - eq.rhs, d)
    if foreign is not None:
        emit("foreign term added", target + foreign)
    if eq.kind == "condition":
        out.append(("bound changed", eq.lhs, 2 * eq.rhs))
    return out


def _foreign(target: sp.Expr, statement: sp.Expr, derivation: Derivation) -> sp.Symbol | None:
    """The first declared symbol of ``target``'s shape that the statement does not contain, signals first (a
    constant added at t and at t − T alike is what a time-delay estimate cancels: the test is a varying term)."""
    want = shape(target)
    present = statement.free_symbols
    signals = derivation.symbols.shift
    for x in sorted(derivation.symbols.declared, key=lambda x: x not in signals):
        if x in present:
            continue
        if (want is None and x.is_commutative) or (want is not None and not x.is_commutative and x.shape == want):
            return x
    return None


def _is_matrix(f: sp.Expr) -> bool:
    base = f.base if isinstance(f, sp.Pow) else f
    return isinstance(base, sp.Symbol) and not base.is_commutative and shape_of(base) == "matrix"


def refute_mutants(eq, equations: dict, derivation: Derivation | None = None) -> list[tuple[str, Verdict]]:
    """Each mutant's verdict. A mutant that is the same statement under the step's hypotheses (e.g.
    (17) with D̂*(t−T) for D̂*(t) in front of a bracket the hypotheses make 0) is not a mutant: it is
    dropped only if random exact evaluation, independent of the rewriting, confirms the equivalence."""
    rules = rules_for(eq, equations, derivation)
    cases = [(label, lhs, rhs, rules) for label, lhs, rhs in mutants(eq, derivation)]
    # an approximation must need each of its assumptions: without one, the step must be refuted
    for a in eq.assumptions if eq.uses else ():
        cases.append((f"assumption dropped: {a.name}", eq.lhs, eq.rhs, [r for r in rules if r.label != a.name]))
    out = []
    for label, lhs, rhs, rules in cases:
        verdict = prove(lhs, rhs, rules)
        if verdict.holds is True and equivalent_numerically(lhs, rhs, rules, derivation=derivation):
            continue
        out.append((label, verdict))
    return out


# --- the whole report ------------------------------------------------------------------------------

def _first_number(number: str) -> int | None:
    """Entries go by their first equation number ("13a" → 13, "21≡27" → 21; "PD" has none)."""
    first = re.match(r"\D*(\d+)", number)
    return None if first is None else int(first.group(1))


def _parse_only(only: str | None):
    """``A-B``, ``A`` or the open ranges ``A-`` and ``-B``; raises ValueError naming the value."""
    if not only:
        return lambda number: True
    lo, dash, hi = only.partition("-")
    try:
        lo_i = int(lo) if lo else 1
        hi_i = int(hi) if hi else (10**9 if dash else lo_i)
    except ValueError:
        raise ValueError(f"--only expects A-B, A, A- or -B with integers, got {only!r}") from None
    if lo_i > hi_i:
        raise ValueError(f"--only {only!r}: the range is reversed ({lo_i} > {hi_i})")
    return lambda number: (n := _first_number(number)) is not None and lo_i <= n <= hi_i


def citations(equations: dict, derivation: Derivation | None = None) -> dict[str, set[str]]:
    """Who reads each entry: other entries (``uses``), findings (``cites``) and lemmas (their number)."""
    d = derivation or _paper()
    cited: dict[str, set[str]] = {n: set() for n in equations}
    for eq in equations.values():
        for use in eq.uses:
            cited.setdefault(use.number, set()).add(eq.number)
    for f in d.extra("findings"):
        for n in f.cites:
            cited.setdefault(n, set()).add(f"finding {f.id}")
    for name in d.extra("lemmas"):
        cited.setdefault(name.split(":")[0], set()).add(f"lemma {name}")
    return cited


def dependents(number: str, equations: dict) -> set[str]:
    """The entries that read ``number``, directly or through other entries (and itself)."""
    out, stack = {number}, [number]
    while stack:
        n = stack.pop()
        for eq in equations.values():
            if eq.number not in out and any(u.number == n for u in eq.uses):
                out.add(eq.number)
                stack.append(eq.number)
    return out


def run(only: str | None = None, instance: bool = True, progress=None, equations: dict | None = None,
        select: set[str] | None = None, points: list[ArmPoint] | None = None,
        derivation: Derivation | None = None, first_failure: bool = False) -> Report:
    """Check every entry of ``derivation`` (default: the paper, with the arm's properties, the lemmas and the
    findings it carries) and collect the results.

    ``equations`` replaces the derivation's entries (e.g. a mutated copy); ``select`` restricts the run to
    those entries and the findings and lemmas that cite them (the model checks are skipped). ``instance``:
    also check with the derivation's instance model, if it has one. ``first_failure``: stop at the first
    failing row (all a mutation test needs to know)."""
    d = derivation or _paper()
    equations = d.equations if equations is None else equations
    keep_only = _parse_only(only)
    checks, lemmas = d.extra("checks"), d.extra("lemmas")
    check_evidence, lemma_evidence = d.extra("check_evidence"), d.extra("lemma_evidence")

    def keep(number: str) -> bool:
        return keep_only(number) and (select is None or number in select)

    report = Report(derivation=d.name)
    points = (points or instance_points(d)) if instance else []
    for name, (number, fn, method) in checks.items() if select is None else ():
        if not keep(number):
            continue
        t0 = time.perf_counter()
        ok = fn()
        report.results.append(StepResult(name.split(":", 1)[0], "robot dynamics (1)-(4)", "identity",
                                         check_evidence.get(name, "proved") if ok else "failed", "arm (Table 1, rods)",
                                         method, time.perf_counter() - t0, name.split(":", 1)[1].strip()))
    cited = citations(equations, d)
    for eq in equations.values():
        if not keep(eq.number):
            continue
        def failure(exc: Exception, eq=eq) -> StepResult:  # a citation that no longer resolves
            return StepResult(eq.number, eq.section, eq.kind, "failed", "generic (any n)", "citation", 0.0,
                              f"{type(exc).__name__}: {exc}")

        try:
            res, _ = check_generic(eq, equations, d)
        except (ValueError, ZeroDivisionError, KeyError) as exc:
            res = failure(exc)
        if eq.kind == "definition" and not cited.get(eq.number):
            res.status, res.detail = "failed", "a definition that nothing cites: no check can see it"
        report.results.append(res)
        if first_failure and not res.ok:
            return report
        if instance and res.method != "citation":
            try:
                inst = check_instance(eq, equations, points, d)
            except (ValueError, ZeroDivisionError, KeyError) as exc:
                inst = failure(exc)
            if inst is not None:
                report.results.append(inst)
                if first_failure and not inst.ok:
                    return report
        if progress:
            progress(eq.number)
    for name, fn in lemmas.items():
        number = name.split(":")[0]
        if not keep(number):
            continue
        t0 = time.perf_counter()
        try:
            ok, method, detail = fn(equations)
        except (ValueError, ZeroDivisionError, TypeError, KeyError, NotImplementedError) as exc:
            ok, method, detail = False, "lemma", f"{type(exc).__name__}: {exc}"  # cannot evaluate: not proved
        report.results.append(StepResult(number, "lemmas", "lemma", lemma_evidence.get(name, "proved") if ok
                                         else "failed", "lemma", method, time.perf_counter() - t0,
                                         name.split(":", 1)[1].strip() + ": " + detail))
        if first_failure and not ok:
            return report
    for f in d.extra("findings"):
        if keep_only(f.equation.split("-")[0]) and (select is None or set(f.cites) & select):
            try:
                report.findings.append(f.evaluate(equations))
            except (ValueError, ZeroDivisionError, KeyError) as exc:
                report.findings.append({"id": f.id, "equation": f.equation, "text": f"{f.text} ({exc})",
                                        "confirmed": False, "method": f.method})
    return report


# --- every entry can fail: the derivation itself mutated ------------------------------------------

@dataclass(frozen=True)
class Mutant:
    """One mutant of one entry put back into the derivation. ``outcome``: ``caught`` (some check of the
    re-run failed: ``by`` names the first failing row), ``equivalent`` (the same statement, by an exact
    evaluation independent of the engine: not a mutant) or ``survives`` (nothing noticed it)."""

    number: str
    label: str
    outcome: str
    by: str = ""


_MUTATING: dict = {}  # the derivation and points a forked worker reads (set before the pool starts)


def _mutate_entry(number: str) -> list[Mutant]:
    d, equations, points, instance = (_MUTATING[k] for k in ("derivation", "equations", "points", "instance"))
    eq = equations[number]
    out = []
    for label, lhs, rhs in mutants(eq, d):
        mutated = dict(equations)
        mutated[number] = replace(eq, lhs=lhs, rhs=rhs)
        try:
            report = run(equations=mutated, select=dependents(number, mutated), points=points, derivation=d,
                         instance=instance, first_failure=True)
            failed = report.failed
        except (ValueError, ZeroDivisionError, TypeError, KeyError) as exc:  # the mutant breaks a check: caught
            failed = [StepResult(number, eq.section, eq.kind, "failed", "", "", 0.0, f"{type(exc).__name__}")]
        if failed:
            out.append(Mutant(number, label, "caught", f"({failed[0].number}) {failed[0].level or 'check'}"))
            continue
        # an equivalent mutant is not a mutant, if an evaluation independent of the engine says so: the same
        # equation (sides swapped), or the same statement under the step's hypotheses
        same = same_equation_numerically(sp.Eq(lhs, rhs, evaluate=False), eq.statement, derivation=d)
        if not same and eq.kind in ("identity", "approximation") and eq.uses:
            same = equivalent_numerically(lhs, rhs, rules_for(eq, equations, d), derivation=d)
        out.append(Mutant(number, label, "equivalent" if same else "survives"))
    return out


def mutation_report(derivation: Derivation | None = None, instance: bool = True, points: list[ArmPoint] | None = None,
                    progress=None, jobs: int = 1) -> list[Mutant]:
    """Every entry of the derivation mutated (sign, scalar, dropped term, factor order, t ↔ t−T; a condition's
    bound), each mutant put back and the entries that read it re-checked. ``jobs`` > 1 forks that many
    processes (one entry per task)."""
    import multiprocessing

    d = derivation or _paper()
    equations = d.equations
    _MUTATING.update(derivation=d, equations=equations, instance=instance,
                     points=(points or instance_points(d)) if instance else [])
    out: list[Mutant] = []
    try:
        if jobs > 1 and "fork" in multiprocessing.get_all_start_methods():
            with multiprocessing.get_context("fork").Pool(jobs) as pool:
                for number, found in zip(equations, pool.imap(_mutate_entry, list(equations))):
                    out += found
                    if progress:
                        progress(number)
        else:
            for number in equations:
                out += _mutate_entry(number)
                if progress:
                    progress(number)
    finally:
        _MUTATING.clear()
    return out


def cannot_fail(report: list[Mutant], derivation: Derivation | None = None) -> list[str]:
    """The entries no check can see: none of their (non-equivalent) mutants is caught, or none was made."""
    d = derivation or _paper()
    caught = {m.number for m in report if m.outcome == "caught"}
    return [n for n in d.equations if n not in caught]


def format_mutants(report: list[Mutant], derivation: Derivation | None = None) -> str:
    weak = cannot_fail(report, derivation)
    counts = {k: sum(m.outcome == k for m in report) for k in ("caught", "equivalent", "survives")}
    lines = ["", f"Mutants: {len(report)} ({counts['caught']} caught, {counts['equivalent']} equivalent, "
             f"{counts['survives']} survive)"]
    lines += [f"  survives: ({m.number}) {m.label}" for m in report if m.outcome == "survives"]
    lines.append("Entries that cannot fail (no mutant of theirs is caught): " + (", ".join(f"({n})" for n in weak)
                                                                             if weak else "none"))
    return "\n".join(lines)


def format_table(report: Report) -> str:
    rows = [("eq.", "kind", "status", "level", "method", "s", "detail")]
    for r in report.results:
        rows.append((r.number, r.kind, r.status, r.level, r.method, f"{r.seconds:.2f}", r.detail[:110]))
    widths = [max(len(row[i]) for row in rows) for i in range(6)]
    lines = ["  ".join(v.ljust(w) for v, w in zip(row[:6], widths)) + "  " + row[6] for row in rows]
    lines.insert(1, "-" * min(160, sum(widths) + 20))
    return "\n".join(lines)


def format_findings(report: Report) -> str:
    out = ["", "Findings (each checked mechanically where it can be):"]
    for f in report.findings:
        mark = "confirmed" if f["confirmed"] else "NOT CONFIRMED"
        out.append(f"  [{f['id']}] ({f['equation']}) {f['text']}  — {mark} ({f['method']})")
    return "\n".join(out)


def markdown(report: Report) -> str:
    lines = [f"# tdcsym proof report: {report.derivation}", "",
             "Generic steps hold for every n×n matrix, every n, wherever the inverses exist.", "",
             "| eq. | kind | status | level | method | s | statement / detail |",
             "|---|---|---|---|---|---|---|"]
    for r in report.results:
        stmt = f"${r.latex}$ " if r.latex else ""
        detail = (stmt + r.detail).replace("|", "\\|")
        lines.append(f"| {r.number} | {r.kind} | {r.status} | {r.level} | {r.method} | {r.seconds:.2f} | {detail} |")
    lines += ["", "## Findings", ""]
    lines += [f"- **{f['id']}** ({f['equation']}): {f['text']} — *{'confirmed' if f['confirmed'] else 'not confirmed'}*"
              f" ({f['method']})" for f in report.findings]
    lines += ["", report.summary()]
    return "\n".join(lines) + "\n"


def _fail(msg: str) -> int:
    from tdcsym.cli import prog

    print(f"{prog('tdcsym.prove')}: error: {msg}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    from tdcsym.cli import Parser, prog

    parser = Parser(prog=prog("tdcsym.prove"), description=__doc__.splitlines()[0])
    parser.add_argument("--derivation", metavar="PATH_OR_MODULE", help="the derivation to check: a .py file or a "
                        "module holding DERIVATION (tdcsym.derivation.Derivation); default: the paper "
                        "(tdcsym.derivations)")
    parser.add_argument("--mutants", action="store_true", help="also mutate every entry (sign, scalar, dropped term, "
                        "factor order, t ↔ t−T, a condition's bound), re-check what reads it, and list the entries "
                        "that cannot fail")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, metavar="N",
                        help="with --mutants: processes (default: the number of cores)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument("--markdown", metavar="FILE", help="also write a Markdown report with LaTeX")
    parser.add_argument("--only", metavar="A-B", help="only equations numbered A to B (29-41, 5-, -7, 13)")
    parser.add_argument("--list", action="store_true", help="list the equations and exit")
    parser.add_argument("--no-instance", action="store_true", help="skip the 3-link instance checks")
    parser.add_argument("--urdf", metavar="FILE", help="instead: the instance checks for this robot (eq. (3), "
                        "Λ = D* where J is square, D SPD, Ḋ − 2C_mat skew, …), exactly at rational states")
    parser.add_argument("--tip", metavar="LINK", help="with --urdf: the chain's last link (default: its unique leaf)")
    parser.add_argument("--base", metavar="LINK", help="with --urdf: the chain's first link (default: the root)")
    parser.add_argument("--task", choices=("position", "pose"), help="with --urdf: the task of J (default: pose "
                        "for 6 joints, else position)")
    parser.add_argument("--points", type=int, default=3, metavar="N", help="with --urdf: rational states")
    args = parser.parse_args(argv)
    if args.urdf:
        return _main_urdf(args)
    if args.tip or args.base or args.task:
        return _fail("--tip, --base and --task need --urdf FILE")
    if args.jobs < 1:
        return _fail(f"--jobs must be at least 1, got {args.jobs}")
    try:
        derivation = _paper() if args.derivation is None else load(args.derivation)
    except ValueError as exc:
        return _fail(f"--derivation {exc}")
    EQUATIONS = derivation.equations
    try:
        keep = _parse_only(args.only)
    except ValueError as exc:
        return _fail(str(exc))
    if args.only and args.mutants:
        return _fail("--mutants mutates the whole derivation: drop --only")
    if args.only and not any(keep(n) for n in EQUATIONS):
        return _fail(f"--only {args.only!r} selects no equation")
    if args.markdown:
        folder = os.path.dirname(os.path.abspath(args.markdown))
        if os.path.isdir(args.markdown) or not os.path.isdir(folder) or not os.access(folder, os.W_OK):
            return _fail(f"--markdown {args.markdown!r}: not a writable file path")
    try:
        if args.list:
            for eq in EQUATIONS.values():
                print(f"({eq.number})  {eq.kind:13s}  {eq.section:32s}  {eq.paper or eq.note}")
            return 0
        t0 = time.perf_counter()
        report = run(args.only, instance=not args.no_instance, derivation=derivation)
        found = mutation_report(derivation, instance=not args.no_instance, jobs=args.jobs) if args.mutants else None
        weak = cannot_fail(found, derivation) if found is not None else []
        if args.json:
            data = {"derivation": derivation.name, "source": derivation.source,
                    "results": [asdict(r) for r in report.results], "findings": report.findings,
                    "summary": report.summary(), "equations": report.tally()}
            if found is not None:
                data["mutants"] = [asdict(m) for m in found]
                data["cannot_fail"] = weak
            print(json.dumps(data, indent=1, default=str))
        else:
            if derivation is not _paper():
                print(f"{derivation.name}" + (f" — {derivation.source}" if derivation.source else ""))
            print(format_table(report))
            if report.findings:
                print(format_findings(report))
            if found is not None:
                print(format_mutants(found, derivation))
            print(f"\nGeneric steps hold for every n×n matrix, every n, wherever the inverses exist. "
                  f"({time.perf_counter() - t0:.1f} s)")
            print(report.summary())
        sys.stdout.flush()
    except BrokenPipeError:
        # the reader went away (e.g. | head): no traceback; the verdict is still the exit code
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except Exception as exc:  # the user's code (an instance model, a sampler) failed: one line, not a traceback
        if derivation is _paper():
            raise
        return _fail(f"--derivation {args.derivation!r}: {type(exc).__name__}: {exc}")
    if args.markdown:
        with open(args.markdown, "w", encoding="utf-8") as fh:
            fh.write(markdown(report))
    survivors = found is not None and any(m.outcome == "survives" for m in found)
    return 0 if not report.failed and not weak and not survivors else 1


def _main_urdf(args) -> int:
    """``--urdf``: the exact instance checks of one robot (``tdcsym.terms.exact_checks``), one row each."""
    from .robot import Robot
    from .terms import exact_checks

    if not 1 <= args.points <= 100:
        return _fail(f"--points must be between 1 and 100, got {args.points}")
    if args.markdown or args.only or args.list or args.no_instance or args.derivation or args.mutants:
        return _fail("--urdf takes only --tip, --base, --task, --points and --json")
    try:
        robot = Robot.from_urdf(args.urdf, base=args.base, tip=args.tip)
    except (ValueError, OSError) as exc:
        return _fail(f"--urdf {args.urdf!r}: {exc}")
    task = args.task or ("pose" if robot.n == 6 else "position")
    t0 = time.perf_counter()
    rows = exact_checks(robot, task, points=args.points)
    failed = sum(not ok for _, ok, _ in rows)
    # every check evaluates an identity exactly at random rational states: evidence (Schwartz–Zippel), not a proof
    word = f"checked exactly at {args.points} random rational states"
    summary = (f"{len(rows)} checks: {len(rows) - failed} {word} (Schwartz–Zippel), {failed} failed "
               f"({time.perf_counter() - t0:.1f} s; exact rational arithmetic, the robot's numbers read as the "
               "rationals they print as)")
    if args.json:
        import json

        print(json.dumps({"robot": robot.name, "joints": [j.name for j in robot.joints], "base": robot.base_name,
                          "tip": robot.tip_name, "task": task, "points": args.points,
                          "checks": [{"name": name, "status": "checked exactly" if ok else "failed", "detail": detail}
                                     for name, ok, detail in rows], "summary": summary}, indent=1))
        return 0 if not failed else 1
    print(f"{robot.name}: {robot.n} joints ({', '.join(j.name for j in robot.joints)}), {robot.base_name} → "
          f"{robot.tip_name}, {task} task")
    width = max(len(name) for name, _, _ in rows)
    for name, ok, detail in rows:
        print(f"  {name.ljust(width)}  {'checked exactly' if ok else 'FAILED'}  {detail}")
    print(summary)
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
