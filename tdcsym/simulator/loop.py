"""The compiled closed loop: one controller sample (the law, the memory, the extras, the bound (41), the halt
checks) as a CasADi graph beside the plant's RK4 step, and the C driver that runs a whole run in one call."""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from tdcsym.derivations import base as b

from ..build import compile_shared, compiler
from ..compiled import called_solver, composes
from ..control import isotropic_recursion, null_space_torque, pose_errors, recursion_matrix, sample, torque_gain
from ..eigen3 import spectral_radius3, sym_eig3
from ..terms import plant_acceleration, spd_solve, task_size, turned_mobility
from .config import MAX_ERROR, MAX_QD, MIN_DET, SimConfig
from .layout import _size, _split
from .plant import _model_terms, _plant_terms, forward_dynamics, plant_rk4
from .structure import Structure, layouts, structure_key, structure_of


def _solved_once(solve):
    """``solve`` that returns the first result again for the same operands (the null space and the bound both
    take D⁻¹Jᵀ: one factorisation, also where it is a call that nothing would merge)."""
    done: list = []

    def once(A, B):
        for A0, B0, x in done:
            if A0.shape == A.shape and B0.shape == B.shape and ca.is_equal(A0, A, 1) and ca.is_equal(B0, B, 1):
                return x
        x = solve(A, B)
        done.append((A, B, x))
        return x
    return once


@lru_cache(maxsize=16)
def _parts(structure: Structure, outline: bool = False) -> dict[str, ca.Function]:
    """The closed loop's two compiled pieces: ``ctrl`` (one controller sample: τ, the memory for the next
    sample, the halt flag and the outputs) and ``rk4`` (one plant step of runtime length h). With ``outline``
    the controller calls its linear solves (``compiled.solve_kernel``: SX call nodes) instead of unrolling them."""
    controller, accel, memory, plant = structure.controller, structure.accel, structure.memory, structure.plant
    model_plant, kT_on, task, with_bound = structure.model, structure.kT_on, structure.task, structure.bound
    extras = structure.extras
    inp, t = _plant_terms(plant, task)
    n = inp["q"].shape[0]
    m = task_size(task)
    lay = layouts(structure)
    fun = {k: ca.Function(k, [inp["q"], inp["qd"]], [v]) for k, v in t.items()}
    solve_spd = _solved_once(called_solver("spd") if outline else spd_solve)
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
        tau_null, Jbar_T = null_space_torque(J, D, s["q"], s["qd"], p["q0"], p["K_null"], p["k_q"],
                                             solve_spd)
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
    # the true acceleration the plant starts the sample with (the "exact" memory): the plant's own equation; the
    # other estimates leave its slot of the memory at zero (one forward dynamics per sample saved)
    if accel == "exact":
        Xdd_now = true["J"] @ plant_acceleration(plant, true, q_true, qd_true, u_tau, mass) + true["Jdot"] @ qd_true
    else:
        Xdd_now = ca.SX.zeros(m, 1)
    # the bound (41): A = I − D*⁻¹ J⁻ᵀ K_T Jᵀ α = I − α J D⁻¹ K_T Jᵀ (no det J in it; Λ⁻¹ for a redundant
    # robot); for m = 3, the isotropic case below, else ‖A‖₂ from the eigenvalues of AᵀA, ρ(A) from the
    # characteristic cubic, λ_min(D*) = 1/λ_max(J D⁻¹ Jᵀ); for m ≠ 3 the two matrices go out and numpy takes the
    # eigenvalues
    mobility = J @ solve_spd(D, J.T)
    gain = kT_torque[0] * mobility if structure.isotropic else J @ solve_spd(D, KT @ J.T)
    # the mobility's eigenvalues (and det J) in the first joint's frame where that frame exposes a block (m = 3: the
    # closed forms below; m = 6 goes out as matrices)
    turned = (turned_mobility(lambda q_at: fun["J"](q_at, s["qd"]), s["q"], D, solve_spd)
              if with_bound and m == 3 else None)
    mobility_sym, J_det = turned if turned is not None else ((mobility + mobility.T) / 2, J)
    if not with_bound:
        bound = []
    elif m == 3 and structure.isotropic and isotropic_recursion(m):
        # D̄* = α*I, K_T = k_T I and the entry's A checked to be I − α*k_T J D⁻¹ Jᵀ: symmetric, so ‖A‖₂ = ρ(A) =
        # max |1 − α*k_T μ| over the extreme eigenvalues μ of J D⁻¹ Jᵀ, and λ_min(D*) = 1/μ_max
        mu = sym_eig3(mobility_sym)
        c = p["alpha"][0] * kT_torque[0]
        rho = ca.fmax(ca.fabs(1 - c * mu[0]), ca.fabs(1 - c * mu[2]))
        bound = [rho, rho, 1 / mu[2]]
    elif m == 3:
        lam_min = 1 / sym_eig3(mobility_sym)[2]
        A = recursion_matrix(gain, ca.diag(p["alpha"]), m)
        rho = spectral_radius3(A)
        ATA = A.T @ A
        norm2 = ca.sqrt(ca.fmax(0, sym_eig3((ATA + ATA.T) / 2)[2]))
        bound = [norm2, rho, lam_min]
    else:
        bound = [ca.reshape(mobility, m * m, 1), ca.reshape(gain, m * m, 1)]
    if n == m and m == 3:
        det_J = ca.det(J_det)
    else:  # the manipulability √det(J Jᵀ) = |Π R_ii| of Jᵀ = QR
        _, Rq = ca.qr(J_det.T)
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
    ctrl = ca.Function("ctrl", [xs, ref_all, par], ca.cse([u, memory_next, halted, out]))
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

