"""Runs in lockstep, one per SIMD lane: LANES runs of one structure and one sampling (T, N, plant step) in one call.

The loop's two functions (``ctrl``, ``rk4``) are generated a second time from their SX instructions with every
value a GCC vector of LANES doubles (one run per lane): +, −, ×, / and the comparisons and selects as vector
operations (with C99's semantics: fmin/fmax return the non-NaN operand, a false condition selects +0), sin, cos,
acos and pow through glibc's vector math library (libmvec, AVX2), sqrt lane by lane. A small driver runs the lanes
sample by sample exactly as the scalar driver does, with a per-lane halt flag (a halted run keeps its state while
the others go on). CasADi's ``map`` cannot do this: it loops the scalar function.

What differs from the scalar loop: libmvec's sin, cos, acos and pow are accurate to a few ulps but are not the
scalar loop's (``tdcsym.libm``'s sin and cos, libm's acos and pow), so runs agree with ``simulate()`` to rounding,
not to the bit — 1e-9 relative on non-chaotic runs;
a chattering or saturated run amplifies any rounding, so those are compared by verdict (test).
"""

from __future__ import annotations

import warnings

import numpy as np

from ..build import compile_shared, compiler
from .inputs import check_reachable
from .layout import _size
from .loop import _CRunner, _parts
from .nominal import feed
from .result import _result, _run_metrics
from .run import simulate_one
from .structure import Structure, layouts, structure_key, structure_of

__all__ = ["LANES", "lane_source", "lane_runner", "simulate_lanes"]

LANES = 4  # doubles per AVX2 register

_VEC_HEAD = r"""
/* --- lanes (tdcsym.simulator.lanes): every value a vector of LANES runs --- */
#include <string.h>
#define LANES {lanes}
typedef double v4 __attribute__((vector_size(8 * LANES)));
typedef long long v4l __attribute__((vector_size(8 * LANES)));
static inline v4 lv_load(const double* p) {{ v4 x; memcpy(&x, p, sizeof x); return x; }}
static inline void lv_store(double* p, v4 x) {{ memcpy(p, &x, sizeof x); }}
static inline v4 lv_splat(double c) {{ v4 x; for (int l = 0; l < LANES; ++l) x[l] = c; return x; }}
static inline v4 lv_b2d(v4l m) {{ return __builtin_convertvector(-m, v4); }}
static inline v4 lv_sel(v4l m, v4 a, v4 b) {{ return (v4)(((v4l)a & m) | ((v4l)b & ~m)); }}
#if defined(__AVX2__) && LANES == 4
v4 _ZGVdN4v_sin(v4); v4 _ZGVdN4v_cos(v4); v4 _ZGVdN4v_acos(v4); v4 _ZGVdN4vv_pow(v4, v4);
#define lv_sin _ZGVdN4v_sin
#define lv_cos _ZGVdN4v_cos
#define lv_acos _ZGVdN4v_acos
#define lv_pow _ZGVdN4vv_pow
#else
static inline v4 lv_sin(v4 x) {{ for (int l = 0; l < LANES; ++l) x[l] = sin(x[l]); return x; }}
static inline v4 lv_cos(v4 x) {{ for (int l = 0; l < LANES; ++l) x[l] = cos(x[l]); return x; }}
static inline v4 lv_acos(v4 x) {{ for (int l = 0; l < LANES; ++l) x[l] = acos(x[l]); return x; }}
static inline v4 lv_pow(v4 x, v4 y) {{ for (int l = 0; l < LANES; ++l) x[l] = pow(x[l], y[l]); return x; }}
#endif
static inline v4 lv_sqrt(v4 x) {{ for (int l = 0; l < LANES; ++l) x[l] = sqrt(x[l]); return x; }}
"""


