"""``SimConfig``: one simulation, validated on construction (every choice a named option; see the package)."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np

from ..control import CONTROLLERS, KT_ON, torque_gain
from ..disturbance import Disturbance
from ..kinematics import DEFAULT_TASK, TASKS
from ..params import ArmParameters
from ..robot import Robot, as_robot
from ..trajectory import Circle, Waypoints
from .layout import LoopExtras, _layouts, _size

MAX_QD, MAX_ERROR, MIN_DET = 50.0, 0.5, 1e-6
CHATTER_LIMIT, SATURATION_LIMIT = 0.01, 0.5
VERDICTS = ("tracks", "drifts", "chatters", "saturated", "lost")
PHYSICS = ("tdcsym", "mujoco")
ACCEL = ("difference", "exact", "filtered")
MAX_DELAY = 100  # samples of computation delay (the torque queue is part of the loop's state)
TRACK_FRACTION = 0.25  # the default track_tol: a quarter of the path's radius (0.05 m on the paper's circle)
MIN_TRACK_TOL = 1e-3  # m: a path of (almost) no size still gets a tolerance
REASONS = {1: "non-finite state", 2: f"joint speed > {MAX_QD:g} rad/s", 3: f"tracking error > {MAX_ERROR:g} m",
           4: f"|det J| < {MIN_DET:g} (singular)"}


@dataclass(frozen=True)
class SimConfig:
    """One simulation: the plant, the law, the path, the timing and what acts on the loop, each field below.

    Validated on construction: a bad value raises ``ValueError`` naming it, before anything is built. The
    semantics (plant, controller sample, acceleration estimate, memory, metrics, verdicts) are those of
    ``tdcsym.simulator``; every field is also an option of ``python -m tdcsym.simulate`` and an axis of a sweep.
    Disturbances, payload, noise, quantization, delay and the filtered acceleration are all compiled into the loop
    (``LoopExtras``); left at their defaults they cost nothing."""

    controller: str = "tdc"
    """The law: ``pd``, ``tdc`` (27), ``dob_nonmodel`` (18)–(20), ``dob_model`` (14), ``tdc_model`` (26)."""
    T: float = 0.001
    """Sampling time T (s); a whole multiple of ``plant_dt``."""
    alpha: float | tuple[float, ...] = 1.0
    """The constant inertia α* of D̄* = α*I (kg), or m values: a diagonal D̄* (robots only)."""
    kT: float | tuple[float, float, float] = 1.0
    """The torque constant k_T of K_T = k_T I (28): a scalar, or one value per joint."""
    Kp: float = 100.0
    """Proportional gain K_P (1/s²) of V = Ẍ_d + K_D ė + K_P e, eq. (6)."""
    Kd: float = 20.0
    """Derivative gain K_D (1/s), eq. (6)."""
    period: float = 10.0
    """The circle's period P (s): one turn."""
    radius: float = 0.2
    """The circle's radius ρ (m)."""
    normal: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """The circle plane's normal (normalised)."""
    center: tuple[float, float, float] | None = None
    """The circle's centre (m); default X0 − ρu, so that the circle passes through the start point."""
    ramp: float = 0.0
    """Seconds of constant angular acceleration at the start (the turn then lasts P + ramp/2)."""
    plant_dt: float = 1e-4
    """The plant's fixed RK4 step (s)."""
    accel: str = "difference"
    """Ẍ(t−T): ``"difference"`` (Ẋ_k − Ẋ_{k−1})/T, ``"exact"`` (the plant's), or ``"filtered"`` (the difference
    through a first-order low-pass of ``accel_cutoff`` Hz)."""
    memory: str = "commanded"
    """The F(t−T) the law remembers: ``"commanded"`` (its own), ``"applied"`` (J⁻ᵀK_T⁻¹τ_applied, anti-windup)
    or ``"torque"`` (J⁻ᵀτ_applied: k_T compounds)."""
    start: str = "zero"
    """How the run starts: ``"zero"`` (at rest at q0 with F(−T) = 0, the paper's), ``"gravity"`` (at rest, F(−T) the
    force holding gravity at q0) or ``"orbit"`` (on the path: the loop's nominal state there — q, q̇, F(−T), Ẋ(−T),
    the filter's and the delay queue's states, ``simulator.nominal`` — so that a run shows the loop, not its
    start-up; a periodic circle only)."""
    mass_error: float = 0.0
    """Relative mass error of the model-based laws' nominal model (``dob_model``, ``tdc_model``)."""
    metric_dt: float | None = None
    """The grid (s) of ``rms_paper`` (a logging rate); default every sample."""
    params: ArmParameters = field(default_factory=ArmParameters)
    """The paper's arm (Table 1): masses, lengths, friction, limits, q0."""
    kT_on: str = "torque"
    """Where k_T acts: ``"torque"`` (τ = K_T JᵀF, 28k) or ``"command"`` (on the commanded acceleration, 27k)."""
    max_samples: int = 1_000_000
    """Refuse runs of more samples (raise it to allow them)."""
    max_substeps: int = 10_000
    """Refuse more RK4 sub-steps per sample (T / ``plant_dt``)."""
    max_memory_mb: float = 2048.0
    """Refuse runs whose buffers are estimated above this many MB."""
    robot: Robot | None = None
    """Any robot (``tdcsym.Robot``) instead of the paper's arm; ``Robot.from_params`` is normalised to ``params``."""
    task: str = DEFAULT_TASK
    """The task of a robot: ``"position"`` (m = 3) or ``"pose"`` (m = 6, orientation error vex(R_d Rᵀ)/2)."""
    trajectory: Circle | Waypoints | None = None
    """The desired path: a ``Circle`` or ``Waypoints`` (``tdcsym.trajectory``); default the circle of
    ``radius``, ``normal``, ``period``, ``center``, ``ramp``."""
    K_null: float = 1.0
    """Null-space damping gain of a redundant robot's posture torque τ₀ = −K_null(q̇ + k_q(q − q0))."""
    k_q: float = 1.0
    """Null-space stiffness of the posture torque (1/s)."""
    bound: bool = True
    """Compute the bound (41) along the run (``False``: the same run, the bound's arrays NaN)."""
    t_end: float | None = None
    """The run's length (s); default the path's duration (one turn of the circle)."""
    track_tol: float | None = None
    """The largest Cartesian error (m) of a run that "tracks"; default ``tolerance`` (a quarter of the
    path's radius)."""
    disturbance: Disturbance | tuple[Disturbance, ...] | None = None
    """A ``tdcsym.disturbance`` Step, Sine, Chirp or Samples (or a tuple, summed): joint torques τ_dis, or task
    forces F_dis with ``space="task"``; the plant gets D q̈ + C + G = τ + τ_dis + JᵀF_dis (eqs. (1), (3))."""
    payload: tuple[float, float] | None = None
    """(mass_kg, time): a point mass at the tool from ``time`` on (the plant changes; the controllers keep
    their model)."""
    noise_q: float | tuple[float, ...] = 0.0
    """Gaussian noise (std, rad or m; one value or one per joint) on the q the controller measures."""
    noise_qd: float | tuple[float, ...] = 0.0
    """Gaussian noise (std, rad/s; one value or one per joint) on the measured q̇."""
    quantization: int | None = None
    """An encoder of this many counts per revolution on the measured q."""
    delay: int = 0
    """Samples of computation delay: the torque reaches the plant ``delay`` samples after it is computed
    (at most 100)."""
    seed: int = 0
    """The seed of the measurement noise."""
    accel_cutoff: float | None = None
    """The cutoff (Hz) of ``accel="filtered"``'s low-pass, β = 1 − e^(−2π f_c T)."""
    physics: str = "tdcsym"
    """The plant: ``"tdcsym"`` (the loop's own RK4 on the robot's equations) or ``"mujoco"`` (MuJoCo steps it:
    ``simulator.mujoco_loop``; the controller's models stay the ``Robot``'s). Needs ``tdcsym[mujoco]``."""
    mjcf: str | None = None
    """A MuJoCo scene (MJCF file) as the plant: the robot with whatever else (a table, objects, contacts), its
    joints found by the robot's joint names, its timestep ``plant_dt``; implies ``physics="mujoco"``. None: the
    robot's own MJCF (``Robot.to_mjcf``: RK4, contacts and joint-limit constraints off, as tdcsym's plant)."""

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
        for name, allowed in (("accel", ACCEL), ("memory", ("commanded", "applied", "torque")),
                              ("start", ("zero", "gravity", "orbit")), ("kT_on", KT_ON)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"SimConfig.{name} must be one of {allowed}, got {getattr(self, name)!r}")
        object.__setattr__(self, "mass_error", number("mass_error", self.mass_error, "a relative error in (-1, 10)"))
        if not -1 < self.mass_error < 10:
            raise ValueError(f"SimConfig.mass_error must be a relative error in (-1, 10), got {self.mass_error!r}")
        if self.track_tol is not None:
            object.__setattr__(self, "track_tol", positive("track_tol", self.track_tol))
        if self.t_end is not None:
            object.__setattr__(self, "t_end", positive("t_end", self.t_end))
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
        self._check_extras()
        self._check_size()
        self._check_physics()
        if self.start == "orbit" and (self.period_samples is None or self.period_samples[0] != 1):
            raise ValueError("SimConfig.start = 'orbit' needs a path periodic from t = 0: a circle without a ramp "
                             f"whose period is a whole number of samples (period {self.period!r}, ramp "
                             f"{self.ramp!r}, T {self.T!r}; waypoints have no orbit)")

    def _check_physics(self) -> None:
        """``physics`` and ``mjcf``: MuJoCo installed, the scene readable, before any run."""
        if self.mjcf is not None:
            object.__setattr__(self, "mjcf", str(self.mjcf))
            object.__setattr__(self, "physics", "mujoco")
        if self.physics not in PHYSICS:
            raise ValueError(f"SimConfig.physics must be one of {PHYSICS}, got {self.physics!r}")
        if self.physics == "mujoco":
            from .._mjcf import mujoco_module

            try:
                mujoco_module()
            except ImportError:
                raise ValueError("SimConfig.physics = 'mujoco' needs MuJoCo: pip install 'tdcsym[mujoco]'") from None
            if self.payload is not None and self.mjcf is not None:
                raise ValueError("SimConfig.payload on a scene (mjcf=): weld the payload into the scene instead (the "
                                 "robot's own MJCF carries one at the tool)")

    def _check_extras(self) -> None:
        """The disturbance, payload, noise, quantization, delay and filter options (each named when wrong)."""
        dis = self.disturbance
        dis = () if dis is None else (dis,) if isinstance(dis, Disturbance) else dis
        if not isinstance(dis, tuple) or not all(isinstance(d, Disturbance) for d in dis):
            raise ValueError(f"SimConfig.disturbance must be a tdcsym.disturbance Step, Sine, Chirp or Samples (or a "
                             f"tuple of them), got {self.disturbance!r}")
        for d in dis:  # the widths must fit this robot and task before the run starts
            d.sample(np.zeros(1), self.n if d.space == "joint" else self.m)
        object.__setattr__(self, "disturbance", dis or None)
        if self.payload is not None:
            try:
                mass, time = (float(v) for v in self.payload)
            except (TypeError, ValueError):
                raise ValueError(f"SimConfig.payload must be (mass_kg, time_s), got {self.payload!r}") from None
            if not (math.isfinite(mass) and mass > 0 and math.isfinite(time) and time >= 0):
                raise ValueError(f"SimConfig.payload must be (mass_kg > 0, time_s >= 0), got {self.payload!r}")
            object.__setattr__(self, "payload", (mass, time))
        for name in ("noise_q", "noise_qd"):
            v = np.atleast_1d(np.asarray(getattr(self, name), dtype=object))
            if v.ndim != 1 or len(v) not in (1, self.n) or any(isinstance(x, bool) or not isinstance(x, numbers.Real)
                                                               or not math.isfinite(x) or x < 0 for x in v):
                raise ValueError(f"SimConfig.{name} must be a std >= 0 or {self.n} of them, got "
                                 f"{getattr(self, name)!r}")
            object.__setattr__(self, name, float(v[0]) if len(v) == 1 else tuple(float(x) for x in v))
        for name, lo in (("quantization", 2), ("delay", 0), ("seed", 0)):
            v = getattr(self, name)
            if name == "quantization" and v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < lo:
                raise ValueError(f"SimConfig.{name} must be an integer >= {lo}, got {v!r}")
            object.__setattr__(self, name, int(v))
        if self.delay > MAX_DELAY:
            raise ValueError(f"SimConfig.delay must be at most {MAX_DELAY} samples, got {self.delay}")
        if self.accel == "filtered":
            if self.accel_cutoff is None:
                raise ValueError("SimConfig.accel = 'filtered' needs accel_cutoff (Hz)")
            cutoff = self.accel_cutoff
            if isinstance(cutoff, bool) or not isinstance(cutoff, numbers.Real) or not 0 < cutoff < math.inf:
                raise ValueError(f"SimConfig.accel_cutoff must be a positive frequency in Hz, got {cutoff!r}")
            object.__setattr__(self, "accel_cutoff", float(cutoff))
        elif self.accel_cutoff is not None:
            raise ValueError(f"SimConfig.accel_cutoff = {self.accel_cutoff!r} needs accel = 'filtered'")

    @property
    def extras(self) -> LoopExtras:
        """What the options above add to the compiled loop's graph (a part of its structure)."""
        dis = self.disturbance or ()
        return LoopExtras(delay=self.delay, filtered=self.accel == "filtered",
                          joint_dis=any(d.space == "joint" for d in dis), task_dis=any(d.space == "task" for d in dis),
                          noise=bool(np.any(np.asarray(self.noise_q) > 0) or np.any(np.asarray(self.noise_qd) > 0)),
                          quantized=self.quantization is not None, payload=self.payload is not None)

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
        lay = _layouts(self.n, self.m, self.bound, self.extras)
        per_sample = 8 * (2 * _size(lay["output"]) + lay["ref"] + _size(lay["params"])) + 500
        return self.samples * per_sample / 2**20

    @property
    def n(self) -> int:
        """Joints: 3 for the paper's arm."""
        return self.plant.n

    @property
    def plant(self) -> Robot:
        """The plant, always a ``Robot``: ``robot``, or the paper's arm ``Robot.from_params(params)`` (its terms
        from the exact derivation). The one thing the simulator, the lanes and the stability test run."""
        return self.robot if self.robot is not None else as_robot(self.params)

    @property
    def m(self) -> int:
        """Task dimensions: 3 (position) or 6 (pose: position and orientation)."""
        return 3 if self.task == "position" else 6

    @property
    def period_samples(self) -> tuple[int, int] | None:
        """(first sample, N) of one whole period of the path at the sample time: a circle after its ramp, N =
        period/T; None where the path is not periodic in whole samples (waypoints, a period that is not a whole
        number of samples). The circle goes on past the run's end, so a run of one turn has its period too."""
        path = self.path
        if not isinstance(path, Circle):
            return None
        n = path.period / self.T
        if abs(n - round(n)) > 1e-9 * n:
            return None
        return int(math.ceil(path.ramp / self.T)) + 1, int(round(n))  # after the ramp the angular speed is constant

    @property
    def path(self) -> Circle | Waypoints:
        """The desired path: ``trajectory``, or the circle of the fields radius, normal, period, center, ramp."""
        if self.trajectory is not None:
            return self.trajectory
        circle = self.__dict__.get("_circle")  # built once (validated) per configuration; not a field
        if circle is None:
            circle = Circle(self.radius, tuple(self.normal), self.period, self.center, self.ramp)
            object.__setattr__(self, "_circle", circle)
        return circle

    @property
    def tolerance(self) -> float:
        """The largest Cartesian error (m) of a run that "tracks": ``track_tol``, or a quarter of the path's radius
        (``TRACK_FRACTION``; 0.05 m on the paper's 0.2 m circle, the error at which a circle is visibly another
        curve), at least ``MIN_TRACK_TOL``."""
        if self.track_tol is not None:
            return self.track_tol
        return max(MIN_TRACK_TOL, TRACK_FRACTION * self.path.size)

    @property
    def tau_max_vector(self) -> np.ndarray:
        """The torque limits per joint: Table 1's τ_max for the arm, each joint's effort for a robot."""
        return self.plant.tau_max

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
        """The run's length: ``t_end``, or the path's duration."""
        return self.t_end if self.t_end is not None else self.path.duration

    @property
    def samples(self) -> int:
        return round(self.duration / self.T)
