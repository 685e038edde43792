"""Where a sampled-data TDC loop really goes unstable: the one-sample closed-loop map linearised on the desired path.

The loop the simulator runs is, per sample k, x_{k+1} = Φ_k(x_k): the controller sample (``ctrl``: the law, the
saturation, the memory F(t−T), Ẋ(t−T), …) then ``substeps`` RK4 steps of the plant with τ held (zero-order hold).
``sampled_stability`` linearises exactly that map — the same generated ``ctrl`` and ``rk4`` functions the compiled
loop is made of, differentiated by CasADi's AD and chained over the sub-steps — at ``points`` samples of the
*desired* path, without simulating: A_k = ∂Φ_k/∂x at the nominal state (q, q̇ from inverse kinematics along X_d
from q0; the remembered force from inverse dynamics under the law's memory convention; Ẋ(t−T) = Ẋ_d(t−T); the
model-based laws' D̂*, Ĥ* at t − T). Its spectral radius ρ_k says whether a small deviation from the path grows
over one sample there (ρ_k > 1) or shrinks.

This is a frozen-time test: it treats the loop near each point as if it stayed there. It is exact for the sampled
loop's local behaviour (T, K_P, K_D, α*, k_T, saturation where it is active, friction, the memory convention all
enter), sharper than the paper's (41), which keeps only I − D*⁻¹D̄* and drops the PD loop and T; but it does not see
losses driven by the start-up transient, and a slowly varying loop can grow over a window even where each ρ_k is
slightly below one (``growth`` measures that: the largest Σ log ρ_k over a stretch of the path, in samples).

Also here: the lower α* limit of the lag model (entry 41L of ``derivations``): treating the TDC estimate as a
first-order lag of time constant T·λ/(α* k_T) inside the PD loop, the characteristic cubic
τ_e s³ + s² + K_D s + K_P is Hurwitz iff α*·k_T > (K_P/K_D)·T·λ_max(D*) (Routh) — an approximation, reported beside
the test, never used to decide it. ``python -m tdcsym.stability`` takes the simulate command's options.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from .build import CODE_HASH, compile_shared, compiler
from .compiled import numeric
from .control import MODEL_BASED, NUMPY, recursion_matrix
from .params import ArmParameters
from .robot import Robot, as_robot
from .simulator.config import SimConfig
from .simulator.inputs import KINEMATICS, _orientation_target, parameters, references, trajectory
from .simulator.layout import _size
from .simulator.loop import _parts
from .simulator.plant import forward_dynamics, rk4_step
from .simulator.structure import Structure, layouts, structure_key, structure_of
from .trajectory import follow_path

__all__ = ["SampledStability", "sampled_stability", "one_sample_map", "plant_flow", "nominal_states", "lower_limit",
           "precompile", "main"]


@dataclass(frozen=True)
class SampledStability:
    """The linearised one-sample map along the desired path (module docstring).

    ``t`` (s) and ``rho`` the points and ρ(A_k) there; ``rho_max`` at ``t_worst``; ``fraction_unstable`` the share of
    points with ρ > 1; ``growth`` the largest Σ log ρ over a stretch of the path, counted per sample (each point
    stands for the samples around it), over ``window`` = (t_start, t_end); ``stable`` ρ_max < 1; ``margin``
    1 − ρ_max; ``alpha_lower`` the lag model's lower α* limit (entry 41L) at the path's largest λ_max(D*) (Λ for a
    robot), None for PD; ``bound41_max`` the paper's max ‖I − D*⁻¹J⁻ᵀK_TJᵀD̄*‖₂ at the same points (the
    simulator's ``bound_max`` is along the simulated run); ``seconds`` what the test cost; ``config`` the
    configuration tested."""

    config: SimConfig
    t: np.ndarray
    rho: np.ndarray
    rho_max: float
    t_worst: float
    fraction_unstable: float
    growth: float
    window: tuple[float, float]
    stable: bool
    margin: float
    alpha_lower: float | None
    bound41_max: float
    seconds: float

    def summary(self) -> dict:
        """The scalar results as plain JSON-able values."""
        return {"stable": self.stable, "rho_max": self.rho_max, "t_worst": self.t_worst,
                "fraction_unstable": self.fraction_unstable, "growth": self.growth, "window": list(self.window),
                "margin": self.margin, "alpha_lower": self.alpha_lower, "bound41_max": self.bound41_max,
                "points": int(len(self.t)),
                "seconds": self.seconds}

    def line(self) -> str:
        """One line: the verdict, ρ_max and where, the unstable share, the growth."""
        word = "stable" if self.stable else "unstable"
        return (f"{word} (sampled-data test, {len(self.t)} points of the desired path): ρ_max = {self.rho_max:.6f} "
                f"at t = {self.t_worst:.3f} s; ρ > 1 at {100 * self.fraction_unstable:.0f} % of the path; "
                f"growth {self.growth:+.3g} (log, over {self.window[0]:.2f}–{self.window[1]:.2f} s)")


# --- the map and its Jacobian ----------------------------------------------------------------------------------

@lru_cache(maxsize=16)
def _ctrl_jacobian(structure: Structure) -> ca.Function:
    """``ctrl_jac`` (x, ref, par) → (τ, memory, ∂(τ, memory)/∂x), differentiated from the loop's own ``ctrl``."""
    ctrl = _parts(structure)["ctrl"]
    xs, ref, par = ctrl.sx_in()
    tau, mem, _, _ = ctrl(xs, ref, par)
    jac = ca.densify(ca.jacobian(ca.vertcat(tau, mem), xs))
    return ca.Function("ctrl_jac", [xs, ref, par], [tau, mem, jac], ["x", "ref", "par"], ["tau", "mem", "jac"])