def _op(ca, op: int, a: str, b: str, value: float | None) -> str:
    """One SX instruction on LANES runs, with the C99 semantics CasADi's scalar code has (fmin/fmax return the
    non-NaN operand; a false condition selects +0 whatever the other value)."""
    zero = "lv_splat(0.0)"
    table = {
        ca.OP_ASSIGN: f"{a}", ca.OP_ADD: f"{a} + {b}", ca.OP_SUB: f"{a} - {b}", ca.OP_MUL: f"{a} * {b}",
        ca.OP_DIV: f"{a} / {b}", ca.OP_NEG: f"-{a}", ca.OP_SQ: f"{a} * {a}", ca.OP_TWICE: f"{a} + {a}",
        ca.OP_INV: f"lv_splat(1.0) / {a}", ca.OP_LT: f"lv_b2d({a} < {b})", ca.OP_LE: f"lv_b2d({a} <= {b})",
        ca.OP_EQ: f"lv_b2d({a} == {b})", ca.OP_NE: f"lv_b2d({a} != {b})", ca.OP_NOT: f"lv_b2d({a} == {zero})",
        ca.OP_AND: f"lv_b2d(({a} != {zero}) & ({b} != {zero}))",
        ca.OP_OR: f"lv_b2d(({a} != {zero}) | ({b} != {zero}))",
        ca.OP_IF_ELSE_ZERO: f"lv_sel({a} != {zero}, {b}, {zero})",
        ca.OP_FABS: f"(v4)((v4l){a} & ~(v4l)lv_splat(-0.0))",  # the sign bit cleared, as fabs
        ca.OP_FMIN: f"lv_sel({a} < {b}, {a}, lv_sel({b} == {b}, {b}, {a}))",
        ca.OP_FMAX: f"lv_sel({a} > {b}, {a}, lv_sel({b} == {b}, {b}, {a}))",
        ca.OP_SIGN: f"lv_sel({a} < {zero}, lv_splat(-1.0), lv_sel({a} > {zero}, lv_splat(1.0), {a}))",
        ca.OP_SQRT: f"lv_sqrt({a})", ca.OP_SIN: f"lv_sin({a})", ca.OP_COS: f"lv_cos({a})",
        ca.OP_ACOS: f"lv_acos({a})", ca.OP_POW: f"lv_pow({a}, {b})", ca.OP_CONSTPOW: f"lv_pow({a}, {b})",
    }
    if op not in table:
        raise RuntimeError(f"SX operation {op} has no lane form")
    return table[op]


def _lane_function(f) -> str:
    """``f`` (an SX casadi.Function) as ``lanes_<name>(arg, res)`` over lane-minor buffers."""
    import casadi as ca

    lines = [f"static void lanes_{f.name()}(const double* const* arg, double* const* res) {{",
             f"  v4 {', '.join(f'w{i}' for i in range(f.sz_w()))};"]
    for k in range(f.n_instructions()):
        op, ins, outs = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            lines.append(f"  w{outs[0]} = lv_load(arg[{ins[0]}] + LANES * {ins[1]});")
        elif op == ca.OP_OUTPUT:
            lines.append(f"  lv_store(res[{outs[0]}] + LANES * {outs[1]}, w{ins[0]});")
        elif op == ca.OP_CONST:
            lines.append(f"  w{outs[0]} = lv_splat({float(f.instruction_constant(k))!r});"
                         .replace("inf)", "INFINITY)").replace("nan)", "NAN)"))
        else:
            a = f"w{ins[0]}" if ins else ""
            b = f"w{ins[1]}" if len(ins) > 1 else ""
            lines.append(f"  w{outs[0]} = {_op(ca, op, a, b, None)};")
    lines.append("}")
    return "\n".join(lines)


def lane_source(parts: dict) -> str:
    """The lane versions of the loop's ``ctrl`` and ``rk4`` (C source), generated from their SX instructions in
    ``parts`` (by function name).
    """
    return _VEC_HEAD.format(lanes=LANES) + "\n".join(_lane_function(parts[name]) for name in ("ctrl", "rk4")) + "\n"


_DRIVER = r"""
#include <string.h>
#define N_STATE {n_state}
#define N_OUT {n_out}
#define N_REF {n_ref}
#define N_Q {n_q}
#define N_U {n_u}
#define N_PAR {n_par}
#define N_MEM (N_STATE - 2 * N_Q - 1)

/* set from Python on Ctrl-C (loop.interruptible): the run stops at its next check */
CASADI_SYMBOL_EXPORT volatile int tdcsym_stop = 0;

/* x0 (N_STATE, LANES), refs (n, N_REF) shared, par (N_PAR, LANES), outs (n, N_OUT, LANES): lane-minor */
CASADI_SYMBOL_EXPORT int tdcsym_run_lanes(const double* x0, const double* refs, const double* par, long n,
                                          long n_sub, double h, double* outs) {{
  double state[N_STATE * LANES], ref[N_REF * LANES], tau[N_U * LANES], mem[N_MEM * LANES + 1], halted[LANES];
  double x[2 * N_Q * LANES], xn[2 * N_Q * LANES], hv[LANES];
  memcpy(state, x0, sizeof(state));
  for (int l = 0; l < LANES; ++l) hv[l] = h;
  for (long k = 0; k < n; ++k) {{
    if (k % 256 == 0 && tdcsym_stop) return 4;
    for (int e = 0; e < N_REF; ++e)
      for (int l = 0; l < LANES; ++l) ref[e * LANES + l] = refs[N_REF * k + e];
    const double* ca_[3] = {{state, ref, par}};
    double* cr[4] = {{tau, mem, halted, outs + (size_t)N_OUT * LANES * k}};
    lanes_ctrl(ca_, cr);
    memcpy(x, state, sizeof(x));
    for (long i = 0; i < n_sub; ++i) {{
      const double* ra[3] = {{x, tau, hv}};
      double* rr[1] = {{xn}};
      lanes_rk4(ra, rr);
      memcpy(x, xn, sizeof(x));
    }}
    for (int l = 0; l < LANES; ++l) {{
      if (halted[l] != 0) {{ state[(N_STATE - 1) * LANES + l] = 1; continue; }}
      for (int e = 0; e < 2 * N_Q; ++e) state[e * LANES + l] = x[e * LANES + l];
      for (int e = 0; e < N_MEM; ++e) state[(2 * N_Q + e) * LANES + l] = mem[e * LANES + l];
      state[(N_STATE - 1) * LANES + l] = 0;
    }}
  }}
  return 0;
}}
"""


