"""``symeig.eigvalsh`` (the C Jacobi loop, four matrices per pass) against eigenvalues known by construction and
against numpy's LAPACK."""

from __future__ import annotations

import numpy as np
import pytest

from tdcsym import symeig
from tdcsym.symeig import MAX_M, eigvalsh

EPS = np.finfo(float).eps


def _orthogonal(rng, m: int) -> np.ndarray:
    Q, R = np.linalg.qr(rng.standard_normal((m, m)))
    return Q * np.sign(np.diag(R))


def _with_spectrum(rng, lam: np.ndarray) -> np.ndarray:
    """Q diag(λ) Qᵀ for a random orthogonal Q (symmetrised: its eigenvalues within a few ε‖λ‖ of λ)."""
    Q = _orthogonal(rng, len(lam))
    S = (Q * lam) @ Q.T
    return (S + S.T) / 2


def test_the_loop_is_compiled():
    assert symeig._routine() is not None  # else every test below would only check numpy against itself


@pytest.mark.parametrize("m", [1, 2, 3, 4, 5, 6, 7, 9, 12, MAX_M])
@pytest.mark.parametrize("P", [1, 3, 4, 5, 257])
def test_random_symmetric_matrices_agree_with_numpy(m, P):
    rng = np.random.default_rng(1000 * m + P)
    A = rng.standard_normal((P, m, m))
    A = (A + A.transpose(0, 2, 1)) / 2
    w, ref = eigvalsh(A), np.linalg.eigvalsh(A)
    assert w.shape == (P, m)
    scale = np.linalg.norm(A, axis=(1, 2))[:, None]
    assert np.all(np.abs(w - ref) <= 8 * EPS * scale)
    assert np.all(np.diff(w, axis=1) >= 0)  # ascending, as numpy


def test_the_loop_itself_converges():
    """No matrix of a hard mix is left to numpy (the wrapper's fallback would hide a loop that gives up)."""
    rng = np.random.default_rng(11)
    A = rng.standard_normal((400, 6, 6))
    A = np.ascontiguousarray(np.concatenate([A + A.transpose(0, 2, 1),
                                             np.stack([_with_spectrum(rng, np.array(v)) for v in SPECTRA.values()])]))
    w = np.empty(A.shape[:2])
    assert symeig._routine()(A.ctypes.data, len(A), 6, w.ctypes.data) == 0
    assert np.all(np.isfinite(w))


SPECTRA = {
    "graded": [1e-12, 1e-6, 1e-3, 1.0, 1e3, 1e6],
    "repeated": [1 / 3, 1 / 3, 1 / 3, 1.0, 1.0, 2.0],
    "all equal": [2.0] * 6,
    "clustered": [0.5, 0.5 + 1e-12, 0.5 + 2e-12, 1.0, 1.0 + 1e-9, 3.0],
    "indefinite": [-5.0, -1.0, 0.0, 0.0, 1e-8, 4.0],
    "rank one": [0.0, 0.0, 0.0, 0.0, 0.0, 7.0],
}


@pytest.mark.parametrize("name", sorted(SPECTRA))
def test_eigenvalues_known_by_construction(name):
    rng = np.random.default_rng(len(name))
    lam = np.array(SPECTRA[name])
    S = np.stack([_with_spectrum(rng, lam) for _ in range(64)])
    w = eigvalsh(S)
    err = np.abs(w - np.sort(lam)).max()
    assert err <= 32 * EPS * np.abs(lam).max(), err  # the construction's own rounding is part of it


@pytest.mark.parametrize("scale", [1e-300, 1e-150, 1e-20, 1e20, 1e150, 1e300])
def test_any_scale_without_over_or_underflow(scale):
    rng = np.random.default_rng(7)
    A = rng.standard_normal((9, 6, 6))
    A = (A + A.transpose(0, 2, 1)) / 4
    w = eigvalsh(A * scale)
    assert np.all(np.isfinite(w))
    assert np.allclose(w / scale, eigvalsh(A), rtol=0, atol=8 * EPS * np.linalg.norm(A, axis=(1, 2)).max())


