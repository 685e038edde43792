"""The closed-loop simulator: PD, TDC and both DOBs in Cartesian space, with the bound (41) along the run.

Semantics (every choice a named option of ``SimConfig``, default first):

- **Plant**, continuous: D(q)q̈ + C(q, q̇) + G(q) + friction(q̇) = τ_applied, friction
  0.5 sgn(q̇) + 0.3 q̇ per joint (Table 1); fixed-step RK4 with ``plant_dt`` = 1e-4 s (T must be a
  whole multiple of it); τ held constant between samples (zero-order hold). Starts at rest at q0.
- **Controller**, at t_k = kT, from exact measurements q_k, q̇_k: X_k = fk(q_k), Ẋ_k = J q̇_k,
  e_k = X_d(t_k) − X_k, ė_k = Ẋ_d(t_k) − Ẋ_k, V_k = Ẍ_d(t_k) + K_D ė_k + K_P e_k (eq. 6), K_P = 100 I,
  K_D = 20 I. Laws (``controller``): ``pd``, ``tdc`` (27), ``dob_nonmodel`` (18)–(20), ``dob_model``
  (14) and ``tdc_model`` (26) with the nominal model (optionally with a relative mass error), all
  evaluated from the ``derivations/`` entries (``tdcsym.control``).
- **Acceleration** Ẍ_{k−1} (``accel``): ``"difference"``: (Ẋ_k − Ẋ_{k−1})/T; ``"exact"``: the plant's
  true Cartesian acceleration J q̈ + J̇ q̇ just after t_{k−1}. Start (``start``): ``"zero"``:
  F_{−1} = 0, Ẍ_{−1} = 0; ``"gravity"``: F_{−1} = J⁻ᵀ K_T⁻¹ G(q0).
- **Torque**: τ_k = sat(K_T J(q_k)ᵀ F_k, ±τ_max), K_T = k_T I (scalar or per-joint vector). The F_{k−1}
  the law remembers (``memory``): ``"commanded"`` (the law's own F), ``"applied"``
  (J⁻ᵀ K_T⁻¹ τ_applied, anti-windup) or ``"torque"`` (J⁻ᵀ τ_applied: the applied force by (28),
  k_T included, so that k_T compounds through the memory).
- **Where k_T acts** (``kT_on``): ``"torque"``: as above (28k); ``"command"``: on the commanded
  acceleration, F = D̄*(k_T V) + F(t−T) − D̄*Ẍ(t−T) (27k), τ = sat(JᵀF) — a scalar k_T, for ``tdc``
  (PD is the same under both readings). Then "applied" memory is J⁻ᵀτ_applied and the bound below
  has no k_T (37c).
- **Trajectory**: circle of radius ρ through X0 at t = 0 in the plane with unit normal ``normal``
  (default (1, 1, 1)/√3), ``period`` P, one full turn. With the shoulder p_s = (0, 0, l1),
  u = normalize((X0 − p_s) − ((X0 − p_s)·n) n), w = n × u, centre c = X0 − ρu (or ``center``),
  θ(t) = 2πt/P, X_d = c + ρ(cos θ u + sin θ w); ``ramp`` seconds of constant angular acceleration
  at the start (then the turn lasts P + ramp/2).
- **Samples**: k = 0, …, N−1, N = round(duration/T); e_k is taken at t_k before the new torque acts.
- **Metrics**: ``rms_paper`` = √Σ‖e_k‖² exactly as (42) is printed (no 1/N; generated from entry 42 by
  ``p_error``), over every sample or,
  with ``metric_dt``, over the samples on that coarser grid (a logging rate); ``rms`` the true root
  mean square; ``max_error``; per-axis errors; ``chatter`` = mean |τ_k − τ_{k−1}| / τ_max;
  ``saturation`` = fraction of joint samples at ±τ_max.
- **Instability**: ``stable=False`` (metrics None) when a state is non-finite, ‖q̇‖ > 50 rad/s, the
  tracking error exceeds 0.5 m, or |det J| < 1e-6; ``reason`` says which and ``t_unstable`` when.
  The state is frozen from then on, so the compiled loop never runs on garbage.
- **Verdict** (``SimResult.verdict``): ``"lost"`` if unstable (above); else ``"saturated"`` if more than
  half (``SATURATION_LIMIT``) of the joint samples sit at ±τ_max; else ``"chatters"`` if ``chatter``
  > ``CHATTER_LIMIT`` = 0.01 (smooth runs measure ~1e-4, chattering ones ≥ 0.1); else ``"tracks"``.
  ``stable`` stays "not lost": a saturated, chattering run is stable but does not track.
- **Limits**: at least 2 samples; at most ``max_samples`` samples, ``max_substeps`` RK4 sub-steps per
  sample and an estimated ``max_memory_mb`` (outputs, inputs and work per sample): beyond them the
  configuration is refused before anything is built (raise the limits to allow it).
- **Bound (41)** at every sample: A_k = I − D*⁻¹ J⁻ᵀ K_T Jᵀ D̄* (= I − k_T α D*⁻¹ for scalar k_T),
  ‖A_k‖₂, ρ(A_k), λ_min(D*), and the admissible interval 0 < α < 2 λ_min(D*)/k_T. ``bound=False`` leaves it
  out of the compiled loop (the run is the same to the bit; the bound's arrays are NaN).

The run is one call into compiled C: two CasADi-generated functions (``ctrl``, one controller sample;
``rk4``, one plant step of runtime length) driven by a small C loop over preallocated numpy buffers
(``_DRIVER``). T, the sub-step count, the run length, gains and the trajectory are runtime inputs, so a
new T or duration never recompiles; one object per structure (controller, options, arm) is cached.
"""

from __future__ import annotations

import math
import numbers
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field, fields, replace
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

from tdcsym import derivations as _derivations
from tdcsym.derivations import base as b

from . import cache
from .compiled import casadi_terms, compile_shared, compiler, expressions_key, spectral_radius3, sym_eig3
from .control import CONTROLLERS, KT_ON, MODEL_BASED, null_space_torque, pose_errors, sample, torque_gain
from .kinematics import TASKS
from .params import ArmParameters
from .robot import Robot
from .trajectory import Circle, Waypoints, check_path

