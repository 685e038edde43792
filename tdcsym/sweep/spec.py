"""A sweep's spec: the axes and fixed settings of a TOML file, validated value by value before any work."""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass, fields
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..params import ArmParameters
from ..robot import Robot
from ..simulator import SimConfig

METRICS = ("rms_paper", "rms", "max_error", "chatter", "saturation", "bound_max", "alpha_max", "t_unstable",
           "orientation_rms", "rho_max", "fraction_unstable", "growth", "floquet_log", "turn_growth", "torque_rms",
           "rejection_rms", "rejection_peak", "settling", "settle_time", "transient_peak", "branch_change")
# the sampled-data test (tdcsym.stability): the frozen profile and, for a periodic path, the periodic test
STABILITY_METRICS = ("rho_max", "fraction_unstable", "growth", "floquet_log", "turn_growth")
PREDICT_METRICS = (*STABILITY_METRICS, "bound_max")  # what predict = true computes (bound_max on the desired path)
UNITS = {"rms_paper": "P_error of (42), m", "rms": "RMS error, m", "max_error": "max error, m",
         "chatter": "chatter, mean |Δτ| / τ_max", "saturation": "saturation, fraction of samples at ±τ_max",
         "bound_max": "(41): max_k ‖A_k‖₂", "alpha_max": "admissible α* < 2λ_min(D*)/k_T, kg",
         "t_unstable": "time of instability, s", "orientation_rms": "orientation RMS error, rad",
         "rho_max": "sampled-data test: max_k ρ(∂Φ_k/∂x)", "fraction_unstable": "share of the path with ρ > 1",
         "growth": "largest Σ log ρ over a stretch of the path", "floquet_log": "periodic test: log ρ(M) per turn",
         "turn_growth": "periodic test: largest amplification within a turn (log)", "torque_rms": "torque rms, N·m",
         "rejection_rms": "error rms after the disturbance starts, m", "rejection_peak": "peak error after the "
         "disturbance starts, m", "settling": "settling time back within the tolerance, s",
         "settle_time": "start-up: from when on the error stays within the tolerance, s",
         "transient_peak": "start-up: the largest error before settle_time, m",
         "branch_change": "start-up: when the joints left the path's inverse-kinematics branch, s"}
LABELS = {"alpha": "α* (kg)", "kT": "k_T", "T": "T (s)", "period": "period (s)", "radius": "radius (m)",
          "Kp": "K_P (1/s²)", "Kd": "K_D (1/s)", "mass_model": "mass model", "plant_dt": "plant step (s)",
          "dis_value": "disturbance amplitude (N·m or N)", "dis_frequency": "disturbance frequency (Hz)",
          "payload_mass": "payload (kg)", "noise_q": "q noise std (rad)", "noise_qd": "q̇ noise std (rad/s)",
          "delay": "computation delay (samples)", "accel_cutoff": "Ẍ filter cutoff (Hz)"}
# a sweep above either is refused without --yes (a typo in num should not start hours of work)
MAX_RUNS = 100_000
MAX_HOURS = 1.0
MAX_AXIS_VALUES = 1_000_000  # an axis's num above this is refused as it is read, before any array is made
MAX_PLAN_RUNS = 2_000_000  # the runs a plan can hold in memory here (~2 kB each while it is made), even with --yes
CHECKED_VALUES = 65  # values of a long range axis validated as the spec is read (the ends, evenly spaced between)
_SIM_FIELDS = {f.name for f in fields(SimConfig)} - {"params", "trajectory", "disturbance"}
# a disturbance and a payload as sweepable numbers (a TOML file cannot hold a Step object): dis_kind "step"
# (dis_time, dis_value) or "sine" (dis_value = amplitude, dis_frequency, dis_phase, from dis_time), dis_space
# "joint" or "task"; payload_mass from payload_time
_DIS_FIELDS = {"dis_kind", "dis_value", "dis_frequency", "dis_time", "dis_phase", "dis_space", "payload_mass",
               "payload_time"}
