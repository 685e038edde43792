"""The generic level: a step's rules from its citations, decided in the free algebra (any n), and a condition's
transition matrix identified."""

from __future__ import annotations

import time

import sympy as sp

from ..algebra import Rule, Verdict, normal, prove, rewrite
from ..derivation import Derivation, Use
from .report import StepResult


def _paper():
    from tdcsym.derivations import PAPER

    return PAPER


# --- rules from citations -------------------------------------------------------------------------

def rules_for(eq, equations: dict, derivation: Derivation | None = None) -> list[Rule]:
    """The hypotheses a step may use: its citations, design choices and assumptions.

    A citation with ``solve_for`` becomes the rule atom = L⁻¹(…) (L the atom's left coefficient,
    invertible wherever the step is meant: D*, Jᵀ or 1 in the paper); the engine uses every rule as a
    two-sided relation atom − expr, with the atom as its elimination hint. ``derivation`` (default: the
    paper) says which signals have delayed twins.

    Args:
        eq: the entry.
        equations: the entries by number.
        derivation: its derivation.
    """
    delayed = (derivation or _paper()).delayed
    rules = []
    for use in eq.uses:
        if use.number not in equations:
            raise ValueError(f"entry ({eq.number}) cites ({use.number}), which is not an entry of the derivation")
        rules.append(rule_of_use(use, equations, delayed, f"equation {eq.number}"))
    rules += [a.rule() for a in eq.design + eq.assumptions]
    return rules


def rule_of_use(use: Use, equations: dict, delayed, who: str = "a claim") -> Rule:
    """The hypothesis a citation ``use`` stands for: the cited entry as the rule that eliminates its left side (or
    ``use.solve_for``), at t − T if ``use.delayed``.

    Args:
        use: the citation.
        equations: the entries by number.
        delayed: the derivation's map t ↦ t − T.
        who: who cites (named in the error).
    """
    cited = equations[use.number]
    lhs, rhs = cited.lhs, cited.rhs
    if use.delayed:
        lhs, rhs = delayed(lhs), delayed(rhs)
    label = f"({use.number}){' delayed' if use.delayed else ''}"
    if use.solve_for is not None:
        return Rule.solve(sp.Eq(lhs, rhs, evaluate=False), use.solve_for, label)
    if isinstance(lhs, sp.Symbol):
        return Rule(lhs, rhs, label)
    raise ValueError(f"{who} cites ({use.number}) whose left side {lhs} is not a symbol: give Use(..., solve_for=atom)")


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
    """The step in the free algebra (any n): its statement from its citations, design and assumptions.

    Args:
        eq: the entry.
        equations: the entries by number.
        derivation: its derivation (default the paper).
    """
    d = derivation or _paper()
    t0 = time.perf_counter()
    base = dict(number=eq.number, section=eq.section, kind=eq.kind, level="generic (any n)", latex=eq.latex())
    if eq.kind == "definition":
        return StepResult(status="definition", method="by definition", seconds=0.0, detail=eq.note, **base), None
    if eq.kind == "condition" and not eq.uses and any(name.split(":")[0] == eq.number for name in d.extra("lemmas")):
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
        if verdict.holds is True:  # each assumption shown needed: without it, the step must not follow
            unneeded = [a.name for a in eq.assumptions if prove(eq.lhs, eq.rhs, [r for r in rules
                                                                                  if r.label != a.name]).holds is True]
            detail += [f"WARNING: not needed (the step follows without it): {name}" for name in unneeded]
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


def _delayable(expr: sp.Expr, derivation: Derivation) -> bool:
    """``expr`` holds no signal already at t − T (only one delay is modelled)."""
    return not expr.free_symbols & set(derivation.symbols.shift.values())