__all__ = ["SimConfig", "SimResult", "p_error", "simulate", "simulate_batch", "simulate_many", "trajectory",
           "verdict", "MAX_QD", "MAX_ERROR", "MIN_DET", "CHATTER_LIMIT", "SATURATION_LIMIT", "VERDICTS"]

MAX_QD, MAX_ERROR, MIN_DET = 50.0, 0.5, 1e-6
CHATTER_LIMIT, SATURATION_LIMIT = 0.01, 0.5
VERDICTS = ("tracks", "chatters", "saturated", "lost")
REASONS = {1: "non-finite state", 2: f"joint speed > {MAX_QD:g} rad/s", 3: f"tracking error > {MAX_ERROR:g} m",
           4: f"|det J| < {MIN_DET:g} (singular)"}


@dataclass(frozen=True)
class SimConfig:
    """One simulation; validated on construction (a bad value raises ValueError naming it)."""

    controller: str = "tdc"
    T: float = 0.001
    alpha: float | tuple[float, ...] = 1.0
    kT: float | tuple[float, float, float] = 1.0
    Kp: float = 100.0
    Kd: float = 20.0
    period: float = 10.0
    radius: float = 0.2
    normal: tuple[float, float, float] = (1.0, 1.0, 1.0)
    center: tuple[float, float, float] | None = None
    ramp: float = 0.0
    plant_dt: float = 1e-4
    accel: str = "difference"
    memory: str = "commanded"
    start: str = "zero"
    mass_error: float = 0.0
    metric_dt: float | None = None
    params: ArmParameters = field(default_factory=ArmParameters)
    kT_on: str = "torque"
    max_samples: int = 1_000_000
    max_substeps: int = 10_000
    max_memory_mb: float = 2048.0
    robot: Robot | None = None
    task: str = "position"
    trajectory: Circle | Waypoints | None = None
    K_null: float = 1.0
    k_q: float = 1.0
    bound: bool = True

    def __post_init__(self) -> None:
        def number(name: str, v, what: str = "a finite number") -> float:
            # any real number (numpy scalars too), never a bool; stored as a plain float
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(float(v)):
                raise ValueError(f"SimConfig.{name} must be {what}, got {v!r}")
            return float(v)

        def positive(name: str, v) -> float:
            x = number(name, v, "a positive finite number")
            if x <= 0:
                raise ValueError(f"SimConfig.{name} must be a positive finite number, got {v!r}")
            return x

        if self.controller not in CONTROLLERS:
            raise ValueError(f"SimConfig.controller must be one of {CONTROLLERS}, got {self.controller!r}")
        for name in ("T", "Kp", "Kd", "period", "radius", "plant_dt", "max_memory_mb"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        for name in ("max_samples", "max_substeps"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < 2:
                raise ValueError(f"SimConfig.{name} must be an integer ≥ 2, got {v!r}")
        self._check_robot()
        if not isinstance(self.bound, bool):
            raise ValueError(f"SimConfig.bound must be True or False, got {self.bound!r}")
        alpha = np.atleast_1d(np.asarray(self.alpha, dtype=object))
        if alpha.ndim != 1 or len(alpha) not in (1, self.m) or (len(alpha) > 1 and self.robot is None):
            # the paper's arm keeps D̄* = α*I (its bound and tables are in one α*)
            raise ValueError(f"SimConfig.alpha must be a number, or {self.m} numbers (a diagonal D̄*) for a robot's "
                             f"task, got {self.alpha!r}")
        alpha = tuple(positive("alpha", v) for v in alpha)
        object.__setattr__(self, "alpha", alpha[0] if len(alpha) == 1 else alpha)
        kT = np.atleast_1d(np.asarray(self.kT, dtype=object))
        if kT.ndim != 1 or len(kT) not in (1, self.n):
            raise ValueError(f"SimConfig.kT must be a number or {self.n} numbers, got {self.kT!r}")
        kT = tuple(positive("kT", v) for v in kT)
        object.__setattr__(self, "kT", kT[0] if len(kT) == 1 else kT)
        ratio = self.T / self.plant_dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ValueError(f"SimConfig.T = {self.T!r} must be a whole multiple of plant_dt = {self.plant_dt!r}")
        n = np.asarray(self.normal, dtype=float)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
            raise ValueError(f"SimConfig.normal must be a nonzero 3-vector, got {self.normal!r}")
        if self.center is not None and (len(self.center) != 3 or not np.all(np.isfinite(self.center))):
            raise ValueError(f"SimConfig.center must be 3 finite numbers, got {self.center!r}")
        object.__setattr__(self, "ramp", number("ramp", self.ramp, "a number >= 0"))
        if self.ramp < 0:
            raise ValueError(f"SimConfig.ramp must be >= 0, got {self.ramp!r}")
        for name, allowed in (("accel", ("difference", "exact")), ("memory", ("commanded", "applied", "torque")),
                              ("start", ("zero", "gravity")), ("kT_on", KT_ON)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"SimConfig.{name} must be one of {allowed}, got {getattr(self, name)!r}")
        object.__setattr__(self, "mass_error", number("mass_error", self.mass_error, "a relative error in (-1, 10)"))
        if not -1 < self.mass_error < 10:
            raise ValueError(f"SimConfig.mass_error must be a relative error in (-1, 10), got {self.mass_error!r}")
        if self.metric_dt is not None:
            object.__setattr__(self, "metric_dt", positive("metric_dt", self.metric_dt))
            r = self.metric_dt / self.T
            if abs(r - round(r)) > 1e-9 * r or round(r) < 1:
                raise ValueError(f"SimConfig.metric_dt = {self.metric_dt!r} must be a whole multiple of T = {self.T!r}")
        if not isinstance(self.params, ArmParameters):
            raise ValueError(f"SimConfig.params must be an ArmParameters, got {type(self.params).__name__}")
        if self.kT_on == "command" and (self.controller not in ("tdc", "pd") or isinstance(self.kT, tuple)):
            raise ValueError(f"SimConfig.kT_on = 'command' (27k) takes controller 'tdc' or 'pd' and a scalar kT, "
                             f"got controller {self.controller!r}, kT = {self.kT!r}")
        self._check_size()

    def _check_robot(self) -> None:
        if self.robot is not None:
            if not isinstance(self.robot, Robot):
                raise ValueError(f"SimConfig.robot must be a tdcsym.Robot, got {type(self.robot).__name__}")
            if self.robot.params is not None:  # the paper's arm: its exact pipeline, as params=
                object.__setattr__(self, "params", self.robot.params)
                object.__setattr__(self, "robot", None)
        if self.task not in TASKS:
            raise ValueError(f"SimConfig.task must be one of {TASKS}, got {self.task!r}")
        if self.n < self.m:
            name = self.robot.name if self.robot is not None else "the paper's arm"
            raise ValueError(f"SimConfig.task = {self.task!r} has {self.m} dimensions but {name} has {self.n} joints")
        if self.robot is not None:
            for j in self.robot.joints:
                if not math.isfinite(j.effort):
                    raise ValueError(f"SimConfig.robot: joint {j.name!r} has no effort (torque) limit; the simulator "
                                     "saturates at each joint's limit")
        if self.trajectory is not None and not isinstance(self.trajectory, (Circle, Waypoints)):
            raise ValueError(f"SimConfig.trajectory must be a Circle, Waypoints or None, got {self.trajectory!r}")
        for name in ("K_null", "k_q"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(float(v)) or v < 0:
                raise ValueError(f"SimConfig.{name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))

    def _check_size(self) -> None:
        """Refuse, before anything is built, a run too short to mean anything or too big for memory."""
        n = self.samples
        if n < 2:
            raise ValueError(f"SimConfig.T = {self.T!r} gives {n} sample(s) over the {self.duration:g} s run "
                             "(period + ramp/2): at least 2 are needed")
        if n > self.max_samples:
            raise ValueError(f"SimConfig: {n} samples (duration {self.duration:g} s / T = {self.T:g} s) exceed "
                             f"max_samples = {self.max_samples}; raise max_samples to allow it")
        if self.substeps > self.max_substeps:
            raise ValueError(f"SimConfig.T = {self.T!r}: {self.substeps} RK4 sub-steps of plant_dt = "
                             f"{self.plant_dt:g} s per sample exceed max_substeps = {self.max_substeps}")
        mb = self.estimated_mb
        if mb > self.max_memory_mb:
            raise ValueError(f"SimConfig: the run needs about {mb:.0f} MB ({n} samples), more than "
                             f"max_memory_mb = {self.max_memory_mb:g}; raise max_memory_mb to allow it")

    @property
    def estimated_mb(self) -> float:
        """Memory of one run: per sample its outputs, its inputs (reference, parameters) and the
        compiled loop's work (~500 bytes, measured), plus the results' copies as numpy arrays."""
        lay = _layouts(self.n, self.m, self.bound)
        per_sample = 8 * (2 * _size(lay["output"]) + lay["ref"] + _size(lay["params"])) + 500
        return self.samples * per_sample / 2**20

    @property
    def n(self) -> int:
        """Joints: 3 for the paper's arm."""
        return 3 if self.robot is None else self.robot.n

    @property
    def m(self) -> int:
        """Task dimensions: 3 (position) or 6 (pose: position and orientation)."""
        return 3 if self.task == "position" else 6

    @property
    def path(self) -> Circle | Waypoints:
        """The desired path: ``trajectory``, or the circle of the fields radius, normal, period, center, ramp."""
        if self.trajectory is not None:
            return self.trajectory
        return Circle(self.radius, tuple(self.normal), self.period, self.center, self.ramp)

    @property
    def tau_max_vector(self) -> np.ndarray:
        """The torque limits per joint: Table 1's τ_max for the arm, each joint's effort for a robot."""
        return np.full(3, self.params.tau_max) if self.robot is None else self.robot.tau_max

    @property
    def alpha_vector(self) -> np.ndarray:
        """The diagonal of D̄* (α*I: α* m times, unless a robot's task gives m values)."""
        return np.broadcast_to(np.asarray(self.alpha, dtype=float), (self.m,)).copy()

    @property
    def kT_vector(self) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.kT, dtype=float), (self.n,)).copy()

    @property
    def kT_torque(self) -> np.ndarray:
        """The K_T between F and τ: kT (28k), or ones when k_T is on the commanded acceleration (27k)."""
        return self.kT_vector if torque_gain(self.controller, self.kT_on) else np.ones(self.n)

    @property
    def substeps(self) -> int:
        return round(self.T / self.plant_dt)

    @property
    def duration(self) -> float:
        return self.path.duration

    @property
    def samples(self) -> int:
        return round(self.duration / self.T)


@dataclass
class SimResult:
    """Arrays per sample k (t, X, X_d, q, qd, tau, F, bound) and the metrics (None if unstable)."""

    config: SimConfig
    t: np.ndarray
    X: np.ndarray
    X_d: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    F: np.ndarray
    bound: dict
    stable: bool
    reason: str
    t_unstable: float | None
    rms_paper: float | None
    rms: float | None
    max_error: float | None
    axis_rms: np.ndarray | None
    chatter: float | None
    saturation: float | None
    bound_max: float
    alpha_range: tuple[float, float]
    e_o: np.ndarray | None = None  # pose task: the orientation error vex(R_d Rᵀ)/2 per sample
    orientation_rms: float | None = None

    @property
    def verdict(self) -> str:
        """"tracks", "chatters", "saturated" or "lost" (thresholds in the module docstring)."""
        return verdict(self.stable, self.chatter, self.saturation)

    def summary(self) -> dict:
        """The run's metrics as plain JSON-able values (NaN and inf become None)."""
        keys = ("verdict", "stable", "reason", "t_unstable", "rms_paper", "rms", "max_error", "chatter",
                "saturation", "bound_max", "alpha_range")
        out = {k: getattr(self, k) for k in keys}
        c = self.config
        out["config"] = {k: getattr(c, k) for k in (f.name for f in fields(c)) if k not in ("params", "robot",
                                                                                              "trajectory")}
        out["config"]["trajectory"] = None if c.trajectory is None else asdict(c.trajectory)
        if c.robot is None:
            out["config"]["mass_model"] = c.params.mass_model
        else:
            out["config"]["robot"] = {"name": c.robot.name, "digest": c.robot.digest(), "joints": c.robot.n}
        return _finite(out)


def verdict(stable: bool, chatter: float | None, saturation: float | None) -> str:
    """The classification of a run (module docstring): shared by the CLI, sweeps and paper_checks."""
    if not stable:
        return "lost"
    if saturation is not None and saturation > SATURATION_LIMIT:
        return "saturated"
    if chatter is not None and chatter > CHATTER_LIMIT:
        return "chatters"
    return "tracks"


def _finite(x):
    """x with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.ndarray):
        return _finite(x.tolist())
    return x



@lru_cache(maxsize=1)
def _p_error_parts():
    """Entry 42 as code: the function of the sum and the summand (so the metric *is* the entry)."""
    import sympy as sp

    from tdcsym.derivations import EQUATIONS
    from tdcsym.derivations.performance import N, e_k

    rhs = EQUATIONS["42"].rhs
    (total,) = rhs.atoms(sp.Sum)
    s = sp.Dummy("s")
    return (sp.lambdify((s, N), rhs.xreplace({total: s}), "numpy"),
            sp.lambdify((e_k, N), total.function, "numpy"))


def p_error(e_norm: np.ndarray) -> float:
    """P_error of (42) over the samples' Cartesian error norms ‖X_d − X‖ (generated from the entry)."""
    outer, summand = _p_error_parts()
    n = len(e_norm)
    return float(outer(np.sum(summand(np.asarray(e_norm, dtype=float), n)), n))

def trajectory(config: SimConfig, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """X_d, Ẋ_d, Ẍ_d at times ``t`` (arrays (N, 3)), exactly as the module docstring defines them."""
    X0, anchor = _start(config)
    return config.path.sample(t, X0, anchor)


def _start(config: SimConfig) -> tuple[np.ndarray, np.ndarray]:
    """The tool's position at q0 and the circle's reference point (the shoulder: joint 2's origin)."""
    if config.robot is None:  # the arm in closed form (the numbers the paper's runs were made with)
        p = config.params
        q0 = np.asarray(p.q0)
        l1, l2, l3 = p.lengths
        r = l2 * math.cos(q0[1]) + l3 * math.cos(q0[1] + q0[2])
        return (np.array([r * math.cos(q0[0]), r * math.sin(q0[0]),
                          l1 + l2 * math.sin(q0[1]) + l3 * math.sin(q0[1] + q0[2])]), np.array([0.0, 0.0, l1]))
    from .kinematics import constants, terms

    q0 = np.asarray(config.robot.q0)
    t = terms(constants(config.robot, False), np.cos(q0), np.sin(q0), q0, np.zeros(config.n))
    anchors = t["anchors"]
    return np.asarray(t["fk"], dtype=float), np.asarray(anchors[min(1, len(anchors) - 1)], dtype=float)


# --- the compiled closed loop ----------------------------------------------------------------------

def _layouts(n: int, m: int, with_bound: bool = True) -> dict:
    """The loop's state, outputs, parameters and reference width for n joints and an m-dimensional task. With
    m = 3 the bound (41) is computed in the loop in closed form; otherwise the loop outputs the m×m matrices
    J D⁻¹ Jᵀ and J D⁻¹ K_T Jᵀ and the bound is taken from them afterwards (``_bound``); without the bound
    (``SimConfig.bound=False``) neither."""
    state = (("q", n), ("qd", n), ("F_prev", m), ("Xdot_prev", m), ("Xdd_exact", m), ("Dhat_prev", m * m),
             ("Hhat_prev", m), ("halted", 1))
    bound = (("norm2", 1), ("rho", 1), ("lam_min", 1)) if m == 3 else (("mobility", m * m), ("gain", m * m))
    bound = bound if with_bound else ()
    output = (("X", 3), *((("e_o", 3),) if m == 6 else ()), ("q", n), ("qd", n), ("tau", n), ("F", m), *bound,
              ("det_J", 1), ("flag", 1))
    params = (("alpha", m), ("kT", n), ("Kp", 1), ("Kd", 1), ("tau_max", n), ("T", 1),
              *((("K_null", 1), ("k_q", 1), ("q0", n)) if n > m else ()))
    return {"state": state, "output": output, "params": params, "ref": 9 if m == 3 else 3 + 9 + 2 * m}


_ARM = _layouts(3, 3)
STATE, OUTPUT, PARAMS = _ARM["state"], _ARM["output"], _ARM["params"]


def _split(x, layout) -> dict:
    """Consecutive row blocks of ``x`` (an SX column or a numpy array) named by ``layout``."""
    out, k = {}, 0
    for name, n in layout:
        out[name] = x[k:k + n]
        k += n
    return out


def _size(layout) -> int:
    return sum(n for _, n in layout)


def _scaled(plant, factor: float):
    """The controller's nominal model: the plant with every mass (and inertia) scaled by ``factor``."""
    if isinstance(plant, ArmParameters):
        return replace(plant, masses=tuple(m * factor for m in plant.masses))
    return plant.scaled(factor)


def _structure(config: SimConfig) -> tuple:
    """What the compiled code depends on: the laws, the options that change the graph, the plant (the arm's
    parameters or a Robot) and the task. T, the sub-step count, the run length, gains, α*, k_T and the
    trajectory are runtime inputs."""
    plant = config.params if config.robot is None else config.robot
    model = _scaled(plant, 1 + config.mass_error) if config.controller in MODEL_BASED else None
    return (config.controller, config.accel, config.memory, plant, model, config.kT_on, config.task, config.bound)


PLANT_TERMS = ("fk", "J", "Jdot", "D", "C", "G", "friction")  # what the loop needs of the plant


def _plant_terms(plant, task: str) -> tuple[dict[str, ca.SX], dict[str, ca.SX]]:
    """(inputs q, qd, tau; the plant's terms as SX): the arm's exact derivation, or any robot's (with its
    tool orientation for the pose task)."""
    if isinstance(plant, ArmParameters):
        return casadi_terms(plant, PLANT_TERMS)
    from .terms import derive_robot

    t = derive_robot(plant, task)
    names = (*PLANT_TERMS, "orientation")
    return {"q": t.q, "qd": t.qd, "tau": ca.SX.sym("tau", plant.n)}, {k: t.sx[k] for k in names}


def _model_terms(model, task: str) -> ca.Function:
    """The nominal model's D̂*, Ĥ* at (q, q̇): eq. (3)'s D*, H* for the arm, Λ and μ + p for any robot (the
    same where J is square: entries 3Λ, 3μ)."""
    if isinstance(model, ArmParameters):
        minp, mt = casadi_terms(model, ("D_star", "H_star"))
        return ca.Function("model", [minp["q"], minp["qd"]], [mt["D_star"], mt["H_star"]])
    from .terms import derive_robot

    t = derive_robot(model, task)
    return ca.Function("model", [t.q, t.qd], [t.sx["Lambda"], t.sx["task_bias"]])


def spd_solve(A: ca.SX, b: ca.SX) -> ca.SX:
    """A⁻¹b for a symmetric positive definite SX matrix by A = L diag(d) Lᵀ (unrolled; no pivoting needed)."""
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    d = [None] * n
    for j in range(n):
        d[j] = A[j, j] - sum((L[j][k] * L[j][k] * d[k] for k in range(j)), ca.SX(0))
        for i in range(j + 1, n):
            L[i][j] = (A[i, j] - sum((L[i][k] * L[j][k] * d[k] for k in range(j)), ca.SX(0))) / d[j]
    y = [None] * n
    for i in range(n):
        y[i] = b[i] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))
    x = [None] * n
    for i in range(n - 1, -1, -1):
        x[i] = y[i] / d[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))
    return ca.vertcat(*x)


