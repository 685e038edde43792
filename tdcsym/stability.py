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
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

from .build import CODE_HASH, compile_shared, compiler
from .compiled import numeric
from .floquet import finite, monodromy
from .params import ArmParameters
from .robot import Robot, as_robot
from .simulator.config import SimConfig
from .simulator.inputs import parameters
from .simulator.nominal import (
    C_FLAGS,
    PATH_TERMS,
    WORK,
    c_function,
    controller_jacobian,
    ctrl_runner,
    joint_path,
    nominal,
    nominal_states,
)
from .simulator.plant import forward_dynamics, rk4_step
from .simulator.structure import structure_of

__all__ = ["SampledStability", "sampled_stability", "one_sample_map", "plant_flow", "nominal_states", "lower_limit",
           "path_lower_limit", "precompile", "explain", "main"]


TRANSIENT_LIMIT = math.log(1e6)
"""The within-turn amplification (log) past which a periodic orbit that contracts over the turn is still not called
stable: a millionfold, so that a 1e-9 deviation (rounding, noise) leaves the linear regime (≥ 1e-3) before the turn
contracts it. Chosen on the arm (``floquet.window_growth``, measured: runs that track 4.4–7.0; runs that chatter,
started on the orbit too, 21.4 and 25.5)."""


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
    method: str = "frozen"
    """What decides ``stable``: ``"floquet"`` (the one-period transition along the loop's own periodic orbit,
    ``tdcsym.floquet``), ``"floquet (nominal path)"`` (its shooting did not converge: along the best state found),
    ``"finite"`` (a path that is not periodic: the transition over the run from the nominal state, ``floquet.finite``)
    or ``"frozen"`` (the test was asked for the frozen profile only: ρ_max < 1)."""
    floquet_log: float | None = None
    """log ρ(M) of the one-period transition M (``"finite"``: of the run's transition; None: not computed)."""
    floquet_rate: float | None = None
    """ρ(M)^(1/N), the contraction per sample along the orbit."""
    orbit_offset: float | None = None
    """The orbit's distance from the nominal path's state (relative, q and q̇)."""
    orbit_residual: float | None = None
    """‖Φ_N(x) − x‖ / (1 + ‖x‖) at the state the periodic test used: ≤ 1e-6 on an orbit found; larger where the
    shooting did not converge (e.g. a loop whose state does not return after a turn although its task does)."""
    period_samples: int | None = None
    """N, the samples of one period (``"finite"``: of the run tested)."""
    turn_growth: float | None = None
    """The largest amplification of a deviation within one period along the orbit (log; ``floquet.window_growth``):
    a periodic test is "stable" only where ρ(M) < 1 and this stays below ``TRANSIENT_LIMIT``."""

    @property
    def floquet_rho(self) -> float | None:
        """ρ(M) (inf past the float range; None: not computed)."""
        if self.floquet_log is None:
            return None
        return math.exp(self.floquet_log) if self.floquet_log < 700 else math.inf

    def summary(self) -> dict:
        """The scalar results as plain JSON-able values (an infinite ρ(M), rate or growth: None)."""
        def finite(v):
            return None if v is None or not math.isfinite(v) else v

        return {"stable": self.stable, "method": self.method, "floquet_rho": finite(self.floquet_rho),
                "floquet_log": finite(self.floquet_log), "floquet_rate": finite(self.floquet_rate),
                "orbit_offset": self.orbit_offset, "orbit_residual": finite(self.orbit_residual),
                "period_samples": self.period_samples,
                "turn_growth": finite(self.turn_growth), "rho_max": self.rho_max,
                "t_worst": self.t_worst, "fraction_unstable": self.fraction_unstable, "growth": self.growth,
                "window": list(self.window), "margin": finite(self.margin), "alpha_lower": self.alpha_lower,
                "bound41_max": self.bound41_max, "points": int(len(self.t)), "seconds": self.seconds}

    def line(self) -> str:
        """One line: the verdict and what decided it; the frozen profile (where the loop expands) beside it."""
        word = "stable" if self.stable else "unstable"
        frozen = (f"ρ_max = {self.rho_max:.6f} at t = {self.t_worst:.3f} s; ρ > 1 at "
                  f"{100 * self.fraction_unstable:.0f} % of the path")
        if self.method == "frozen":
            return (f"{word} (sampled-data test, frozen at {len(self.t)} points of the desired path): {frozen}; "
                    f"growth {self.growth:+.3g} (log ρ summed over {self.window[0]:.2f}–{self.window[1]:.2f} s)")
        if self.method == "finite":
            return (f"{word} (over this run, which is not periodic: the transition of its {self.period_samples} "
                    f"samples from the nominal state): ρ = e^{self.floquet_log:+.3g}, the largest growth within it "
                    f"e^{self.turn_growth:.3g} (limit e^{TRANSIENT_LIMIT:.3g}); frozen profile: {frozen}")
        along = "the loop's periodic orbit" if self.method == "floquet" else (
            f"the best state found: no periodic orbit was found, a turn leaves the loop's state "
            f"{self.orbit_residual:.2g} off (relative)")
        expands = (" — the loop expands there and contracts more elsewhere: the turn decides"
                   if self.fraction_unstable > 0 and self.stable else "")
        amplified = (f"; but within a turn a deviation grows by e^{self.turn_growth:.3g} (over the limit "
                     f"e^{TRANSIENT_LIMIT:.3g}): it leaves the linear regime first" if self.floquet_log < 0 and
                     self.turn_growth >= TRANSIENT_LIMIT else "")
        rho = ("∞: the loop is lost within a turn started on the path" if self.floquet_log == math.inf else
               f"e^{self.floquet_log:+.3g}, {self.floquet_rate:.6f} per sample")
        return (f"{word} (periodic test along {along}, {self.period_samples} samples a turn): ρ(M) = "
                f"{rho}{amplified}; frozen profile: {frozen}{expands}")


