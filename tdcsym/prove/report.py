"""What a check found (``StepResult``), a derivation's report (``Report``: rows, findings, the tally of status
words) and its text, JSON-able and Markdown forms."""

from __future__ import annotations

from dataclasses import dataclass, field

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
    """One row of a proof report: entry ``number`` of ``section``, its ``kind`` and ``status`` (one of
    ``STATUS_OK`` or "failed"), the ``level`` (generic, instance, lemma, arm), the ``method`` that decided it,
    ``seconds``, a ``detail`` line, the statement in ``latex`` and, for a refuted step, its ``counterexample``."""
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
    """The rows of one ``prove`` run (``results``), the paper's ``findings`` and the ``derivation``'s name."""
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
            if any(not r.ok and not r.status.startswith("rests on") for r in rs):
                out[number] = "failed"
            elif any(r.status.startswith("rests on") for r in rs):
                out[number] = "rests on a failed entry"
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
        """The last line of ``python -m tdcsym.prove``: ``E equations, each counted once by its overall status (rows,
        one per check: …): K definitions; P proved, …, F failed`` (and ``; W warnings`` where a row warns)."""
        tally = list(self.tally().values())
        levels: dict[str, int] = {}
        for r in self.results:
            levels[r.level.split(" (")[0]] = levels.get(r.level.split(" (")[0], 0) + 1
        rows = ", ".join(f"{k} {v}" for k, v in levels.items())
        warned = sum("WARNING" in r.detail for r in self.results)
        return (f"{len(tally)} equations, each counted once by its overall status (rows, one per check: {rows}): "
                f"{tally.count('definition')} definitions; "
                f"{tally.count('proved')} proved, {tally.count('checked exactly')} checked exactly, "
                f"{tally.count('checked numerically')} checked numerically, {tally.count('under assumptions')} under "
                f"assumptions, {tally.count('failed')} failed"
                + (f", {tally.count('rests on a failed entry')} resting on a failed entry"
                   if "rests on a failed entry" in tally else "") + (f"; {warned} warnings" if warned else ""))


def format_table(report: Report) -> str:
    """``report`` as the fixed-width table ``python -m tdcsym.prove`` prints."""
    rows = [("eq.", "kind", "status", "level", "method", "s", "detail")]
    for r in report.results:
        rows.append((r.number, r.kind, r.status, r.level, r.method, f"{r.seconds:.2f}", r.detail[:110]))
    widths = [max(len(row[i]) for row in rows) for i in range(6)]
    lines = ["  ".join(v.ljust(w) for v, w in zip(row[:6], widths)) + "  " + row[6] for row in rows]
    lines.insert(1, "-" * min(160, sum(widths) + 20))
    for k, r in reversed(list(enumerate(report.results, start=2))):
        if not r.ok:  # a failure shows its evidence whole: the residual, what it rested on, the counterexample
            lines[k + 1:k + 1] = [f"    ↳ {part}" for part in evidence(r)]
        elif "WARNING" in r.detail:
            lines[k + 1:k + 1] = [f"    ↳ {part}" for part in evidence(r) if part.startswith("WARNING")]
    return "\n".join(lines)


def evidence(r: StepResult) -> list[str]:
    """A failed row's detail in full, one part a line, and its counterexample (each symbol's exact value).

    Args:
        r: the row.
    """
    parts = [p.strip() for p in r.detail.split(" | ") if p.strip()]
    if r.counterexample:
        parts.append("counterexample: " + "; ".join(f"{k} = {_matrix(v)}" for k, v in r.counterexample.items()))
    return parts


def format_findings(report: Report) -> str:
    """The findings of ``report``, one line each, with whether the check confirmed them."""
    out = ["", "Findings (each checked mechanically where it can be):"]
    for f in report.findings:
        mark = "confirmed" if f["confirmed"] else "NOT CONFIRMED"
        out.append(f"  [{f['id']}] ({f['equation']}) {f['text']}  — {mark} ({f['method']})")
    return "\n".join(out)


def _matrix(v) -> str:
    """An exact value as a person writes it: ``[1, 2; 3, 4]`` for a matrix (rows of rationals), or the scalar."""
    return v if isinstance(v, str) else "[" + "; ".join(", ".join(row) for row in v) + "]"


def markdown(report: Report) -> str:
    """``report`` as Markdown with each statement in LaTeX (``--markdown FILE``)."""
    lines = [f"# tdcsym proof report: {report.derivation}", "",
             "Generic steps hold for every n×n matrix, every n, wherever the inverses exist.", "",
             "| eq. | kind | status | level | method | s | statement / detail |",
             "|---|---|---|---|---|---|---|"]
    for r in report.results:
        stmt = f"${r.latex}$ " if r.latex else ""
        detail = (stmt + (" · ".join(evidence(r)) if not r.ok else r.detail)).replace("|", "\\|")
        lines.append(f"| {r.number} | {r.kind} | {r.status} | {r.level} | {r.method} | {r.seconds:.2f} | {detail} |")
    lines += ["", "## Findings", ""]
    lines += [f"- **{f['id']}** ({f['equation']}): {f['text']} — *{'confirmed' if f['confirmed'] else 'not confirmed'}*"
              f" ({f['method']})" for f in report.findings]
    lines += ["", report.summary()]
    return "\n".join(lines) + "\n"