def plant_rk4(params: ArmParameters | Robot, h: float | None = None, task: str = "position") -> ca.Function:
    """One RK4 step of the plant x = (q, q̇): D q̈ + C + G + friction = τ (forward dynamics by a linear
    solve, not an inverse). With ``h`` None the step length is the function's third input."""
    inp, t = _plant_terms(params, task)
    q, qd, tau = inp["q"], inp["qd"], inp["tau"]
    n = q.shape[0]
    rhs = tau - t["C"] - t["G"] - t["friction"]
    # the arm keeps the QR solve its published runs were made with; any other robot solves by LDLᵀ (D is
    # symmetric positive definite: no pivoting, no square roots, n³/3 operations)
    qdd = ca.solve(t["D"], rhs) if isinstance(params, ArmParameters) else spd_solve(t["D"], rhs)
    f_dyn = ca.Function("plant", [q, qd, tau], [qdd])
    x = ca.SX.sym("x", 2 * n)
    hs = ca.SX.sym("h") if h is None else h

    def deriv(xx):
        return ca.vertcat(xx[n:], f_dyn(xx[:n], xx[n:], tau))

    k1 = deriv(x)
    k2 = deriv(x + hs / 2 * k1)
    k3 = deriv(x + hs / 2 * k2)
    k4 = deriv(x + hs * k3)
    x_next = x + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    if h is None:
        return ca.Function("rk4", [x, tau, hs], [x_next], ["x", "tau", "h"], ["x_next"])
    return ca.Function("rk4", [x, tau], [x_next], ["x", "tau"], ["x_next"])


