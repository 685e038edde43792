"""Every entry can fail: mutants of a statement (sign, scalar, dropped term, factor order, t ↔ t−T, a foreign
term), refuted as steps (``refute_mutants``) and put back into the derivation (``mutation_report``)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import sympy as sp

from ..algebra import ShapeError, Verdict, normal, prove, shape, shape_of
from ..algebra.symbols import check_equal_shapes
from ..derivation import Derivation
from .checks import dependents, run
from .instance import ArmPoint, equivalent_numerically, instance_points, same_equation_numerically
from .report import StepResult
from .steps import _paper, rules_for

# --- mutants ---------------------------------------------------------------------------------------

def mutants(eq, derivation: Derivation | None = None) -> list[tuple[str, sp.Expr, sp.Expr]]:
    """Mutated statements (label, lhs, rhs): a sign flipped, a scalar changed (a term doubled), a term
    dropped, a factor order swapped, t and t−T swapped (the derivation's signals), a foreign term added (the
    first declared symbol of the side's shape it does not hold: so that an entry ``x = 0`` has a mutant that
    is not the same statement). Mutants identical to the original are skipped.

    Args:
        eq: the entry.
        derivation: its derivation (its signals and symbols).
    """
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
    if side_is_rhs and eq.kind in ("identity", "approximation"):  # a step's left side too: a slip there (its sign,
        # its instant, a term) must be made as well; a definition's left side is the name it defines
        left = normal(eq.lhs)
        first = sp.Add.make_args(left)[0]
        for label, new in (("lhs: sign of term 1 flipped", left - 2 * first), ("lhs: t and t−T swapped",
                                                                                left.xreplace(swap_t)),
                           *((("lhs: term 1 dropped", left - first),) if len(sp.Add.make_args(left)) > 1 else ())):
            if normal(new - left) != 0:
                out.append((label, new, eq.rhs))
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
    dropped only if random exact evaluation, independent of the rewriting, confirms the equivalence.

    Args:
        eq: the entry.
        equations: the entries by number.
        derivation: its derivation.
    """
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


# --- every entry can fail: the derivation itself mutated ------------------------------------------

@dataclass(frozen=True)
class Mutant:
    """One mutant of one entry put back into the derivation. ``outcome``: ``caught`` (some check of the
    re-run failed: ``by`` names the first failing row), ``equivalent`` (the same statement, by an exact
    evaluation independent of the engine: not a mutant) or ``survives`` (nothing noticed it)."""

    number: str
    """The mutated entry."""
    label: str
    """What was mutated (e.g. ``sign of term 2``)."""
    outcome: str
    """``caught``, ``equivalent`` or ``survives``."""
    by: str = ""
    """The first failing row of a caught mutant."""


_MUTATING: dict = {}  # the derivation and points a forked worker reads (set before the pool starts)


def _mutate_entry(number: str) -> list[Mutant]:
    d, equations, points, instance = (_MUTATING[k] for k in ("derivation", "equations", "points", "instance"))
    eq = equations[number]
    out = []
    # an approximation's assumptions are mutated too: one dropped, the step must no longer follow
    dropped = [(f"assumption dropped: {a.name}", replace(eq, assumptions=tuple(b for b in eq.assumptions if b != a)))
               for a in (eq.assumptions if eq.kind == "approximation" and eq.uses else ())]
    for label, new in [(label, replace(eq, lhs=lhs, rhs=rhs)) for label, lhs, rhs in mutants(eq, d)] + dropped:
        lhs, rhs = new.lhs, new.rhs
        mutated = dict(equations)
        mutated[number] = new
        try:
            report = run(equations=mutated, select=dependents(number, mutated), points=points, derivation=d,
                         instance=instance, first_failure=True)
            failed = report.failed
        except (ValueError, ZeroDivisionError, TypeError, KeyError) as exc:  # the mutant breaks a check: caught
            failed = [StepResult(number, eq.section, eq.kind, "failed", "", "", 0.0, f"{type(exc).__name__}")]
        if failed:
            out.append(Mutant(number, label, "caught", f"({failed[0].number}) {failed[0].level or 'check'}"))
            continue
        if new.assumptions != eq.assumptions:  # the step follows without that assumption: it is not needed
            out.append(Mutant(number, label, "survives"))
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
    """Every entry of the derivation mutated (``mutants``: sign, scalar, dropped term, factor order, t ↔ t−T, a
    foreign term; a condition's bound), each mutant put back and the entries that read it re-checked. ``jobs`` > 1
    forks that many processes (one entry per task).

    Args:
        derivation: what to mutate (default the paper).
        instance: also the instance rows.
        points: the instance points (default: drawn once).
        progress: called as each entry is done, or None.
        jobs: processes.
    """
    import multiprocessing

    d = derivation or _paper()
    equations = list(d.equations)
    _MUTATING.update(derivation=d, equations=d.equations, instance=instance,
                     points=(points or instance_points(d)) if instance else [])
    fork = jobs > 1 and "fork" in multiprocessing.get_all_start_methods()
    pool = multiprocessing.get_context("fork").Pool(jobs) if fork else None
    out: list[Mutant] = []
    try:
        for number, found in zip(equations, (pool.imap if pool else map)(_mutate_entry, equations)):
            out += found
            if progress:
                progress(number)
    finally:
        if pool:
            pool.terminate()
        _MUTATING.clear()
    return out


def cannot_fail(report: list[Mutant], derivation: Derivation | None = None) -> list[str]:
    """The entries no check can see: none of their (non-equivalent) mutants is caught, or none was made.

    Args:
        report: the mutants (``mutation_report``).
        derivation: their derivation.
    """
    d = derivation or _paper()
    caught = {m.number for m in report if m.outcome == "caught"}
    return [n for n in d.equations if n not in caught]


def format_mutants(report: list[Mutant], derivation: Derivation | None = None) -> str:
    """The mutation summary: counts (caught, equivalent, survive), the survivors and the entries of
    ``derivation`` that cannot fail (``cannot_fail``).

    Args:
        report: the mutants.
        derivation: their derivation.
    """
    weak = cannot_fail(report, derivation)
    counts = {k: sum(m.outcome == k for m in report) for k in ("caught", "equivalent", "survives")}
    lines = ["", f"Mutants: {len(report)} ({counts['caught']} caught, {counts['equivalent']} equivalent, "
             f"{counts['survives']} survive)"]
    lines += [f"  survives: ({m.number}) {m.label}" for m in report if m.outcome == "survives"]
    lines.append("Entries that cannot fail (no mutant of theirs is caught): " + (", ".join(f"({n})" for n in weak)
                                                                             if weak else "none"))
    return "\n".join(lines)
