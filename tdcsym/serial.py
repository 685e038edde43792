"""SymPy expressions as plain JSON data — a cache format that cannot execute code.

``pickle`` (and ``sympify``/``srepr``, which call ``eval``) run code from the data they read; this
format is a tree of lists whose node kinds come from a fixed whitelist: numbers as integer pairs,
symbols as a name and their boolean assumptions, and ``Add``, ``Mul``, ``Pow`` and a few
functions. Anything else is refused on writing and on reading.
"""

from __future__ import annotations

import sympy as sp

__all__ = ["decode_matrices", "encode_matrices", "from_data", "to_data"]

_OPS = {"Add": sp.Add, "Mul": sp.Mul, "Pow": sp.Pow}
_FUNCS = {"sign": sp.sign, "sin": sp.sin, "cos": sp.cos, "Abs": sp.Abs}


def _node(e: sp.Expr, index: dict, nodes: list) -> int:
    """Index of ``e`` in the node table (children first; shared subexpressions stored once)."""
    if e in index:
        return index[e]
    if e.is_Rational:
        node = ["Q", int(e.p), int(e.q)]
    elif type(e) is sp.Symbol:
        node = ["S", e.name, {k: v for k, v in sorted(e.assumptions0.items()) if k in _ASSUMPTION_KEYS}]
    elif type(e).__name__ in _OPS or type(e).__name__ in _FUNCS:
        node = [type(e).__name__, *[_node(a, index, nodes) for a in e.args]]
    else:
        raise TypeError(f"cannot store {type(e).__name__} ({e}) in the cache format")
    index[e] = len(nodes)
    nodes.append(node)
    return index[e]


def to_data(exprs: list[sp.Expr]) -> dict:
    """A JSON-able table of ``exprs``; raises ``TypeError`` for a node outside the whitelist."""
    index: dict = {}
    nodes: list = []
    roots = [_node(sp.sympify(e), index, nodes) for e in exprs]
    return {"nodes": nodes, "roots": roots}


def from_data(data: dict) -> list[sp.Expr]:
    """The expressions of a table written by ``to_data``; raises ``ValueError`` on anything else.

    Args:
        data: the table.
    """
    built: list[sp.Expr] = []
    for node in data["nodes"]:
        if not isinstance(node, list) or not node or not isinstance(node[0], str):
            raise ValueError("malformed expression data")
        tag, args = node[0], node[1:]
        if tag == "Q":
            p, q = args
            if not (isinstance(p, int) and isinstance(q, int)) or q == 0:
                raise ValueError("malformed number")
            built.append(sp.Rational(p, q))
        elif tag == "S":
            name, assumptions = args
            if not isinstance(name, str) or set(assumptions) - _ASSUMPTION_KEYS or \
                    not all(isinstance(v, bool) for v in assumptions.values()):
                raise ValueError("malformed symbol")
            built.append(sp.Symbol(name, **assumptions))
        elif tag in _OPS or tag in _FUNCS:
            if not all(isinstance(i, int) and 0 <= i < len(built) for i in args):
                raise ValueError("malformed node reference")
            children = [built[i] for i in args]
            built.append((_OPS.get(tag) or _FUNCS[tag])(*children, evaluate=False))
        else:
            raise ValueError(f"node kind {tag!r} is not allowed in the cache format")
    return [built[i] for i in data["roots"]]


# the assumptions a Symbol is stored with (SymPy derives the rest from them)
_ASSUMPTION_KEYS = {"real", "positive", "negative", "nonnegative", "nonpositive", "integer", "commutative"}


def encode_matrices(d: dict[str, sp.Matrix]) -> dict:
    """{name: matrix} as one shared node table and the shapes.

    Args:
        d: {name: matrix}.
    """
    names = list(d)
    table = to_data([e for k in names for e in d[k]])
    return {"names": names, "shapes": [list(d[k].shape) for k in names], **table}


def decode_matrices(data: dict) -> dict[str, sp.Matrix]:
    """The SymPy matrices that ``encode_matrices`` wrote into ``data`` (names, shapes and entries), by name."""
    entries = from_data(data)
    out, at = {}, 0
    for name, (rows, cols) in zip(data["names"], data["shapes"]):
        out[name] = sp.Matrix(rows, cols, entries[at:at + rows * cols])
        at += rows * cols
    if at != len(entries):
        raise ValueError(f"{len(entries)} entries for the stored shapes")
    return out