# --- the map and its Jacobian ----------------------------------------------------------------------------------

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
        self._lib, self._f = c_function(path, "tdcsym_flow", [dp, dp, ctypes.c_long, ctypes.c_long, ctypes.c_double,
                                                                dp, dp, dp])
        self._dp = dp

    def __call__(self, x0: np.ndarray, taus: np.ndarray, n_sub: int, h: float):
        P, n = x0.shape[0], self.n
        args = [np.ascontiguousarray(a, dtype=float) for a in (x0, taus)]
        xT, Px, Pu = np.empty((P, 2 * n)), np.empty((P, 2 * n, 2 * n)), np.empty((P, n, 2 * n))

        def part(lo: int, hi: int) -> int:
            return self._f(*(a[lo:hi].ctypes.data_as(self._dp) for a in args), hi - lo, n_sub, h,
                           *(b[lo:hi].ctypes.data_as(self._dp) for b in (xT, Px, Pu)))

        # the points are independent and ctypes releases the GIL: a turn's thousands of points on every core
        cores = min(len(os.sched_getaffinity(0)), 8) if P >= 1000 else 1
        edges = np.linspace(0, P, cores + 1).astype(int)
        if cores > 1:
            with ThreadPoolExecutor(cores) as pool:
                codes = list(pool.map(part, edges[:-1], edges[1:]))
        else:
            codes = [part(0, P)]
        if any(codes):
            raise RuntimeError(f"the compiled plant flow failed (code {max(codes)})")
        return xT, Px.transpose(0, 2, 1), Pu.transpose(0, 2, 1)  # column-major blocks → (P, rows, cols)


@lru_cache(maxsize=16)
def _flow_runner(plant):
    """The compiled flow of ``plant`` (one object per plant), or None without a C compiler."""
    cc = compiler()
    if cc is None:
        return None
    n = plant.n
    key = "|".join(("flow", CODE_HASH, plant.digest()))
    so = compile_shared(lambda: {"rk4_jac": _rk4_jacobian(plant)}, "tdcsym_flow", key, cc,
                        extra_c=_FLOW.format(n_q=n, work=WORK.format(f="rk4_jac")), flags=C_FLAGS)
    return _FlowRunner(str(so), n)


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
    tau, mem, jc = controller_jacobian(config, states, refs, par) if evaluated is None else evaluated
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


def precompile(configs) -> None:
    """Compile (or load) the test's code for the structure and plant of each of ``configs``, e.g. before a process
    pool forks: the controller's Jacobian, the plant's flow and the path's numerics.

    Args:
        configs: the configurations.
    """
    for c in configs:
        ctrl_runner(structure_of(c))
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


def _points(config: SimConfig, points: int) -> np.ndarray:
    """The samples of the path the test linearises at: ``points`` evenly spaced over the run (sample 0 excluded)."""
    N = config.samples
    return np.unique(np.round(np.linspace(1, N - 1, min(points, N - 1))).astype(int))


def path_lower_limit(config: SimConfig, points: int = 50) -> float | None:
    """``lower_limit`` at the test's own points of the desired path (the same value the test reports as
    ``alpha_lower``), without the test: for the bound line of a run that is not tested.

    Args:
        config: the configuration.
        points: the path's points (as ``sampled_stability``).
    """
    if config.controller not in ("tdc", "dob_nonmodel"):
        return None
    samples = _points(config, points)
    path = joint_path(config, samples)
    return lower_limit(config, float(path["lam_max"][[path["index"][int(k)] for k in samples]].max()))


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


