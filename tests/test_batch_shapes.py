"""Batches keep their shape: a (k, n) input returns (k, …) for every k ≥ 1 (k = 1 included), equal row by row
to the single calls; with ``on_singular="nan"`` a singular row is NaN in every entry and the others untouched."""

from __future__ import annotations

import numpy as np
import pytest
from oracle import robots_dir

import tdcsym
from tdcsym import Robot


def _numerics():
    ur5 = robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf"
    return {"arm": tdcsym.numeric(), "ur5": tdcsym.numeric(Robot.from_urdf(ur5), "pose")}


@pytest.fixture(scope="module", params=["arm", "ur5"])
def num(request):
    return _numerics()[request.param]


def _args(f, rows: np.ndarray, rng) -> list:
    """Inputs of ``f``: the q rows first, then a velocity / torque row per state, scalars shared."""
    out = []
    for i in range(f.n_in()):
        size = f.size1_in(i) * f.size2_in(i)
        if size == 1:
            out.append(float(rng.uniform(0.5, 2.0)))
        elif i == 0:
            out.append(rows)
        else:
            out.append(rng.uniform(-1, 1, (len(rows), size)))
    return out


def _regular(num, k: int, rng) -> np.ndarray:
    n = num.functions["fk"].size1_in(0)
    rows = []
    while len(rows) < k:
        q = rng.uniform(-1.2, 1.2, n)
        measure = num.det_J(q) if hasattr(num, "det_J") else num.manipulability(q)
        if abs(measure) > 1e-2:
            rows.append(q)
    return np.array(rows)


@pytest.mark.parametrize("k", [1, 2, 5])
def test_every_function_keeps_the_batch_axis(num, k):
    rng = np.random.default_rng(k)
    for name, f in num.functions.items():
        args = _args(f, _regular(num, k, rng), rng)
        batch = getattr(num, name)(*args)
        for out_i, out in enumerate(batch if isinstance(batch, tuple) else (batch,)):
            rows, cols = f.size1_out(out_i), f.size2_out(out_i)
            want = (k,) if rows * cols == 1 else (k, rows) if cols == 1 else (k, rows, cols)
            assert np.shape(out) == want, (name, out_i, np.shape(out), want)
        for j in range(k):
            single = getattr(num, name)(*(a[j] if isinstance(a, np.ndarray) else a for a in args))
            for b, s in zip(batch if isinstance(batch, tuple) else (batch,),
                            single if isinstance(single, tuple) else (single,)):
                np.testing.assert_array_equal(np.asarray(b)[j], s, err_msg=name)


def _singular(num) -> np.ndarray:
    if num.params is not None:  # the arm: sin q3 = 0
        return np.array([0.7, 0.7, 0.0])
    return np.array([0.3, -1.0, 1.2, 0.4, 0.0, 0.5])  # the UR5's wrist: q5 = 0


@pytest.mark.parametrize("k", [1, 3])
def test_singular_rows_are_nan_in_every_entry(num, k):
    rng = np.random.default_rng(7)
    Q = _regular(num, k, rng)
    Q[0] = _singular(num)
    guarded = [n for n in num.functions if isinstance(getattr(num, n), tdcsym.compiled._Guarded)]
    assert guarded
    for name in guarded:
        args = _args(num.functions[name], Q, rng)
        out = getattr(num, name)(*args, on_singular="nan")
        assert np.shape(out)[0] == k, name
        assert np.isnan(out[0]).all(), (name, out[0])
        for j in range(1, k):
            single = getattr(num, name)(*(a[j] if isinstance(a, np.ndarray) else a for a in args))
            np.testing.assert_array_equal(out[j], single, err_msg=name)
        with pytest.raises(tdcsym.SingularConfigurationError):
            getattr(num, name)(*args)
