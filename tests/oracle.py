"""Pinocchio model of the same arm, built from ArmParameters only: the independent dynamics oracle."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from tdcsym import ArmParameters


def pinocchio_arm(params: ArmParameters):
    """(model, data, tip frame id): joint 1 about z, joints 2 and 3 about −y (positive angle raises)."""
    m1, m2, m3 = params.masses
    l1, l2, l3 = params.lengths
    model = pin.Model()
    model.gravity.linear = np.array([0.0, 0.0, -params.gravity])
    pitch = np.array([0.0, -1.0, 0.0])
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    j2 = model.addJoint(j1, pin.JointModelRevoluteUnaligned(pitch), pin.SE3(np.eye(3), np.array([0, 0, l1])), "j2")
    j3 = model.addJoint(j2, pin.JointModelRevoluteUnaligned(pitch), pin.SE3(np.eye(3), np.array([l2, 0, 0])), "j3")
    if params.mass_model == "rod":
        rod_x = lambda m, ln: np.diag([0.0, m * ln**2 / 12, m * ln**2 / 12])  # noqa: E731
        inertias = [
            pin.Inertia(m1, np.array([0, 0, l1 / 2]), np.diag([m1 * l1**2 / 12, m1 * l1**2 / 12, 0.0])),
            pin.Inertia(m2, np.array([l2 / 2, 0, 0]), rod_x(m2, l2)),
            pin.Inertia(m3, np.array([l3 / 2, 0, 0]), rod_x(m3, l3)),
        ]
    else:
        inertias = [
            pin.Inertia(m1, np.array([0, 0, l1]), np.zeros((3, 3))),  # at the shoulder, on the joint-1 axis
            pin.Inertia(m2, np.array([l2, 0, 0]), np.zeros((3, 3))),
            pin.Inertia(m3, np.array([l3, 0, 0]), np.zeros((3, 3))),
        ]
    # link 1 is carried by joint 1, whose frame sits at the base: the column rises from it to the shoulder
    for j, inertia in zip((j1, j2, j3), inertias):
        model.appendBodyToJoint(j, inertia, pin.SE3.Identity())
    tip = model.addFrame(pin.Frame("tip", j3, 0, pin.SE3(np.eye(3), np.array([l3, 0, 0])), pin.FrameType.OP_FRAME))
    return model, model.createData(), tip


def robots_dir():
    """example-robot-data's URDFs (a dev dependency: installed with the cmeel prefix beside site-packages)."""
    import sysconfig
    from pathlib import Path

    return Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"


def pinocchio_chain(urdf, robot):
    """(model, data, tip frame id): Pinocchio's own parse of the URDF, every joint off ``robot``'s chain locked
    at its neutral value (``buildReducedModel``)."""
    full = pin.buildModelFromUrdf(str(urdf))
    keep = {j.name for j in robot.joints}
    lock = [i for i in range(1, full.njoints) if full.names[i] not in keep]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    return model, model.createData(), model.getFrameId(robot.tip_name)


def pinocchio_state(model, data, frame: int, q, qd, task: str) -> dict:
    """Pinocchio's D (CRBA), C + G (RNEA), G, tool position and rotation, J (LOCAL_WORLD_ALIGNED), J̇q̇ (the
    frame's classical acceleration at q̈ = 0), and Λ, μ + p, J̄ formed from its D and J."""
    D = pin.crba(model, data, q)
    D = np.triu(D) + np.triu(D, 1).T
    nle = pin.rnea(model, data, q, qd, np.zeros(model.nv))
    G = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
    pin.forwardKinematics(model, data, q, qd, np.zeros(model.nv))
    acc = pin.getFrameClassicalAcceleration(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
    Jdqd = np.r_[acc.linear, acc.angular]
    if task == "position":
        J, Jdqd = J[:3], Jdqd[:3]
    Dinv = np.linalg.inv(D)
    Lam = np.linalg.inv(J @ Dinv @ J.T)
    return {"D": D, "C+G": nle, "G": G, "fk": data.oMf[frame].translation.copy(),
            "orientation": data.oMf[frame].rotation.copy(), "J": J, "Jdot qd": Jdqd, "Lambda": Lam,
            "task_bias": Lam @ (J @ Dinv @ nle - Jdqd), "J_bar": Dinv @ J.T @ Lam}


def _vex(M):
    return 0.5 * np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])


