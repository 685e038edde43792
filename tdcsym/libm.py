"""sin and cos for the generated C: within one ulp of the true value, and cheaper than libm's calls.

CasADi's C calls libm's ``sin`` and ``cos``; in a robot's plant they were about a fifth of its time (perf of a UR5
run; a quarter in a C loop over the plant alone), and the ones below cost about 0.4 of that (the same C loop: 785 →
650 ns per call, 570 with trivial stand-ins). ``own_trig`` rewrites a generated source to call them: FreeBSD msun's
polynomial kernels (``k_sin.c``, ``k_cos.c``, from Sun's fdlibm) after its medium-size argument reduction
(``e_rem_pio2.c``: Cody–Waite with π/2 in three parts, to 151 bits where x is close to a multiple of π/2), with libm
itself for |x| ≥ 2²⁰·π/2, infinities and NaN. A sin and a cos of the same value (a joint's) are one call,
``tdcsym_sincos``, that reduces the argument once (gcc does not merge two calls), with the same bits as the two apart
(Panda plant 385 → 367 ns per call). Measured against 200-bit references (``tests/test_libm.py``): within 0.72 ulp
(glibc: 0.51); they differ from glibc's in about 3 % of arguments, by one ulp — results agree with CasADi's virtual
machine (libm) to rounding, not to the bit. Needs round-to-nearest and no -ffast-math (the package's flags;
``-ffp-contract=off``).
"""

from __future__ import annotations

import re

__all__ = ["PRELUDE", "own_trig"]

PRELUDE = r"""
/* tdcsym_sin, tdcsym_cos: the kernels and the argument reduction of FreeBSD msun (k_sin.c, k_cos.c, e_rem_pio2.c),
 * from fdlibm, whose notice follows:
 * ====================================================
 * Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.
 *
 * Developed at SunPro, a Sun Microsystems, Inc. business.
 * Permission to use, copy, modify, and distribute this
 * software is freely granted, provided that this notice
 * is preserved.
 * ====================================================
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

static inline double tdcsym_ksin(double x, double y, int iy) {
  const double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
               S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
               S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  double z = x * x, w = z * z, r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6), v = z * x;
  if (iy == 0) return x + v * (S1 + z * r);
  return x - ((z * (0.5 * y - v * r) - y) - v * S1);
}

static inline double tdcsym_kcos(double x, double y) {
  const double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
               C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
               C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  double z = x * x, w = z * z, r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
  double hz = 0.5 * z;
  w = 1.0 - hz;
  return w + (((1.0 - w) - hz) + (z * r - x * y));
}

static inline uint32_t tdcsym_high(double x) {
  uint64_t b;
  memcpy(&b, &x, sizeof b);
  return (uint32_t)(b >> 32);
}

/* x − n·π/2 as y0 + y1 with |y0 + y1| ≤ π/4 (about), for |x| < 2^20·π/2; returns n */
static inline int tdcsym_rem_pio2(double x, double* y0, double* y1) {
  const double invpio2 = 6.36619772367581382433e-01, pio2_1 = 1.57079632673412561417e+00,
               pio2_1t = 6.07710050650619224932e-11, pio2_2 = 6.07710050630396597660e-11,
               pio2_2t = 2.02226624879595063154e-21, pio2_3 = 2.02226624871116645580e-21,
               pio2_3t = 8.47842766036889956997e-32, toint = 6755399441055744.0; /* 1.5·2^52 */
  double big = x * invpio2 + toint; /* round to nearest (no -ffast-math: not reassociated) */
  double fn = big - toint;
  int n = (int)fn;
  double r = x - fn * pio2_1, w = fn * pio2_1t;
  int j = (int)((tdcsym_high(x) >> 20) & 0x7ff);
  *y0 = r - w;
  if (j - (int)((tdcsym_high(*y0) >> 20) & 0x7ff) > 16) { /* a second round: 118 bits */
    double t = r;
    w = fn * pio2_2;
    r = t - w;
    w = fn * pio2_2t - ((t - r) - w);
    *y0 = r - w;
    if (j - (int)((tdcsym_high(*y0) >> 20) & 0x7ff) > 49) { /* a third: 151 bits */
      t = r;
      w = fn * pio2_3;
      r = t - w;
      w = fn * pio2_3t - ((t - r) - w);
      *y0 = r - w;
    }
  }
  *y1 = (r - *y0) - w;
  return n;
}

static __attribute__((noinline, unused)) double tdcsym_sin(double x) {
  uint32_t ix = tdcsym_high(x) & 0x7fffffff;
  if (ix < 0x3e500000) return x;                       /* |x| < 2^-26: sin x = x to rounding (and −0 stays −0) */
  if (ix <= 0x3fe921fb) return tdcsym_ksin(x, 0.0, 0); /* |x| ≤ π/4 */
  if (ix >= 0x413921fb) return sin(x);                 /* |x| ≥ 2^20·π/2, inf, NaN */
  double y0, y1;
  switch (tdcsym_rem_pio2(x, &y0, &y1) & 3) {
    case 0: return tdcsym_ksin(y0, y1, 1);
    case 1: return tdcsym_kcos(y0, y1);
    case 2: return -tdcsym_ksin(y0, y1, 1);
    default: return -tdcsym_kcos(y0, y1);
  }
}

static __attribute__((noinline, unused)) double tdcsym_cos(double x) {
  uint32_t ix = tdcsym_high(x) & 0x7fffffff;
  if (ix < 0x3e46a09e) return 1.0;                     /* |x| < 2^-27·√2: cos x = 1 to rounding */
  if (ix <= 0x3fe921fb) return tdcsym_kcos(x, 0.0);
  if (ix >= 0x413921fb) return cos(x);
  double y0, y1;
  switch (tdcsym_rem_pio2(x, &y0, &y1) & 3) {
    case 0: return tdcsym_kcos(y0, y1);
    case 1: return -tdcsym_ksin(y0, y1, 1);
    case 2: return -tdcsym_kcos(y0, y1);
    default: return tdcsym_ksin(y0, y1, 1);
  }
}

typedef struct { double s, c; } tdcsym_sc;

/* sin x and cos x as tdcsym_sin and tdcsym_cos compute them (the same branches, reduction and kernels: the same
 * bits), the reduction done once */
static __attribute__((noinline, unused)) tdcsym_sc tdcsym_sincos(double x) {
  uint32_t ix = tdcsym_high(x) & 0x7fffffff;
  if (ix <= 0x3fe921fb) {
    tdcsym_sc r = {ix < 0x3e500000 ? x : tdcsym_ksin(x, 0.0, 0), ix < 0x3e46a09e ? 1.0 : tdcsym_kcos(x, 0.0)};
    return r;
  }
  if (ix >= 0x413921fb) {
    tdcsym_sc r = {sin(x), cos(x)};
    return r;
  }
  double y0, y1;
  int n = tdcsym_rem_pio2(x, &y0, &y1) & 3;
  double s = n & 1 ? tdcsym_kcos(y0, y1) : tdcsym_ksin(y0, y1, 1);
  double c = n & 1 ? tdcsym_ksin(y0, y1, 1) : tdcsym_kcos(y0, y1);
  tdcsym_sc r = {n == 0 || n == 1 ? s : -s, n == 0 || n == 3 ? c : -c};
  return r;
}
"""
"""The C functions ``tdcsym_sin``, ``tdcsym_cos`` and ``tdcsym_sincos``: one copy per translation unit, called, not
inlined — inline, each call site carried the reduction and four polynomial copies, and the paper's arm's RK4 (its
plant inlined at four stages) ran ~10 % slower than with libm's calls (``benchmarks/simulate.py``, alternating
processes); the robots' plants take the same time either way."""

