"""The simulator on any robot (UR5, Panda): against an independent Python loop with Pinocchio's ``aba`` as the
plant, the recursion (37) at every sample, the null space, energy, TDC ≡ nonmodel DOB, paths and validation."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from oracle import pinocchio_tdc_loop, robots_dir

import tdcsym
from tdcsym import Robot, SimConfig, simulate
from tdcsym.simulator import plant_rk4, trajectory
from tdcsym.trajectory import Circle, Waypoints

UR5 = robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf"
PANDA = robots_dir() / "panda_description" / "urdf" / "panda.urdf"
POSE_ALPHA = (1.0, 1.0, 1.0, 0.01, 0.01, 0.01)  # D̄* = diag(α_p I, α_o I): kg and kg m²


@pytest.fixture(scope="module")
def ur5():
    return Robot.from_urdf(UR5)


@pytest.fixture(scope="module")
def panda():
    return Robot.from_urdf(PANDA, tip="panda_hand_tcp")


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_against_a_pinocchio_aba_loop(name, ur5, panda):
    """UR5 in the pose task (square J: the paper's law with J⁻ᵀ), Panda in the position task (redundant: the
    null-space posture torque through J̄): 2 s of the circle, the same run written again with Pinocchio."""
    robot, urdf, task, alpha = ((ur5, UR5, "pose", POSE_ALPHA) if name == "ur5" else
                                (panda, PANDA, "position", 0.5))
    cfg = SimConfig(robot=robot, task=task, controller="tdc", T=0.001, alpha=alpha,
                    trajectory=Circle(radius=0.1, period=2.0))
    res = simulate(cfg)
    assert res.verdict == "tracks"
    q_ref, tau_ref = pinocchio_tdc_loop(cfg, urdf)
    assert np.abs(res.q - q_ref).max() < 1e-9
    assert np.abs(res.tau - tau_ref).max() / np.abs(tau_ref).max() < 1e-9


def test_tdc_and_nonmodel_dob_are_one_law_on_the_ur5(ur5):
    kw = dict(robot=ur5, task="pose", T=0.001, alpha=POSE_ALPHA, trajectory=Circle(radius=0.1, period=1.0))
    a, b = simulate(SimConfig(controller="tdc", **kw)), simulate(SimConfig(controller="dob_nonmodel", **kw))
    assert a.stable and b.stable
    assert np.abs(a.q - b.q).max() < 1e-12 and np.abs(a.tau - b.tau).max() < 1e-9


def test_recursion_37_at_every_sample_on_the_ur5(ur5):
    """ζ_k = (I − D*⁻¹D̄*)ζ_{k−1} + r_k, r from (38) with D* = Λ, H̄* = H* (no friction), exact Ẍ, evaluated with
    numpy from the run's states: the paper's recursion for a 6-joint robot in the pose task."""
    cfg = SimConfig(robot=ur5, task="pose", controller="tdc", T=0.002, alpha=POSE_ALPHA, accel="exact",
                    trajectory=Circle(radius=0.1, period=1.0))
    res = simulate(cfg)
    assert res.stable and res.saturation == 0.0
    num = tdcsym.numeric(ur5, "pose")
    _, Xd_d, Xd_dd = trajectory(cfg, res.t)
    Dbar = np.diag(cfg.alpha_vector)
    zeta, V, Dst, Hb, Xdd = [], [], [], [], []
    for k in range(len(res.t)):
        q, qd, tau = res.q[k], res.qd[k], res.tau[k]
        J = num.J(q)
        e = np.concatenate([res.X_d[k] - res.X[k], res.e_o[k]])
        e_d = np.concatenate([Xd_d[k], np.zeros(3)]) - J @ qd
        V.append(np.concatenate([Xd_dd[k], np.zeros(3)]) + cfg.Kd * e_d + cfg.Kp * e)
        Xdd.append(J @ num.forward_dynamics(q, qd, tau) + num.Jdot(q, qd) @ qd)
        Dst.append(num.D_star(q))
        Hb.append(num.H_star(q, qd))
        zeta.append(Xdd[-1] - V[-1])
    worst = 0.0
    for k in range(1, len(res.t)):
        Di = np.linalg.inv(Dst[k])
        A = np.eye(6) - Di @ Dbar
        r = A @ (V[k - 1] - V[k]) - (np.eye(6) - Di @ Dst[k - 1]) @ Xdd[k - 1] + Di @ (Hb[k - 1] - Hb[k])
        worst = max(worst, np.abs(zeta[k] - A @ zeta[k - 1] - r).max() / max(1, np.abs(zeta[k]).max()))
    # rounding, amplified by D*⁻¹: the pose task's D* spans kg and kg m² (condition number ~10³–10⁴)
    cond = max(np.linalg.cond(D) for D in Dst)
    assert worst < 1e-12 * cond
    # and the bound the run reports is ‖A_k‖₂ at its own states
    for k in (0, 200, len(res.t) - 1):
        A = np.eye(6) - np.linalg.inv(num.Lambda(res.q[k])) @ Dbar
        assert res.bound["norm2"][k] == pytest.approx(np.linalg.norm(A, 2), rel=1e-9)


def test_null_space_torque_leaves_the_task_alone(panda):
    """Redundant Panda, position task: the run's torque minus K_T JᵀF is the null-space term, and
    J D⁻¹ of it vanishes at every sample (numerically; proved for every m < n by the lemma 3J̄)."""
    cfg = SimConfig(robot=panda, task="position", controller="tdc", T=0.001, alpha=0.5, K_null=10.0,
                    trajectory=Circle(radius=0.1, period=1.0))
    res = simulate(cfg)
    assert res.verdict == "tracks" and res.saturation == 0.0
    num = tdcsym.numeric(panda, "position")
    worst, size = 0.0, 0.0
    for k in range(0, len(res.t), 25):
        q = res.q[k]
        J, D = num.J(q), num.D(q)
        tau_null = res.tau[k] - cfg.kT_vector * (J.T @ res.F[k])
        size = max(size, np.abs(tau_null).max())
        worst = max(worst, np.abs(J @ np.linalg.solve(D, tau_null)).max())
    assert size > 1e-3 and worst < 1e-9 * max(1.0, size)


def test_energy_conserved_without_torque(ur5):
    num = tdcsym.numeric(ur5, "pose")
    h, steps = 1e-4, 20000
    run = plant_rk4(ur5, h, "pose").mapaccum(steps)
    x0 = np.concatenate([np.array(ur5.q0), np.array([0.5, -0.4, 0.8, 0.2, -0.3, 0.1])])
    xs = np.asarray(run(x0, np.zeros((6, steps))))

    def energy(x):
        return 0.5 * x[6:] @ num.D(x[:6]) @ x[6:] + num.potential(x[:6])

    E0 = energy(x0)
    drift = max(abs(energy(xs[:, k]) - E0) for k in range(0, steps, 500))
    assert drift / max(1.0, abs(E0)) < 1e-6


def test_waypoints_spline():
    wp = Waypoints(t=(0.0, 1.0, 2.5, 3.0), X=((0, 0, 0), (0.1, 0.2, 0.0), (0.3, -0.1, 0.2), (0.2, 0.0, 0.1)))
    X, Xd, Xdd = wp.sample(np.array(wp.t))
    np.testing.assert_allclose(X, np.asarray(wp.X), atol=1e-15)
    np.testing.assert_allclose(Xd[[0, -1]], 0.0, atol=1e-12)  # clamped ends
    eps = 1e-7
    for knot in wp.t[1:-1]:  # C²: velocity and acceleration continuous across interior knots
        a, b = wp.sample(np.array([knot - eps, knot + eps]))[1:], None
        assert np.abs(a[0][0] - a[0][1]).max() < 1e-5 and np.abs(a[1][0] - a[1][1]).max() < 1e-5
        del b
    t = np.linspace(0.1, 2.9, 50)
    X1, Xd1, _ = wp.sample(t)
    X2 = wp.sample(t + 1e-6)[0]
    np.testing.assert_allclose((X2 - X1) / 1e-6, Xd1, atol=1e-5)  # Ẋ_d is the derivative of X_d
    with pytest.raises(ValueError, match="increase"):
        Waypoints(t=(0.0, 2.0, 1.0), X=((0, 0, 0),) * 3)


def test_waypoints_drive_a_robot(ur5):
    num = tdcsym.numeric(ur5, "position")
    X0 = num.fk(np.array(ur5.q0))
    wp = Waypoints(t=(0.0, 0.5, 1.0), X=(tuple(X0), tuple(X0 + [0.05, 0.05, 0.0]), tuple(X0 + [0.1, 0.0, 0.05])))
    res = simulate(SimConfig(robot=ur5, task="position", T=0.001, alpha=1.0, trajectory=wp))
    # a 0.16 m path in 1 s, tracked within a few mm (the ramp-free start is the worst moment), ends on the last
    # waypoint
    assert res.verdict == "tracks" and res.max_error < 1e-2
    assert np.linalg.norm(res.X[-1] - np.asarray(wp.X[-1])) < 2e-3


def test_paths_outside_the_workspace_are_refused(ur5):
    with pytest.raises(ValueError, match="leaves the reachable set at t = "):
        simulate(SimConfig(robot=ur5, task="position", T=0.01, trajectory=Circle(radius=1.5, period=2.0)))


@pytest.mark.parametrize("kwargs,needle", [
    (dict(task="pose"), "task = 'pose' has 6 dimensions but the paper's arm has 3 joints"),
    (dict(alpha=(1.0, 2.0, 3.0)), "alpha"),
    (dict(task="twist"), "task"),
    (dict(K_null=-1.0), "K_null"),
])
def test_bad_robot_configs(kwargs, needle):
    with pytest.raises(ValueError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        SimConfig(**kwargs)


def test_robot_config_validation(ur5, panda):
    with pytest.raises(ValueError, match="kT must be a number or 7 numbers"):
        SimConfig(robot=panda, kT=(1.0, 2.0, 3.0))
    no_limit = Robot(ur5.name, tuple(j if k else type(j)(**{**j.__dict__, "effort": float("inf")})
                                     for k, j in enumerate(ur5.joints)), ur5.q0)
    with pytest.raises(ValueError, match="no effort"):
        SimConfig(robot=no_limit)
    arm = SimConfig(robot=Robot.from_params())
    assert arm.robot is None and arm.params == tdcsym.ArmParameters()  # the paper's arm: its exact pipeline


def test_one_plant_type_the_arm_is_a_robot():
    """Every configuration's plant is a Robot (the paper's arm is Robot.from_params); the arm's run through its
    chain (params=None: the kinematic core, as for any URDF) is the closed form's run to rounding."""
    from dataclasses import replace

    from tdcsym.simulator import structure_of

    cfg = SimConfig(T=0.002, t_end=1.0)
    assert cfg.plant == Robot.from_params(cfg.params) and isinstance(structure_of(cfg).plant, Robot)
    model = structure_of(replace(cfg, controller="dob_model", mass_error=0.2)).model
    assert model.params.masses == tuple(1.2 * m for m in cfg.params.masses)
    exact_run = simulate(cfg)
    chain = replace(Robot.from_params(), params=None)
    chain_run = simulate(replace(cfg, robot=chain))
    assert chain_run.config.robot is chain and structure_of(chain_run.config).plant.params is None
    assert exact_run.stable and chain_run.stable
    np.testing.assert_allclose(chain_run.X, exact_run.X, atol=1e-9)
    np.testing.assert_allclose(chain_run.tau, exact_run.tau, atol=1e-6)


