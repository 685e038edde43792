"""The nominal loop state on the desired path: the state the compiled loop holds there (q, q̇ by inverse kinematics,
the remembered force that makes the law command the path's inverse-dynamics torque, Ẋ(t−T), the model-based laws'
D̂*, Ĥ*, the filter's and the delay queue's states), and the controller's Jacobian it is solved with.

``stability`` linearises the loop at these states; ``simulate`` starts a run on them (``SimConfig(start="orbit")``).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from ..build import compile_shared, compiler
from ..compiled import numeric
from ..control import MODEL_BASED, NUMPY, recursion_matrix
from ..trajectory import follow_path
from .config import SimConfig
from .inputs import KINEMATICS, _inputs, _orientation_target, parameters, references, trajectory
from .layout import _size
from .loop import _parts
from .structure import Structure, layouts, structure_key, structure_of

__all__ = ["C_FLAGS", "PATH_TERMS", "WORK", "c_function", "controller_jacobian", "ctrl_jacobian", "ctrl_runner",
           "feed", "nominal", "nominal_states"]

# -O1 for the linearisation's objects: the RK4 Jacobian is large and gcc's -O2/-O3 time grows with the square of
# a function's size (measured on a UR5's step differentiated at once: -O1 19 s, -O2 211 s)
C_FLAGS = ("-O1",)


# a generated function's work arrays, sized by its own _work (the drivers below start with it): arg and res as long
# as it asks (sz_arg, sz_res), not only its inputs and outputs: an MX function passes the rest to those it calls
WORK = """  casadi_int sz[4];
  {f}_work(sz, sz + 1, sz + 2, sz + 3);
  const double** arg = (const double**)malloc(sizeof(double*) * (size_t)(1 + sz[0]));
  double** res = (double**)malloc(sizeof(double*) * (size_t)(1 + sz[1]));
  casadi_int* iw = (casadi_int*)malloc(sizeof(casadi_int) * (size_t)(1 + sz[2]));
  double* w = (double*)malloc(sizeof(double) * (size_t)(1 + sz[3]));
#define FREE_WORK free(arg); free(res); free(iw); free(w)
  if (!arg || !res || !iw || !w) {{ FREE_WORK; return 1; }}"""


def c_function(path: str, symbol: str, argtypes: list):
    """(the library, its function ``symbol`` returning int) through ctypes.

    Args:
        path: the shared object.
        symbol: the function's name in it.
        argtypes: its ctypes argument types.
    """
    import ctypes

    lib = ctypes.CDLL(path)
    f = getattr(lib, symbol)
    f.argtypes = argtypes
    f.restype = ctypes.c_int
    return lib, f


@lru_cache(maxsize=16)
def ctrl_jacobian(structure: Structure) -> ca.Function:
    """``ctrl_jac`` (x, ref, par) → (τ, memory, ∂(τ, memory)/∂x), differentiated from the loop's own ``ctrl``.

    Args:
        structure: the loop's structure (its law, options and plant).
    """
    ctrl = _parts(structure)["ctrl"]
    xs, ref, par = ctrl.sx_in()
    tau, mem, _, _ = ctrl(xs, ref, par)
    jac = ca.densify(ca.jacobian(ca.vertcat(tau, mem), xs))
    return ca.Function("ctrl_jac", [xs, ref, par], [tau, mem, jac], ["x", "ref", "par"], ["tau", "mem", "jac"])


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
        self._lib, self._f = c_function(path, "tdcsym_ctrl", [dp, dp, dp, ctypes.c_long, dp, dp, dp])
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
def ctrl_runner(structure: Structure):
    """The compiled controller Jacobian (one object per structure), or None without a C compiler."""
    cc = compiler()
    if cc is None:
        return None
    # the sizes from the layout, so that a cached object is loaded without differentiating the controller (~2 s)
    lay = layouts(structure)
    n_state, n = _size(lay["state"]), lay["u"]
    n_mem = n_state - 2 * structure.plant.n - 1  # the state without q, q̇ and the halt flag

    def build() -> dict[str, ca.Function]:
        f = ctrl_jacobian(structure)
        assert (f.size1_in(0), f.size1_in(1), f.size1_out(0), f.size1_out(1)) == (n_state, lay["ref"], n, n_mem)
        return {"ctrl_jac": f}

    so = compile_shared(build, f"tdcsym_ctrljac_{structure.controller}", structure_key(structure, "ctrl_jac"), cc,
                        flags=C_FLAGS, extra_c=_CTRL.format(n_state=n_state, n_out=n + n_mem, n_ref=lay["ref"], n_q=n,
                                                           work=WORK.format(f="ctrl_jac")))
    return _CtrlRunner(str(so), n_state, n + n_mem, n)


def controller_jacobian(config: SimConfig, states: np.ndarray, refs: np.ndarray, par: np.ndarray):
    """(τ (P, n), memory (P, n_mem), ∂(τ, memory)/∂x (P, n + n_mem, n_state)) at P states.

    Args:
        config: the configuration.
        states: the loop states (P, n_state).
        refs: their references (P, width).
        par: the loop's runtime parameters.
    """
    structure = structure_of(config)
    runner = ctrl_runner(structure)
    if runner is not None:
        return runner(states, refs, par)
    f = ctrl_jacobian(structure)  # CasADi's VM: slow, the same numbers to rounding
    out = [tuple(np.asarray(v) for v in f(x, r, par)) for x, r in zip(states, refs)]
    return (np.array([o[0].ravel() for o in out]), np.array([o[1].ravel() for o in out]),
            np.array([o[2] for o in out]))


def nominal_states(config: SimConfig, samples: np.ndarray, refs: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The nominal loop states and references of ``config`` at the sample indices ``samples`` (each ≥ 1) of its
    desired path (``refs``: those references, if already computed).
    """
    return nominal(config, samples, refs)[:2]


