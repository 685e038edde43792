"""The loop on MuJoCo's plant (``SimConfig(physics="mujoco")``): the same compiled controller sample at T — the
loop's own ``ctrl``, from its compiled object — the zero-order hold, and the plant stepped by MuJoCo
(``mj_step`` ``substeps`` times per sample at ``timestep = plant_dt``, its integrator), the torque held as
``qfrc_applied`` on the robot's joints. One C loop calls both through function pointers (the controller's from
the loop's object, ``mj_step`` from the ``libmujoco`` the Python package loaded), so it compiles against no
MuJoCo header and costs the controller and MuJoCo's steps alone.

The plant is the robot's own MJCF (``Robot.to_mjcf``: RK4, contacts and joint-limit constraints off, the same
armature, damping and friction — tdcsym's plant in another engine, for sim-to-sim) or a scene (``SimConfig.mjcf``:
the robot's joints found by name; its integrator, contacts and limits as the file says; its own actuators switched
off, since the controller drives the joints). Joints of the scene that are not the robot's (a gripper's fingers, free
objects) start at the scene's reference and move as MuJoCo says.
"""

from __future__ import annotations

import copy
import ctypes
from functools import lru_cache

import numpy as np

from .._mjcf import PAYLOAD, mujoco_module
from ..build import compile_shared, compiler
from .config import SimConfig
from .layout import _size
from .loop import _runner, interruptible
from .structure import layouts, structure_of

__all__ = ["mujoco_model", "mujoco_runner"]

_C = r"""
#include <stdlib.h>
#include <string.h>
/* casadi_int and CASADI_SYMBOL_EXPORT come from CasADi's prelude (build.compile_shared) */
typedef int (*ctrl_t)(const double**, double**, casadi_int*, double*, int);
typedef int (*work_t)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);
typedef void (*step_t)(const void*, void*);

/* set from Python on Ctrl-C (another thread): the run stops at its next check */
CASADI_SYMBOL_EXPORT volatile int tdcsym_stop = 0;

CASADI_SYMBOL_EXPORT int tdcsym_mj_run(void* ctrl_p, void* work_p, void* step_p, const void* m, void* d,
                  double* qpos, double* qvel, double* qfrc, double* payload_mass, const int* qadr,
                  const int* dadr, long n_q,
                  long n_state, long n_ref, long n_out, long n_u, const double* x0, const double* refs,
                  const double* par, long n, long n_sub, double* outs, double* states) {
  ctrl_t ctrl = (ctrl_t)ctrl_p;
  step_t step = (step_t)step_p;
  casadi_int sz[4];
  ((work_t)work_p)(sz, sz + 1, sz + 2, sz + 3);
  const double** arg = (const double**)malloc(sizeof(double*) * (size_t)(3 + sz[0]));
  double** res = (double**)malloc(sizeof(double*) * (size_t)(4 + sz[1]));
  casadi_int* iw = (casadi_int*)malloc(sizeof(casadi_int) * (size_t)(1 + sz[2]));
  double* w = (double*)malloc(sizeof(double) * (size_t)(1 + sz[3]));
  double* state = (double*)malloc(sizeof(double) * (size_t)n_state);
  double* tau = (double*)malloc(sizeof(double) * (size_t)n_u);
  double* mem = (double*)malloc(sizeof(double) * (size_t)(n_state - 2 * n_q));
#define FREE_ALL free(arg); free(res); free(iw); free(w); free(state); free(tau); free(mem)
  if (!arg || !res || !iw || !w || !state || !tau || !mem) { FREE_ALL; return 1; }
  double halted;
  memcpy(state, x0, sizeof(double) * (size_t)n_state);
  for (long i = 0; i < n_q; ++i) { qpos[qadr[i]] = state[i]; qvel[dadr[i]] = state[n_q + i]; }
  for (long k = 0; k < n; ++k) {
    if (k % 256 == 0 && tdcsym_stop) { FREE_ALL; return 4; }
    if (states) memcpy(states + (size_t)n_state * k, state, sizeof(double) * (size_t)n_state);
    arg[0] = state; arg[1] = refs + n_ref * k; arg[2] = par;
    res[0] = tau; res[1] = mem; res[2] = &halted; res[3] = outs + n_out * k;
    if (ctrl(arg, res, iw, w, 0)) { FREE_ALL; return 2; }
    if (halted != 0) { state[n_state - 1] = 1; continue; }
    for (long i = 0; i < n_q; ++i) qfrc[dadr[i]] = tau[i];  /* held over the sample */
    if (payload_mass && n_u > n_q) *payload_mass = tau[n_q];  /* u = (τ, m_p): the payload's mass now */
    for (long i = 0; i < n_sub; ++i) step(m, d);
    for (long i = 0; i < n_q; ++i) { state[i] = qpos[qadr[i]]; state[n_q + i] = qvel[dadr[i]]; }
    memcpy(state + 2 * n_q, mem, sizeof(double) * (size_t)(n_state - 2 * n_q - 1));
    state[n_state - 1] = 0;
  }
  if (states) memcpy(states + (size_t)n_state * n, state, sizeof(double) * (size_t)n_state);
  FREE_ALL;
  return 0;
}
"""