def check_condition(eq, equations: dict, derivation: Derivation, base: dict, t0: float) -> tuple[StepResult,
                                                                                                  Verdict | None]:
    """A condition ‖A‖ < 1: A must be the transition matrix of the recursion it cites, x(t) = A x(t−T) + r(t), and
    r must be free of x(t−T) once every entry the recursion cites is resolved (r may hold x(t−T) through a
    definition, e.g. q̈(t−T) = ζ(t−T) + u(t−T): then the loop's matrix is not A). A forcing that still holds the
    delayed state must be dropped by the assumptions of an approximation the condition cites; the condition is
    then decided only under those (each shown needed). That ‖A‖ ≤ γ < 1 and a bounded r bound x
    (‖x(k)‖ ≤ γᵏ‖x(0)‖ + sup‖r‖/(1 − γ)) is the geometric series.

    Args:
        eq: the condition.
        equations: the entries by number.
        derivation: its derivation.
        base: the row's fixed fields (number, section, kind, level, latex).
        t0: when the step started (``time.perf_counter``).
    """
    def failed(why: str, verdict: Verdict | None = None) -> tuple[StepResult, Verdict | None]:
        return StepResult(status="failed", method="condition", seconds=time.perf_counter() - t0, detail=why,
                          **base), verdict

    if eq.rhs != 1:
        return failed(f"the bound of a contraction condition ‖A‖ < 1 is 1, not {eq.rhs}")
    shift = derivation.symbols.shift
    recursions = [u for u in eq.uses if equations[u.number].lhs in shift and equations[u.number].kind != "definition"]
    approximations = [u for u in eq.uses if u not in recursions]
    if not recursions:
        return failed("a condition must cite the recursion x(t) = A x(t−T) + r(t) whose matrix A it bounds (an entry "
                      "whose left side is a declared signal x(t), Symbols.signal)")
    for use in approximations:
        if equations[use.number].kind != "approximation":
            return failed(f"({use.number}) is neither a recursion x(t) = A x(t−T) + r(t) nor an approximation: a "
                          "condition cites its recursion and the approximations that drop the forcing's delayed state")
    pool = [a for u in approximations for a in equations[u.number].assumptions]
    needed: list[str] = []
    notes = []
    verdict = None
    for use in recursions:
        rec = equations[use.number]
        x_prev = shift[rec.lhs]
        forcing = normal(rec.rhs).xreplace({x_prev: 0})
        verdict = prove(rec.rhs - forcing, eq.lhs * x_prev)
        if verdict.holds is not True:
            return failed(f"‖{eq.lhs}‖ is not the matrix of {x_prev} in ({use.number}): residual "
                          f"{verdict.residual}", verdict)
        resolved = _resolved(rec, rec.rhs - eq.lhs * x_prev, x_prev, equations, derivation)
        hidden = normal(resolved - resolved.xreplace({x_prev: 0}))
        if hidden == 0:
            notes.append(f"the forcing of ({use.number}), its definitions resolved, is free of {x_prev}")
            continue
        hyps = [*rec.assumptions, *pool]
        if prove(hidden, 0, [a.rule() for a in hyps]).holds is not True:
            return failed(f"the forcing of ({use.number}) still holds the delayed state {x_prev}: {hidden} (its "
                          f"definitions resolved), so the loop's matrix is not {eq.lhs}; cite an approximation whose "
                          "assumptions drop that term")
        mine = [a.name for a in hyps  # each assumption kept only where the term needs it
                if prove(hidden, 0, [b.rule() for b in hyps if b is not a]).holds is not True] or [a.name for a in hyps]
        needed += [n for n in mine if n not in needed]
        notes.append(f"the forcing's {x_prev} term {hidden} vanishes under: " + "; ".join(mine))
    cited = ", ".join(u.number for u in recursions)
    detail = " | ".join([f"A multiplies the delayed state in ({cited}); ‖A‖ ≤ γ < 1 with r bounded ⇒ bounded "
                         "(geometric series)", *notes, *([eq.note] if eq.note else [])])
    return StepResult(status="proved under assumptions" if needed else "proved",
                      method="transition matrix identified (free-algebra proof)", seconds=time.perf_counter() - t0,
                      detail=detail, **base), verdict


def _solved_for(rec, equations: dict, state: set[str]) -> list[sp.Symbol]:
    """The letters the derivation itself solves the state's delayed definition for, in ``rec``'s citations and
    theirs (e.g. ``Use("29", solve_for=X_dd_prev, delayed=True)``)."""
    out, stack, seen = [], [rec], set()
    while stack:
        e = stack.pop()
        if e.number in seen:
            continue
        seen.add(e.number)
        out += [u.solve_for for u in e.uses if u.number in state and u.delayed and u.solve_for is not None
                and u.solve_for not in out]
        stack += [equations[u.number] for u in e.uses]
    return out


def _resolved(rec, forcing: sp.Expr, x_prev, equations: dict, derivation: Derivation) -> sp.Expr:
    """``forcing`` of recursion ``rec`` with every definition of a letter it holds substituted (r := …, at t and at
    t − T), repeatedly; then the state's own definition x(t−T) = g(t−T) solved for the delayed letter of g that the
    derivation solves it for (where it never does: each letter no definition names, the plant's q̈, never the
    command u := …), so q̈(t−T) in r is read as ζ(t−T) + u(t−T) when ζ = q̈ − u. Substitution only, no ideal: the
    plant's and the law's relations together would let the forcing take equal forms that show or hide the state."""
    x, delayed, shift = rec.lhs, derivation.delayed, derivation.symbols.shift
    named = {e.lhs for e in equations.values() if e.kind == "definition" and isinstance(e.lhs, sp.Symbol)}
    subs = {}
    for e in equations.values():  # the state x itself is kept: its delayed twin is the letter read for
        if e.kind == "definition" and e.lhs in named and e.lhs != x:
            subs[e.lhs] = e.rhs
            if e.lhs in shift and _delayable(e.rhs, derivation):
                subs[shift[e.lhs]] = delayed(e.rhs)
    for _ in range(len(subs) + 1):  # definitions of definitions; a cycle stops at the bound
        new = forcing.xreplace(subs)
        if new == forcing:
            break
        forcing = new
    state = [e for e in equations.values() if e.kind == "definition" and e.lhs == x and _delayable(e.rhs, derivation)]
    solved = _solved_for(rec, equations, {e.number for e in state})
    back = {v: k for k, v in shift.items()}
    for e in state:
        statement = sp.Eq(x_prev, delayed(e.rhs), evaluate=False)
        letters = solved or sorted((s for s in statement.rhs.free_symbols & set(back) if back[s] not in named), key=str)
        for letter in (s for s in letters if s in forcing.free_symbols):
            try:
                forcing = forcing.xreplace({letter: Rule.solve(statement, letter).expr})
            except ValueError:  # not a right factor of every term: this letter cannot be read as the state
                continue
    return normal(forcing)