@lru_cache(maxsize=16)
def _parts(structure: tuple) -> dict[str, ca.Function]:
    """The closed loop's two compiled pieces: ``ctrl`` (one controller sample: τ, the memory for the next
    sample, the halt flag and the outputs) and ``rk4`` (one plant step of runtime length h)."""
    controller, accel, memory, plant, model_plant, kT_on, task, with_bound = structure
    inp, t = _plant_terms(plant, task)
    n = inp["q"].shape[0]
    m = 3 if task == "position" else 6
    lay = _layouts(n, m, with_bound)
    fun = {k: ca.Function(k, [inp["q"], inp["qd"]], [v]) for k, v in t.items()}
    model = _model_terms(model_plant, task) if model_plant is not None else None

    xs = ca.SX.sym("state", _size(lay["state"]))
    ref = ca.SX.sym("ref", lay["ref"])
    par = ca.SX.sym("par", _size(lay["params"]))
    s, p = _split(xs, lay["state"]), _split(par, lay["params"])
    J = fun["J"](s["q"], s["qd"])
    X = fun["fk"](s["q"], s["qd"])
    Xdot = J @ s["qd"]
    Xdd_prev = (Xdot - s["Xdot_prev"]) / p["T"] if accel == "difference" else s["Xdd_exact"]
    I3 = ca.SX.eye(m)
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
    qdd_now = ca.solve(D, tau_k - fun["C"](s["q"], s["qd"]) - fun["G"](s["q"], s["qd"])
                       - fun["friction"](s["q"], s["qd"]))
    Xdd_now = J @ qdd_now + fun["Jdot"](s["q"], s["qd"]) @ s["qd"]
    # the bound (41): A = I − D*⁻¹ J⁻ᵀ K_T Jᵀ α = I − α J D⁻¹ K_T Jᵀ (no det J in it; Λ⁻¹ for a redundant
    # robot); for m = 3 ‖A‖₂ from the eigenvalues of AᵀA, ρ(A) from the characteristic cubic,
    # λ_min(D*) = 1/λ_max(J D⁻¹ Jᵀ); otherwise the two matrices go out and numpy takes the eigenvalues
    mobility = J @ ca.solve(D, J.T)
    gain = J @ ca.solve(D, KT @ J.T)
    if not with_bound:
        bound = []
    elif m == 3:
        lam_min = 1 / sym_eig3((mobility + mobility.T) / 2)[2]
        A = I3 - gain @ ca.diag(p["alpha"])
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
    memory_next = ca.vertcat(F_mem, Xdot, Xdd_now, ca.reshape(Dhat, m * m, 1), Hhat)
    out = ca.vertcat(X, *([e_o] if e_o is not None else []), s["q"], s["qd"], tau_k, F, *bound, det_J,
                     ca.if_else(s["halted"] > 0, 9, flag))
    ctrl = ca.Function("ctrl", [xs, ref, par], [tau_k, memory_next, halted, out])
    return {"ctrl": ctrl, "rk4": plant_rk4(plant, task=task)}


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
  double state[N_STATE], tau[N_Q], mem[N_STATE - 2 * N_Q - 1], halted, x[2 * N_Q], xn[2 * N_Q];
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
_CODE_HASH = cache.source_hash(*Path(__file__).parent.rglob("*.py"), *Path(_derivations.__file__).parent.glob("*.py"))


