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

from .compiled import compile_shared, compiler
from .control import MODEL_BASED
from .params import ArmParameters
from .robot import Robot
from .simulator.config import SimConfig
from .simulator.layout import _layouts, _size
from .simulator.loop import (
    _inputs,
    _numeric,
    _orientation_target,
    _parts,
    _structure,
    structure_key,
    trajectory,
)
from .trajectory import follow_path

__all__ = ["SampledStability", "sampled_stability", "one_sample_map", "nominal_states", "lower_limit", "main"]


@dataclass(frozen=True)
class SampledStability:
    """The linearised one-sample map along the desired path (module docstring).

    ``t`` (s) and ``rho`` the points and ρ(A_k) there; ``rho_max`` at ``t_worst``; ``fraction_unstable`` the share of
    points with ρ > 1; ``growth`` the largest Σ log ρ over a stretch of the path, counted per sample (each point
    stands for the samples around it), over ``window`` = (t_start, t_end); ``stable`` ρ_max < 1; ``margin``
    1 − ρ_max; ``alpha_lower`` the lag model's lower α* limit (entry 41L) at the path's largest λ_max(D*) (Λ for a
    robot), None for PD; ``seconds`` what the test cost."""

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
    seconds: float

    def summary(self) -> dict:
        """The scalar results as plain JSON-able values."""
        return {"stable": self.stable, "rho_max": self.rho_max, "t_worst": self.t_worst,
                "fraction_unstable": self.fraction_unstable, "growth": self.growth, "window": list(self.window),
                "margin": self.margin, "alpha_lower": self.alpha_lower, "points": int(len(self.t)),
                "seconds": self.seconds}

    def line(self) -> str:
        """One line: the verdict, ρ_max and where, the unstable share, the growth."""
        word = "stable" if self.stable else "unstable"
        return (f"{word} (sampled-data test, {len(self.t)} points of the desired path): ρ_max = {self.rho_max:.6f} "
                f"at t = {self.t_worst:.3f} s; ρ > 1 at {100 * self.fraction_unstable:.0f} % of the path; "
                f"growth {self.growth:+.3g} (log, over {self.window[0]:.2f}–{self.window[1]:.2f} s)")


# --- the map and its Jacobian ----------------------------------------------------------------------------------

@lru_cache(maxsize=16)
def _jacobians(structure: tuple) -> dict[str, ca.Function]:
    """``ctrl_jac`` (x, ref, par) → (τ, memory, ∂(τ, memory)/∂x) and ``rk4_jac`` (x, τ, h) → (x⁺, ∂x⁺/∂x, ∂x⁺/∂τ),
    differentiated from the loop's own ``ctrl`` and ``rk4`` (dense, column-major, as the C driver reads them)."""
    parts = _parts(structure)
    ctrl, rk4 = parts["ctrl"], parts["rk4"]
    xs, ref, par = ctrl.sx_in()
    tau, mem, _, _ = ctrl(xs, ref, par)
    jac = ca.densify(ca.jacobian(ca.vertcat(tau, mem), xs))
    ctrl_jac = ca.Function("ctrl_jac", [xs, ref, par], [tau, mem, jac], ["x", "ref", "par"], ["tau", "mem", "jac"])
    x, u, h = rk4.sx_in()
    x_next = rk4(x, u, h)
    rk4_jac = ca.Function("rk4_jac", [x, u, h], [x_next, ca.densify(ca.jacobian(x_next, x)),
                                                 ca.densify(ca.jacobian(x_next, u))],
                          ["x", "tau", "h"], ["x_next", "jac_x", "jac_tau"])
    return {"ctrl_jac": ctrl_jac, "rk4_jac": rk4_jac}


