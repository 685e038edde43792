"""What the compiled loop is fed for one run: the desired path, the references with the disturbances and the
noise, the runtime parameters, the initial state; and the check that the path can be followed."""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

import numpy as np

from ..compiled import numeric
from ..control import MODEL_BASED
from ..robot import Robot
from ..trajectory import Circle, Waypoints, check_path
from .config import SimConfig
from .structure import structure_of


def trajectory(config: SimConfig, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """X_d, Ẋ_d, Ẍ_d of ``config``'s path at the times ``t`` (arrays (N, 3)), as ``tdcsym.simulator`` defines them."""
    X0, anchor = _robot_start(config.plant)
    return config.path.sample(t, X0, anchor)


@lru_cache(maxsize=64)
def _robot_start(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """A robot's tool position at q0 and the circle's reference point, its joint 2's origin there (the shoulder),
    once per robot: every run starts there."""
    from ..kinematics import constants, terms

    q0 = np.asarray(robot.q0)
    t = terms(constants(robot, False), np.cos(q0), np.sin(q0), q0, np.zeros(robot.n))
    anchors = t["anchors"]
    start = np.asarray(t["fk"], dtype=float), np.asarray(anchors[min(1, len(anchors) - 1)], dtype=float)
    for a in start:
        a.flags.writeable = False  # shared by every run of the robot
    return start


# what the inputs read of a robot's numerics (the path check, the start): an object of their own, so that a first
# run compiles neither C_mat nor Λ nor J̄ (most of the whole object's compile)
KINEMATICS = ("fk", "orientation", "J", "manipulability", "G")


def _initial_state(config: SimConfig) -> np.ndarray:
    plant = config.plant
    n, m = config.n, config.m
    # a redundant robot's gravity start needs J̄ (Λ inside): the whole object, not a third one beside the subset
    needs_J_bar = n > m and config.start == "gravity"
    num = numeric(plant, config.task) if needs_J_bar else numeric(plant, config.task, KINEMATICS)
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
    return numeric(config.plant, config.task, KINEMATICS).orientation(np.asarray(config.plant.q0))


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
    payload mass.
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
    """Refuse ``config`` (ValueError naming the path) if its path leaves the workspace or nears the singular set,
    before the run: every robot's, the paper's arm's too (a circle of radius 5 m, or q0 on the singular set)."""
    _checked_path(config.plant, config.task, config.path)


@lru_cache(maxsize=64)
def _checked_path(robot: Robot, task: str, path) -> None:
    """The path is reachable and away from the singular set (``trajectory.check_path``, 201 points); a circle that
    is not is refused with the largest radius of the same circle that is (bisection, to 1 %)."""
    try:
        _check_once(robot, task, path)
    except ValueError as exc:
        if not isinstance(path, Circle) or "starts on the singular set" in str(exc):
            raise
        fits = _largest_radius(robot, task, path)
        hint = (f"; the same circle fits up to --radius {fits:.3g} m" if fits else
                "; no circle of this centre and normal fits from q0: try another --q0, --center or --normal")
        raise ValueError(f"{exc}{hint}") from None


def _check_once(robot: Robot, task: str, path) -> None:
    config = SimConfig(robot=robot, task=task, trajectory=path)
    t = np.linspace(0.0, config.duration, 201)
    Xd = trajectory(config, t)[0]
    num = numeric(robot, task, KINEMATICS)
    check_path(num, np.asarray(robot.q0), Xd, _orientation_target(config) if task == "pose" else None, t,
               np.array([j.lower for j in robot.joints]), np.array([j.upper for j in robot.joints]),
               f"SimConfig.trajectory ({robot.name}, {task} task)")


def _largest_radius(robot: Robot, task: str, path: Circle) -> float | None:
    """The largest radius ≤ ``path.radius`` at which the circle passes the check (None: not even 1 % of it)."""
    def fits(radius: float) -> bool:
        try:
            _check_once(robot, task, replace(path, radius=radius))
        except ValueError:
            return False
        return True

    lo, hi = 0.0, path.radius
    if not fits(0.01 * hi):
        return None
    lo = 0.01 * hi
    while hi - lo > 0.01 * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo
