"""SymPy → CasADi SX: a mapping over the expression tree (after CSE), every node type named.

``to_casadi(exprs, inputs)`` takes SymPy expressions and a dict {SymPy symbol: SX scalar} and
returns SX expressions. Supported: numbers, symbols, Add, Mul, Pow (integer, half-integer and
general real exponents), sin, cos, tan, exp, log, sqrt, Abs, sign, Min, Max, Piecewise-free code
only; anything else raises ``UnsupportedExpression`` naming it.
"""

from __future__ import annotations

import casadi as ca
import sympy as sp

__all__ = ["UnsupportedExpression", "to_casadi"]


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