@lru_cache(maxsize=16)
def _rk4_jacobian(plant) -> ca.Function:
    """``rk4_jac`` (x, τ, h) → (x⁺, ∂x⁺/∂x, ∂x⁺/∂τ) of the loop's own RK4 step (dense, column-major).

    The loop's RK4 step (``rk4_step``) applied to the variational equations; each stage's ẋ = (q̇, q̈) and its
    Jacobian come from generated functions called four times, the Jacobian in three blocks ∂ẋ/∂q, ∂ẋ/∂q̇, ∂ẋ/∂τ:
    gcc's register allocation grows faster than a function's size (the Panda's step differentiated at once, as
    before: 7.7 MB of C, 45 s at -O1; this: 15 s, and half the run time). No task in it: without a payload the
    plant's step is the same for every task (one object per plant)."""
    f = forward_dynamics(plant)
    n = f.size1_in(0)
    q, qd, u = (ca.SX.sym(k, n) for k in ("q", "qd", "tau"))
    state = ca.vertcat(q, qd)
    xdot = ca.vertcat(qd, f(q, qd, u))
    value = ca.Function("xdot", [state, u], [xdot])
    blocks = [ca.Function(f"xdot_{k}", [state, u], [ca.densify(ca.jacobian(xdot, v))])
              for k, v in (("q", q), ("qd", qd), ("tau", u))]
    x, tau, h = ca.MX.sym("x", 2 * n), ca.MX.sym("tau", n), ca.MX.sym("h")
    hold = ca.DM.eye(3 * n)[2 * n:, :]  # ∂τ/∂(x, τ)
    d = 2 * n * 3 * n  # the entries of S = ∂x/∂(x, τ), carried beside x (column-major)

    def deriv(xs):  # (ẋ, Ṡ = ∂ẋ/∂(x, τ) S): the variational equations
        xx, S = xs[:2 * n], ca.reshape(xs[2 * n:], 2 * n, 3 * n)
        jac = ca.horzcat(*(block(xx, tau) for block in blocks))
        return ca.vertcat(value(xx, tau), ca.reshape(jac @ ca.vertcat(S, hold), d, 1))

    # plant_rk4's step (x⁺ the same arithmetic, to the last bit), on x and S(0) = [I 0]
    start = ca.reshape(ca.DM.eye(3 * n)[:2 * n, :], d, 1)
    out = rk4_step(deriv, ca.vertcat(x, start), h)
    S = ca.reshape(out[2 * n:], 2 * n, 3 * n)
    return ca.Function("rk4_jac", [x, tau, h], [out[:2 * n], S[:, :2 * n], S[:, 2 * n:]],
                       ["x", "tau", "h"], ["x_next", "jac_x", "jac_tau"])


# a generated function's work arrays, sized by its own _work (the drivers below start with it): arg and res as long
# as it asks (sz_arg, sz_res), not only its inputs and outputs: an MX function passes the rest to those it calls
_WORK = """  casadi_int sz[4];
  {f}_work(sz, sz + 1, sz + 2, sz + 3);
  const double** arg = (const double**)malloc(sizeof(double*) * (size_t)(1 + sz[0]));
  double** res = (double**)malloc(sizeof(double*) * (size_t)(1 + sz[1]));
  casadi_int* iw = (casadi_int*)malloc(sizeof(casadi_int) * (size_t)(1 + sz[2]));
  double* w = (double*)malloc(sizeof(double) * (size_t)(1 + sz[3]));
#define FREE_WORK free(arg); free(res); free(iw); free(w)
  if (!arg || !res || !iw || !w) {{ FREE_WORK; return 1; }}"""


