"""The generated C's own sin and cos (``tdcsym.libm``) against 200-bit references (mpmath): within one ulp of the
true value at random arguments of every size the reduction handles, next to multiples of π/2 (where the reduction
needs all three parts of π/2), and libm's own results beyond it; signed zeros, infinities and NaN as libm's."""

from __future__ import annotations

import math
import re

import casadi as ca
import mpmath
import numpy as np
import pytest

from tdcsym import build
from tdcsym.libm import PRELUDE, own_trig


@pytest.fixture(scope="module")
def compiled_trig():
    """sin and cos of any number of arguments through the package's own build (``compile_shared``: CasADi's C,
    ``own_trig``)."""
    cc = build.compiler()
    if cc is None:
        pytest.skip("no C compiler")
    x = ca.SX.sym("x", 500)
    f = ca.Function("trig", [x], [ca.sin(x), ca.cos(x)])
    so = build.compile_shared(lambda: {"trig": f}, "test_trig", f"test_libm|{build.CODE_HASH}", cc, announce=False)
    g = ca.external("trig", str(so))

    def call(v):
        v = np.asarray(v, dtype=float)
        pad = np.concatenate([v, np.zeros(-len(v) % 500)]).reshape(-1, 500)
        out = [tuple(np.asarray(o, dtype=float).ravel() for o in g(row)) for row in pad]
        return tuple(np.concatenate([o[k] for o in out])[:len(v)] for k in range(2))
    return call


def _ulps(got: np.ndarray, x: np.ndarray, fn) -> np.ndarray:
    """|got − fn(x)| in ulps of the true value, fn(x) evaluated with 200 bits."""
    out = np.empty(len(x))
    with mpmath.workprec(200):
        for i, (g, v) in enumerate(zip(got, x)):
            true = fn(mpmath.mpf(float(v)))
            out[i] = float(abs(mpmath.mpf(float(g)) - true) / math.ulp(float(true)))
    return out


def _arguments(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    sizes = np.repeat([1e-9, 0.5, 1.0, 4.0, 100.0, 1e4, 1.6e6], 400)
    k = rng.integers(1, 2 ** 20, 1200)
    near = np.concatenate([k * (np.pi / 2), np.nextafter(k[:400] * (np.pi / 2), np.inf)])  # the hard ones
    return np.concatenate([rng.uniform(-1, 1, len(sizes)) * sizes, near])


def test_within_one_ulp_of_the_true_value(compiled_trig):
    x = _arguments(0)
    s, c = compiled_trig(x)
    worst_s, worst_c = _ulps(s, x, mpmath.sin).max(), _ulps(c, x, mpmath.cos).max()
    assert worst_s < 1 and worst_c < 1, (worst_s, worst_c)
    assert np.any(s != np.sin(x)) or np.any(c != np.cos(x))  # they are not libm's (numpy calls libm)


def test_the_reference_tells_two_ulps_apart(compiled_trig):
    x = _arguments(1)[:200]
    s, _ = compiled_trig(x)
    off = np.nextafter(np.nextafter(s, np.inf), np.inf)  # two ulps up
    assert _ulps(off, x, mpmath.sin).max() > 1


def test_special_values_and_libm_beyond_the_reduction(compiled_trig):
    special = [0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, -1e-300, 1e300, -3e7, 2.0 ** 20 * np.pi / 2 * 1.0001]
    s, c = compiled_trig(special)
    assert s[0] == 0 and not math.copysign(1, s[0]) < 0 and math.copysign(1, s[1]) < 0  # sin(−0) = −0
    assert np.all(np.isnan(s[2:5])) and np.all(np.isnan(c[2:5]))
    assert s[5] == 5e-324 and s[6] == -1e-300 and c[5] == c[6] == 1.0
    np.testing.assert_array_equal(s[7:], np.sin(special[7:]))  # libm's own, beyond 2^20·π/2
    np.testing.assert_array_equal(c[7:], np.cos(special[7:]))


def test_every_generated_call_is_replaced():
    x = ca.SX.sym("x", 2)
    f = ca.Function("f", [x], [ca.vertcat(ca.sin(x[0]) * ca.cos(x[1]), ca.asin(x[0] / 2), ca.cos(x[0]))])
    code = build._source({"f": f}, "f")
    body = code[len(PRELUDE):]
    assert code.startswith(PRELUDE) and own_trig("") == PRELUDE
    assert not re.search(r"(?<![\w.])(sin|cos)\(", body) and "asin(" in body
    assert "tdcsym_sin(" in body and "tdcsym_cos(" in body