def pinocchio_tdc_loop(cfg, urdf, seconds: float | None = None, tau_dis=None, noise=None, delay: int = 0):
    """The TDC closed loop (27) written again with numpy and Pinocchio only, for ``cfg.robot`` from ``urdf``:
    position or pose task (orientation error vex(R_d Rᵀ)/2), Ẍ(t−T) by difference, τ = sat(K_T JᵀF + N τ₀)
    with the null-space posture torque through J̄ (Λ J D⁻¹, from Pinocchio's D) when redundant, RK4 of ``aba``
    plus the joints' friction at plant_dt. ``tau_dis`` (N, n): joint torques added to the plant's input, held
    per sample; ``noise`` ((N, n), (N, n)): added to the q, q̇ the controller reads; ``delay``: the torque reaches
    the plant that many samples late (zeros before). Returns (q, τ) per sample, for ``seconds`` (default: the
    whole run)."""
    from tdcsym.simulator import trajectory

    model, data, frame = pinocchio_chain(urdf, cfg.robot)
    n, T, h = model.nv, cfg.T, cfg.plant_dt
    N = cfg.samples if seconds is None else round(seconds / T)
    t = np.arange(N) * T
    Xd, Xd_d, Xd_dd = trajectory(cfg, t)
    q, qd = np.array(cfg.robot.q0), np.zeros(n)
    q0 = q.copy()
    pin.framesForwardKinematics(model, data, q)
    R_d = data.oMf[frame].rotation.copy()
    pose = cfg.task == "pose"
    m = 6 if pose else 3
    Dbar, Kp, Kd = np.diag(cfg.alpha_vector), cfg.Kp, cfg.Kd
    tmax, kT = cfg.tau_max_vector, cfg.kT_vector
    coulomb = np.array([j.coulomb for j in cfg.robot.joints])
    viscous = np.array([j.viscous for j in cfg.robot.joints])
    F_prev, Xdot_prev = np.zeros(m), np.zeros(m)
    qs, taus = [], []
    queue = [np.zeros(n)] * delay

    def f(x, tau):
        v = x[n:]
        return np.concatenate([v, pin.aba(model, data, x[:n], v, tau - coulomb * np.sign(v) - viscous * v)])

    for k in range(N):
        q_true, qd_true = q, qd
        if noise is not None:
            q, qd = q + noise[0][k], qd + noise[1][k]
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:m]
        X, R = data.oMf[frame].translation, data.oMf[frame].rotation
        Xdot = J @ qd
        if pose:
            e = np.concatenate([Xd[k] - X, _vex(R_d @ R.T)])
            e_d = np.concatenate([Xd_d[k], np.zeros(3)]) - Xdot
            acc = np.concatenate([Xd_dd[k], np.zeros(3)])
        else:
            e, e_d, acc = Xd[k] - X, Xd_d[k] - Xdot, Xd_dd[k]
        V = acc + Kd * e_d + Kp * e
        F = Dbar @ V + F_prev - Dbar @ ((Xdot - Xdot_prev) / T)
        command = kT * (J.T @ F)
        if n > m:
            D = pin.crba(model, data, q)
            D = np.triu(D) + np.triu(D, 1).T
            DJ = np.linalg.solve(D, J.T)
            Jbar_T = np.linalg.solve(J @ DJ, DJ.T)
            tau0 = -cfg.K_null * (qd + cfg.k_q * (q - q0))
            command = command + tau0 - J.T @ (Jbar_T @ tau0)
        tau = np.clip(command, -tmax, tmax)
        q, qd = q_true, qd_true
        qs.append(q.copy())
        taus.append(tau)
        queue.append(tau)
        u = queue.pop(0) + (0 if tau_dis is None else tau_dis[k])
        x = np.concatenate([q, qd])
        for _ in range(cfg.substeps):
            k1 = f(x, u)
            k2 = f(x + h / 2 * k1, u)
            k3 = f(x + h / 2 * k2, u)
            k4 = f(x + h * k3, u)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        q, qd = x[:n], x[n:]
        F_prev, Xdot_prev = F, Xdot
    return np.array(qs), np.array(taus)