def test_a_path_through_the_singular_set_is_refused():
    """The paper's arm: a straight line from X0 = (0.3, 0.3, 0.5) over the base axis (reach r = 0, det J = 0)."""
    wp = Waypoints(t=(0.0, 1.0, 2.0), X=((0.3, 0.3, 0.5), (0.0, 0.0, 0.5), (-0.3, -0.3, 0.5)))
    with pytest.raises(ValueError, match="crosses the singular set at t = "):
        simulate(SimConfig(T=0.01, trajectory=wp))
    # the same path beside the axis is accepted and tracked
    ok = Waypoints(t=(0.0, 1.0, 2.0), X=((0.3, 0.3, 0.5), (0.25, 0.3, 0.45), (0.2, 0.3, 0.5)))
    res = simulate(SimConfig(T=0.001, alpha=1.1, trajectory=ok))
    assert res.verdict == "tracks"


def test_changing_only_q0_recompiles_nothing(ur5, capfd):
    """q0 is where runs start, a runtime input: a robot that differs only in q0 reuses every compiled object."""
    cfg = SimConfig(robot=ur5, controller="tdc", T=0.001, alpha=0.5, t_end=0.2, trajectory=Circle(radius=0.1,
                    period=2.0))
    simulate(cfg)
    capfd.readouterr()
    moved = ur5.with_q0(np.asarray(ur5.q0) + 0.05)
    assert moved.digest() == ur5.digest() and moved != ur5
    res = simulate(SimConfig(robot=moved, controller="tdc", T=0.001, alpha=0.5, t_end=0.2,
                             trajectory=Circle(radius=0.1, period=2.0)))
    assert res.stable and np.allclose(res.q[0], moved.q0)
    assert "compiling" not in capfd.readouterr().err