def nominal(config: SimConfig, samples: np.ndarray, refs: np.ndarray | None = None, par: np.ndarray | None = None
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
    (τ, memory, Jacobian) at the states).

    Args:
        config: the configuration.
        samples: the sample indices (each ≥ 1).
        refs: the run's references, if already made.
        par: the run's parameters, if already made.
    """
    samples = np.asarray(samples, dtype=int)
    if samples.min() < 1:
        raise ValueError("nominal_states: sample indices must be ≥ 1 (sample 0 has the start's memory)")
    n, m = config.n, config.m
    d = config.extras.delay  # with a delay the law commands now the torque the path needs d samples later
    path = joint_path(config, samples)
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
    tau, mem, jc = controller_jacobian(config, states, refs, par)
    # the command: the plant's input, or with a delay the queue's newest entry (the last n of the memory)
    cmd, dcmd = (mem[:, -n:], jc[:, -n:, block]) if d else (tau, jc[:, :n, block])
    # the law is affine in F(t−T) away from saturation: one Newton step solves it (PD remembers nothing: B = 0)
    states[:, block] += (np.linalg.pinv(dcmd) @ (targets - cmd)[:, :, None])[:, :, 0]
    evaluated = controller_jacobian(config, states, refs, par)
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


def joint_path(config: SimConfig, samples: np.ndarray) -> dict:
    """The desired path in the joints (``_joint_path``) at the samples ``samples``, the one before each and, with
    a delay of d samples, the d after: what ``nominal`` reads there.

    Args:
        config: the configuration.
        samples: the sample indices (each ≥ 1).
    """
    d = config.extras.delay
    around = np.unique(np.concatenate([samples - 1, *(samples + j for j in range(d + 1))]))
    return _joint_path(config.plant, config.task, config.path, config.T, config.duration,
                       tuple(int(k) for k in around),
                       None if config.task == "position" else tuple(_orientation_target(config).ravel()))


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
    config = SimConfig(robot=plant, task=task, trajectory=path, T=T, plant_dt=T)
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


def feed(config: SimConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t, X_d, refs, par, x0): what the compiled loop is fed for one run, started as ``config.start`` says: at rest
    (``simulator.inputs``), or with ``"orbit"`` on the path — the nominal state at sample N of the period, which is
    sample 0's (the path is periodic from t = 0)."""
    t, Xd, refs, par, x0 = _inputs(config)
    if config.start == "orbit":
        x0 = nominal(config, np.array([config.period_samples[1]]), None, par)[0][0]
    return t, Xd, refs, par, x0