_ARM_FIELDS = {"mass_model"}
_ROBOT_FIELDS = {"robot", "tip"}  # robot = "path.urdf" (relative to the spec file's folder), tip = "LINK"


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: axes (name → tuple of values), fixed settings, chunk size, metrics, map; ``log_axes``
    the axes drawn on a log scale (log ranges, and lists of positive values more evenly spaced in log than in
    linear terms over at least a decade); ``predict`` only the sampled-data test at ``points`` points of the
    desired path, no simulation (``tdcsym.stability``)."""

    axes: dict
    """Name → tuple of values (the product is swept)."""
    fixed: dict
    """Settings every run shares."""
    chunk: int = 50
    """Runs per stored chunk."""
    metrics: tuple = ("rms_paper", "chatter", "bound_max")
    """The columns kept per run."""
    map_x: str | None = None
    """The heat map's x axis (default the first axis)."""
    map_y: str | None = None
    """Its y axis (default the second)."""
    map_metric: str = "rms_paper"
    """The metric it colours."""
    log_axes: frozenset = frozenset()
    """Axes drawn on a log scale."""
    predict: bool = False
    """Only the sampled-data test, no simulation."""
    points: int = 50
    """Path points of the sampled-data test."""
    floquet: bool = True
    """The periodic test for a periodic path (``sampled_stability(floquet=…)``); false: the frozen profile alone
    (~25× cheaper on the paper's arm at T = 10 ms, and the verdict it gives is local)."""

    @property
    def stability(self) -> bool:
        """Whether the runs get the sampled-data test (``predict``, or a stability metric asked for)."""
        return self.predict or any(m in STABILITY_METRICS for m in (*self.metrics, self.map_metric))

    @property
    def runs(self) -> int:
        """The number of runs: the product of the axes' lengths (known without building a configuration)."""
        return math.prod(len(v) for v in self.axes.values())

    @property
    def robot(self) -> Robot | None:
        """The robot of ``robot = "path.urdf"`` (parsed once), or None for the paper's arm."""
        if "robot" not in self.fixed:
            return None
        return robot_from(str(self.fixed["robot"]), self.fixed.get("tip"))

    def settings(self) -> list[dict]:
        """Each run's settings as the spec gives them (the fixed ones and its point on the axes)."""
        names = list(self.axes)
        combos = itertools.product(*(self.axes[n] for n in names))
        return [{**self.fixed, **dict(zip(names, combo))} for combo in combos]

    def configs(self) -> list[SimConfig]:
        """Every run of the sweep as a ``SimConfig`` (the axes' product over the fixed settings), in plan order."""
        robot = self.robot
        return [config(s, robot) for s in self.settings()]


@lru_cache(maxsize=16)
def robot_from(path: str, tip: str | None) -> Robot:
    """``Robot.from_urdf`` of a spec's ``robot`` path, parsed once per process.

    Args:
        path: the URDF.
        tip: the chain's last link, or None.
    """
    return Robot.from_urdf(path, tip=tip)


def config(values: dict, robot: Robot | None = None) -> SimConfig:
    """The SimConfig of one run's settings (``robot``: the parsed robot of ``values["robot"]``, if known)."""
    settings = dict(values)
    arm = {k: settings.pop(k) for k in list(settings) if k in _ARM_FIELDS}
    path, tip = settings.pop("robot", None), settings.pop("tip", None)
    if path is not None:
        if arm:
            raise ValueError("sweep spec: mass_model is the paper's arm's; it does not apply to a robot")
        settings["robot"] = robot if robot is not None else robot_from(str(path), tip)
    elif tip is not None:
        raise ValueError("sweep spec: tip needs robot = \"path.urdf\"")
    for name in ("kT", "alpha", "normal", "center", "payload", "noise_q", "noise_qd"):
        if isinstance(settings.get(name), list):
            settings[name] = tuple(settings[name])
    dis = {k: settings.pop(k) for k in list(settings) if k in _DIS_FIELDS}
    if "payload_mass" in dis:
        settings["payload"] = (dis.pop("payload_mass"), dis.pop("payload_time", 0.0))
    elif "payload_time" in dis:
        raise ValueError("sweep spec: payload_time needs payload_mass")
    if dis:
        settings["disturbance"] = _disturbance(dis)
    return SimConfig(**settings, params=ArmParameters(**arm))


def _disturbance(d: dict):
    """The Step or Sine of a spec's dis_* settings."""
    from ..disturbance import Sine, Step

    kind, space = d.pop("dis_kind", None), d.pop("dis_space", "joint")
    value = tuple(d.pop("dis_value")) if isinstance(d.get("dis_value"), list) else d.pop("dis_value", None)
    if kind not in ("step", "sine") or value is None:
        raise ValueError(f"sweep spec: a disturbance needs dis_kind = \"step\" or \"sine\" and dis_value, got "
                         f"dis_kind = {kind!r}, dis_value = {value!r}")
    if kind == "step":
        if set(d) - {"dis_time"}:
            raise ValueError(f"sweep spec: a step takes dis_time and dis_value, not {sorted(set(d) - {'dis_time'})}")
        return Step(d.get("dis_time", 0.0), value, space=space)
    if "dis_frequency" not in d:
        raise ValueError("sweep spec: a sine needs dis_frequency (Hz)")
    return Sine(value, d["dis_frequency"], d.get("dis_phase", 0.0), space=space, start=d.get("dis_time", 0.0))