@lru_cache(maxsize=64)
def _runner(structure: tuple):
    """The compiled driver of ``structure`` (loaded once per process), or a Python loop over CasADi's
    VM without a compiler."""
    cc = compiler()
    if cc is None:
        return _VMRunner(_parts(structure))
    plant, model, task, with_bound = structure[3], structure[4], structure[6], structure[7]
    key = "|".join(map(str, (_CODE_HASH, _plant_key(plant), structure[:3], structure[5:],
                             _plant_key(model) if model else "")))
    lay = _layouts(_joints(plant), 3 if task == "position" else 6, with_bound)
    driver = _DRIVER.format(n_state=_size(lay["state"]), n_out=_size(lay["output"]), n_ref=lay["ref"],
                            n_q=_joints(plant))
    # the CasADi graph is built only when the object is not in the cache yet
    so = compile_shared(lambda: _parts(structure), f"tdcsym_sim_{structure[0]}", key, cc, extra_c=driver)
    return _CRunner(str(so), _size(lay["output"]))


def _plant_key(plant) -> str:
    """The expressions a plant's code comes from: the arm's derivation, or the robot's description."""
    return expressions_key(plant) if isinstance(plant, ArmParameters) else plant.digest()


def _joints(plant) -> int:
    return 3 if isinstance(plant, ArmParameters) else plant.n