def test_pose_bound_is_the_same_on_threads(ur5):
    """The pose task's bound comes from ``symeig``'s C loop after each run, with the GIL released: runs on two
    threads give every sample's bound bit for bit as one run at a time."""
    configs = [SimConfig(robot=ur5, task="pose", controller="tdc", T=0.002, alpha=POSE_ALPHA, kT=k,
                         trajectory=Circle(radius=0.1, period=1.0), t_end=0.3) for k in (0.8, 1.0, 1.3, 1.6)]
    single = [simulate(c) for c in configs]
    for got, ref in zip(simulate(configs, engine="threads", workers=2), single):
        assert got.bound.keys() == ref.bound.keys()
        for key, value in ref.bound.items():
            assert np.array_equal(got.bound[key], value, equal_nan=True), key
        assert np.isfinite(ref.bound["norm2"]).all()


@pytest.mark.parametrize("gains", ["isotropic", "diagonal", "general"])
def test_pose_bound_equals_numpy(ur5, gains, monkeypatch):
    """The pose task's bound (41) per sample, from the loop's J D⁻¹ Jᵀ and J D⁻¹ K_T Jᵀ by the result's shortcuts
    — isotropic (one symmetric eigenproblem), a diagonal D̄* with K_T = k_T I (ρ(A) from D̄*^½ G D̄*^½, ‖A‖₂ from
    AᵀA), an anisotropic K_T (the general eigenvalues) — against numpy's ‖A‖₂ (SVD), eigenvalues and λ_min(Λ) of
    A = I − J D⁻¹ K_T Jᵀ D̄* formed from the robot's own J and D at the run's states (an independent evaluation).
    A wrong entry 37K fails the shortcuts' checks."""
    from dataclasses import replace

    from tdcsym import control
    from tdcsym.derivations import EQUATIONS
    from tdcsym.derivations import base as b

    alpha = 0.5 if gains == "isotropic" else POSE_ALPHA
    kT = (1.0, 1.5, 0.8, 1.2, 1.0, 2.0) if gains == "general" else 1.3
    cfg = SimConfig(robot=ur5, task="pose", controller="tdc", T=0.002, alpha=alpha, kT=kT,
                    trajectory=Circle(radius=0.1, period=1.0), t_end=0.3)
    res = simulate(cfg)
    num = tdcsym.numeric(ur5, "pose")
    Dbar, KT = np.diag(cfg.alpha_vector), np.diag(cfg.kT_torque)
    for k in range(0, len(res.t), 10):
        J, D = num.J(res.q[k]), num.D(res.q[k])
        A = np.eye(6) - J @ np.linalg.solve(D, KT @ J.T) @ Dbar
        assert res.bound["norm2"][k] == pytest.approx(np.linalg.norm(A, 2), rel=1e-12)
        assert res.bound["spectral_radius"][k] == pytest.approx(np.abs(np.linalg.eigvals(A)).max(), rel=1e-12)
        Lam = np.linalg.inv(J @ np.linalg.solve(D, J.T))
        assert res.bound["lambda_min_D_star"][k] == pytest.approx(np.linalg.eigvalsh(Lam)[0], rel=1e-10)
    assert control.isotropic_recursion(6) and control.diagonal_recursion(6)
    entry = EQUATIONS["37K"]
    term = (1 - sp.Pow(b.D_star, -1) * b.M_KT * b.D_bar) * b.zeta_prev
    monkeypatch.setitem(EQUATIONS, "37K", replace(entry, rhs=entry.rhs - term + (1 - b.D_bar * sp.Pow(b.D_star, -1)
                                                                                 * b.M_KT) * b.zeta_prev))
    control._recursion.cache_clear()
    try:  # D̄* on the wrong side: isotropic still (α*I commutes), no longer I − G D̄*
        assert control.isotropic_recursion(6) and not control.diagonal_recursion(6)
    finally:
        monkeypatch.undo()
        control._recursion.cache_clear()