# Φ and A = ∂Φ/∂x at P states: the controller's Jacobian, then the chain rule through the n_sub RK4 steps with τ
# held, S ← (∂x⁺/∂x) S + (∂x⁺/∂τ)(∂τ/∂x); A = [S; ∂memory/∂x] over the state without its halt flag.
_DRIVER = r"""
#include <stdlib.h>
#include <string.h>
#define NS {n_state}
#define NQ {n_q}
#define NX (2 * NQ)
#define NM (NS - NX - 1)
#define ND (NS - 1)
#define NR {n_ref}
#define NP {n_par}

CASADI_SYMBOL_EXPORT int tdcsym_phi(const double* states, const double* refs, const double* par, long P,
                                    long n_sub, double h, double* next, double* A) {{
  casadi_int sz[4], zr[4];
  ctrl_jac_work(sz, sz + 1, sz + 2, sz + 3);
  rk4_jac_work(zr, zr + 1, zr + 2, zr + 3);
  casadi_int* iw = (casadi_int*)malloc(sizeof(casadi_int) * (size_t)(1 + (sz[2] > zr[2] ? sz[2] : zr[2])));
  double* w = (double*)malloc(sizeof(double) * (size_t)(1 + (sz[3] > zr[3] ? sz[3] : zr[3])));
  double* jc = (double*)malloc(sizeof(double) * (size_t)((NQ + NM) * NS));
  double* S = (double*)malloc(sizeof(double) * (size_t)(NX * ND));
  double* S2 = (double*)malloc(sizeof(double) * (size_t)(NX * ND));
  if (!iw || !w || !jc || !S || !S2) {{ free(iw); free(w); free(jc); free(S); free(S2); return 1; }}
  double tau[NQ], mem[NM > 0 ? NM : 1], x[NX], xn[NX], jx[NX * NX], ju[NX * NQ];
  for (long p = 0; p < P; ++p) {{
    const double* st = states + NS * p;
    const double* ca_[3] = {{st, refs + NR * p, par}};
    double* cr[3] = {{tau, mem, jc}};
    if (ctrl_jac(ca_, cr, iw, w, 0)) {{ free(iw); free(w); free(jc); free(S); free(S2); return 2; }}
    memcpy(x, st, sizeof(x));
    for (int j = 0; j < ND; ++j) for (int i = 0; i < NX; ++i) S[i + NX * j] = (i == j);
    for (long k = 0; k < n_sub; ++k) {{
      const double* ra[3] = {{x, tau, &h}};
      double* rr[3] = {{xn, jx, ju}};
      if (rk4_jac(ra, rr, iw, w, 0)) {{ free(iw); free(w); free(jc); free(S); free(S2); return 3; }}
      for (int j = 0; j < ND; ++j)
        for (int i = 0; i < NX; ++i) {{
          double acc = 0;
          for (int l = 0; l < NX; ++l) acc += jx[i + NX * l] * S[l + NX * j];
          for (int l = 0; l < NQ; ++l) acc += ju[i + NX * l] * jc[l + (NQ + NM) * j];
          S2[i + NX * j] = acc;
        }}
      memcpy(S, S2, sizeof(double) * (size_t)(NX * ND));
      memcpy(x, xn, sizeof(x));
    }}
    double* out = next + NS * p;
    memcpy(out, x, sizeof(x));
    memcpy(out + NX, mem, sizeof(double) * NM);
    out[NS - 1] = 0;
    double* a = A + (size_t)ND * ND * p;  /* row-major (ND, ND) */
    for (int i = 0; i < ND; ++i)
      for (int j = 0; j < ND; ++j)
        a[ND * i + j] = i < NX ? S[i + NX * j] : jc[(NQ + i - NX) + (NQ + NM) * j];
  }}
  free(iw); free(w); free(jc); free(S); free(S2);
  return 0;
}}
"""