/* set from Python on Ctrl-C (another thread): every run of this object stops at its next check */
CASADI_SYMBOL_EXPORT volatile int tdcsym_stop = 0;
#define STOP_EVERY 256

/* the run; with states != NULL also the loop's state before each sample and after the last ((n + 1) rows) */
static int run(const double* x0, const double* refs, const double* par, long n, long n_sub, double h,
               double* outs, double* states) {{
  casadi_int zc[4], zr[4];
  tdcsym_work(ctrl_work, zc);
  tdcsym_work(rk4_work, zr);
  /* arg and res as long as each function asks (an MX step passes the rest on to the plant it calls) */
  const double** ra = (const double**)malloc(sizeof(double*) * (size_t)(3 + zr[0]));
  double** rr = (double**)malloc(sizeof(double*) * (size_t)(1 + zr[1]));
  const double** ca_ = (const double**)malloc(sizeof(double*) * (size_t)(3 + zc[0]));
  double** cr = (double**)malloc(sizeof(double*) * (size_t)(4 + zc[1]));
  casadi_int* iw = (casadi_int*)malloc(sizeof(casadi_int) * (size_t)(1 + (zc[2] > zr[2] ? zc[2] : zr[2])));
  double* w = (double*)malloc(sizeof(double) * (size_t)(1 + (zc[3] > zr[3] ? zc[3] : zr[3])));
#define FREE_ALL free(ra); free(rr); free(ca_); free(cr); free(iw); free(w)
  if (!ra || !rr || !ca_ || !cr || !iw || !w) {{ FREE_ALL; return 1; }}
  double state[N_STATE], tau[N_U], mem[N_STATE - 2 * N_Q - 1], halted, x[2 * N_Q], xn[2 * N_Q];
  memcpy(state, x0, sizeof(state));
  for (long k = 0; k < n; ++k) {{
    if (k % STOP_EVERY == 0 && tdcsym_stop) {{ FREE_ALL; return 4; }}
    if (states) memcpy(states + (size_t)N_STATE * k, state, sizeof(state));
    ca_[0] = state; ca_[1] = refs + N_REF * k; ca_[2] = par;
    cr[0] = tau; cr[1] = mem; cr[2] = &halted; cr[3] = outs + N_OUT * k;
    if (ctrl(ca_, cr, iw, w, 0)) {{ FREE_ALL; return 2; }}
    if (halted != 0) {{ state[N_STATE - 1] = 1; continue; }}
    memcpy(x, state, sizeof(x));
    for (long i = 0; i < n_sub; ++i) {{
      ra[0] = x; ra[1] = tau; ra[2] = &h;
      rr[0] = xn;
      if (rk4(ra, rr, iw, w, 0)) {{ FREE_ALL; return 3; }}
      memcpy(x, xn, sizeof(x));
    }}
    memcpy(state, x, sizeof(x));
    memcpy(state + 2 * N_Q, mem, sizeof(mem));
    state[N_STATE - 1] = 0;
  }}
  if (states) memcpy(states + (size_t)N_STATE * n, state, sizeof(state));
  FREE_ALL;
  return 0;
}}

CASADI_SYMBOL_EXPORT int tdcsym_run(const double* x0, const double* refs, const double* par, long n,
                                    long n_sub, double h, double* outs) {{
  return run(x0, refs, par, n, n_sub, h, outs, NULL);
}}