def _c_function(path: str, symbol: str, argtypes: list):
    """(the library, its function ``symbol`` returning int) through ctypes."""
    import ctypes

    lib = ctypes.CDLL(path)
    f = getattr(lib, symbol)
    f.argtypes = argtypes
    f.restype = ctypes.c_int
    return lib, f


# The plant's flow over one sample with τ held (zero-order hold), and its sensitivities, at P points: n_sub RK4
# steps, Φx ← (∂x⁺/∂x) Φx, Φu ← (∂x⁺/∂x) Φu + ∂x⁺/∂τ. Column-major blocks per point.
_FLOW = r"""
#include <stdlib.h>
#include <string.h>
#define NQ {n_q}
#define NX (2 * NQ)

CASADI_SYMBOL_EXPORT int tdcsym_flow(const double* x0, const double* taus, long P, long n_sub, double h,
                                     double* xT, double* Px, double* Pu) {{
{work}
  double x[NX], xn[NX], jx[NX * NX], ju[NX * NQ], A[NX * NX], B[NX * NQ], A2[NX * NX], B2[NX * NQ];
  for (long p = 0; p < P; ++p) {{
    const double* tau = taus + NQ * p;
    memcpy(x, x0 + NX * p, sizeof(x));
    for (int i = 0; i < NX * NX; ++i) A[i] = (i % (NX + 1)) == 0;
    memset(B, 0, sizeof(B));
    for (long k = 0; k < n_sub; ++k) {{
      arg[0] = x, arg[1] = tau, arg[2] = &h;
      res[0] = xn, res[1] = jx, res[2] = ju;
      if (rk4_jac(arg, res, iw, w, 0)) {{ FREE_WORK; return 2; }}
      for (int j = 0; j < NX; ++j)
        for (int i = 0; i < NX; ++i) {{
          double acc = 0;
          for (int l = 0; l < NX; ++l) acc += jx[i + NX * l] * A[l + NX * j];
          A2[i + NX * j] = acc;
        }}
      for (int j = 0; j < NQ; ++j)
        for (int i = 0; i < NX; ++i) {{
          double acc = ju[i + NX * j];
          for (int l = 0; l < NX; ++l) acc += jx[i + NX * l] * B[l + NX * j];
          B2[i + NX * j] = acc;
        }}
      memcpy(A, A2, sizeof(A));
      memcpy(B, B2, sizeof(B));
      memcpy(x, xn, sizeof(x));
    }}
    memcpy(xT + NX * p, x, sizeof(x));
    memcpy(Px + NX * NX * p, A, sizeof(A));
    memcpy(Pu + NX * NQ * p, B, sizeof(B));
  }}
  FREE_WORK;
  return 0;
}}
"""


class _FlowRunner:
    """``tdcsym_flow`` through ctypes (the GIL released while it runs)."""

    def __init__(self, path: str, n: int):
        import ctypes

        self.n = n
        dp = ctypes.POINTER(ctypes.c_double)
        self._lib, self._f = _c_function(path, "tdcsym_flow", [dp, dp, ctypes.c_long, ctypes.c_long, ctypes.c_double,
                                                                dp, dp, dp])
        self._dp = dp

    def __call__(self, x0: np.ndarray, taus: np.ndarray, n_sub: int, h: float):
        P, n = x0.shape[0], self.n
        args = [np.ascontiguousarray(a, dtype=float) for a in (x0, taus)]
        xT, Px, Pu = np.empty((P, 2 * n)), np.empty((P, 2 * n, 2 * n)), np.empty((P, n, 2 * n))
        rc = self._f(*(a.ctypes.data_as(self._dp) for a in args), P, n_sub, h,
                     *(b.ctypes.data_as(self._dp) for b in (xT, Px, Pu)))
        if rc != 0:
            raise RuntimeError(f"the compiled plant flow failed (code {rc})")
        return xT, Px.transpose(0, 2, 1), Pu.transpose(0, 2, 1)  # column-major blocks → (P, rows, cols)


# -O1: the RK4 Jacobian is large and gcc's -O2/-O3 time grows with the square of a function's size (measured on a
# UR5's step differentiated at once: -O1 19 s, -O2 211 s)
_FLAGS = ("-O1",)