class _CRunner:
    """``tdcsym_run`` through ctypes: one call per run, the GIL released while it runs."""

    def __init__(self, path: str, n_out: int):
        import ctypes

        self.n_out = n_out
        lib = ctypes.CDLL(path)
        self._lib = lib
        f = lib.tdcsym_run
        dp = ctypes.POINTER(ctypes.c_double)
        f.argtypes = [dp, dp, dp, ctypes.c_long, ctypes.c_long, ctypes.c_double, dp]
        f.restype = ctypes.c_int
        self._f, self._dp = f, dp

    def __call__(self, x0: np.ndarray, refs: np.ndarray, par: np.ndarray, n_sub: int, h: float) -> np.ndarray:
        n = refs.shape[0]
        out = np.empty((n, self.n_out))
        args = [np.ascontiguousarray(a, dtype=float) for a in (x0, refs, par)]
        rc = self._f(*(a.ctypes.data_as(self._dp) for a in args), n, n_sub, h, out.ctypes.data_as(self._dp))
        if rc != 0:
            raise RuntimeError(f"the compiled loop failed (code {rc})")
        return out


class _VMRunner:
    """The same loop in Python over CasADi's virtual machine (no C compiler: slow, but the same numbers)."""

    def __init__(self, parts: dict):
        self.ctrl, self.rk4 = parts["ctrl"], parts["rk4"]
        self.n_q = self.rk4.size1_in(1)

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


def _numeric(plant, task: str):
    from .compiled import numeric

    return numeric(plant) if isinstance(plant, ArmParameters) else numeric(plant, task)


def _initial_state(config: SimConfig) -> np.ndarray:
    plant = _structure(config)[3]
    num = _numeric(plant, config.task)
    n, m = config.n, config.m
    q0 = np.asarray(plant.q0, dtype=float)
    F0 = np.zeros(m)
    if config.start == "gravity":  # the force that holds the arm: J⁻ᵀ K_T⁻¹ G (J̄ᵀ for a redundant robot)
        G = num.G(q0) / config.kT_torque
        F0 = np.linalg.solve(num.J(q0).T, G) if n == m else num.J_bar(q0).T @ G
    Dhat0, Hhat0 = np.zeros(m * m), np.zeros(m)
    if config.controller in MODEL_BASED:
        model = _numeric(_structure(config)[4], config.task)
        if isinstance(plant, ArmParameters):
            Dhat0, Hhat0 = model.D_star(q0).reshape(-1, order="F"), model.H_star(q0, np.zeros(n))
        else:
            Dhat0, Hhat0 = model.Lambda(q0).reshape(-1, order="F"), model.task_bias(q0, np.zeros(n))
    return np.concatenate([q0, np.zeros(n), F0, np.zeros(m), np.zeros(m), Dhat0, Hhat0, [0.0]])


def _orientation_target(config: SimConfig) -> np.ndarray:
    """R_d of the pose task: the Waypoints' R, or the tool's orientation at q0."""
    traj = config.trajectory
    if isinstance(traj, Waypoints) and traj.R is not None:
        return np.asarray(traj.R, dtype=float)
    return _numeric(config.robot, config.task).orientation(np.asarray(config.robot.q0))


