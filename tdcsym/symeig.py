"""The eigenvalues of many small symmetric matrices in one C call — what the bound (41) of a 6-dimensional task
needs per sample, three times (``simulator.result``): the cyclic Jacobi method (Jacobi 1846; Rutishauser's
rotation formulas, as in Numerical Recipes' ``jacobi``, eigenvalues only), four matrices at once in the lanes of a
GCC vector.

Jacobi's control flow is the same for every matrix, so four run in lockstep in one AVX2 register; the rotations
of a sweep go in round-robin order, whose N/2 rotations per round are disjoint and independent. A lane stops
changing once its off-diagonal Frobenius norm is below ε/2 of the matrix's (then, by Weyl's inequality, every
diagonal entry is within ε/√2 ‖S‖_F of its eigenvalue); the loop ends when all four have. numpy's batched
``eigvalsh`` (LAPACK's tridiagonal QL) takes 2.2–3.2 µs a 6 × 6 of a UR5 run on this 2-core EPYC, this 0.8–1.4 µs
(``benchmarks/symeig.py``, two runs: 0.37–0.44×); both are backward stable, and they agree to a few ε‖S‖
(tests). Each matrix is scaled by a power of two first (exact), so no square over- or underflows; a matrix with a
non-finite entry gives NaN eigenvalues, and one not converged after 40 sweeps (quadratic convergence makes that
~5; never seen) is left to numpy.
"""

from __future__ import annotations

import ctypes
import warnings
from functools import lru_cache

import numpy as np

from .build import CompileError, compile_shared, compiler

__all__ = ["eigvalsh"]

MAX_M = 32
"""The largest order the C loop takes (its work arrays are on the stack); larger matrices go to numpy."""

_C = r"""
#include <float.h>
#include <math.h>
#define MAX_M 32
#define W 4
typedef double vd __attribute__((vector_size(8 * W)));
typedef long long vl __attribute__((vector_size(8 * W)));
static inline vd sel(vl m, vd a, vd b) { return (vd)(((vl)a & m) | ((vl)b & ~m)); }
/* lane by lane, one vector instruction with -fno-math-errno (sqrt is exact-rounded: the same numbers) */
static inline vd vsqrt(vd x) { for (int l = 0; l < W; ++l) x[l] = sqrt(x[l]); return x; }
static inline vd vabs(vd x) { vd z = {0}; return sel(x < z, -x, x); }
/* x 2^e: a product while 2^e is a normal number (exact unless the result is subnormal), else ldexp */
static inline double scaled(double x, int e) { return e > -1000 && e < 1000 ? x * ldexp(1.0, e) : ldexp(x, e); }

/* W matrices at once, lane l the l-th: cyclic Jacobi in round-robin order (the N/2 rotations of a round are
   disjoint, so their parameters come from the same entries and are independent) until every lane's off-diagonal
   part is below eps/2 of its Frobenius norm; a lane that is stops changing. Returns the lanes not converged after
   40 sweeps, as bits (0: none). */
static int jacobi(int n, vd* a) {
  int N = n + (n & 1), pos[MAX_M + 1];
  for (int i = 0; i < N; ++i) pos[i] = i;
  vd fro = {0};
  for (int i = 0; i < n * n; ++i) fro += a[i] * a[i];
  vd tol = fro * (0.25 * DBL_EPSILON * DBL_EPSILON);
  for (int sweep = 0;; ++sweep) {
    vd off = {0};
    for (int i = 1; i < n; ++i)
      for (int k = 0; k < i; ++k) off += a[i * n + k] * a[i * n + k];
    vl more = off > tol;
    int left = 0;
    for (int l = 0; l < W; ++l) left |= (more[l] != 0) << l;
    if (!left || sweep == 40) return left;
    for (int r = 0; r < N - 1; ++r) {
      for (int k = 0; k < N / 2; ++k) {
        int p = pos[k], q = pos[N - 1 - k];
        if (p >= n || q >= n) continue;
        vd apq = a[p * n + q], zero = {0}, one = zero + 1.0;
        vd theta = (a[q * n + q] - a[p * n + p]) / (apq + apq);
        vd t = one / (vabs(theta) + vsqrt(theta * theta + one));
        t = sel(theta < zero, -t, t);
        vl go = more & (apq != zero);  /* a converged lane is left as it is: its numbers do not depend on the others */
        t = sel(go, t, zero);
        vd c = one / vsqrt(t * t + one), s = t * c, tau = s / (one + c);
        a[p * n + p] -= t * apq;
        a[q * n + q] += t * apq;
        a[p * n + q] = a[q * n + p] = sel(go, zero, apq);
        for (int j = 0; j < n; ++j) {
          if (j == p || j == q) continue;
          vd g = a[j * n + p], h = a[j * n + q];
          a[j * n + p] = a[p * n + j] = g - s * (h + g * tau);
          a[j * n + q] = a[q * n + j] = h + s * (g - h * tau);
        }
      }
      int last = pos[N - 1];
      for (int i = N - 1; i > 1; --i) pos[i] = pos[i - 1];
      pos[1] = last;
    }
  }
}

/* P symmetric n x n matrices S (row-major, lower triangles read) -> their eigenvalues in ascending order, a row of
   n per matrix in w; W matrices per pass, each scaled by a power of two (exact) so that no square over- or
   underflows. Returns how many did not converge (their rows NaN, as are those of a matrix with a non-finite
   entry). */
CASADI_SYMBOL_EXPORT long tdcsym_eigvalsh(const double* S, long P, int n, double* w) {
  long failed = 0;
  vd a[MAX_M * MAX_M];
  for (long p0 = 0; p0 < P; p0 += W) {
    int ex[W] = {0}, live[W] = {0};
    for (int l = 0; l < W; ++l) {
      long p = p0 + l;
      if (p >= P) { for (int i = 0; i < n * n; ++i) a[i][l] = 0.0; continue; }
      const double* s = S + (long)n * n * p;
      double big = 0.0;
      int finite = 1;
      for (int i = 0; i < n; ++i)
        for (int k = 0; k <= i; ++k) {
          big = fmax(big, fabs(s[i * n + k]));
          finite &= isfinite(s[i * n + k]) != 0;
        }
      live[l] = finite;
      if (finite && big > 0.0) frexp(big, &ex[l]);
      for (int i = 0; i < n; ++i)
        for (int k = 0; k <= i; ++k) a[i * n + k][l] = a[k * n + i][l] = finite ? scaled(s[i * n + k], -ex[l]) : 0.0;
    }
    int left = jacobi(n, a);
    for (int l = 0; l < W && p0 + l < P; ++l) {
      double* d = w + (long)n * (p0 + l);
      for (int i = 0; i < n; ++i) {
        double x = a[i * n + i][l];
        int j = i - 1;
        for (; j >= 0 && d[j] > x; --j) d[j + 1] = d[j];
        d[j + 1] = x;
      }
      int bad = (left >> l) & 1;
      for (int i = 0; i < n; ++i) d[i] = live[l] && !bad ? scaled(d[i], ex[l]) : NAN;
      failed += live[l] && bad;
    }
  }
  return failed;
}
"""