@lru_cache(maxsize=16)
def _flow_runner(plant):
    """The compiled flow of ``plant`` (one object per plant), or None without a C compiler."""
    cc = compiler()
    if cc is None:
        return None
    n = plant.n
    key = "|".join(("flow", CODE_HASH, plant.digest()))
    so = compile_shared(lambda: {"rk4_jac": _rk4_jacobian(plant)}, "tdcsym_flow", key, cc,
                        extra_c=_FLOW.format(n_q=n, work=_WORK.format(f="rk4_jac")), flags=_FLAGS)
    return _FlowRunner(str(so), n)


# The controller's Jacobian at P states: one call, the GIL released.
_CTRL = r"""
#include <stdlib.h>
#define NS {n_state}
#define NO {n_out}
#define NR {n_ref}
#define NQ {n_q}

CASADI_SYMBOL_EXPORT int tdcsym_ctrl(const double* states, const double* refs, const double* par, long P,
                                     double* taus, double* mems, double* jacs) {{
{work}
  for (long p = 0; p < P; ++p) {{
    arg[0] = states + NS * p, arg[1] = refs + NR * p, arg[2] = par;
    res[0] = taus + NQ * p, res[1] = mems + (NO - NQ) * p, res[2] = jacs + (size_t)NO * NS * p;
    if (ctrl_jac(arg, res, iw, w, 0)) {{ FREE_WORK; return 2; }}
  }}
  FREE_WORK;
  return 0;
}}
"""


class _CtrlRunner:
    """``tdcsym_ctrl`` through ctypes."""

    def __init__(self, path: str, n_state: int, n_out: int, n: int):
        import ctypes

        self.n_state, self.n_out, self.n = n_state, n_out, n
        dp = ctypes.POINTER(ctypes.c_double)
        self._lib, self._f = _c_function(path, "tdcsym_ctrl", [dp, dp, dp, ctypes.c_long, dp, dp, dp])
        self._dp = dp

    def __call__(self, states, refs, par):
        P = states.shape[0]
        args = [np.ascontiguousarray(a, dtype=float) for a in (states, refs, par)]
        tau, mem = np.empty((P, self.n)), np.empty((P, self.n_out - self.n))
        jac = np.empty((P, self.n_state, self.n_out))
        rc = self._f(*(a.ctypes.data_as(self._dp) for a in args), P,
                     *(b.ctypes.data_as(self._dp) for b in (tau, mem, jac)))
        if rc != 0:
            raise RuntimeError(f"the compiled controller Jacobian failed (code {rc})")
        return tau, mem, jac.transpose(0, 2, 1)  # column-major blocks → (P, n_out, n_state)


@lru_cache(maxsize=16)
def _ctrl_runner(structure: Structure):
    """The compiled controller Jacobian (one object per structure), or None without a C compiler."""
    cc = compiler()
    if cc is None:
        return None
    # the sizes from the layout, so that a cached object is loaded without differentiating the controller (~2 s)
    lay = layouts(structure)
    n_state, n = _size(lay["state"]), lay["u"]
    n_mem = n_state - 2 * structure.plant.n - 1  # the state without q, q̇ and the halt flag

    def build() -> dict[str, ca.Function]:
        f = _ctrl_jacobian(structure)
        assert (f.size1_in(0), f.size1_in(1), f.size1_out(0), f.size1_out(1)) == (n_state, lay["ref"], n, n_mem)
        return {"ctrl_jac": f}

    so = compile_shared(build, f"tdcsym_ctrljac_{structure.controller}", structure_key(structure, "ctrl_jac"), cc,
                        flags=_FLAGS, extra_c=_CTRL.format(n_state=n_state, n_out=n + n_mem, n_ref=lay["ref"], n_q=n,
                                                           work=_WORK.format(f="ctrl_jac")))
    return _CtrlRunner(str(so), n_state, n + n_mem, n)


_FLOWS: dict = {}  # (plant, task, n_sub, h, the states' and torques' bytes) → the flow: an α*, k_T sweep reuses it