def _inputs(config: SimConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t, X_d, refs (N, width), par, x0): what the compiled loop is fed for one run."""
    N = config.samples
    t = np.arange(N) * config.T
    Xd, Xd_d, Xd_dd = trajectory(config, t)
    if config.m == 3:
        refs = np.hstack([Xd, Xd_d, Xd_dd])
    else:  # position, R_d (column-major, as CasADi reshapes), then (v_d, ω_d = 0) and (a_d, ω̇_d = 0)
        R_d = np.tile(_orientation_target(config).reshape(-1, order="F"), (N, 1))
        zero = np.zeros((N, 3))
        refs = np.hstack([Xd, R_d, Xd_d, zero, Xd_dd, zero])
    par = [config.alpha_vector, config.kT_vector, [config.Kp, config.Kd], config.tau_max_vector, [config.T]]
    if config.n > config.m:
        par += [[config.K_null, config.k_q], np.asarray(config.robot.q0)]
    return t, Xd, refs, np.concatenate(par), _initial_state(config)


@lru_cache(maxsize=64)
def _checked_path(robot: Robot, task: str, path) -> None:
    """The path is reachable and away from the singular set (``trajectory.check_path``, 201 points)."""
    config = SimConfig(robot=robot, task=task, trajectory=path)
    t = np.linspace(0.0, config.duration, 201)
    Xd = trajectory(config, t)[0]
    num = _numeric(robot, task)
    check_path(num, np.asarray(robot.q0), Xd, _orientation_target(config) if task == "pose" else None, t,
               np.array([j.lower for j in robot.joints]), np.array([j.upper for j in robot.joints]),
               f"SimConfig.trajectory ({robot.name}, {task} task)")


def _run(config: SimConfig) -> SimResult:
    if config.robot is not None:
        _checked_path(config.robot, config.task, config.path)
    feed = _inputs(config)
    return _result(config, feed[0], feed[1], _loop_only(config, feed).T)


def _loop_only(config: SimConfig, feed: tuple) -> np.ndarray:
    """The compiled run alone (thread-safe: its buffers are its own; the GIL is released)."""
    _, _, refs, par, x0 = feed
    return _runner(_structure(config))(x0, refs, par, config.substeps, config.plant_dt)


def simulate(config: SimConfig) -> SimResult:
    """Run one closed-loop simulation (compiled once per structure; T and the run length are inputs)."""
    if not isinstance(config, SimConfig):
        raise TypeError(f"simulate expects a SimConfig, got {type(config).__name__}")
    return _run(config)


def simulate_batch(configs: list[SimConfig], threads: int = 2) -> list[SimResult]:
    """Many runs on ``threads`` threads (the compiled loop releases the GIL); any structures."""
    configs = list(configs)
    for c in configs:
        if not isinstance(c, SimConfig):
            raise TypeError(f"simulate_batch expects SimConfigs, got {type(c).__name__}")
    if threads <= 1 or len(configs) <= 1:
        return [_run(c) for c in configs]
    precompile(configs)
    from concurrent.futures import ThreadPoolExecutor

    # inputs and results in this thread (they use the shared numeric() buffers); only the runs in threads
    feeds = [_inputs(c) for c in configs]
    with ThreadPoolExecutor(threads) as pool:
        outs = list(pool.map(_loop_only, configs, feeds))
    return [_result(c, f[0], f[1], o.T) for c, f, o in zip(configs, feeds, outs)]


def _result(config: SimConfig, t: np.ndarray, Xd: np.ndarray, out: np.ndarray) -> SimResult:
    N = config.samples
    y = _split_rows(out, _layouts(config.n, config.m, config.bound)["output"])
    flags = y["flag"][:, 0].astype(int)
    bad = np.nonzero(flags)[0]
    stable = bad.size == 0
    k_bad = int(bad[0]) if bad.size else N
    bound = _bound(config, y)
    valid = slice(0, k_bad)
    alpha_range = (0.0, float(np.min(bound["alpha_max"][valid]))) if k_bad else (0.0, float("nan"))
    err = Xd - y["X"]
    tmax = config.tau_max_vector
    metrics = dict(rms_paper=None, rms=None, max_error=None, axis_rms=None, chatter=None, saturation=None)
    if stable:
        sq = np.sum(err**2, axis=1)
        dtau = np.abs(np.diff(y["tau"], axis=0))
        every = 1 if config.metric_dt is None else round(config.metric_dt / config.T)
        metrics = dict(rms_paper=p_error(np.sqrt(sq[::every])), rms=float(np.sqrt(sq.mean())),
                       max_error=float(np.sqrt(sq.max())), axis_rms=np.sqrt(np.mean(err**2, axis=0)),
                       chatter=float(np.mean(dtau.mean(axis=0) / tmax)),
                       saturation=float(np.mean(np.abs(y["tau"]) >= tmax * (1 - 1e-12))))
    e_o = y.get("e_o")
    return SimResult(config=config, t=t, X=y["X"], X_d=Xd, q=y["q"], qd=y["qd"], tau=y["tau"], F=y["F"],
                     bound=bound, stable=stable,
                     reason="stable" if stable else REASONS[int(flags[k_bad])],
                     t_unstable=None if stable else float(t[k_bad]),
                     bound_max=float(np.max(bound["norm2"][valid])) if k_bad else float("nan"),
                     alpha_range=alpha_range, e_o=e_o,
                     orientation_rms=float(np.sqrt(np.mean(np.sum(e_o**2, axis=1)))) if stable and e_o is not None
                     else None, **metrics)


def _bound(config: SimConfig, y: dict) -> dict[str, np.ndarray]:
    """The bound (41) per sample: ‖A‖₂, ρ(A), λ_min(D*) (λ_min(Λ) for any robot), α*'s upper limit
    2 λ_min / max k_T and det J (the manipulability for a robot) — from the loop's closed forms (m = 3), or
    from its J D⁻¹ Jᵀ and J D⁻¹ K_T Jᵀ by numpy's eigenvalue routines (m = 6)."""
    kT = config.kT_torque
    if not config.bound:  # not asked for: NaN, never a number that was not computed
        nan = np.full(len(y["det_J"]), np.nan)
        return {"norm2": nan, "spectral_radius": nan.copy(), "lambda_min_D_star": nan.copy(), "alpha_max": nan.copy(),
                "det_J": y["det_J"][:, 0]}
    if "lam_min" in y:
        lam, norm2, rho = y["lam_min"][:, 0], y["norm2"][:, 0], y["rho"][:, 0]
    else:
        m = config.m
        M = y["mobility"].reshape(-1, m, m).transpose(0, 2, 1)  # CasADi's column-major blocks
        B = y["gain"].reshape(-1, m, m).transpose(0, 2, 1)
        ok = np.isfinite(M).all(axis=(1, 2)) & np.isfinite(B).all(axis=(1, 2))
        lam, norm2, rho = (np.full(len(M), np.nan) for _ in range(3))
        A = np.eye(m) - B[ok] * config.alpha_vector  # B D̄* with D̄* = diag(α)
        lam[ok] = 1 / np.linalg.eigvalsh((M[ok] + M[ok].transpose(0, 2, 1)) / 2)[:, -1]
        norm2[ok] = np.linalg.norm(A, 2, axis=(1, 2))
        rho[ok] = np.abs(np.linalg.eigvals(A)).max(axis=1)
    return {"norm2": norm2, "spectral_radius": rho, "lambda_min_D_star": lam, "alpha_max": 2 * lam / kT.max(),
            "det_J": y["det_J"][:, 0]}


def _split_rows(out: np.ndarray, layout=OUTPUT) -> dict[str, np.ndarray]:
    """The loop's outputs by name, one row per sample."""
    return {name: rows.T.copy() for name, rows in _split(out, layout).items()}


def _progress(iterable, total: int, desc: str):
    try:
        from tqdm import tqdm

        return tqdm(iterable, total=total, desc=desc, file=sys.stderr, disable=None)
    except ImportError:  # tqdm is optional: plain counter on stderr
        def gen():
            for i, item in enumerate(iterable, 1):
                print(f"\r{desc}: {i}/{total}", end="" if i < total else "\n", file=sys.stderr)
                yield item
        return gen()


