"""An evaluator of matrix expressions in floating point with numpy — independent of tdcsym.algebra's
engine and of its exact evaluator: the ground truth the prover's verdicts are tested against."""

from __future__ import annotations

import numpy as np
import sympy as sp


def ev(e: sp.Expr, values: dict):
    """Float value of ``e``; a scalar comes back as a Python float, a matrix as an ndarray."""
    if e.is_number:
        return complex(e).real if not e.is_real else float(e)
    if isinstance(e, sp.Symbol):
        link = getattr(e, "transpose_of", None)
        if e not in values and link is not None:
            return np.asarray(values[link], dtype=float).T
        v = values[e]
        return float(v) if e.is_commutative else np.asarray(v, dtype=float)
    if isinstance(e, sp.Add):
        parts = [ev(a, values) for a in e.args]
        arrays = [p for p in parts if isinstance(p, np.ndarray)]
        if not arrays:
            return float(sum(parts))
        k = arrays[0].shape[0]
        return sum((p if isinstance(p, np.ndarray) else p * np.eye(k) for p in parts), np.zeros_like(arrays[0]))
    if isinstance(e, sp.Mul):
        out = 1.0
        for a in e.args:
            v = ev(a, values)
            out = out @ v if isinstance(out, np.ndarray) and isinstance(v, np.ndarray) else out * v
        return out
    if isinstance(e, sp.Pow) and e.exp.is_Integer:
        b = ev(e.base, values)
        if not isinstance(b, np.ndarray):
            return b ** int(e.exp)
        if e.exp < 0:
            b = np.linalg.inv(b)
        return np.linalg.matrix_power(b, abs(int(e.exp)))
    if e.is_commutative:
        return float(e.xreplace({k: sp.Float(float(v)) for k, v in values.items() if k.is_commutative}))
    raise ValueError(f"numpy oracle cannot evaluate {e!r}")


def size(e) -> float:
    return float(np.max(np.abs(e))) if isinstance(e, np.ndarray) else abs(e)