def log_spaced(values) -> bool:
    """Positive numbers over at least a decade, more evenly spaced in log than in linear terms.

    Args:
        values: an axis's values.
    """
    if len(values) < 3 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0
                                  for v in values):
        return False
    v = np.sort(np.asarray(values, dtype=float))
    if v[-1] / v[0] < 10:
        return False

    def spread(d):
        return np.std(d) / np.mean(d)

    return bool(spread(np.diff(np.log(v))) < spread(np.diff(v)))


def sampled(values: tuple, k: int = CHECKED_VALUES) -> tuple:
    """At most ``k`` of an axis's ``values``: all of a short axis, else both ends and evenly spaced ones between.

    Args:
        values: the axis's values.
        k: how many at most.
    """
    if len(values) <= k:
        return values
    return tuple(values[i] for i in np.unique(np.linspace(0, len(values) - 1, k).round().astype(int)))


def _axis_values(name: str, raw) -> tuple:
    if isinstance(raw, list):
        # vector values (kT per joint, normal) as SimConfig stores them: tuples of floats
        values = tuple(tuple(float(x) for x in v) if isinstance(v, list) else v for v in raw)
    elif isinstance(raw, dict):
        unknown = set(raw) - {"start", "stop", "num", "scale"}
        if unknown:
            raise ValueError(f"sweep spec: axes.{name} has unknown keys {sorted(unknown)}")
        try:
            start, stop, num = raw["start"], raw["stop"], raw["num"]
        except KeyError as err:
            raise ValueError(f"sweep spec: axes.{name} needs start, stop and num (missing {err})") from None
        if isinstance(num, bool) or not isinstance(num, int):
            raise ValueError(f"sweep spec: axes.{name}.num must be an integer, got {num!r}")
        for key, v in (("start", start), ("stop", stop)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise ValueError(f"sweep spec: axes.{name}.{key} must be a finite number, got {v!r}")
        start, stop = float(start), float(stop)
        scale = raw.get("scale", "linear")
        if scale not in ("linear", "log"):
            raise ValueError(f"sweep spec: axes.{name}.scale must be 'linear' or 'log', got {scale!r}")
        if num < 1:
            raise ValueError(f"sweep spec: axes.{name} is an empty range (num = {num})")
        if num > MAX_AXIS_VALUES:
            raise ValueError(f"sweep spec: axes.{name}.num = {num} is more than the {MAX_AXIS_VALUES} values an axis "
                             "can have")
        if scale == "log" and (start <= 0 or stop <= 0):
            raise ValueError(f"sweep spec: axes.{name} log range needs positive start and stop")
        grid = np.geomspace(start, stop, num) if scale == "log" else np.linspace(start, stop, num)
        values = tuple(float(v) for v in grid)
    else:
        values = (raw,)
    if not values:
        raise ValueError(f"sweep spec: axes.{name} is empty")
    return values


def load_spec(source: str | Path | dict) -> SweepSpec:
    """Parse and validate a spec (a TOML path, TOML text, or the parsed dict); errors name the field.

    Args:
        source: a TOML file's path, TOML text, or the parsed dict.
    """
    home = None  # a spec file's folder: its robot path is read from there
    if isinstance(source, dict):
        raw = source
    else:
        is_file = Path(str(source)).exists()
        text = Path(source).read_text() if is_file else str(source)
        home = Path(source).resolve().parent if is_file else None
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ValueError(f"sweep spec: not valid TOML ({err})") from None
    unknown_top = set(raw) - {"sweep", "axes"}
    if unknown_top:
        raise ValueError(f"sweep spec: unknown section(s) {sorted(unknown_top)}")
    sweep = dict(raw.get("sweep", {}))
    axes_raw = raw.get("axes", {})
    if not axes_raw:
        raise ValueError("sweep spec: [axes] is missing or empty")
    allowed = _SIM_FIELDS | _ARM_FIELDS | _ROBOT_FIELDS | _DIS_FIELDS
    for name in axes_raw:
        if name in _ROBOT_FIELDS:
            raise ValueError(f"sweep spec: {name!r} must be a fixed setting in [sweep], not an axis")
        if name not in allowed:
            raise ValueError(f"sweep spec: unknown axis {name!r}; axes can be {sorted(allowed)}")
    axes = {name: _axis_values(name, v) for name, v in axes_raw.items()}
    chunk = sweep.pop("chunk", 50)
    predict = sweep.pop("predict", False)
    points = sweep.pop("points", 50)
    floquet = sweep.pop("floquet", True)
    if not isinstance(floquet, bool):
        raise ValueError(f"sweep spec: sweep.floquet must be true or false, got {floquet!r}")
    if not isinstance(predict, bool):
        raise ValueError(f"sweep spec: sweep.predict must be true or false, got {predict!r}")
    if isinstance(points, bool) or not isinstance(points, int) or points < 2:
        raise ValueError(f"sweep spec: sweep.points must be an integer ≥ 2, got {points!r}")
    metrics = tuple(sweep.pop("metrics", ("rms_paper", "chatter", "bound_max")))
    bad = [m for m in metrics if m not in METRICS]
    if bad:
        raise ValueError(f"sweep spec: unknown metric(s) {bad}; known: {list(METRICS)}")
    mp = sweep.pop("map", {}) or {}
    if not isinstance(mp, dict) or set(mp) - {"x", "y", "metric"}:
        raise ValueError(f"sweep spec: sweep.map takes x, y and metric, got {mp!r}")
    fixed = sweep
    for name in fixed:
        if name not in allowed:
            raise ValueError(f"sweep spec: unknown setting sweep.{name}; settings can be {sorted(allowed)}")
        if name in axes:
            raise ValueError(f"sweep spec: {name!r} is both an axis and a fixed setting")
    if "robot" in fixed and home is not None and isinstance(fixed["robot"], str):
        fixed["robot"] = str(home / fixed["robot"])  # relative to the spec's folder (an absolute path stays)
    if "robot" in fixed:
        try:
            robot_from(str(fixed["robot"]), fixed.get("tip"))
        except (ValueError, OSError) as err:
            raise ValueError(f"sweep spec: sweep.robot = {fixed['robot']!r}: {err}") from None
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise ValueError(f"sweep spec: sweep.chunk must be a positive integer, got {chunk!r}")
    names = list(axes)
    map_x = mp.get("x", names[0])
    map_y = mp.get("y", names[1] if len(names) > 1 else None)
    for key, v in (("x", map_x), ("y", map_y)):
        if v is not None and v not in axes:
            raise ValueError(f"sweep spec: map.{key} = {v!r} is not an axis")
    map_metric = mp.get("metric", metrics[0] if not predict or metrics[0] in PREDICT_METRICS else "rho_max")
    if map_metric not in METRICS:
        raise ValueError(f"sweep spec: map.metric {map_metric!r} unknown; known: {list(METRICS)}")
    if predict:  # metrics asked for (not the defaults) must be ones the test gives
        asked = (*(metrics if "metrics" in raw.get("sweep", {}) else ()), map_metric)
        needs = sorted({m for m in asked if m not in PREDICT_METRICS})
        if needs:
            raise ValueError(f"sweep spec: predict = true simulates nothing; {needs} need a simulation "
                             f"(predict gives {list(PREDICT_METRICS)})")
        metrics = tuple(m for m in metrics if m in PREDICT_METRICS) or STABILITY_METRICS
    log_axes = frozenset(n for n, v in axes_raw.items()
                         if (isinstance(v, dict) and v.get("scale") == "log") or log_spaced(axes[n]))
    spec = SweepSpec(axes, fixed, chunk, metrics, map_x, map_y, map_metric, log_axes, predict, points, floquet)
    # every value of every axis must make a valid SimConfig (the others at their first value), a long range at
    # CHECKED_VALUES of its values; every run, and the combinations of axes that only fail together (e.g. T and
    # period), are checked again when the plan is made, before any run
    robot = spec.robot
    for name in names:
        for v in sampled(axes[name]):
            try:
                config({**fixed, **{n: axes[n][0] for n in names}, name: v}, robot)
            except (ValueError, TypeError) as err:
                raise ValueError(f"sweep spec: axes.{name} = {v!r}: {err}") from None
    tasks = axes.get("task", (fixed.get("task", "position"),))
    if "orientation_rms" in (*metrics, map_metric) and "pose" not in tasks:
        raise ValueError("sweep spec: metric 'orientation_rms' needs task = \"pose\" (a robot's pose task)")
    return spec
