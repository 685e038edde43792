"""Every check of a derivation in one run (``run``): the model's checks, each entry at the generic and instance
levels, the lemmas and the findings; ``--only`` ranges; who cites whom."""

from __future__ import annotations

import importlib
import re
import time
from dataclasses import replace

from ..algebra import prove
from ..derivation import Derivation
from . import findings as _findings
from .instance import ArmPoint, check_instance, instance_points
from .report import Report, StepResult
from .steps import _paper, check_generic, rule_of_use, rules_for


def _resolve(check, library: str):
    """A derivation's check: a callable (a user's), or the name of one in the prover's ``library`` module
    (``arm``, ``lemmas``: the paper's derivation lists its checks by name, as data)."""
    if callable(check):
        return check
    module = importlib.import_module(f"{__package__}.{library}")
    fn = getattr(module, check, None)
    if not callable(fn):
        raise ValueError(f"the derivation names the check {check!r}, which tdcsym.prove.{library} does not have")
    return fn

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
    """Who reads each entry: other entries (``uses``), findings (``cites``) and lemmas (their number).

    Args:
        equations: the entries by number.
        derivation: their derivation (its findings and lemmas); default the paper.
    """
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
    """The entries that read ``number``, directly or through other entries (and itself).

    Args:
        number: an entry's number.
        equations: the entries by number.
    """
    out, stack = {number}, [number]
    while stack:
        n = stack.pop()
        for eq in equations.values():
            if eq.number not in out and any(u.number == n for u in eq.uses):
                out.add(eq.number)
                stack.append(eq.number)
    return out


def _unresolved(eq, exc: Exception, level: str = "generic (any n)") -> StepResult:
    """The row of an entry whose check at ``level`` could not be made (a citation that no longer resolves)."""
    return StepResult(eq.number, eq.section, eq.kind, "failed", level, "citation", 0.0, f"{type(exc).__name__}: {exc}")


def _rests_on(res: StepResult, eq, equations: dict, d: Derivation, failed: set[str]) -> None:
    """A failed step that cites a failed entry (F) is marked "rests on (F)" when it holds with (F) replaced by what
    (F) itself cites: the step is right, the entry it leans on is not."""
    bad = [u for u in eq.uses if u.number in failed and u.number != eq.number]
    if not bad or eq.kind not in ("identity", "approximation"):
        return
    delayed = d.delayed
    rules = [rule_of_use(u, equations, delayed, f"equation {eq.number}") for u in eq.uses if u not in bad]
    for u in bad:
        behind = rules_for(equations[u.number], equations, d)
        rules += [replace(r, expr=delayed(r.expr), atom=delayed(r.atom)) for r in behind] if u.delayed else behind
    rules += [a.rule() for a in eq.design + eq.assumptions]
    try:
        holds = prove(eq.lhs, eq.rhs, rules).holds is True
    except (ValueError, ZeroDivisionError, KeyError):
        return
    if holds:
        names = ", ".join(f"({u.number})" for u in bad)
        res.status = f"rests on {names}"
        res.detail = f"holds with {names} replaced by what {names} cites: fix {names}, not this step | " + res.detail


def run(only: str | None = None, instance: bool = True, progress=None, equations: dict | None = None,
        select: set[str] | None = None, points: list[ArmPoint] | None = None,
        derivation: Derivation | None = None, first_failure: bool = False) -> Report:
    """Check every entry of ``derivation`` (default: the paper, with the arm's properties, the lemmas and the
    findings it carries) and collect the results.

    ``equations`` replaces the derivation's entries (e.g. a mutated copy); ``select`` restricts the run to
    those entries and the findings and lemmas that cite them (the model checks are skipped). ``instance``:
    also check with the derivation's instance model, if it has one. ``first_failure``: stop at the first
    failing row (all a mutation test needs to know).

    Args:
        only: only the entries numbered in this range (``29-41``, ``5-``, ``-7``, ``13``).
        instance: also the exact instance rows.
        progress: called with each row's number as it is checked, or None.
        equations: replaces the derivation's entries (e.g. a mutated copy).
        select: only these entries (and the findings and lemmas that cite them).
        points: the instance points (default: drawn from the instance model).
        derivation: what to check (default the paper).
        first_failure: stop at the first failing row.
    """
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
        ok = _resolve(fn, "arm")()
        report.results.append(StepResult(name.split(":", 1)[0], "robot dynamics (1)-(4)", "identity",
                                         check_evidence.get(name, "proved") if ok else "failed", "arm (Table 1, rods)",
                                         method, time.perf_counter() - t0, name.split(":", 1)[1].strip()))
    cited = citations(equations, d)
    failed_generic: set[str] = set()
    for eq in equations.values():
        if not keep(eq.number):
            continue
        try:
            res, _ = check_generic(eq, equations, d)
        except (ValueError, ZeroDivisionError, KeyError) as exc:
            res = _unresolved(eq, exc)
        if res.status == "failed":
            failed_generic.add(eq.number)
            _rests_on(res, eq, equations, d, failed_generic)
        if eq.kind == "definition" and not cited.get(eq.number):
            res.status, res.detail = "failed", "a definition that nothing cites: no check can see it"
        report.results.append(res)
        if first_failure and not res.ok:
            return report
        if instance and res.method != "citation":
            try:
                inst = check_instance(eq, equations, points, d)
            except (ValueError, ZeroDivisionError, KeyError) as exc:
                inst = _unresolved(eq, exc, f"instance ({d.instance.name})")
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
            ok, method, detail = _resolve(fn, "lemmas")(equations)
        except (ValueError, ZeroDivisionError, TypeError, KeyError, NotImplementedError) as exc:
            ok, method, detail = False, "lemma", f"{type(exc).__name__}: {exc}"  # cannot evaluate: not proved
        report.results.append(StepResult(number, "lemmas", "lemma", lemma_evidence.get(name, "proved") if ok
                                         else "failed", "lemma", method, time.perf_counter() - t0,
                                         name.split(":", 1)[1].strip() + ": " + detail))
        if first_failure and not ok:
            return report
    for f in d.extra("findings"):
        if not keep_only(f.equation.split("-")[0]):
            continue
        try:
            # a selection runs every finding that reads a selected entry, also through a step it takes whole
            if select is None or _findings.reads(f, equations, d) & select:
                report.findings.append(_findings.evaluate(f, equations, d))
        except (ValueError, ZeroDivisionError, KeyError) as exc:
            report.findings.append({"id": f.id, "equation": f.equation, "text": f"{f.text} ({exc})",
                                    "confirmed": False, "method": f.method})
    return report