def precompile(configs) -> None:
    """Compile (or load) each structure's loop once, e.g. before a process pool forks."""
    for structure in {_structure(c) for c in configs}:
        _runner(structure)


def simulate_many(configs: list[SimConfig], workers: int | None = None, desc: str = "simulate") -> list[SimResult]:
    """Run many simulations with a progress bar; ``workers`` > 1 uses a process pool."""
    configs = list(configs)
    precompile(configs)
    workers = workers if workers is not None else (1 if len(configs) < 8 else min(2, os.cpu_count() or 1))
    if workers <= 1:
        return list(_progress(map(simulate, configs), len(configs), desc))
    with ProcessPoolExecutor(workers) as pool:
        return list(_progress(pool.map(simulate, configs, chunksize=4), len(configs), desc))


# --- command line ----------------------------------------------------------------------------------

def plot(result: SimResult, path: str) -> None:
    """The paper's Figs. 6/7/11 for one run: circle tracking, joint torques, axis errors."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = result.config
    fig = plt.figure(figsize=(13, 4.2))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    ax.plot(*result.X_d.T, "k--", lw=1, label="desired")
    ax.plot(*result.X.T, "C0", lw=1.2, label="actual")
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title="circle tracking")
    ax.legend(fontsize=8)
    ax2 = fig.add_subplot(1, 3, 2)
    ax2.plot(result.t, result.tau, lw=0.8)
    ax2.set(xlabel="t (s)", ylabel="τ (N m or N)", title="joint torques")
    ax2.legend([f"τ{i + 1}" for i in range(result.tau.shape[1])], fontsize=8)
    ax3 = fig.add_subplot(1, 3, 3)
    ax3.plot(result.t, result.X_d - result.X, lw=0.8)
    ax3.set(xlabel="t (s)", ylabel="error (m)", title="axis errors")
    ax3.legend(["x", "y", "z"], fontsize=8)
    status = (f"rms_paper = {result.rms_paper:.4f}" if result.stable
              else f"UNSTABLE at t = {result.t_unstable:.2f} s ({result.reason})")
    fig.suptitle(f"{c.controller}: T = {c.T:g} s, α* = {c.alpha}, k_T = {c.kT}; {status}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    import json

    from .cli import PLOT_SUFFIXES, Parser, UsageError, check_file, guard

    prog = "python -m tdcsym.simulate"
    ap = Parser(prog=prog, description="Run one closed-loop simulation.")
    ap.add_argument("--controller", default="tdc", choices=CONTROLLERS)
    ap.add_argument("--T", type=float, default=0.001, help="sampling time (s)")
    ap.add_argument("--alpha", type=float, nargs="+", default=[1.0],
                    help="constant inertia α* (or m values: the diagonal of D̄* for a robot's task)")
    ap.add_argument("--kT", type=float, nargs="+", default=[1.0], help="torque constant (1 or 3 values)")
    ap.add_argument("--period", type=float, default=10.0)
    ap.add_argument("--accel", default="difference", choices=("difference", "exact"))
    ap.add_argument("--memory", default="commanded", choices=("commanded", "applied", "torque"))
    ap.add_argument("--kT-on", default="torque", choices=KT_ON, help="k_T on the torque (28k) or the command (27k)")
    ap.add_argument("--mass-model", default="rod", choices=("rod", "point"))
    ap.add_argument("--max-samples", type=int, default=SimConfig.max_samples, help="refuse longer runs")
    ap.add_argument("--urdf", metavar="FILE", help="simulate this robot instead of the paper's arm")
    ap.add_argument("--tip", metavar="LINK", help="with --urdf: the chain's last link")
    ap.add_argument("--task", default="position", choices=TASKS, help="position (m = 3) or pose (m = 6)")
    ap.add_argument("--radius", type=float, default=0.2, help="circle radius (m)")
    ap.add_argument("--plot", metavar="FILE.png", help=f"figure ({', '.join(PLOT_SUFFIXES)})")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)

    def work() -> int:
        if a.tip and not a.urdf:
            raise UsageError("--tip needs --urdf FILE")
        try:
            robot = Robot.from_urdf(a.urdf, tip=a.tip) if a.urdf else None
        except ValueError as err:
            raise UsageError(f"--urdf {a.urdf!r}: {err}") from None
        try:
            cfg = SimConfig(controller=a.controller, T=a.T, alpha=a.alpha[0] if len(a.alpha) == 1 else tuple(a.alpha),
                            kT=a.kT[0] if len(a.kT) == 1 else tuple(a.kT), period=a.period, accel=a.accel,
                            memory=a.memory, kT_on=a.kT_on, params=ArmParameters(mass_model=a.mass_model),
                            max_samples=a.max_samples, robot=robot, task=a.task, radius=a.radius)
        except ValueError as err:
            raise UsageError(str(err)) from None
        plot_path = check_file(a.plot, "--plot", PLOT_SUFFIXES) if a.plot else None
        cache.cache_dir()  # an unsafe cache is refused before the work
        try:
            res = simulate(cfg)
        except ValueError as err:  # the path leaves the workspace (checked before the run)
            raise UsageError(str(err)) from None
        summary = res.summary()
        if a.json:
            print(json.dumps(summary, indent=1, allow_nan=False))
        else:
            if res.stable:
                print(f"{res.verdict}: rms_paper (42) = {res.rms_paper:.5f}, rms = {res.rms:.6f} m, "
                      f"max error = {res.max_error:.5f} m, chatter = {res.chatter:.5f}, "
                      f"saturation = {res.saturation:.3f}")
            else:
                print(f"lost (unstable): {res.reason} at t = {res.t_unstable:.3f} s")
            scalar = not isinstance(cfg.alpha, tuple)
            print(f"bound (41): max ‖I − D*⁻¹J⁻ᵀK_TJᵀD̄*‖₂ = {res.bound_max:.4f} "
                  f"({'< 1' if res.bound_max < 1 else '≥ 1'}); "
                  + (f"α* admissible for the whole run: 0 < α* < {res.alpha_range[1]:.4f}" if scalar else
                     f"min λ_min(D*) over the run {np.nanmin(res.bound['lambda_min_D_star']):.4f} (D̄* diagonal)"))
        if plot_path:
            plot(res, str(plot_path))
            print(f"wrote {plot_path}", file=sys.stderr if a.json else sys.stdout)
        return 0

    return guard(prog, work)
