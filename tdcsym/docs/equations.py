"""A derivation as a page: every entry rendered from its statement (the paper's equations are written once, in
``derivations/``, and this page is read from them, never retyped)."""

from __future__ import annotations

import re

from ..derivation import Derivation

__all__ = ["EQUATION_MARK", "anchor", "equations_page", "expand_equations"]

#: where a guide page shows an entry: ``<!-- eq 27 -->`` becomes (27)'s statement, rendered from the derivation
EQUATION_MARK = re.compile(r"<!-- eq (\S+) -->")

_KIND = {"definition": "definition", "identity": "identity (proved for every n)",
         "approximation": "approximation (holds under its assumptions)", "condition": "condition"}


def anchor(number: str) -> str:
    """The HTML id of entry ``number`` on the equations page: ``eq-27``; other characters by their code point
    (``3Λ`` → ``eq-3_39b``, ``37*`` → ``eq-37_2a``), so that every entry has its own."""
    return "eq-" + "".join(c if c.isascii() and (c.isalnum() or c == "-") else f"_{ord(c):x}" for c in number)


def _text(text: str) -> str:
    """Plain text safe in Markdown: the paper's D* and α* are stars, not emphasis; brackets are not links."""
    for c in "\\*_]":  # "]" alone breaks a link; an escaped "[" would open arithmatex's \[ display math
        text = text.replace(c, "\\" + c)
    return text


def _cites(eq) -> str:
    parts = [f"({u.number})" + (" at t − T" if u.delayed else "") for u in eq.uses]
    return ", ".join(parts)


def equations_page(derivation: Derivation, title: str | None = None) -> str:
    """The Markdown of ``derivation``: one section per ``Section``, each entry with its number, kind, statement
    (LaTeX from the entry), citations, assumptions and notes.

    Args:
        derivation: the derivation to render (the paper: ``tdcsym.derivations.PAPER``).
        title: the page's heading (default: the derivation's name).

    Returns:
        The page's Markdown (math as ``$$…$$`` blocks, typeset by the site's MathJax).
    """
    lines = [f"# {title or derivation.name}", ""]
    if derivation.source:
        lines += [derivation.source, ""]
    lines += ["Each entry below is rendered from its statement in the derivation, the same object "
              "`python -m tdcsym.prove` decides; the status of each is that command's output (the kinds say what "
              "is claimed: an identity is proved, an approximation holds under the assumptions it names, a "
              "condition is decided against the recursion it cites).", ""]
    for section in derivation.sections:
        lines += [f"## {section.name}", ""]
        for eq in section.equations:
            lines += [f"### ({_text(eq.number)}) {{#{anchor(eq.number)}}}", "", f"$$ {eq.latex()} $$", "",
                      f"*{_KIND.get(eq.kind, eq.kind)}*" + (f" — from {_cites(eq)}" if eq.uses else "")]
            if eq.assumptions or eq.design:
                names = ", ".join(f"**{_text(a.name)}**" + (f" ({_text(a.why)})" if a.why else "")
                                  for a in (*eq.assumptions, *eq.design))
                lines[-1] += f"; assuming {names}"
            lines.append("")
            if eq.paper:
                lines += [f"The paper: {_text(eq.paper)}", ""]
            if eq.note:
                lines += [_text(eq.note), ""]
    return "\n".join(lines)


def expand_equations(text: str, derivation: Derivation, page: str = "equations.md") -> str:
    """``text`` with every ``<!-- eq N -->`` replaced by entry N's statement as a display formula, tagged with its
    number and linked to its place on the equations page.

    Args:
        text: a guide page's Markdown.
        derivation: where the entries come from.
        page: the equations page, relative to the guide page.

    Returns:
        The Markdown with the statements in place.

    Raises:
        KeyError: a mark names an entry the derivation does not have.
    """
    def one(match: re.Match) -> str:
        number = match.group(1)
        if number not in derivation.equations:
            raise KeyError(f"<!-- eq {number} -->: {derivation.name} has no entry ({number})")
        eq = derivation.equations[number]
        return f"$$ {eq.latex()} \\tag{{{number}}} $$\n\n[entry ({number})]({page}#{anchor(number)})"

    return EQUATION_MARK.sub(one, text)
