"""An independent checker of ideal-membership certificates — it shares no code with the completion.

A certificate says lhs − rhs = Σ c·a·gᵢ·b where every gᵢ is a hypothesis (lhs − rhs of a given
equation), its transpose, or S·u − I / u·S − I for an inverse letter u standing for S⁻¹. This module
re-derives each gᵢ from its stated origin, replaces every inverse by its stand-in letter (so SymPy
cannot cancel S·S⁻¹ behind our back), and re-expands the sum with ``sympy.expand``: the certificate
is valid iff the difference expands to 0 in the free algebra of the letters.
"""

from __future__ import annotations

import sympy as sp

from .symbols import transpose

__all__ = ["check"]


def _stand_ins(e: sp.Expr, table: dict) -> sp.Expr:
    """``e`` with every negative power S⁻ᵏ written uᵏ, u the stand-in letter of S⁻¹."""
    if not e.args:
        return e
    if isinstance(e, sp.Pow) and e.exp.is_Integer and e.exp < 0 and not e.base.is_commutative:
        base = sp.expand(_stand_ins(e.base, table))
        if base not in table:
            raise ValueError(f"the certificate names no letter for the inverse of {e.base}")
        return table[base] ** (-e.exp)
    return e.func(*[_stand_ins(a, table) for a in e.args])


def check(lhs: sp.Expr, rhs: sp.Expr, hypotheses: list[sp.Expr], certificate) -> bool:
    """True iff ``certificate`` proves lhs − rhs from ``hypotheses`` (each an expression = 0)."""
    table: dict = {}
    pending = list(certificate.stand_ins)
    for _ in range(len(pending) + 1):  # nested inverses: inner letters first
        rest = []
        for u, meaning in pending:
            try:
                table[sp.expand(_stand_ins(meaning.base, table))] = u
            except ValueError:
                rest.append((u, meaning))
        pending = rest
    if pending:
        return False
    letters = {u: sp.expand(_stand_ins(m.base, table)) for u, m in certificate.stand_ins}
    gens = []
    for origin, g in certificate.generators:
        if origin[0] == "hypothesis":
            expected = _stand_ins(hypotheses[origin[1]], table)
        elif origin[0] == "transpose":
            expected = _stand_ins(transpose(hypotheses[origin[1]]), table)
        elif origin[0] == "inverse":
            u, side = origin[1], origin[2]
            expected = (letters[u] * u if side == "right" else u * letters[u]) - 1
        else:
            return False
        if not _is_zero(expected - g):
            return False
        gens.append(g)
    total = sp.Add(*[c * a * gens[i] * b for c, a, i, b in certificate.terms])
    return _is_zero(total - _stand_ins(lhs - rhs, table))


def _is_zero(e: sp.Expr) -> bool:
    """Zero in the free algebra: expanded, each word's scalar coefficient simplifies to 0."""
    by_word: dict = {}
    for term in sp.Add.make_args(sp.expand(e)):
        c, nc = term.args_cnc()
        key = sp.Mul(*nc)
        by_word[key] = by_word.get(key, 0) + sp.Mul(*c)
    for c in by_word.values():
        c = sp.cancel(c)
        if c != 0 and (not c.atoms(sp.Function) or sp.simplify(c) != 0):
            return False
    return True
