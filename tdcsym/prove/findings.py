"""A derivation's findings decided: each ``Claim`` of a ``Finding`` (data, ``tdcsym.derivation``) proved or refuted
in the free algebra from the entries as given, so that a wrong entry makes its finding *not confirmed*."""

from __future__ import annotations

import sympy as sp

from ..algebra import Rule, prove
from ..derivation import Assumption, Claim, Derivation, Finding, Side, StepOf, Use
from .steps import _paper, rule_of_use, rules_for


def _term(term, equations: dict) -> sp.Expr:
    """A claim's side: an expression, or a ``Side`` of an entry read from ``equations``."""
    if not isinstance(term, Side):
        return sp.sympify(term)
    if term.side not in ("lhs", "rhs"):
        raise ValueError(f"Side({term.number!r}, {term.side!r}): the side is 'lhs' or 'rhs'")
    expr = getattr(equations[term.number], term.side)
    return expr.xreplace(dict(term.subs)) + term.plus


def _kept(step: StepOf, rule: Rule) -> bool:
    """Whether a claim that takes ``step`` keeps ``rule`` of that step (neither its atom nor its label dropped)."""
    return rule.atom not in step.drop and not any(part in rule.label for part in step.drop_labels)


def _hypotheses(given: tuple, equations: dict, derivation: Derivation) -> list[Rule]:
    rules: list[Rule] = []
    for g in given:
        if isinstance(g, Use):
            rules.append(rule_of_use(g, equations, derivation.delayed))
        elif isinstance(g, Assumption):
            rules.append(Rule(g.atom, _term(g.expr, equations), g.name))
        elif isinstance(g, StepOf):
            rules += [r for r in rules_for(equations[g.number], equations, derivation) if _kept(g, r)]
        else:
            raise TypeError(f"a claim's hypothesis is a Use, an Assumption or a StepOf, got {type(g).__name__}")
    return rules


def reads(finding: Finding, equations: dict, derivation: Derivation | None = None) -> set[str]:
    """The entries ``finding``'s claims read: the entries of their ``Side``s and ``Use``s, each ``StepOf``'s
    entry and the citations of its step that the claim keeps. ``cites`` must be among them; a run with ``select``
    (the mutation runner's: the dependents of the mutated entry) runs every finding that reads a selected entry.

    Args:
        finding: the finding.
        equations: the entries by number.
        derivation: its derivation (its map t ↦ t − T); default the paper.
    """
    d = derivation or _paper()
    out: set[str] = set()
    for claim in finding.claims:
        for term in (claim.lhs, claim.rhs, *(g.expr for g in claim.given if isinstance(g, Assumption))):
            if isinstance(term, Side):
                out.add(term.number)
        for g in claim.given:
            if isinstance(g, Use):
                out.add(g.number)
            elif isinstance(g, StepOf):
                out.add(g.number)
                out |= {use.number for use in equations[g.number].uses
                        if _kept(g, rule_of_use(use, equations, d.delayed))}
    return out


def decide(claim: Claim, equations: dict, derivation: Derivation | None = None) -> bool:
    """Whether ``claim`` comes out as it says: proved if ``claim.holds``, refuted (an exact counterexample) if not;
    undecided is False either way.

    Args:
        claim: the claim.
        equations: the entries by number (a mutated copy in the mutation tests).
        derivation: the derivation (its map t ↦ t − T); default the paper.
    """
    d = derivation or _paper()
    verdict = prove(_term(claim.lhs, equations), _term(claim.rhs, equations),
                    _hypotheses(claim.given, equations, d))
    return verdict.holds is claim.holds


def evaluate(finding: Finding, equations: dict | None = None, derivation: Derivation | None = None) -> dict:
    """The finding as a report row, ``confirmed`` when every claim comes out as it says (a reading, with no
    claims, is confirmed by its citation of the text).

    Args:
        finding: the finding.
        equations: the entries by number; default the derivation's.
        derivation: its derivation; default the paper.
    """
    d = derivation or _paper()
    equations = d.equations if equations is None else equations
    unread = set(finding.cites) - reads(finding, equations, d)
    if unread:  # a citation no claim reads: a wrong entry there could not fail the finding, whatever cites says
        raise ValueError(f"finding {finding.id!r} cites entries none of its claims reads: {', '.join(sorted(unread))}")
    confirmed = all(decide(c, equations, d) for c in finding.claims)
    return {"id": finding.id, "equation": finding.equation, "text": finding.text, "confirmed": confirmed,
            "method": finding.method}