class _PhiRunner:
    """``tdcsym_phi`` through ctypes (the GIL released while it runs)."""

    def __init__(self, path: str, n_state: int):
        import ctypes

        self.n_state = n_state
        self._lib = ctypes.CDLL(path)
        f = self._lib.tdcsym_phi
        dp = ctypes.POINTER(ctypes.c_double)
        f.argtypes = [dp, dp, dp, ctypes.c_long, ctypes.c_long, ctypes.c_double, dp, dp]
        f.restype = ctypes.c_int
        self._f, self._dp = f, dp

    def __call__(self, states, refs, par, n_sub: int, h: float):
        P, d = states.shape[0], self.n_state - 1
        args = [np.ascontiguousarray(a, dtype=float) for a in (states, refs, par)]
        nxt, A = np.empty((P, self.n_state)), np.empty((P, d, d))
        rc = self._f(*(a.ctypes.data_as(self._dp) for a in args), P, n_sub, h, nxt.ctypes.data_as(self._dp),
                     A.ctypes.data_as(self._dp))
        if rc != 0:
            raise RuntimeError(f"the compiled one-sample map failed (code {rc})")
        return nxt, A


@lru_cache(maxsize=16)
def _phi(structure: tuple):
    """The compiled map (``_PhiRunner``), or None without a C compiler (then CasADi's VM serves)."""
    cc = compiler()
    if cc is None:
        return None
    plant, task, with_bound = structure[3], structure[6], structure[7]
    n = 3 if isinstance(plant, ArmParameters) else plant.n
    lay = _layouts(n, 3 if task == "position" else 6, with_bound)
    driver = _DRIVER.format(n_state=_size(lay["state"]), n_q=n, n_ref=lay["ref"], n_par=_size(lay["params"]))
    # -O1: the RK4 Jacobian is large (184k instructions for a UR5's pose task) and gcc's -O2/-O3 time grows with
    # the square of a function's size (measured there: -O1 19 s, -O2 211 s)
    so = compile_shared(lambda: _jacobians(structure), f"tdcsym_phi_{structure[0]}",
                        structure_key(structure, "phi"), cc, extra_c=driver, flags=("-O1",))
    return _PhiRunner(str(so), _size(lay["state"]))