CASADI_SYMBOL_EXPORT int tdcsym_run_states(const double* x0, const double* refs, const double* par, long n,
                                           long n_sub, double h, double* outs, double* states) {{
  return run(x0, refs, par, n, n_sub, h, outs, states);
}}
"""


CALL_PLANT_FROM = 1000
"""Plant instructions from which the compiled loop's RK4 calls the plant's function at its four stages instead of
inlining it four times: a quarter of the plant's C for gcc (the robots' plants are ~1000 (UR5) to ~7200 (n = 24)
instructions), at the cost of a call per stage; the paper's arm's few hundred stay inline."""


def _compiled_parts(structure: Structure) -> dict[str, ca.Function]:
    """The functions the C driver compiles: ``_parts``, with an RK4 that calls a large plant (``CALL_PLANT_FROM``)
    and, for a robot that ``compiled.composes``, a controller that calls a numeric LDLᵀ
    (gcc's time grows faster than a function's size: a 24-joint chain's controller is 13 k instructions so, 21 k
    with the factorisation unrolled; measured, its gcc 20 → 13 s and its call 9.3 → 13.7 µs of a 210 µs sample)."""
    # a copy: the lanes and the VM read _parts' SX step
    parts = dict(_parts(structure, composes(structure.plant, structure.task)))
    plant = forward_dynamics(structure.plant, structure.task, structure.extras.payload)
    if plant.n_instructions() >= CALL_PLANT_FROM:
        parts["rk4"] = plant_rk4(structure.plant, task=structure.task, payload=structure.extras.payload, calls=True)
    return parts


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
    so = compile_shared(lambda: _compiled_parts(structure), f"tdcsym_sim_{structure.controller}", key, cc,
                        extra_c=driver)
    return _CRunner(str(so), _size(lay["output"]))


def interruptible(call, lib):
    """``call()`` (a C run of ``lib``, the GIL released) so that Ctrl-C stops it: from the main thread the run goes
    on a helper thread while this one waits, and on KeyboardInterrupt it sets ``lib``'s ``tdcsym_stop`` (checked every
    ``STOP_EVERY`` samples), waits for the run to return and re-raises. Python delivers signals only to the main
    thread, and not while it is inside a C call: the plain call finished a 25 s run before Ctrl-C was seen."""
    import ctypes
    import threading

    if threading.current_thread() is not threading.main_thread():
        return call()  # a worker thread: the main thread is the one Ctrl-C reaches
    box: list = []
    worker = threading.Thread(target=lambda: box.append(call()), daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(0.05)
    except KeyboardInterrupt:
        stop = ctypes.c_int.in_dll(lib, "tdcsym_stop")
        stop.value = 1
        worker.join()
        stop.value = 0
        raise
    return box[0]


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
        def call() -> int:
            return self._f(*(a.ctypes.data_as(self._dp) for a in args), n, n_sub, h, out.ctypes.data_as(self._dp))

        rc = interruptible(call, self._lib)
        if rc != 0:
            raise RuntimeError(f"the compiled loop failed (code {rc})")
        return out

    def __call__(self, x0: np.ndarray, refs: np.ndarray, par: np.ndarray, n_sub: int, h: float) -> np.ndarray:
        args = [np.ascontiguousarray(a, dtype=float) for a in (x0, refs, par)]
        return self._call(args, n_sub, h, np.empty((refs.shape[0], self.n_out)))

    def states(self, x0: np.ndarray, refs: np.ndarray, par: np.ndarray, n_sub: int, h: float) -> np.ndarray:
        """The loop's state before each sample of ``refs`` and after the last ((N + 1, n_state)): the run from
        ``x0``, as ``__call__`` makes it (``tdcsym_run_states``)."""
        import ctypes

        f = self._lib.tdcsym_run_states
        f.argtypes = [self._dp] * 3 + [ctypes.c_long, ctypes.c_long, ctypes.c_double, self._dp, self._dp]
        f.restype = ctypes.c_int
        args = [np.ascontiguousarray(a, dtype=float) for a in (x0, refs, par)]
        n = refs.shape[0]
        out, states = np.empty((n, self.n_out)), np.empty((n + 1, len(args[0])))
        rc = interruptible(lambda: f(*(a.ctypes.data_as(self._dp) for a in args), n, n_sub, h,
                                     out.ctypes.data_as(self._dp), states.ctypes.data_as(self._dp)), self._lib)
        if rc != 0:
            raise RuntimeError(f"the compiled loop failed (code {rc})")
        return states


class _VMRunner:
    """The same loop in Python over CasADi's virtual machine (no C compiler: slow, but the same numbers to rounding:
    its sin and cos are libm's, the compiled loop's ``tdcsym.libm``'s, within one ulp)."""

    def __init__(self, parts: dict):
        self.ctrl, self.rk4 = parts["ctrl"], parts["rk4"]
        self.n_q = self.rk4.size1_in(0) // 2

    def __call__(self, x0, refs, par, n_sub, h):
        return self._run(x0, refs, par, n_sub, h)[0]

    def states(self, x0, refs, par, n_sub, h):
        """As ``_CRunner.states``."""
        return self._run(x0, refs, par, n_sub, h)[1]

    def _run(self, x0, refs, par, n_sub, h):
        state = np.array(x0, dtype=float)
        outs = np.empty((refs.shape[0], self.ctrl.size1_out(3)))
        states = np.empty((refs.shape[0] + 1, len(state)))
        for k in range(refs.shape[0]):
            states[k] = state
            tau, mem, halted, out = (np.asarray(v).ravel() for v in self.ctrl(state, refs[k], par))
            outs[k] = out
            if halted[0] != 0:
                state[-1] = 1
                continue
            x = state[:2 * self.n_q]
            for _ in range(n_sub):
                x = np.asarray(self.rk4(x, tau, h)).ravel()
            state = np.concatenate([x, mem, [0.0]])
        states[-1] = state
        return outs, states


def _loop_only(config: SimConfig, feed: tuple) -> np.ndarray:
    """The compiled run alone (thread-safe: its buffers are its own; the GIL is released)."""
    _, _, refs, par, x0 = feed
    return _runner(structure_of(config))(x0, refs, par, config.substeps, config.plant_dt)
