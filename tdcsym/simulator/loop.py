"""The compiled closed loop: the desired path, the plant (RK4 of any robot), one controller sample, the C driver
over a whole run, and what it is fed (T, N, gains, the trajectory are runtime inputs)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

from tdcsym import derivations as _derivations
from tdcsym.derivations import base as b

from .. import cache
from ..build import compile_shared, compiler
from ..compiled import numeric
from ..control import MODEL_BASED, null_space_torque, pose_errors, recursion_matrix, sample, torque_gain
from ..eigen3 import spectral_radius3, sym_eig3
from ..params import ArmParameters
from ..robot import Robot, as_robot
from ..terms import acceleration, derive_robot
from ..trajectory import Waypoints, check_path
from .config import MAX_ERROR, MAX_QD, MIN_DET, SimConfig
from .layout import NO_EXTRAS, LoopExtras, _layouts, _size, _split


def trajectory(config: SimConfig, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """X_d, Ẋ_d, Ẍ_d of ``config``'s path at the times ``t`` (arrays (N, 3)), as ``tdcsym.simulator`` defines them."""
    X0, anchor = _start(config)
    return config.path.sample(t, X0, anchor)


def _start(config: SimConfig) -> tuple[np.ndarray, np.ndarray]:
    """The tool's position at q0 and the circle's reference point (the shoulder: joint 2's origin)."""
    return _robot_start(config.plant)


