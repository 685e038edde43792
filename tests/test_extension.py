"""The CPython single-call wrappers (``tdcsym.extension``) against CasADi's virtual machine."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from tdcsym import build, compiled


def test_a_function_that_calls_others_gets_their_argument_space(tmp_path, monkeypatch):
    """An MX function passes the arguments and results of the functions it calls in the entries of ``arg`` and
    ``res`` past its own (its ``_work`` says how many). Wrappers that gave it arrays of n_in and n_out let it
    write past them: a 24-joint chain's composed Λ came back as uninitialised memory. Here one input fans out to a
    called function of 60 inputs and 30 outputs, many times over."""
    cc = build.compiler()
    if cc is None or compiled._extension_build("probe") is None:
        pytest.skip("no C compiler or no Python headers")
    monkeypatch.setenv("TDCSYM_CACHE_DIR", str(tmp_path))
    xs = [ca.SX.sym(f"x{i}") for i in range(60)]
    wide = ca.Function("wide", xs, [xs[i] * xs[59 - i] + i for i in range(30)], {"never_inline": True})
    x = ca.MX.sym("x", 3)
    parts = [x[i % 3] * (1 + i / 7) for i in range(60)]
    f = ca.Function("fans_out", [x], [ca.vertcat(*wide(*parts)), ca.sumsqr(x)])
    assert f.sz_arg() > f.n_in() and f.sz_res() > f.n_out()
    _, funcs, ext = compiled._load(lambda: {"fans_out": f}, "tdcsym_fans_out", "fans-out-" + build.CODE_HASH, cc,
                                   ["fans_out"])
    assert ext is not None
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-2, 2, 3)
        got, norm = ext.fans_out(q)
        want = f(q)
        np.testing.assert_allclose(got.ravel(), np.asarray(want[0]).ravel(), rtol=1e-15, atol=0)
        assert norm == pytest.approx(float(want[1]), rel=1e-15)
