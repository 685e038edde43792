"""SymPy → CasADi SX: a mapping over the expression tree (after CSE), every node type named.

``to_casadi(exprs, inputs)`` takes SymPy expressions and a dict {SymPy symbol: SX scalar} and
returns SX expressions. Supported: numbers, symbols, Add, Mul, Pow (integer, half-integer and
general real exponents), sin, cos, tan, exp, log, sqrt, Abs, sign, Min, Max, Piecewise-free code
only; anything else raises ``UnsupportedExpression`` naming it.

``casadi_terms(params)`` is the paper's arm's exact derivation (``tdcsym.model``) so translated: the closed-form
term source of ``Robot.from_params`` (``tdcsym.terms.derive_robot``) and of everything compiled from it.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import sympy as sp

from .model import derive
from .params import ArmParameters
from .ring import c, qd, s

__all__ = ["UnsupportedExpression", "to_casadi", "casadi_terms", "TERMS"]


class UnsupportedExpression(TypeError):
    """A SymPy node with no CasADi counterpart in this translator."""


_UNARY = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.exp: ca.exp, sp.log: ca.log,
    sp.Abs: ca.fabs, sp.sign: ca.sign, sp.asin: ca.asin, sp.acos: ca.acos, sp.atan: ca.atan,
    sp.tanh: ca.tanh,
}


def _pow(base, exp: sp.Expr, conv):
    if exp.is_Integer:
        n = int(exp)
        if n == 2:
            return base * base  # exact and cheaper than pow
        return ca.constpow(base, n)
    if exp == sp.Rational(1, 2):
        return ca.sqrt(base)
    if exp == sp.Rational(-1, 2):
        return 1 / ca.sqrt(base)
    return ca.power(base, conv(exp))


def to_casadi(exprs: list[sp.Expr], inputs: dict[sp.Symbol, ca.SX]) -> list[ca.SX]:
    """Translate ``exprs`` to SX with common subexpressions shared (SymPy's cse first).

    Args:
        exprs: SymPy expressions.
        inputs: SymPy symbol → the SX it becomes.
    """
    replacements, reduced = sp.cse(exprs, optimizations="basic")
    env: dict[sp.Symbol, ca.SX] = dict(inputs)
    cache: dict[sp.Expr, ca.SX] = {}

    def conv(e: sp.Expr):
        if e in cache:
            return cache[e]
        if isinstance(e, sp.Symbol):
            if e not in env:
                raise UnsupportedExpression(f"free symbol {e} has no CasADi input")
            out = env[e]
        elif e.is_Integer or e.is_Rational or e.is_Float:
            out = ca.SX(float(e))
        elif e in (sp.pi, sp.E):
            out = ca.SX(float(e))
        elif isinstance(e, sp.Add):
            out = conv(e.args[0])
            for a in e.args[1:]:
                out = out + conv(a)
        elif isinstance(e, sp.Mul):
            out = conv(e.args[0])
            for a in e.args[1:]:
                out = out * conv(a)
        elif isinstance(e, sp.Pow):
            out = _pow(conv(e.base), e.exp, conv)
        elif type(e) in (sp.Min, sp.Max):
            op = ca.fmin if isinstance(e, sp.Min) else ca.fmax
            out = conv(e.args[0])
            for a in e.args[1:]:
                out = op(out, conv(a))
        elif e.func in _UNARY:
            out = _UNARY[e.func](conv(e.args[0]))
        else:
            raise UnsupportedExpression(f"no CasADi translation for {type(e).__name__}: {e}")
        cache[e] = out
        return out

    for sym, sub in replacements:
        env[sym] = conv(sub)
    return [conv(e) for e in reduced]


TERMS = ("fk", "J", "Jdot", "D", "C", "G", "potential", "friction", "D_star", "H_star", "det_J")


@lru_cache(maxsize=32)
def casadi_terms(params: ArmParameters | None = None,
                 names: tuple[str, ...] = TERMS) -> tuple[dict[str, ca.SX], dict[str, ca.SX]]:
    """(inputs, terms) of the paper's arm: SX symbols q, qd, tau and the model's terms as SX expressions.

    Args:
        params: the arm (default Table 1).
        names: only these terms (the Cartesian D*, H* are most of the translation, and the plant does not need
            them).
    """
    arm = derive(params)
    q_sx, qd_sx, tau_sx = ca.SX.sym("q", 3), ca.SX.sym("qd", 3), ca.SX.sym("tau", 3)
    inputs = {c[i]: ca.cos(q_sx[i]) for i in range(3)} | {s[i]: ca.sin(q_sx[i]) for i in range(3)}
    inputs |= {qd[i]: qd_sx[i] for i in range(3)}
    flat, shapes = [], {}
    for name in names:
        M = arm.cs[name]
        shapes[name] = M.shape
        flat += [M[i, j] for j in range(M.shape[1]) for i in range(M.shape[0])]  # column-major, as CasADi
    sx = to_casadi(flat, inputs)
    terms, k = {}, 0
    for name in names:
        n_rows, n_cols = shapes[name]
        terms[name] = ca.reshape(ca.vertcat(*sx[k:k + n_rows * n_cols]), n_rows, n_cols)
        k += n_rows * n_cols
    return {"q": q_sx, "qd": qd_sx, "tau": tau_sx}, terms