SIM_OPTIONS = '<flag contact="disable" limit="disable"/>'
"""What the robot's own MJCF turns off so that MuJoCo's plant is tdcsym's: contacts and joint-limit constraints."""


@lru_cache(maxsize=1)
def _driver():
    cc = compiler()
    if cc is None:
        raise ValueError("SimConfig.physics = 'mujoco' needs a C compiler (cc, gcc or clang) for its loop")
    lib = ctypes.CDLL(str(compile_shared(dict, "tdcsym_mujoco_loop", "mujoco_loop", cc, extra_c=_C,
                                         announce=False)))
    f = lib.tdcsym_mj_run
    f.restype = ctypes.c_int
    return lib, f


@lru_cache(maxsize=8)
def _model(robot, mjcf: str | None, plant_dt: float, payload: bool):
    from .._mjcf import load_model

    if mjcf is None:
        return load_model(robot.to_mjcf(timestep=plant_dt, options=SIM_OPTIONS, payload=payload))
    model = load_model(mjcf)
    if abs(model.opt.timestep - plant_dt) > 1e-12 * plant_dt:
        raise ValueError(f"SimConfig.mjcf {mjcf!r}: its timestep {model.opt.timestep!r} is not plant_dt = "
                         f"{plant_dt!r} (set <option timestep=\"{plant_dt!r}\"/> or plant_dt)")
    # the controller drives the joints (qfrc_applied): the scene's own actuators (a Menagerie arm's position
    # servos, which at ctrl = 0 pull every joint to 0) are switched off
    model.opt.disableflags |= int(mujoco_module().mjtDisableBit.mjDSBL_ACTUATION)
    return model


def mujoco_model(config: SimConfig) -> tuple:
    """(the ``mujoco.MjModel`` of ``config``'s plant, the robot's joints' qpos and dof addresses in it).

    Raises:
        ValueError: an unreadable scene, a timestep that is not ``plant_dt``, robot joints the scene lacks (or of
            another kind).
    """
    mujoco = mujoco_module()

    model = _model(config.plant, config.mjcf, config.plant_dt, config.payload is not None)
    qadr, dadr, missing = [], [], []
    for j in config.plant.joints:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j.name)
        kind = {"revolute": mujoco.mjtJoint.mjJNT_HINGE, "prismatic": mujoco.mjtJoint.mjJNT_SLIDE}[j.type]
        if i < 0 or model.jnt_type[i] != kind:
            missing.append(j.name)
            continue
        qadr.append(int(model.jnt_qposadr[i]))
        dadr.append(int(model.jnt_dofadr[i]))
    if missing:
        raise ValueError(f"SimConfig.mjcf {config.mjcf!r}: the robot's joint(s) {', '.join(missing)} are not "
                         f"{'hinge' if len(missing) == 1 else 'hinge or slide'} joints of the scene (by name)")
    return model, np.array(qadr, dtype=np.int32), np.array(dadr, dtype=np.int32)