_CALL = re.compile(r"(?<![\w.])(sin|cos)\(")
_ASSIGN = re.compile(r"^\s*(a\d+)=(.*);$")
_TRIG = re.compile(r"tdcsym_(sin|cos)\((a\d+)\)")
_STORE = re.compile(r"^\s*if \(res\[\d+\]!=0\) res\[\d+\]\[\d+\]=a\d+;$")  # an output: writes no aK


def own_trig(code: str) -> str:
    """``code`` (CasADi-generated C) with its ``sin(`` and ``cos(`` calls made ``tdcsym_sin(`` and ``tdcsym_cos(``,
    ``PRELUDE`` in front, and a sin and a cos of the same value made one ``tdcsym_sincos`` (``_paired``).

    Args:
        code: the C source.
    """
    return PRELUDE + _paired(_CALL.sub(r"tdcsym_\1(", code))


def _paired(code: str) -> str:
    """``code`` with each ``aI=tdcsym_sin(aX);`` and a later ``aJ=tdcsym_cos(aX);`` (either order) of the same aX
    made one call of ``tdcsym_sincos`` where the first stood, the second reading its result. Only within a run of
    plain assignments ``aK=…;`` and output stores (CasADi's straight-line code: one block, nothing else writes an
    aK), with aX not assigned from the first up to the second, so both see the same value; a joint's sin and cos
    reduce it once."""
    lines = code.split("\n")
    pending: dict[str, tuple[int, str]] = {}  # aX → (line, sin or cos) of an unpaired call
    count = 0
    for i, line in enumerate(lines):
        m = _ASSIGN.match(line)
        if m is None:
            if not _STORE.match(line):
                pending.clear()
            continue
        out, rhs = m.groups()
        t = _TRIG.fullmatch(rhs)
        if t is not None and t.group(2) in pending and pending[t.group(2)][1] != t.group(1):
            first, kind = pending.pop(t.group(2))
            name = f"tdcsym_sc{count}"
            count += 1
            f = _ASSIGN.match(lines[first])
            indent = lines[first][:len(lines[first]) - len(lines[first].lstrip())]
            lines[first] = f"{indent}tdcsym_sc {name}=tdcsym_sincos({t.group(2)}); {f.group(1)}={name}.{kind[0]};"
            lines[i] = f"{indent}{out}={name}.{t.group(1)[0]};"
            t = None
        pending.pop(out, None)  # aX written: a later call sees another value
        if t is not None and t.group(2) != out:
            pending[t.group(2)] = (i, t.group(1))
    return "\n".join(lines)