@lru_cache(maxsize=64)
def _robot_start(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """A robot's tool position at q0 and its joint 2's origin there (once per robot: every run starts there)."""
    from ..kinematics import constants, terms

    q0 = np.asarray(robot.q0)
    t = terms(constants(robot, False), np.cos(q0), np.sin(q0), q0, np.zeros(robot.n))
    anchors = t["anchors"]
    start = np.asarray(t["fk"], dtype=float), np.asarray(anchors[min(1, len(anchors) - 1)], dtype=float)
    for a in start:
        a.flags.writeable = False  # shared by every run of the robot
    return start


# --- the compiled closed loop ----------------------------------------------------------------------

@dataclass(frozen=True)
class Structure:
    """What the compiled code depends on (hashable: the key of the compiled objects, and the seam between the
    loop, the lanes, the stability test and the sweeps). T, the sub-step count, the run length, gains, α*, k_T,
    the trajectory, the disturbances' and the noise's samples are runtime inputs."""

    controller: str
    """The law (``SimConfig.controller``)."""
    accel: str
    """How Ẍ(t−T) is estimated (``SimConfig.accel``)."""
    memory: str
    """The F(t−T) the law remembers (``SimConfig.memory``)."""
    plant: Robot
    """The plant (``SimConfig.plant``: the paper's arm is ``Robot.from_params``)."""
    model: Robot | None
    """The model-based laws' nominal model (the plant with every mass scaled by 1 + the mass error), or None."""
    kT_on: str
    """Where k_T acts (``SimConfig.kT_on``)."""
    task: str
    """``"position"`` or ``"pose"``."""
    bound: bool
    """Whether the loop computes the bound (41) along the run."""
    extras: LoopExtras = NO_EXTRAS
    """The disturbances, noise, payload, delay and filter the loop carries."""


def structure_of(config: SimConfig) -> Structure:
    """The ``Structure`` of ``config``: the laws, the options that change the graph, the plant, the controller's
    model, the task and the loop's extras."""
    plant = config.plant
    model = plant.scaled(1 + config.mass_error) if config.controller in MODEL_BASED else None
    return Structure(config.controller, config.accel, config.memory, plant, model, config.kT_on, config.task,
                     config.bound, config.extras)


PLANT_TERMS = ("fk", "J", "Jdot", "D", "C", "G", "friction")  # what the loop needs of the plant


def _plant_terms(plant: Robot, task: str) -> tuple[dict[str, ca.SX], dict[str, ca.SX]]:
    """(inputs q, qd, tau; the plant's terms as SX, with its tool orientation for the pose task), from its term
    source (``terms.derive_robot``: the exact derivation for the paper's arm)."""
    t = derive_robot(plant, task)
    names = (*PLANT_TERMS, "orientation")
    return {"q": t.q, "qd": t.qd, "tau": ca.SX.sym("tau", plant.n)}, {k: t.sx[k] for k in names}


def _model_terms(model: Robot, task: str) -> ca.Function:
    """The nominal model's D̂*, Ĥ* at (q, q̇): Λ and μ + p, eq. (3)'s D*, H* where J is square (entries 3Λ,
    3μ; the exact derivation's D*, H* for the paper's arm)."""
    t = derive_robot(model, task)
    return ca.Function("model", [t.q, t.qd], [t.sx["Lambda"], t.sx["task_bias"]])


def forward_dynamics(params: Robot | ArmParameters, task: str = "position", payload: bool = False) -> ca.Function:
    """``acceleration`` as a CasADi function of (q, q̇, u).

    Args:
        params: the plant.
        task: the task whose tool point carries a payload.
        payload: u = (τ, m_p) instead of u = τ.
    """
    params = as_robot(params)
    inp, t = _plant_terms(params, task)
    q, qd, tau = inp["q"], inp["qd"], inp["tau"]
    mass = ca.SX.sym("m_p") if payload else None
    u = tau if mass is None else ca.vertcat(tau, mass)
    qdd = acceleration(t, qd, tau, mass, params.gravity)
    return ca.Function("plant", [q, qd, u], [qdd], ["q", "qd", "u"], ["qdd"])


def rk4_step(deriv, x, h):
    """One classical RK4 step of ẋ = ``deriv(x)`` (SX or MX). Applied to the state with its sensitivities (the
    variational equations) it is the exact derivative of the step (``stability._rk4_jacobian``).

    Args:
        deriv: ẋ as a function of x.
        x: the state.
        h: the step.
    """
    k1 = deriv(x)
    k2 = deriv(x + h / 2 * k1)
    k3 = deriv(x + h / 2 * k2)
    k4 = deriv(x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def plant_rk4(params: Robot | ArmParameters, h: float | None = None, task: str = "position",
              payload: bool = False) -> ca.Function:
    """One RK4 step of the plant x = (q, q̇) under the input u held over the step (``forward_dynamics``).

    Args:
        params: the plant.
        h: the step (s); None: the step length is the function's third input.
        task: as ``forward_dynamics``.
        payload: as ``forward_dynamics``.
    """
    f_dyn = forward_dynamics(params, task, payload)
    n = f_dyn.size1_in(0)
    tau = ca.SX.sym("u", f_dyn.size1_in(2))
    x = ca.SX.sym("x", 2 * n)
    hs = ca.SX.sym("h") if h is None else h

    x_next = rk4_step(lambda xx: ca.vertcat(xx[n:], f_dyn(xx[:n], xx[n:], tau)), x, hs)
    if h is None:
        return ca.Function("rk4", [x, tau, hs], [x_next], ["x", "tau", "h"], ["x_next"])
    return ca.Function("rk4", [x, tau], [x_next], ["x", "tau"], ["x_next"])


@lru_cache(maxsize=16)
def _parts(structure: Structure) -> dict[str, ca.Function]:
    """The closed loop's two compiled pieces: ``ctrl`` (one controller sample: τ, the memory for the next
    sample, the halt flag and the outputs) and ``rk4`` (one plant step of runtime length h)."""
    controller, accel, memory, plant = structure.controller, structure.accel, structure.memory, structure.plant
    model_plant, kT_on, task, with_bound = structure.model, structure.kT_on, structure.task, structure.bound
    extras = structure.extras
    inp, t = _plant_terms(plant, task)
    n = inp["q"].shape[0]
    m = 3 if task == "position" else 6
    lay = _layouts(n, m, with_bound, extras)
    fun = {k: ca.Function(k, [inp["q"], inp["qd"]], [v]) for k, v in t.items()}
    model = _model_terms(model_plant, task) if model_plant is not None else None

    xs = ca.SX.sym("state", _size(lay["state"]))
    ref_all = ca.SX.sym("ref", lay["ref"])
    ref, dist = ref_all[:lay["ref_base"]], _split(ref_all[lay["ref_base"]:], lay["ref_extra"])
    par = ca.SX.sym("par", _size(lay["params"]))
    s, p = _split(xs, lay["state"]), _split(par, lay["params"])
    q_true, qd_true = s["q"], s["qd"]
    sensed = extras.noise or extras.quantized
    if sensed:  # the controller sees measured joints; the plant and outputs the true
        q_m, qd_m = (q_true + dist["noise_q"], qd_true + dist["noise_qd"]) if extras.noise else (q_true, qd_true)
        if extras.quantized:  # an encoder: the nearest multiple of the quantum 2π/counts
            q_m = p["quantum"] * ca.floor(q_m / p["quantum"] + 0.5)
        s = {**s, "q": q_m, "qd": qd_m}
    J = fun["J"](s["q"], s["qd"])
    X = fun["fk"](s["q"], s["qd"])
    Xdot = J @ s["qd"]
    Xdd_diff = (Xdot - s["Xdot_prev"]) / p["T"]
    # the filtered estimate: a first-order low-pass of the difference, exact discretisation β = 1 − e^(−2π f_c T)
    Xdd_filt = s["Xdd_filt"] + p["beta"] * (Xdd_diff - s["Xdd_filt"]) if accel == "filtered" else None
    Xdd_prev = {"difference": Xdd_diff, "exact": s["Xdd_exact"], "filtered": Xdd_filt}[accel]
    models = None
    if model is not None:
        Dhat, Hhat = model(s["q"], s["qd"])
        models = {b.D_hat: Dhat, b.H_hat: Hhat, b.D_hat_prev: ca.reshape(s["Dhat_prev"], m, m),
                  b.H_hat_prev: s["Hhat_prev"]}
    else:
        Dhat, Hhat = ca.SX.zeros(m, m), ca.SX.zeros(m, 1)
    D = fun["D"](s["q"], s["qd"])
    errors, e_o = None, None
    if m == 6:  # position and orientation: e_o = vex(R_d Rᵀ)/2 (control.pose_errors)
        errors, e_o = pose_errors(X, fun["orientation"](s["q"], s["qd"]), Xdot, ref)
    tau_null, Jbar_T = None, None
    if n > m:  # redundant: a posture torque through the dynamically consistent null space
        tau_null, Jbar_T = null_space_torque(J, D, s["q"], s["qd"], p["q0"], p["K_null"], p["k_q"])
    tau_k, F, e = sample(controller, J, X, Xdot, ref, Xdd_prev, s["F_prev"], p["alpha"], p["kT"], p["Kp"],
                         p["Kd"], p["tau_max"], models, kT_on, errors, tau_null)
    on_torque = torque_gain(controller, kT_on)
    kT_torque = p["kT"] if on_torque else ca.DM.ones(n)  # the K_T between F and τ (none for 27k)
    KT = ca.diag(kT_torque)

    def task_force(x):  # the F that the torque x would exert: J⁻ᵀx (square) or J̄ᵀx (redundant; J̄ᵀN = 0)
        return ca.solve(J.T, x) if Jbar_T is None else Jbar_T @ x

    F_mem = {"commanded": F, "applied": task_force(tau_k / kT_torque), "torque": task_force(tau_k)}[memory]
    # what reaches the plant: the torque computed `delay` samples ago (a queue in the state), the disturbances
    # (eq. (1): τ + τ_dis; eq. (3)'s F_dis through the true Jᵀ), and the payload's mass
    queue_next = []
    tau_applied = tau_k
    if extras.delay:
        tau_applied = s["tau_queue"][:n]
        queue_next = [ca.vertcat(s["tau_queue"][n:], tau_k)]
    # the plant's terms at the true state: the controller's own J and D unless it measures another state
    true = {k: fun[k](q_true, qd_true) for k in ("C", "G", "friction", "Jdot")}
    true |= {"J": fun["J"](q_true, qd_true), "D": fun["D"](q_true, qd_true)} if sensed else {"J": J, "D": D}
    u_tau = tau_applied
    if extras.joint_dis:
        u_tau = u_tau + dist["tau_dis"]
    if extras.task_dis:
        u_tau = u_tau + true["J"].T @ dist["F_dis"]
    mass = dist["payload"] if extras.payload else None
    u = u_tau if mass is None else ca.vertcat(u_tau, mass)
    # the true acceleration the plant starts the sample with (the "exact" memory): the plant's own equation
    qdd_now = acceleration(true, qd_true, u_tau, mass, plant.gravity)
    Xdd_now = true["J"] @ qdd_now + true["Jdot"] @ qd_true
    # the bound (41): A = I − D*⁻¹ J⁻ᵀ K_T Jᵀ α = I − α J D⁻¹ K_T Jᵀ (no det J in it; Λ⁻¹ for a redundant
    # robot); for m = 3 ‖A‖₂ from the eigenvalues of AᵀA, ρ(A) from the characteristic cubic,
    # λ_min(D*) = 1/λ_max(J D⁻¹ Jᵀ); otherwise the two matrices go out and numpy takes the eigenvalues
    mobility = J @ ca.solve(D, J.T)
    gain = J @ ca.solve(D, KT @ J.T)
    if not with_bound:
        bound = []
    elif m == 3:
        lam_min = 1 / sym_eig3((mobility + mobility.T) / 2)[2]
        A = recursion_matrix(gain, ca.diag(p["alpha"]), m)
        rho = spectral_radius3(A)
        ATA = A.T @ A
        norm2 = ca.sqrt(ca.fmax(0, sym_eig3((ATA + ATA.T) / 2)[2]))
        bound = [norm2, rho, lam_min]
    else:
        bound = [ca.reshape(mobility, m * m, 1), ca.reshape(gain, m * m, 1)]
    if n == m and m == 3:
        det_J = ca.det(J)
    else:  # the manipulability √det(J Jᵀ) = |Π R_ii| of Jᵀ = QR
        _, Rq = ca.qr(J.T)
        det_J = ca.fabs(ca.mtimes([Rq[i, i] for i in range(m)]))
    # instability, checked on the state at t_k (before the new torque acts)
    x_abs = ca.sum1(ca.fabs(xs[:2 * n]))
    finite = ca.logic_and(x_abs < 1e12, x_abs == x_abs)
    flag = ca.if_else(ca.logic_not(finite), 1,
                      ca.if_else(ca.norm_2(s["qd"]) > MAX_QD, 2,
                                 ca.if_else(ca.norm_2(e[0:3]) > MAX_ERROR, 3,
                                            ca.if_else(ca.fabs(det_J) < MIN_DET, 4, 0))))
    halted = ca.logic_or(s["halted"] > 0, flag > 0)
    memory_next = ca.vertcat(F_mem, Xdot, Xdd_now, ca.reshape(Dhat, m * m, 1), Hhat,
                             *([Xdd_filt] if Xdd_filt is not None else []), *queue_next)
    X_out = fun["fk"](q_true, qd_true) if sensed else X
    out = ca.vertcat(X_out, *([e_o] if e_o is not None else []), q_true, qd_true, tau_k, F, *bound, det_J,
                     ca.if_else(s["halted"] > 0, 9, flag))
    ctrl = ca.Function("ctrl", [xs, ref_all, par], [u, memory_next, halted, out])
    return {"ctrl": ctrl, "rk4": plant_rk4(plant, task=task, payload=extras.payload)}


# The driver: the whole run as one C call over preallocated numpy buffers (refs (N, N_REF) and outputs
# (N, n_out), row-major). Per sample: the controller, then n_sub RK4 steps of length h with τ held
# (zero-order hold); a halted run keeps its state, so the loop never computes on garbage.
_DRIVER = r"""
#include <stdlib.h>
#include <string.h>

#define N_STATE {n_state}
#define N_OUT {n_out}
#define N_REF {n_ref}
#define N_Q {n_q}
#define N_U {n_u}

static int tdcsym_work(int (*work)(casadi_int*, casadi_int*, casadi_int*, casadi_int*),
                       casadi_int* sz) {{
  return work(sz, sz + 1, sz + 2, sz + 3);
}}

CASADI_SYMBOL_EXPORT int tdcsym_run(const double* x0, const double* refs, const double* par, long n,
                                    long n_sub, double h, double* outs) {{
  casadi_int zc[4], zr[4];
  tdcsym_work(ctrl_work, zc);
  tdcsym_work(rk4_work, zr);
  casadi_int* iw = (casadi_int*)malloc(sizeof(casadi_int) * (size_t)(1 + (zc[2] > zr[2] ? zc[2] : zr[2])));
  double* w = (double*)malloc(sizeof(double) * (size_t)(1 + (zc[3] > zr[3] ? zc[3] : zr[3])));
  if (!iw || !w) {{ free(iw); free(w); return 1; }}
  double state[N_STATE], tau[N_U], mem[N_STATE - 2 * N_Q - 1], halted, x[2 * N_Q], xn[2 * N_Q];
  memcpy(state, x0, sizeof(state));
  for (long k = 0; k < n; ++k) {{
    const double* ca_[3] = {{state, refs + N_REF * k, par}};
    double* cr[4] = {{tau, mem, &halted, outs + N_OUT * k}};
    if (ctrl(ca_, cr, iw, w, 0)) {{ free(iw); free(w); return 2; }}
    if (halted != 0) {{ state[N_STATE - 1] = 1; continue; }}
    memcpy(x, state, sizeof(x));
    for (long i = 0; i < n_sub; ++i) {{
      const double* ra[3] = {{x, tau, &h}};
      double* rr[1] = {{xn}};
      if (rk4(ra, rr, iw, w, 0)) {{ free(iw); free(w); return 3; }}
      memcpy(x, xn, sizeof(x));
    }}
    memcpy(state, x, sizeof(x));
    memcpy(state + 2 * N_Q, mem, sizeof(mem));
    state[N_STATE - 1] = 0;
  }}
  free(iw);
  free(w);
  return 0;
}}
"""


# the generator's own code is part of the key: an edited law or loop never meets a stale object
_CODE_HASH = cache.source_hash(*Path(__file__).parent.parent.rglob("*.py"),
                               *Path(_derivations.__file__).parent.glob("*.py"))


@lru_cache(maxsize=64)
def _runner(structure: Structure):
    """The compiled driver of ``structure`` (loaded once per process), or a Python loop over CasADi's
    VM without a compiler."""
    cc = compiler()
    if cc is None:
        return _VMRunner(_parts(structure))
    key = structure_key(structure)
    lay = layouts(structure)
    driver = _DRIVER.format(n_state=_size(lay["state"]), n_out=_size(lay["output"]), n_ref=lay["ref"],
                            n_q=structure.plant.n, n_u=lay["u"])
    # the CasADi graph is built only when the object is not in the cache yet
    so = compile_shared(lambda: _parts(structure), f"tdcsym_sim_{structure.controller}", key, cc, extra_c=driver)
    return _CRunner(str(so), _size(lay["output"]))


def layouts(structure: Structure) -> dict:
    """The state, outputs, parameters and references of the loop of ``structure`` (``layout._layouts``)."""
    return _layouts(structure.plant.n, 3 if structure.task == "position" else 6, structure.bound,
                    structure.extras)


def structure_key(structure: Structure, *tags) -> str:
    """The cache key of code generated from ``structure`` (``tags`` name what is generated: lanes, Jacobians)."""
    s = structure
    return "|".join(map(str, (*tags, _CODE_HASH, s.plant.digest(), (s.controller, s.accel, s.memory),
                              (s.kT_on, s.task, s.bound, s.extras), s.model.digest() if s.model else "")))


class _CRunner:
    """``tdcsym_run`` (or another driver of the same signature) through ctypes: one call per run, the GIL
    released while it runs."""

    def __init__(self, path: str, n_out: int, symbol: str = "tdcsym_run"):
        import ctypes

        self.n_out = n_out
        lib = ctypes.CDLL(path)
        self._lib = lib
        f = getattr(lib, symbol)
        dp = ctypes.POINTER(ctypes.c_double)
        f.argtypes = [dp, dp, dp, ctypes.c_long, ctypes.c_long, ctypes.c_double, dp]
        f.restype = ctypes.c_int
        self._f, self._dp = f, dp

    def _call(self, args: list[np.ndarray], n_sub: int, h: float, out: np.ndarray) -> np.ndarray:
        n = args[1].shape[0]
        rc = self._f(*(a.ctypes.data_as(self._dp) for a in args), n, n_sub, h, out.ctypes.data_as(self._dp))
        if rc != 0:
            raise RuntimeError(f"the compiled loop failed (code {rc})")
        return out

    def __call__(self, x0: np.ndarray, refs: np.ndarray, par: np.ndarray, n_sub: int, h: float) -> np.ndarray:
        args = [np.ascontiguousarray(a, dtype=float) for a in (x0, refs, par)]
        return self._call(args, n_sub, h, np.empty((refs.shape[0], self.n_out)))


class _VMRunner:
    """The same loop in Python over CasADi's virtual machine (no C compiler: slow, but the same numbers)."""

    def __init__(self, parts: dict):
        self.ctrl, self.rk4 = parts["ctrl"], parts["rk4"]
        self.n_q = self.rk4.size1_in(0) // 2

    def __call__(self, x0, refs, par, n_sub, h):
        state = np.array(x0, dtype=float)
        outs = np.empty((refs.shape[0], self.ctrl.size1_out(3)))
        for k in range(refs.shape[0]):
            tau, mem, halted, out = (np.asarray(v).ravel() for v in self.ctrl(state, refs[k], par))
            outs[k] = out
            if halted[0] != 0:
                state[-1] = 1
                continue
            x = state[:2 * self.n_q]
            for _ in range(n_sub):
                x = np.asarray(self.rk4(x, tau, h)).ravel()
            state = np.concatenate([x, mem, [0.0]])
        return outs


def _initial_state(config: SimConfig) -> np.ndarray:
    plant = config.plant
    num = numeric(plant, config.task)
    n, m = config.n, config.m
    q0 = np.asarray(plant.q0, dtype=float)
    F0 = np.zeros(m)
    if config.start == "gravity":  # the force that holds the arm: J⁻ᵀ K_T⁻¹ G (J̄ᵀ for a redundant robot)
        G = num.G(q0) / config.kT_torque
        F0 = np.linalg.solve(num.J(q0).T, G) if n == m else num.J_bar(q0).T @ G
    Dhat0, Hhat0 = np.zeros(m * m), np.zeros(m)
    extras = config.extras
    if config.controller in MODEL_BASED:
        model = numeric(structure_of(config).model, config.task)
        Dhat0, Hhat0 = model.Lambda(q0).reshape(-1, order="F"), model.task_bias(q0, np.zeros(n))
    # a delayed loop starts with its queue full of the torque that holds F0 (zero, or the gravity torque)
    tau0 = config.kT_torque * (num.J(q0).T @ F0) if extras.delay and config.start == "gravity" else np.zeros(n)
    return np.concatenate([q0, np.zeros(n), F0, np.zeros(m), np.zeros(m), Dhat0, Hhat0,
                           np.zeros(m if extras.filtered else 0), np.tile(tau0, extras.delay), [0.0]])


def _orientation_target(config: SimConfig) -> np.ndarray:
    """R_d of the pose task: the Waypoints' R, or the tool's orientation at q0."""
    traj = config.trajectory
    if isinstance(traj, Waypoints) and traj.R is not None:
        return np.asarray(traj.R, dtype=float)
    return numeric(config.plant, config.task).orientation(np.asarray(config.plant.q0))


def references(config: SimConfig, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(X_d (N, 3), the loop's references (N, width)) of ``config`` at the times ``t``."""
    N = len(t)
    Xd, Xd_d, Xd_dd = trajectory(config, t)
    if config.m == 3:
        return Xd, np.hstack([Xd, Xd_d, Xd_dd, *perturbations(config, t)])
    # position, R_d (column-major, as CasADi reshapes), then (v_d, ω_d = 0) and (a_d, ω̇_d = 0)
    R_d = np.tile(_orientation_target(config).reshape(-1, order="F"), (N, 1))
    zero = np.zeros((N, 3))
    return Xd, np.hstack([Xd, R_d, Xd_d, zero, Xd_dd, zero, *perturbations(config, t)])


def perturbations(config: SimConfig, t: np.ndarray) -> list[np.ndarray]:
    """The per-sample inputs after the reference at the times ``t``, in the layout's ``ref_extra`` order: τ_dis,
    F_dis, the noise of q and q̇ (Gaussian, seeded by ``config.seed``: the same seed, the same sequence), the
    payload
    mass.
    """
    from ..disturbance import sampled

    extras, N, dis = config.extras, len(t), config.disturbance or ()
    cols = []
    if extras.joint_dis:
        cols.append(sampled(dis, t, config.n, config.m, "joint"))
    if extras.task_dis:
        cols.append(sampled(dis, t, config.n, config.m, "task"))
    if extras.noise:
        rng = np.random.default_rng(config.seed)
        cols += [rng.standard_normal((N, config.n)) * np.broadcast_to(np.asarray(std, dtype=float), (config.n,))
                 for std in (config.noise_q, config.noise_qd)]
    if extras.payload:
        mass, start = config.payload
        cols.append((mass * (np.asarray(t) >= start))[:, None])
    return cols


def parameters(config: SimConfig) -> np.ndarray:
    """The loop's runtime parameters of ``config`` (the layout's ``params``): α*, k_T, gains, τ_max, T, the
    null-space terms, the filter's β.
    """
    par = [config.alpha_vector, config.kT_vector, [config.Kp, config.Kd], config.tau_max_vector, [config.T]]
    if config.n > config.m:
        par += [[config.K_null, config.k_q], np.asarray(config.robot.q0)]
    if config.accel == "filtered":
        par.append([1 - math.exp(-2 * math.pi * config.accel_cutoff * config.T)])
    if config.quantization is not None:
        par.append([2 * math.pi / config.quantization])
    return np.concatenate(par)


def _inputs(config: SimConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t, X_d, refs (N, width), par, x0): what the compiled loop is fed for one run."""
    t = np.arange(config.samples) * config.T
    Xd, refs = references(config, t)
    return t, Xd, refs, parameters(config), _initial_state(config)


def check_reachable(config: SimConfig) -> None:
    """Refuse ``config`` (ValueError naming the path) if its path leaves the workspace or nears the singular set;
    a robot's path always, the paper's arm's when a trajectory is given (its default circle is Table 1's)."""
    if config.robot is not None or config.trajectory is not None:
        _checked_path(config.plant, config.task, config.path)


@lru_cache(maxsize=64)
def _checked_path(robot: Robot, task: str, path) -> None:
    """The path is reachable and away from the singular set (``trajectory.check_path``, 201 points)."""
    config = SimConfig(robot=robot, task=task, trajectory=path)
    t = np.linspace(0.0, config.duration, 201)
    Xd = trajectory(config, t)[0]
    num = numeric(robot, task)
    check_path(num, np.asarray(robot.q0), Xd, _orientation_target(config) if task == "pose" else None, t,
               np.array([j.lower for j in robot.joints]), np.array([j.upper for j in robot.joints]),
               f"SimConfig.trajectory ({robot.name}, {task} task)")


def _loop_only(config: SimConfig, feed: tuple) -> np.ndarray:
    """The compiled run alone (thread-safe: its buffers are its own; the GIL is released)."""
    _, _, refs, par, x0 = feed
    return _runner(structure_of(config))(x0, refs, par, config.substeps, config.plant_dt)