class _MujocoRunner:
    """``_CRunner``'s interface (``__call__``, ``states``) with MuJoCo as the plant."""

    def __init__(self, config: SimConfig):

        structure = structure_of(config)
        loop = _runner(structure)
        if not hasattr(loop, "_lib"):
            raise ValueError("SimConfig.physics = 'mujoco' needs a C compiler (cc, gcc or clang) for its loop")
        lay = layouts(structure)
        self.n_state, self.n_out, self.n_ref, self.n_u = (_size(lay["state"]), _size(lay["output"]), lay["ref"],
                                                          lay["u"])
        self.model, self.qadr, self.dadr = mujoco_model(config)
        self.n_q = config.n
        self._ctrl = ctypes.cast(loop._lib.ctrl, ctypes.c_void_p).value
        self._work = ctypes.cast(loop._lib.ctrl_work, ctypes.c_void_p).value
        self._step = ctypes.cast(ctypes.CDLL(_libmujoco()).mj_step, ctypes.c_void_p).value
        self._lib, self._run_c = _driver()

    def _run(self, x0, refs, par, n_sub, with_states: bool):
        mujoco = mujoco_module()

        # a fresh plant per run: runs on threads share the model only — but a payload's mass is the model's, so a
        # run with one steps a copy of its own
        payload = None
        model = self.model
        if self.n_u > self.n_q:
            model = copy.copy(self.model)
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, PAYLOAD)
            payload = model.body_mass[body:body + 1]  # a view: the loop writes the model's own entry
        data = mujoco.MjData(model)
        args = [np.ascontiguousarray(a, dtype=float) for a in (x0, refs, par)]
        n = refs.shape[0]
        outs = np.empty((n, self.n_out))
        states = np.empty((n + 1, self.n_state)) if with_states else None
        ptr = ctypes.c_void_p

        def arr(a):
            return ptr(a.ctypes.data) if a is not None else ptr(0)

        call = lambda: self._run_c(  # noqa: E731
            ptr(self._ctrl), ptr(self._work), ptr(self._step), ptr(model._address), ptr(data._address),
            arr(data.qpos), arr(data.qvel), arr(data.qfrc_applied), arr(payload), arr(self.qadr), arr(self.dadr),
            ctypes.c_long(self.n_q), ctypes.c_long(self.n_state), ctypes.c_long(self.n_ref),
            ctypes.c_long(self.n_out), ctypes.c_long(self.n_u), *(arr(a) for a in args), ctypes.c_long(n),
            ctypes.c_long(n_sub), arr(outs), arr(states))
        rc = interruptible(call, self._lib)
        if rc != 0:
            raise RuntimeError(f"the MuJoCo loop failed (code {rc})")
        return outs, states

    def __call__(self, x0, refs, par, n_sub, h):
        return self._run(x0, refs, par, n_sub, False)[0]

    def states(self, x0, refs, par, n_sub, h):
        """As ``_CRunner.states``."""
        return self._run(x0, refs, par, n_sub, True)[1]


@lru_cache(maxsize=1)
def _libmujoco() -> str:
    """The ``libmujoco`` the Python package ships (beside its ``__init__.py``): already loaded by ``import mujoco``."""
    from pathlib import Path

    mujoco = mujoco_module()

    here = Path(mujoco.__file__).parent
    found = sorted(here.glob("libmujoco.so*")) or sorted(here.glob("libmujoco*.dylib"))
    if not found:
        raise ValueError(f"SimConfig.physics = 'mujoco': no libmujoco beside {here}")
    return str(found[0])


_RUNNERS: dict = {}  # (plant, scene, plant_dt, structure) → its runner: the model is compiled once


def mujoco_runner(config: SimConfig) -> _MujocoRunner:
    """The MuJoCo loop of ``config`` (one per plant, structure and scene in a process).

    Raises:
        ValueError: as ``mujoco_model``; no C compiler.
    """
    key = (config.plant, config.mjcf, config.plant_dt, config.payload is not None, structure_of(config))
    if key not in _RUNNERS:
        _RUNNERS[key] = _MujocoRunner(config)
    return _RUNNERS[key]