def plant_flow(plant: Robot | ArmParameters, task: str, x0: np.ndarray, taus: np.ndarray, n_sub: int, h: float):
    """(x(T), ∂x(T)/∂x(0), ∂x(T)/∂τ) of the plant over one sample: the loop's RK4 sub-steps and their exact
    derivatives.

    Args:
        plant: the plant (the arm's parameters are taken as ``Robot.from_params``).
        task: the task (kept for the signature: the undisturbed plant's flow is the same for every task).
        x0: P start states (P, 2n).
        taus: the torques held over the sample (P, n).
        n_sub: RK4 sub-steps per sample.
        h: the sub-step (s).
    """
    plant = as_robot(plant)
    key = (plant, n_sub, h, x0.tobytes(), taus.tobytes())
    if key in _FLOWS:
        return _FLOWS[key]
    runner = _flow_runner(plant)
    if runner is not None:
        out = runner(x0, taus, n_sub, h)
    else:  # CasADi's VM: slow, the same numbers to rounding (libm's sin and cos, not libm.own_trig's)
        f = _rk4_jacobian(plant)
        n = taus.shape[1]
        parts = []
        for x, u in zip(x0, taus):
            A, B = np.eye(2 * n), np.zeros((2 * n, n))
            for _ in range(n_sub):
                xn, jx, ju = (np.asarray(v) for v in f(x, u, h))
                A, B, x = jx @ A, jx @ B + ju, xn.ravel()
            parts.append((x, A, B))
        out = tuple(np.array(v) for v in zip(*parts))
    if len(_FLOWS) > 64:
        _FLOWS.pop(next(iter(_FLOWS)))
    _FLOWS[key] = out
    return out


def _ctrl(config: SimConfig, states: np.ndarray, refs: np.ndarray, par: np.ndarray):
    """(τ (P, n), memory (P, n_mem), ∂(τ, memory)/∂x (P, n + n_mem, n_state)) at P states."""
    structure = structure_of(config)
    runner = _ctrl_runner(structure)
    if runner is not None:
        return runner(states, refs, par)
    f = _ctrl_jacobian(structure)  # CasADi's VM: slow, the same numbers to rounding
    out = [tuple(np.asarray(v) for v in f(x, r, par)) for x, r in zip(states, refs)]
    return (np.array([o[0].ravel() for o in out]), np.array([o[1].ravel() for o in out]),
            np.array([o[2] for o in out]))


