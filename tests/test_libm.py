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
from tdcsym.libm import PRELUDE, _paired, own_trig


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
    assert "tdcsym_sincos(x" not in body and "tdcsym_cos(" in body  # cos x₁ alone; sin x₀ and cos x₀ paired:
    assert body.count("tdcsym_sincos(") == 1 and "tdcsym_sin(" not in body


def test_sincos_is_sin_and_cos_bit_for_bit(compiled_trig):
    """The paired call (``tdcsym_sincos``) against sin and cos generated apart (functions of one of them: nothing to
    pair), at arguments of every quadrant and size, the hard ones next to multiples of π/2, and special values."""
    cc = build.compiler()
    if cc is None:
        pytest.skip("no C compiler")
    x = ca.SX.sym("x", 500)
    functions = {"sin_only": ca.Function("sin_only", [x], [ca.sin(x)]),
                 "cos_only": ca.Function("cos_only", [x], [ca.cos(x)])}
    assert "tdcsym_sincos(a" not in build._source(functions, "apart")
    both = ca.Function("trig", [x], [ca.sin(x), ca.cos(x)])  # compiled_trig's function
    assert build._source({"trig": both}, "t").count("tdcsym_sincos(a") == 500
    so = build.compile_shared(lambda: functions, "test_trig_apart", f"test_libm|{build.CODE_HASH}", cc, announce=False)
    apart = [ca.external(k, str(so)) for k in functions]
    v = np.concatenate([_arguments(2), [0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, -1e-300, 1e300, -3e7, 1e-8,
                                        -2e-8, np.pi / 4, -np.pi / 4, np.nextafter(np.pi / 4, 4), 3 * np.pi / 4]])
    v = np.concatenate([v, np.linspace(1e-8, 2e-8, 41), -np.linspace(1e-8, 2e-8, 41)])  # both tiny-x thresholds
    v = np.concatenate([v, np.zeros(-len(v) % 500)])
    s, c = compiled_trig(v)
    rows = v.reshape(-1, 500)
    s_apart, c_apart = (np.concatenate([np.asarray(f(r), dtype=float).ravel() for r in rows]) for f in apart)
    assert np.array_equal(s, s_apart, equal_nan=True) and np.array_equal(c, c_apart, equal_nan=True)
    assert np.array_equal(np.signbit(s), np.signbit(s_apart))  # sin(−0) = −0 in both


def test_pairing_only_where_the_argument_is_the_same_value():
    code = "\n".join(["  a1=tdcsym_sin(a0);", "  if (res[0]!=0) res[0][0]=a1;",  # two pairs
                      "  a2=tdcsym_cos(a3);", "  a3=tdcsym_sin(a3);",
                      "  a4=(a1*a2);", "  a0=tdcsym_cos(a0);",
                      "  a5=tdcsym_sin(a6);", "  a6=(a5+a4);", "  a7=tdcsym_cos(a6);",  # a6 rewritten: not a pair
                      "  a8=tdcsym_sin(a8);", "  a9=tdcsym_cos(a8);",  # a8 overwritten by its own sin
                      "  a10=tdcsym_sin(a11);", "  if (a10>0) a10=0;", "  a12=tdcsym_cos(a11);",  # not plain
                      "  a13=tdcsym_sin(a14);", "  a15=tdcsym_sin(a14);"])  # not a sin and a cos
    assert _paired(code).split("\n") == [
        "  tdcsym_sc tdcsym_sc1=tdcsym_sincos(a0); a1=tdcsym_sc1.s;", "  if (res[0]!=0) res[0][0]=a1;",
        "  tdcsym_sc tdcsym_sc0=tdcsym_sincos(a3); a2=tdcsym_sc0.c;", "  a3=tdcsym_sc0.s;",
        "  a4=(a1*a2);", "  a0=tdcsym_sc1.c;", *code.split("\n")[6:]]