def sampled_stability(config: SimConfig, points: int = 50, floquet: bool | None = None) -> SampledStability:
    """The sampled-data stability test: the loop's one-sample map linearised at points of the desired path.

    For a periodic path (``SimConfig.period_samples``) ``stable`` is decided by the one-period transition along the
    loop's own orbit (``tdcsym.floquet``: exact for the periodic loop, to first order); for a path that is not, by
    the transition over the run from the nominal state (``method = "finite"``: a statement about this run); the
    frozen profile (ρ_k at ``points`` points) says where it expands. With ``floquet=False``, by ρ_max < 1 alone,
    in the frozen-time, local sense stated in the module docstring.

    Args:
        config: the configuration (a payload or an encoder is refused).
        points: samples of the path tested (≥ 2).
        floquet: the transition tests (default: the periodic one for a periodic path, else the finite one; True
            refuses a path that is not periodic; False: the frozen profile alone).

    Returns:
        ``SampledStability``: its ``method`` says what decided ``stable``.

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
    samples = _points(config, points)
    par = parameters(config)
    states, refs, taus, lam, bound41, evaluated = nominal(config, samples, None, par)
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
    period = config.period_samples if floquet is not False else None
    if floquet and period is None:
        raise ValueError("the periodic test needs a periodic path (a circle whose period is a whole number of samples)")
    test = None
    if period is not None:
        first, n_period = period
        start = states if samples[0] == first else nominal(config, np.array([first]), None, par)[0]
        test = monodromy(config, start[0], first, n_period, one_sample_map)
    elif floquet is None:  # samples[0] is the run's first sample after the start
        test = finite(config, states[0], int(samples[0]), N - int(samples[0]), one_sample_map)
    stable = rho_max < 1 if test is None else bool(test.log_rho < 0 and test.growth < TRANSIENT_LIMIT)
    margin = 1 - rho_max if test is None else 1 - test.rate
    extra = {} if test is None else dict(method=test.method, floquet_log=test.log_rho, floquet_rate=test.rate,
                                         orbit_offset=None if test.method == "finite" else test.offset,
                                         orbit_residual=None if test.method == "finite" else test.residual,
                                         period_samples=test.samples, turn_growth=test.growth)
    return SampledStability(config, t, rho, rho_max, float(t[worst]), float(np.mean(rho > 1)), float(growth),
                            (float(t[i0]), float(t[i1])), stable, margin, lower_limit(config, lam),
                            bound41, time.perf_counter() - t0, **extra)


def explain(result, test: SampledStability) -> str | None:
    """One line on why a run and the test of the same configuration disagree (None where they agree): a stable
    orbit beside a run that its start-up throws off (or onto another branch), or a test that says "unstable" beside
    a run that tracks (the frozen profile is local; a redundant robot's posture); a run on a MuJoCo scene, which is
    not the plant the test linearised.

    Args:
        result: the run (``SimResult``).
        test: its test (``sampled_stability`` of the same configuration).
    """
    tracks = result.verdict == "tracks"
    if test.stable == tracks:
        return None
    if result.config.mjcf is not None:  # another plant than the one linearised: its own MJCF is the same one
        return (f"why they differ: the test linearises tdcsym's plant (the Robot's model); this run's plant is the "
                f"MuJoCo scene {Path(result.config.mjcf).name}, whose armature, friction, contacts or limits the "
                "model lacks — they move the stable range")
    if test.method == "finite":  # no orbit and no --start orbit: the test starts on the path, the run at rest
        return ("why they differ: the test follows this path from its nominal state (a run that is not periodic: "
                + (f"deviations die by its end), the run starts at rest and {result.verdict}: its start-up"
                   if test.stable else
                   f"a deviation grows by e^{test.turn_growth:.3g}), the run tracks: the growth is in directions "
                   "its error does not see, or its start-up damps it"))
    if test.stable:
        if result.branch_change is not None:
            return (f"why they differ: the orbit is stable, but this run's start-up flipped the joints to another "
                    f"inverse-kinematics branch at t = {result.branch_change:.2f} s (--start orbit runs the loop on "
                    "the path)")
        if result.verdict == "drifts" and result.settle_time is not None:
            return (f"why they differ: the orbit is stable; this run's start-up leaves the tolerance and is back "
                    f"within it after {result.settle_time:.2f} s (--start orbit runs the loop alone)")
        if result.verdict in ("drifts", "lost"):
            return ("why they differ: the orbit is stable to first order, but this run's start-up leaves its basin "
                    "(--start orbit runs the loop on the path)")
        return (f"why they differ: the orbit is stable to first order (a deviation grows by at most "
                f"e^{test.turn_growth:.3g} within a turn); this run {result.verdict}: saturation or friction, which "
                "the linearisation smooths, or a start-up outside its basin (--start orbit runs the loop on the path)")
    if test.method == "frozen":
        return (f"why they differ: the frozen test is local (ρ > 1 on {100 * test.fraction_unstable:.0f} % of the "
                "path) and the run tracks; a periodic path (a period of whole samples) gets the exact test")
    redundant = result.config.n > result.config.m
    return ("why they differ: " + (f"no periodic orbit was found (a turn leaves the state {test.orbit_residual:.2g} "
                                   "off), so the test is along the best state found; " if
                                   test.method != "floquet" else "") +
            (f"a redundant robot: the growing mode can be the posture's self-motion, which the task does not see "
             f"(K_null = {result.config.K_null:g}: raise --K-null)" if redundant else
             "the growth is slow against the run's length"))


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
        if cfg.physics == "mujoco":  # the test is of tdcsym's plant: said, not silently swapped
            print(f"{name}: the test linearises tdcsym's plant, not MuJoCo's (--physics mujoco runs in "
                  "python -m tdcsym.simulate)", file=sys.stderr)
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