class _LaneRunner(_CRunner):
    """``tdcsym_run_lanes`` through ctypes (the GIL released while it runs)."""

    def __init__(self, path: str, n_out: int):
        super().__init__(path, n_out, "tdcsym_run_lanes")

    def __call__(self, x0: np.ndarray, refs: np.ndarray, par: np.ndarray, n_sub: int, h: float) -> np.ndarray:
        """x0 (LANES, N_STATE), par (LANES, N_PAR), refs (n, N_REF) → outputs (LANES, n, N_OUT)."""
        args = [np.ascontiguousarray(x0.T), np.ascontiguousarray(refs), np.ascontiguousarray(par.T)]
        out = self._call(args, n_sub, h, np.empty((refs.shape[0], self.n_out, LANES)))
        return out.transpose(2, 0, 1)


_RUNNERS: dict = {}


def lane_runner(structure: Structure) -> _LaneRunner | None:
    """The compiled lanes of ``structure`` (None without a C compiler: the scalar loop serves)."""
    if structure in _RUNNERS:
        return _RUNNERS[structure]
    cc = compiler()
    if cc is None:
        return None
    lay = layouts(structure)
    key = structure_key(structure, "lanes", LANES)
    driver = _DRIVER.format(n_state=_size(lay["state"]), n_out=_size(lay["output"]), n_ref=lay["ref"],
                            n_q=structure.plant.n, n_u=lay["u"], n_par=_size(lay["params"]))
    try:
        so = compile_shared(lambda: _parts(structure), f"tdcsym_lanes_{structure.controller}", key, cc, extra_c=driver,
                            transform=lambda code: code + lane_source(_parts(structure)), libs=("-lmvec", "-lm"))
        _RUNNERS[structure] = _LaneRunner(str(so), _size(lay["output"]))
    except (RuntimeError, OSError) as err:  # no libmvec, an unknown operation, …: the scalar loop serves
        warnings.warn(f"tdcsym: SIMD lanes unavailable ({str(err).splitlines()[0][:160]}); runs go one by one",
                      RuntimeWarning, stacklevel=3)
        _RUNNERS[structure] = None
    return _RUNNERS[structure]


def simulate_lanes(configs: list, metrics_only: bool = False) -> list:
    """``simulate`` for many runs, LANES at a time in lockstep (one per SIMD lane).

    Runs that share a structure and their inputs' timing (T, the plant step, the sample count and the reference) go
    together; any other run goes through ``simulate``.

    Args:
        configs: the runs.
        metrics_only: return ``RunMetrics`` (the scalar results, no per-sample arrays: what sweeps keep).

    Returns:
        One result per configuration, in order.
    """
    configs = list(configs)
    results: list = [None] * len(configs)
    groups: dict = {}
    for i, c in enumerate(configs):
        groups.setdefault((structure_of(c), c.T, c.plant_dt, c.samples), []).append(i)
    for (structure, *_), members in groups.items():
        runner = lane_runner(structure)
        if runner is None or len(members) < 2:
            for i in members:
                results[i] = simulate_one(configs[i])  # a SimResult is a RunMetrics too
            continue
        for i in members:
            check_reachable(configs[i])
        feeds = {i: feed(configs[i]) for i in members}
        # runs share a reference only if it is the same array (it depends on the path, not on the gains)
        by_ref: dict = {}
        for i in members:
            by_ref.setdefault(feeds[i][2].tobytes(), []).append(i)
        for same in by_ref.values():
            for start in range(0, len(same), LANES):
                part = same[start:start + LANES]
                lanes = part + [part[-1]] * (LANES - len(part))  # pad with copies of the last run
                x0 = np.stack([feeds[i][4] for i in lanes])
                par = np.stack([feeds[i][3] for i in lanes])
                c0 = configs[part[0]]
                outs = runner(x0, feeds[part[0]][2], par, c0.substeps, c0.plant_dt)
                finish = _run_metrics if metrics_only else _result
                for lane, i in enumerate(part):
                    results[i] = finish(configs[i], feeds[i][0], feeds[i][1], outs[lane].T)
    return results