def one_sample_map(config: SimConfig, states: np.ndarray, refs: np.ndarray, par: np.ndarray | None = None,
                   taus: np.ndarray | None = None, evaluated: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Φ_k of the compiled loop at P states at once, and its Jacobian.

    A = ∂Φ/∂x over the state without its halt flag (d = n_state − 1): the controller's Jacobian, then the plant's
    flow with τ held, A = [Φx [I 0] + Φu ∂τ/∂x; ∂memory/∂x].

    Args:
        config: the configuration (its law, options and plant).
        states: (P, n_state) loop states (the layout of ``simulator.layout``).
        refs: (P, width) the references of those samples.
        par: the loop's runtime parameters (default ``simulator.inputs.parameters(config)``).
        taus: the torques the law commands there, when known exactly (the nominal path's: then the flow is shared
            by every α*, k_T); they must equal the law's to 1e-9 (relative).
        evaluated: the law's (τ, memory, Jacobian) at these states, if already computed.

    Returns:
        (the next states (P, n_state), A (P, d, d)).

    Raises:
        ValueError: ``taus`` differ from the law's.
    """
    states = np.atleast_2d(np.asarray(states, dtype=float))
    refs = np.atleast_2d(np.asarray(refs, dtype=float))
    par = parameters(config) if par is None else np.asarray(par, dtype=float)
    n, d = config.n, states.shape[1] - 1
    tau, mem, jc = _ctrl(config, states, refs, par) if evaluated is None else evaluated
    if taus is not None:
        if np.abs(taus - tau).max() > 1e-9 * max(1.0, np.abs(tau).max()):
            raise ValueError("one_sample_map: the given torques are not the law's at these states")
        tau = np.ascontiguousarray(taus, dtype=float)
    xT, Px, Pu = plant_flow(config.plant, config.task, np.ascontiguousarray(states[:, :2 * n]), tau,
                            config.substeps, config.plant_dt)
    S = Pu @ jc[:, :n, :d]
    S[:, :, :2 * n] += Px
    A = np.concatenate([S, jc[:, n:, :d]], axis=1)
    return np.hstack([xT, mem, np.zeros((len(states), 1))]), A


def nominal_states(config: SimConfig, samples: np.ndarray, refs: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The nominal loop states and references of ``config`` at the sample indices ``samples`` (each ≥ 1) of its
    desired path (``refs``: those references, if already computed).
    """
    return _nominal(config, samples, refs)[:2]


def _nominal(config: SimConfig, samples: np.ndarray, refs: np.ndarray | None = None, par: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float, tuple]:
    """(loop states, references) at the sample indices ``samples`` (each ≥ 1) of the desired path: q by inverse
    kinematics along X_d from q0 (``trajectory.follow_path``), q̇ = J⁺Ẋ_d; Ẋ(t−T) = Ẋ_d(t−T), the exact
    Ẍ(t−T) = Ẍ_d(t−T), the nominal model's D̂*(t−T), Ĥ*(t−T); and the remembered force F(t−T) that makes the law
    command the inverse-dynamics torque τ = D q̈ + C + G + friction of the path at t (saturated at ±τ_max; solved
    by Newton on the law itself, least squares for a redundant robot): the state on the path that the loop holds
    there. With a computation delay of d samples the torque queue holds the path's torques at t … t + (d−1)T and
    the law is solved to command the one at t + dT; a filtered estimate holds Ẍ_d(t−T); disturbances and noise are
    inputs of the loop, zero on the nominal path (the test is of the undisturbed loop they act on).
    ``refs``, ``par``: the run's references (all N samples) and parameters (``simulator.inputs.references``,
    ``parameters``), if already made.
    Returns (states, refs, the law's torques there — the targets, or the law's own where it cannot reach them,
    e.g. PD — the largest λ_max(D*) (Λ for a robot) at the samples, the paper's (41) there, and the law's
    (τ, memory, Jacobian) at the states)."""
    samples = np.asarray(samples, dtype=int)
    if samples.min() < 1:
        raise ValueError("nominal_states: sample indices must be ≥ 1 (sample 0 has the start's memory)")
    plant = config.plant
    n, m = config.n, config.m
    d = config.extras.delay  # with a delay the law commands now the torque the path needs d samples later
    path = _joint_path(plant, config.task, config.path, config.T, config.duration,
                       tuple(int(k) for k in np.unique(np.concatenate([samples - 1, *(samples + j for j in
                                                                                       range(d + 1))]))),
                       None if config.task == "position" else tuple(_orientation_target(config).ravel()))
    now = np.array([path["index"][int(k)] for k in samples])
    before = np.array([path["index"][int(k) - 1] for k in samples])
    later = [np.array([path["index"][int(k) + j] for k in samples]) for j in range(d + 1)]
    refs = references(config, samples * config.T)[1] if refs is None else refs[samples]
    refs = refs.copy()
    # disturbances and noise are inputs: the nominal loop has none
    refs[:, layouts(structure_of(config))["ref_base"]:] = 0
    par = parameters(config) if par is None else par
    P = len(samples)
    Dhat, Hhat = np.zeros((P, m * m)), np.zeros((P, m))
    if config.controller in MODEL_BASED:
        model = numeric(structure_of(config).model, config.task)
        qp, qdp = path["q"][before], path["qd"][before]
        Dhat, Hhat = model.Lambda(qp).transpose(0, 2, 1).reshape(P, -1), model.task_bias(qp, qdp)
    tau_max = config.tau_max_vector
    queue = [np.clip(path["tau"][later[j]], -tau_max, tau_max) for j in range(d)]  # applied at t, …, t + (d−1)T
    states = np.hstack([path["q"][now], path["qd"][now], np.zeros((P, m)), path["v"][before], path["a"][before],
                        Dhat, Hhat, *([path["a"][before]] if config.extras.filtered else []), *queue,
                        np.zeros((P, 1))])
    targets = np.clip(path["tau"][later[d]], -tau_max, tau_max)
    block = slice(2 * n, 2 * n + m)  # F(t−T) in the state
    tau, mem, jc = _ctrl(config, states, refs, par)
    # the command: the plant's input, or with a delay the queue's newest entry (the last n of the memory)
    cmd, dcmd = (mem[:, -n:], jc[:, -n:, block]) if d else (tau, jc[:, :n, block])
    # the law is affine in F(t−T) away from saturation: one Newton step solves it (PD remembers nothing: B = 0)
    states[:, block] += (np.linalg.pinv(dcmd) @ (targets - cmd)[:, :, None])[:, :, 0]
    evaluated = _ctrl(config, states, refs, par)
    tau = evaluated[0]
    if d:  # the plant receives the queue's head, exactly the path's torque at t
        taus = queue[0]
    else:
        reached = np.abs(tau - targets).max(axis=1) <= 1e-9 * max(1.0, np.abs(targets).max())
        taus = np.where(reached[:, None], targets, tau)
    # (41) on the path: A = I − J D⁻¹ K_T Jᵀ D̄* (= I − D*⁻¹J⁻ᵀK_TJᵀD̄* for a square J; Λ⁻¹ in place of D*⁻¹)
    J = path["J"][now]
    gain = path["JDinv"][now] @ (config.kT_torque[:, None] * np.transpose(J, (0, 2, 1)))
    A = recursion_matrix(gain, np.diag(config.alpha_vector), m, NUMPY)
    bound41 = float(np.linalg.norm(A, 2, axis=(1, 2)).max())
    return states, refs, taus, float(path["lam_max"][now].max()), bound41, evaluated


# what the nominal path reads of a robot's numerics: an object of its own (as the simulator's start has), without
# C_mat, μ + p, J̄ — most of the whole object's compile
PATH_TERMS = (*KINEMATICS, "Jdot", "dynamics", "Lambda", "friction")


@lru_cache(maxsize=32)
def _joint_path(plant, task: str, path, T: float, duration: float, samples: tuple, R_d: tuple | None) -> dict:
    """The desired path at the sample indices ``samples`` (sorted): arrays, one row per sample, of q, q̇, q̈ (inverse
    kinematics by continuation from q0 over the samples and a coarse grid, q̇ = J⁺Ẋ_d, q̈ = J⁺(Ẍ_d − J̇q̇)), J,
    Ẋ_d, Ẍ_d (with ω_d = ω̇_d = 0 for the pose task), τ = D q̈ + C + G + friction (the inverse dynamics), λ_max of
    D* (Λ for a robot) and J D⁻¹; ``index`` maps a sample to its row. Once per plant, path and timing: an α* or
    k_T sweep reuses it."""
    num = numeric(plant, task, PATH_TERMS)
    config = SimConfig(robot=plant, task=task, trajectory=path, T=T)
    ks = np.asarray(samples)
    grid = np.unique(np.concatenate([np.linspace(0.0, duration, 51), ks * T]))
    Xd, Xd_d, Xd_dd = trajectory(config, grid)
    lower, upper = (np.array([getattr(j, side) for j in plant.joints]) for side in ("lower", "upper"))
    R = None if R_d is None else np.asarray(R_d).reshape(3, 3)
    q_path = follow_path(num, np.asarray(plant.q0), Xd, R, grid, lower, upper, "stability: the desired path")
    rows = np.searchsorted(grid, ks * T)
    q, v, a = q_path[rows], Xd_d[rows], Xd_dd[rows]
    if task == "pose":  # the orientation is held
        v, a = np.hstack([v, np.zeros_like(v)]), np.hstack([a, np.zeros_like(a)])
    J = num.J(q)
    Jp = np.linalg.pinv(J)
    qd = (Jp @ v[:, :, None])[:, :, 0]
    qdd = (Jp @ (a - (num.Jdot(q, qd) @ qd[:, :, None])[:, :, 0])[:, :, None])[:, :, 0]
    D, C, G = num.dynamics(q, qd)
    M = num.Lambda(q)
    return {"index": {int(k): i for i, k in enumerate(ks)}, "q": q, "qd": qd, "J": J, "v": v, "a": a,
            "tau": (D @ qdd[:, :, None])[:, :, 0] + C + G + num.friction(qd),
            "lam_max": np.linalg.eigvalsh((M + np.transpose(M, (0, 2, 1))) / 2)[:, -1],
            "JDinv": np.transpose(np.linalg.solve(D, np.transpose(J, (0, 2, 1))), (0, 2, 1))}


def precompile(configs) -> None:
    """Compile (or load) the test's code for the structure and plant of each of ``configs``, e.g. before a process
    pool forks: the controller's Jacobian, the plant's flow and the path's numerics.

    Args:
        configs: the configurations.
    """
    for c in configs:
        _ctrl_runner(structure_of(c))
        _flow_runner(c.plant)
        numeric(c.plant, c.task, PATH_TERMS)


def lower_limit(config: SimConfig, lam_max: float) -> float | None:
    """The lag model's lower α* limit (entry 41L): α* > (K_P/K_D)·T·λ_max / k_T.

    k_T is its largest joint value (k_T = 1 on the commanded acceleration, 27k).

    Args:
        config: the configuration (its gains, T, k_T, law).
        lam_max: the path's largest λ_max(D*) (Λ for a robot).

    Returns:
        The limit for the laws with a constant D̄*; None for PD and the model-based laws.
    """
    if config.controller not in ("tdc", "dob_nonmodel"):
        return None
    return config.Kp / config.Kd * config.T * lam_max / float(config.kT_torque.max())


def _growth(log_rho: np.ndarray, per_point: float) -> tuple[float, int, int]:
    """The largest sum of log ρ over consecutive points (Kadane), times the samples each point stands for."""
    best, start, end = -math.inf, 0, 0
    run, run_start = 0.0, 0
    for i, v in enumerate(log_rho):
        if run <= 0:
            run, run_start = v, i
        else:
            run += v
        if run > best:
            best, start, end = run, run_start, i
    return best * per_point, start, end


def sampled_stability(config: SimConfig, points: int = 50) -> SampledStability:
    """The sampled-data stability test: the loop's one-sample map linearised at points of the desired path.

    Args:
        config: the configuration (a payload or an encoder is refused).
        points: samples of the path tested (≥ 2).

    Returns:
        ``SampledStability``: ρ_max < 1 is "stable" in the frozen-time, local sense stated in the module docstring.

    Raises:
        TypeError: ``config`` is not a ``SimConfig``.
        ValueError: fewer than 2 points, a payload or quantization, or a path that leaves the workspace.
    """
    if not isinstance(config, SimConfig):
        raise TypeError(f"sampled_stability expects a SimConfig, got {type(config).__name__}")
    if isinstance(points, bool) or not isinstance(points, int) or points < 2:
        raise ValueError(f"points must be an integer ≥ 2, got {points!r}")
    extras = config.extras
    if extras.payload or extras.quantized:
        # a payload changes the plant the nominal path is solved for; an encoder's rounding has no derivative
        raise ValueError("the sampled-data test does not model a payload or encoder quantization: test the "
                         "configuration without them")
    t0 = time.perf_counter()
    N = config.samples
    samples = np.unique(np.round(np.linspace(1, N - 1, min(points, N - 1))).astype(int))
    par = parameters(config)
    states, refs, taus, lam, bound41, evaluated = _nominal(config, samples, None, par)
    _, A = one_sample_map(config, states, refs, par, taus, evaluated)
    # coordinates that nothing reads (zero columns at every point: the memory a law does not use) add eigenvalues
    # 0 only (A is block triangular in them): the spectrum of the rest is the spectrum
    live = np.abs(A).max(axis=(0, 1)) > 0
    rho = np.abs(np.linalg.eigvals(A[:, live][:, :, live])).max(axis=1)
    worst = int(np.argmax(rho))
    t = samples * config.T
    log_rho = np.log(np.maximum(rho, 1e-300))
    growth, i0, i1 = _growth(log_rho, (N - 1) / len(samples))
    rho_max = float(rho[worst])
    return SampledStability(config, t, rho, rho_max, float(t[worst]), float(np.mean(rho > 1)), float(growth),
                            (float(t[i0]), float(t[i1])), rho_max < 1, 1 - rho_max, lower_limit(config, lam),
                            bound41, time.perf_counter() - t0)


def build_parser():
    """The parser of ``python -m tdcsym.stability``: the options of ``simulate`` and ``--points``."""
    from .cli import prog
    from .simulator.cli import parser

    ap = parser(prog("tdcsym.stability"), "The sampled-data stability test of one configuration: the loop's "
                "one-sample map linearised along the desired path, without simulating (same options as simulate).",
                "Exit codes: 0 stable (ρ_max < 1), 1 unstable, 2 a bad option or value.", plot=False)
    ap.add_argument("--points", type=int, default=50, help="points of the desired path")
    return ap


def main(argv: list[str] | None = None) -> int:
    """``python -m tdcsym.stability [the simulate options] [--points N] [--json]`` with ``argv``: the test, one
    line (exit 0 stable, 1 unstable, 2 a user error).
    """
    import json
    import sys

    from .cli import UsageError, guard
    from .simulator.cli import config_from_args

    ap = build_parser()
    name = ap.prog
    a = ap.parse_args(argv)

    def work() -> int:
        cfg = config_from_args(a)
        if a.points > cfg.samples - 1:  # the test has one point per sample at most: never cap a request silently
            raise UsageError(f"--points {a.points} is more than the run's {cfg.samples - 1} samples after the first")
        try:
            res = sampled_stability(cfg, a.points)
        except ValueError as err:
            raise UsageError(str(err)) from None
        if a.json:
            print(json.dumps(res.summary(), indent=1))
        else:
            print(res.line())
            if res.alpha_lower is not None:
                print(f"lower α* limit of the lag model (41L): α* > {res.alpha_lower:.4f} kg "
                      f"(α* = {cfg.alpha} {'>' if np.min(cfg.alpha_vector) > res.alpha_lower else '≤'} it)")
        sys.stdout.flush()
        return 0 if res.stable else 1

    return guard(name, work)


if __name__ == "__main__":
    import sys as _sys

    _sys.exit(main())