def test_subnormal_matrices():
    rng = np.random.default_rng(9)
    A = rng.standard_normal((5, 6, 6))
    S = (A + A.transpose(0, 2, 1)) * 1e-310  # subnormal entries: a scale beyond a normal power of two
    w = eigvalsh(S)
    assert np.all(np.abs(w - np.linalg.eigvalsh(S)) <= 1e-13 * np.abs(S).max())
    assert np.all(w != 0)


def test_diagonal_and_zero_matrices_are_exact():
    d = np.array([3.0, -1.0, 0.5, 2.0, -7.0, 1e-300])
    S = np.stack([np.diag(np.roll(d, k)) for k in range(6)] + [np.zeros((6, 6))])
    w = eigvalsh(S)
    assert np.array_equal(w[:6], np.tile(np.sort(d), (6, 1)))
    assert np.array_equal(w[6], np.zeros(6))


def test_only_the_lower_triangle_is_read():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((10, 6, 6))
    L = np.tril(A) + np.tril(A, -1).transpose(0, 2, 1)
    junk = np.tril(A) + np.triu(rng.standard_normal((10, 6, 6)) * 1e3, 1)
    assert np.array_equal(eigvalsh(junk), eigvalsh(L))
    assert np.allclose(eigvalsh(junk), np.linalg.eigvalsh(junk), rtol=0, atol=1e-13)  # numpy's UPLO='L' too


def test_a_non_finite_matrix_gives_nan_and_leaves_its_neighbours_alone():
    rng = np.random.default_rng(4)
    A = rng.standard_normal((6, 6, 6))
    A = (A + A.transpose(0, 2, 1)) / 2
    B = A.copy()
    B[2, 4, 1] = np.nan
    B[3, 5, 5] = np.inf
    w = eigvalsh(B)
    assert np.isnan(w[2]).all() and np.isnan(w[3]).all()
    keep = [0, 1, 4, 5]
    assert np.array_equal(w[keep], eigvalsh(A[keep]))  # the same four lanes' numbers, whatever their batch


def test_the_batch_keeps_its_shape():
    rng = np.random.default_rng(5)
    A = rng.standard_normal((2, 3, 6, 6))
    A = A + np.swapaxes(A, -1, -2)
    assert eigvalsh(A).shape == (2, 3, 6)
    assert eigvalsh(A[0, 0]).shape == (6,)
    assert np.allclose(eigvalsh(A)[1, 2], np.linalg.eigvalsh(A[1, 2]), rtol=0, atol=1e-13)
    assert eigvalsh(np.zeros((0, 6, 6))).shape == (0, 6)
    with pytest.raises(ValueError, match="square"):
        eigvalsh(np.zeros((4, 6, 5)))


def test_larger_matrices_go_to_numpy():
    rng = np.random.default_rng(6)
    A = rng.standard_normal((2, MAX_M + 1, MAX_M + 1))
    A = A + A.transpose(0, 2, 1)
    assert np.array_equal(eigvalsh(A), np.linalg.eigvalsh(A))


def test_a_matrix_the_loop_gives_up_on_is_solved_by_numpy(monkeypatch):
    """The loop reports a non-converged matrix with a NaN row; the wrapper solves exactly those again."""
    rng = np.random.default_rng(8)
    A = rng.standard_normal((5, 6, 6))
    A = A + A.transpose(0, 2, 1)
    real = symeig._routine()

    def gives_up_on_one(S, P, m, w):
        real(S, P, m, w)
        np.ctypeslib.as_array(ctypes.cast(w, ctypes.POINTER(ctypes.c_double)), shape=(P * m,))[m:2 * m] = np.nan
        return 1

    import ctypes

    monkeypatch.setattr(symeig, "_routine", lambda: gives_up_on_one)
    w = eigvalsh(A)
    assert np.allclose(w, np.linalg.eigvalsh(A), rtol=0, atol=1e-13)
    assert np.array_equal(w[1], np.linalg.eigvalsh(A[1]))