def one_sample_map(config: SimConfig, states: np.ndarray, refs: np.ndarray,
                   par: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Φ_k of the compiled loop at P states at once: ``states`` (P, n_state) loop states (the layout of
    ``simulator.layout``), ``refs`` (P, width) the references of those samples; returns the next states (P, n_state)
    and A = ∂Φ/∂x (P, d, d) over the state without its halt flag (d = n_state − 1)."""
    structure = _structure(config)
    states = np.atleast_2d(np.asarray(states, dtype=float))
    refs = np.atleast_2d(np.asarray(refs, dtype=float))
    par = _inputs(config)[3] if par is None else np.asarray(par, dtype=float)
    runner = _phi(structure)
    if runner is not None:
        return runner(states, refs, par, config.substeps, config.plant_dt)
    return _vm_map(config, structure, states, refs, par)


def _vm_map(config: SimConfig, structure: tuple, states, refs, par) -> tuple[np.ndarray, np.ndarray]:
    """The same map in CasADi's virtual machine (no C compiler): slow, the same numbers."""
    f = _jacobians(structure)
    n, d = config.n, states.shape[1] - 1
    nxt, out = [], []
    for x0, ref in zip(states, refs):
        tau, mem, jc = (np.asarray(v) for v in f["ctrl_jac"](x0, ref, par))
        jc = jc[:, :d]
        x, S = x0[:2 * n], np.eye(2 * n, d)
        for _ in range(config.substeps):
            xn, jx, ju = (np.asarray(v) for v in f["rk4_jac"](x, tau, config.plant_dt))
            S = jx @ S + ju @ jc[:n]
            x = xn.ravel()
        nxt.append(np.concatenate([x, mem.ravel(), [0.0]]))
        out.append(np.vstack([S, jc[n:]]))
    return np.array(nxt), np.array(out)


# --- the nominal point on the desired path ---------------------------------------------------------------------

def _plant(config: SimConfig) -> ArmParameters | Robot:
    return config.params if config.robot is None else config.robot


def nominal_states(config: SimConfig, samples: np.ndarray, refs: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(loop states, references) at the sample indices ``samples`` (each ≥ 1) of the desired path: q by inverse
    kinematics along X_d from q0 (``trajectory.follow_path``), q̇ = J⁺Ẋ_d, q̈ = J⁺(Ẍ_d − J̇q̇); the memory of
    sample k − 1 as the law keeps it: F(t−T) from the inverse dynamics τ = Dq̈ + C + G + friction through
    (K_T J)⁻ᵀ ("commanded", "applied"; J⁻ᵀ for "torque"; J̄ᵀ in place of J⁻ᵀ for a redundant robot),
    Ẋ(t−T) = Ẋ_d(t−T), the exact Ẍ(t−T) = Ẍ_d(t−T), D̂*(t−T), Ĥ*(t−T) of the nominal model. ``refs``: the run's
    references (``simulator.loop._inputs``), if already made."""
    samples = np.asarray(samples, dtype=int)
    if samples.min() < 1:
        raise ValueError("nominal_states: sample indices must be ≥ 1 (sample 0 has the start's memory)")
    plant = _plant(config)
    num = _numeric(plant, config.task)
    n, m = config.n, config.m
    joint = _joint_path(plant, config.task, config.path, config.T, config.duration,
                        tuple(int(k) for k in np.unique(np.concatenate([samples, samples - 1]))),
                        None if config.task == "position" else tuple(_orientation_target(config).ravel()))

    model = _numeric(_structure(config)[4], config.task) if config.controller in MODEL_BASED else None
    kT = config.kT_torque
    refs_all = _inputs(config)[2] if refs is None else refs
    states = []
    for k in samples:
        q, qd = joint[int(k)][:2]
        qp, qdp, qddp, Jp_, vp, ap = joint[int(k) - 1]
        D, C, G = num.dynamics(qp, qdp)
        tau = D @ qddp + C + G + num.friction(qdp)
        applied = tau if config.memory == "torque" else tau / kT
        if n == m:
            F_prev = np.linalg.solve(Jp_.T, applied)
        else:  # J̄ᵀ = Λ J D⁻¹: the task force of a torque (JᵀF + a null-space part)
            F_prev = num.J_bar(qp).T @ applied
        Dhat, Hhat = np.zeros(m * m), np.zeros(m)
        if model is not None:
            if isinstance(plant, ArmParameters):
                Dhat, Hhat = model.D_star(qp).reshape(-1, order="F"), model.H_star(qp, qdp)
            else:
                Dhat, Hhat = model.Lambda(qp).reshape(-1, order="F"), model.task_bias(qp, qdp)
        states.append(np.concatenate([q, qd, F_prev, vp, ap, Dhat, Hhat, [0.0]]))
    return np.array(states), refs_all[samples]


@lru_cache(maxsize=32)
def _joint_path(plant, task: str, path, T: float, duration: float, samples: tuple, R_d: tuple | None) -> dict:
    """Sample k → (q, q̇, q̈, J, Ẋ_d, Ẍ_d) on the desired path (inverse kinematics by continuation from q0 over
    the samples and a coarse grid), once per plant, path and timing: an α* or k_T sweep reuses it."""
    num = _numeric(plant, task)
    config = SimConfig(robot=plant if isinstance(plant, Robot) else None, task=task, trajectory=path, T=T,
                       params=plant if isinstance(plant, ArmParameters) else ArmParameters())
    ks = np.asarray(samples)
    grid = np.unique(np.concatenate([np.linspace(0.0, duration, 51), ks * T]))
    Xd, Xd_d, Xd_dd = trajectory(config, grid)
    if isinstance(plant, Robot):
        lower, upper = (np.array([getattr(j, side) for j in plant.joints]) for side in ("lower", "upper"))
    else:
        lower, upper = np.full(3, -np.inf), np.full(3, np.inf)
    R = None if R_d is None else np.asarray(R_d).reshape(3, 3)
    q_path = follow_path(num, np.asarray(plant.q0), Xd, R, grid, lower, upper, "stability: the desired path")
    at = {round(float(t) / T): i for i, t in enumerate(grid)}
    out = {}
    for k in samples:
        i = at[k]
        q = q_path[i]
        J = num.J(q)
        v, a = Xd_d[i], Xd_dd[i]
        if task == "pose":  # ω_d = 0, ω̇_d = 0: the orientation is held
            v, a = np.concatenate([v, np.zeros(3)]), np.concatenate([a, np.zeros(3)])
        Jp = np.linalg.pinv(J)
        qd = Jp @ v
        out[k] = (q, qd, Jp @ (a - num.Jdot(q, qd) @ qd), J, v, a)
    return out


def lower_limit(config: SimConfig, lam_max: float) -> float | None:
    """The lag model's lower α* limit (entry 41L): α* > (K_P/K_D)·T·λ_max / k_T (k_T its largest joint value;
    k_T = 1 on the commanded acceleration, 27k), for the laws with a constant D̄*; None for PD and the model-based
    laws."""
    if config.controller not in ("tdc", "dob_nonmodel"):
        return None
    return config.Kp / config.Kd * config.T * lam_max / float(config.kT_torque.max())


def _lam_max(config: SimConfig, states: np.ndarray) -> float:
    """The largest λ_max(D*) (λ_max(Λ) for a robot) over the nominal states."""
    num = _numeric(_plant(config), config.task)
    n = config.n
    worst = 0.0
    for x in states:
        q = x[:n]
        M = num.D_star(q) if isinstance(_plant(config), ArmParameters) else num.Lambda(q)
        worst = max(worst, float(np.linalg.eigvalsh((M + M.T) / 2)[-1]))
    return worst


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
    """The sampled-data stability test of ``config`` at ``points`` samples of its desired path (module docstring);
    raises ValueError for fewer than 2 points or a path that leaves the workspace."""
    if not isinstance(config, SimConfig):
        raise TypeError(f"sampled_stability expects a SimConfig, got {type(config).__name__}")
    if isinstance(points, bool) or not isinstance(points, int) or points < 2:
        raise ValueError(f"points must be an integer ≥ 2, got {points!r}")
    t0 = time.perf_counter()
    N = config.samples
    samples = np.unique(np.round(np.linspace(1, N - 1, min(points, N - 1))).astype(int))
    _, _, refs_all, par, _ = _inputs(config)
    states, refs = nominal_states(config, samples, refs_all)
    _, A = one_sample_map(config, states, refs, par)
    rho = np.abs(np.linalg.eigvals(A)).max(axis=1)
    worst = int(np.argmax(rho))
    t = samples * config.T
    log_rho = np.log(np.maximum(rho, 1e-300))
    growth, i0, i1 = _growth(log_rho, (N - 1) / len(samples))
    lam = _lam_max(config, states)
    rho_max = float(rho[worst])
    return SampledStability(config, t, rho, rho_max, float(t[worst]), float(np.mean(rho > 1)), float(growth),
                            (float(t[i0]), float(t[i1])), rho_max < 1, 1 - rho_max, lower_limit(config, lam),
                            time.perf_counter() - t0)


def main(argv: list[str] | None = None) -> int:
    """``python -m tdcsym.stability [the simulate options] [--points N] [--json]``: the test, one line (exit 0
    stable, 1 unstable, 2 a user error)."""
    import json
    import sys

    from .cli import UsageError, guard
    from .cli import prog as cli_prog
    from .simulator.cli import config_from_args, parser

    name = cli_prog("tdcsym.stability")
    ap = parser(name, "The sampled-data stability test of one configuration: the loop's one-sample map "
                      "linearised along the desired path, without simulating (same options as simulate).",
                "Exit codes: 0 stable (ρ_max < 1), 1 unstable, 2 a bad option or value.", plot=False)
    ap.add_argument("--points", type=int, default=50, help="points of the desired path")
    a = ap.parse_args(argv)

    def work() -> int:
        cfg = config_from_args(a)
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