@lru_cache(maxsize=1)
def _routine():
    """The compiled loop through ctypes (the GIL released while it runs), or None without a working C compiler."""
    cc = compiler()
    if cc is None:
        return None
    try:
        so = compile_shared(dict, "tdcsym_symeig", "symeig", cc, extra_c=_C, flags=("-fno-math-errno",),
                            announce=False)
    except CompileError as exc:  # numpy gives the eigenvalues too (to rounding), only slower
        warnings.warn(f"tdcsym: the eigenvalue loop did not compile; numpy is used ({exc})", stacklevel=3)
        return None
    f = ctypes.CDLL(str(so)).tdcsym_eigvalsh
    f.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_int, ctypes.c_void_p]
    f.restype = ctypes.c_long
    return f


def eigvalsh(S: np.ndarray) -> np.ndarray:
    """The eigenvalues of each symmetric matrix in ``S``, ascending: ``numpy.linalg.eigvalsh`` for a stack
    (its lower triangle read, as numpy's default), in one C loop.

    Args:
        S: an array (..., m, m) of symmetric matrices.

    Returns:
        An array (..., m): each matrix's eigenvalues in ascending order (NaN for a matrix with a non-finite entry
        in its lower triangle).
    """
    S = np.asarray(S, dtype=float)
    if S.ndim < 2 or S.shape[-1] != S.shape[-2]:
        raise ValueError(f"eigvalsh: square matrices expected, got shape {S.shape}")
    m = S.shape[-1]
    f = _routine() if 0 < m <= MAX_M else None
    if f is None or S.size == 0:
        return np.linalg.eigvalsh(S)
    flat = np.ascontiguousarray(S.reshape(-1, m, m))
    w = np.empty((flat.shape[0], m))
    if f(flat.ctypes.data, flat.shape[0], m, w.ctypes.data):  # not converged (never seen): numpy for those
        redo = np.isnan(w).any(axis=1) & np.isfinite(np.tril(flat)).all(axis=(1, 2))  # what the loop reads
        w[redo] = np.linalg.eigvalsh(flat[redo])
    return w.reshape(S.shape[:-1])
