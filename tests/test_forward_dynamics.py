"""The plant's forward dynamics: the articulated-body algorithm (``kinematics.articulated_body``, the route of a
chain of ``ABA_FROM`` joints or more) against the linear solve of eq. (1) exactly over the rationals, and against
Pinocchio's ``aba`` (an independent implementation) through the compiled function and the loop's RK4 step."""

from __future__ import annotations

import math
from fractions import Fraction

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from oracle import pinocchio_chain, robots_dir

import tdcsym
from tdcsym import DHLink, Robot
from tdcsym import kinematics as kin
from tdcsym.simulator import plant_rk4
from tdcsym.terms import ABA_FROM, derive_robot, exact, solve_exact


def _chain(n: int, armature: float = 0.0, prismatic: int | None = None) -> Robot:
    """A DH chain of n joints (alternating twists, offset centres of mass, full inertias), joint ``prismatic``
    sliding, every joint with ``armature``, Coulomb and viscous friction."""
    rows = []
    for i in range(n):
        slide = i == prismatic
        rows.append(DHLink(a=0.15 + 0.01 * i, d=0.0 if slide else 0.04 * (i % 3), alpha=(math.pi / 2) * (-1) ** i,
                           type="prismatic" if slide else "revolute", offset=0.1 if slide else 0.0,
                           mass=1.0 + 0.1 * i, com=(-0.07, 0.01 * i, 0.02),
                           inertia=np.array([[0.002, 1e-4, 0], [1e-4, 0.004, 2e-4], [0, 2e-4, 0.003]]),
                           armature=armature, coulomb=0.3, viscous=0.1))
    return Robot.from_dh(rows, name=f"chain{n}")


def _pinocchio(robot: Robot):
    """Pinocchio's model of ``robot`` built from its joints' numbers (placements, axes, inertias, armature)."""
    model = pin.Model()
    model.gravity.linear = np.array(robot.gravity, dtype=float)
    parent = 0
    for j in robot.joints:
        axis = np.array(j.axis, dtype=float)
        joint = (pin.JointModelRevoluteUnaligned(axis) if j.type == "revolute" else
                 pin.JointModelPrismaticUnaligned(axis))
        place = pin.SE3(np.array(j.origin_rotation, dtype=float), np.array(j.origin_translation, dtype=float))
        parent = model.addJoint(parent, joint, place, j.name)
        b = j.body
        model.appendBodyToJoint(parent, pin.Inertia(b.mass, np.array(b.com, dtype=float),
                                                    np.array(b.inertia, dtype=float)), pin.SE3.Identity())
    model.armature = np.array([j.armature for j in robot.joints], dtype=float)
    return model, model.createData()


def _friction(robot: Robot, qd: np.ndarray) -> np.ndarray:
    return np.array([j.coulomb * np.sign(v) + j.viscous * v for j, v in zip(robot.joints, qd)])


def _exact_pair(robot: Robot, seed: int, payload: Fraction | None):
    """(the ABA's q̈, the linear solve's q̈) at one random rational state, both exact."""
    rng = np.random.default_rng(seed)
    n = robot.n
    t = [Fraction(int(rng.integers(-9, 10)), int(rng.integers(1, 10))) for _ in range(n)]
    q = [Fraction(int(rng.integers(-5, 6)), 20) for _ in range(n)]
    qd = np.array([Fraction(int(rng.integers(-9, 10)), 7) for _ in range(n)], dtype=object)
    tau = np.array([Fraction(int(rng.integers(-9, 10)), 3) for _ in range(n)], dtype=object)
    e = exact(robot, "position", t, list(qd), q)
    K = kin.constants(robot, True)
    c, s = kin.torus_point(t)
    aba = kin.articulated_body(K, c, s, q, qd, list(tau), payload)
    D, rhs = e["D"], tau - e["C"] - e["G"]
    if payload is not None:  # a point mass at the tool: m Jvᵀ(Jv q̈ + J̇v q̇ − g) on the left of eq. (1)
        Jv, Jv_dot = e["J"][:3], e["Jdot"][:3]
        D = D + payload * (Jv.T @ Jv)
        rhs = rhs - payload * (Jv.T @ (Jv_dot @ qd - np.array(K.gravity, dtype=object)))
    return aba, solve_exact(D, rhs)


@pytest.mark.parametrize("name", ["chain", "ur5", "panda"])
@pytest.mark.parametrize("payload", [None, Fraction(3, 2)])
def test_articulated_body_is_the_linear_solve_exactly(name, payload):
    robot = {"chain": lambda: _chain(9, armature=0.05, prismatic=4),
             "ur5": lambda: Robot.from_urdf(robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf"),
             "panda": lambda: Robot.from_urdf(robots_dir() / "panda_description" / "urdf" / "panda.urdf",
                                              tip="panda_hand_tcp")}[name]()
    aba, solve = _exact_pair(robot, 0, payload)
    assert all(isinstance(x, Fraction) for x in aba)
    assert list(aba) == list(solve)


def test_the_exact_comparison_can_fail():
    """The check tells robots apart: the ABA of a chain without its armature is not the solve with it."""
    robot, bare = _chain(9, armature=0.05, prismatic=4), _chain(9, armature=0.0, prismatic=4)
    aba, _ = _exact_pair(bare, 0, None)
    _, solve = _exact_pair(robot, 0, None)
    assert list(aba) != list(solve)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1, -1])
def test_plane_rotation_is_the_axis_rotation_exactly(axis, sign):
    """The ABA's rotation about ±e_k (its products and its double-angle congruence) against the matrix
    c I + s [u]× + (1 − c) u uᵀ, over the rationals at a point of the circle: vectors, the inverse, a general
    and a symmetric 3 × 3."""
    (c,), (s,) = kin.torus_point([Fraction(2, 7)])
    u = np.array([Fraction(0)] * 3, dtype=object)
    u[axis] = Fraction(sign)
    R = kin._axis_rotation(u, c, s)
    E = kin._joint_rotation(kin.Constants(R0=(np.eye(3, dtype=int).astype(object),), p0=(u,), axis=(u,), mass=(1,),
                                          com=(u,), inertia=(np.eye(3),), tool_R=None, tool_p=u, gravity=u,
                                          revolute=(True,), armature=(0,)), 0, [c], [s])[-1]
    assert isinstance(E, kin._PlaneRotation)
    rng = np.random.default_rng(axis + 3 * (sign + 1))
    X = np.array([[Fraction(int(rng.integers(-9, 10)), int(rng.integers(1, 9))) for _ in range(3)] for _ in range(3)],
                 dtype=object)
    Y = kin._upper(X)
    v = X[0]
    assert list(E @ v) == list(R @ v) and list(E.T @ v) == list(R.T @ v)
    assert (E @ X == R @ X).all()
    assert (E.congruent(X, False) == R @ X @ R.T).all()
    assert (E.congruent(Y, True) == R @ Y @ R.T).all()
    assert (E.T.congruent(X, False) == R.T @ X @ R).all()


@pytest.mark.parametrize("n", [max(ABA_FROM, 3), 12])
def test_compiled_forward_dynamics_against_pinocchio_aba(n):
    """The compiled ``forward_dynamics`` of a chain on the ABA route (friction subtracted) against Pinocchio's
    ``aba`` at random states, to 1e-12 relative."""
    robot = _chain(n, armature=0.02, prismatic=n // 2)
    num = tdcsym.numeric(robot, functions=("forward_dynamics",))
    model, data = _pinocchio(robot)
    rng = np.random.default_rng(n)
    for _ in range(20):
        q, qd, tau = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), rng.uniform(-5, 5, n)
        ours = num.forward_dynamics(q, qd, tau)
        theirs = pin.aba(model, data, q, qd, tau - _friction(robot, qd))
        assert np.abs(ours - theirs).max() <= 1e-12 * max(1.0, np.abs(theirs).max())


def test_the_loops_rk4_step_against_pinocchio_aba():
    """The loop's plant step (``plant_rk4``, ABA route at 10 joints) against RK4 of Pinocchio's ``aba``."""
    robot = _chain(10, armature=0.01)
    step = plant_rk4(robot, 1e-3)
    model, data = _pinocchio(robot)
    rng = np.random.default_rng(3)
    x, tau = rng.uniform(-1, 1, 20), rng.uniform(-3, 3, 10)

    def f(x):
        return np.concatenate([x[10:], pin.aba(model, data, x[:10], x[10:], tau - _friction(robot, x[10:]))])

    h = 1e-3
    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    ref = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.abs(np.asarray(step(x, tau)).ravel() - ref).max() < 1e-13


def test_the_chain_model_is_pinocchios_own_parse():
    """The hand-built Pinocchio model of a URDF robot is Pinocchio's own parse of it (so the chains' models above
    are built the way the URDF parser builds them)."""
    urdf = robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf"
    robot = Robot.from_urdf(urdf)
    parsed, parsed_data, _ = pinocchio_chain(urdf, robot)
    built, built_data = _pinocchio(robot)
    rng = np.random.default_rng(0)
    q, qd, tau = rng.uniform(-2, 2, 6), rng.uniform(-2, 2, 6), rng.uniform(-5, 5, 6)
    a = pin.aba(parsed, parsed_data, q, qd, tau)
    assert np.abs(pin.aba(built, built_data, q, qd, tau) - a).max() < 1e-12 * np.abs(a).max()


def test_the_compiled_loop_calls_a_large_plant_with_the_same_arithmetic():
    """The C driver's RK4 calls the plant at its four stages (an MX graph) for a plant of ``CALL_PLANT_FROM``
    instructions or more, and inlines the paper's arm; the called step is the inline one bit for bit."""
    from tdcsym import SimConfig
    from tdcsym.simulator.loop import _compiled_parts, _parts
    from tdcsym.simulator.structure import structure_of

    robot = Robot.from_urdf(robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf")
    structure = structure_of(SimConfig(robot=robot, T=0.001, alpha=0.5))
    assert _compiled_parts(structure)["rk4"].is_a("MXFunction") and _parts(structure)["rk4"].is_a("SXFunction")
    assert _compiled_parts(structure_of(SimConfig()))["rk4"].is_a("SXFunction")  # the arm: inline
    inline, called = plant_rk4(robot), plant_rk4(robot, calls=True)
    rng = np.random.default_rng(5)
    for _ in range(20):
        x, tau, h = rng.uniform(-2, 2, 12), rng.uniform(-5, 5, 6), 10 ** rng.uniform(-5, -3)
        assert np.array_equal(np.asarray(inline(x, tau, h)), np.asarray(called(x, tau, h)))


def test_composed_operational_terms_against_pinocchio():
    """A chain past ``COMPOSE_FROM``: Λ, μ + p, J̄ and the bound (41) as calls of the chain's D, J, J̇, dynamics
    and numeric LDLᵀ (``compiled._composed``), against the same formulas on Pinocchio's D (CRBA), C + G (RNEA) and
    frame Jacobian, and numpy's eigenvalues, at random states (CasADi's virtual machine: nothing compiled)."""
    from oracle import pinocchio_state

    from tdcsym.compiled import COMPOSE_FROM, composes, robot_functions

    robot = _chain(12, armature=0.02, prismatic=5)
    f = robot_functions(robot, "position")
    assert f["D"].n_instructions() >= COMPOSE_FROM and composes(robot)
    assert not any(f[k].is_a("SXFunction") for k in ("Lambda", "task_bias", "J_bar", "stability"))
    model, data = _pinocchio(robot)
    tool = pin.SE3(np.array(robot.tool_rotation, dtype=float), np.array(robot.tool_translation, dtype=float))
    model.addFrame(pin.Frame("tool", model.njoints - 1, 0, tool, pin.FrameType.OP_FRAME))
    data = model.createData()
    rng = np.random.default_rng(12)
    for _ in range(10):
        q, qd = rng.uniform(-2, 2, 12), rng.uniform(-2, 2, 12)
        ref = pinocchio_state(model, data, model.getFrameId("tool"), q, qd, "position")
        assert np.abs(np.asarray(f["J"](q)) - ref["J"]).max() < 1e-12  # the same tool point
        for name, args in (("Lambda", (q,)), ("task_bias", (q, qd)), ("J_bar", (q,))):
            ours, theirs = np.asarray(f[name](*args)).reshape(np.shape(ref[name])), ref[name]
            assert np.abs(ours - theirs).max() <= 1e-10 * np.abs(theirs).max(), name
        mu = np.linalg.eigvalsh(ref["J"] @ np.linalg.solve(ref["D"], ref["J"].T))
        alpha, kT = 0.7, 1.3
        rho = max(abs(1 - alpha * kT * mu[0]), abs(1 - alpha * kT * mu[-1]))
        norm2, rho2, lam = (float(x) for x in f["stability"](q, alpha, kT))
        assert norm2 == pytest.approx(rho, rel=1e-12) and rho2 == pytest.approx(rho, rel=1e-12)
        assert lam == pytest.approx(1 / mu[-1], rel=1e-12)


def test_a_large_robots_compiled_controller_calls_a_numeric_factorisation(tmp_path, monkeypatch):
    """From ``COMPOSE_FROM`` instructions of D the C driver's controller calls a numeric LDLᵀ (an SX call node)
    instead of unrolling it; the compiled run (that controller) against the same run in CasADi's virtual machine
    on the unrolled controller: to rounding (the two factorisations order their sums differently)."""
    from dataclasses import replace

    from tdcsym import SimConfig
    from tdcsym.compiled import COMPOSE_FROM
    from tdcsym.simulator.inputs import _inputs
    from tdcsym.simulator.loop import _compiled_parts, _loop_only, _parts, _VMRunner
    from tdcsym.simulator.structure import structure_of
    from tdcsym.trajectory import Circle

    robot = _chain(12, armature=0.02)
    t = derive_robot(robot)
    assert ca.Function("D", [t.q, t.qd], [t.sx["D"]]).n_instructions() >= COMPOSE_FROM  # 12 joints: past it
    # the same route on 9 joints (a third of the compile), the threshold lowered, in a cache of its own
    monkeypatch.setattr("tdcsym.compiled.COMPOSE_FROM", 1000)
    monkeypatch.setenv("TDCSYM_CACHE_DIR", str(tmp_path))
    robot = _chain(9, armature=0.02)
    robot = replace(robot, joints=tuple(replace(j, effort=200.0) for j in robot.joints))
    config = SimConfig(robot=robot, T=0.001, alpha=0.5, trajectory=Circle(radius=0.02, period=2.0), t_end=0.1)
    structure = structure_of(config)
    called = _compiled_parts(structure)["ctrl"]
    assert {f.name() for f in called.find_functions()} == {"solve_spd_9x3", "solve_spd_3x9"}
    assert not _parts(structure)["ctrl"].find_functions()  # the lanes', the VM's and the stability test's: inline
    feed = _inputs(config)
    _, _, refs, par, x0 = feed
    ours = _loop_only(config, feed)
    vm = _VMRunner(_parts(structure))(x0, refs, par, config.substeps, config.plant_dt)
    assert ours.shape == vm.shape and np.all(np.isfinite(ours))
    assert np.abs(ours - vm).max() <= 1e-10 * np.abs(vm).max()


@pytest.mark.parametrize("case", ["revolute", "prismatic", "tilted"])
def test_turned_mobility_keeps_the_eigenvalues(case):
    """``terms.turned_mobility``'s claim, J(q) = R J(0, q₂, …) with D free of q₁: the mobility J D⁻¹ Jᵀ at q and
    J₀ D⁻¹ J₀ᵀ have the same eigenvalues and J J₀ᵀ's manipulability is J's — on chains whose first joint is a
    revolute about the base z axis, a prismatic one, and a revolute tilted and offset from the base origin;
    against J and D from Pinocchio (frame Jacobian, CRBA) at random q. Zeroing the second joint instead (a wrong
    frame) fails the same comparison."""
    from dataclasses import replace

    from tdcsym.terms import turned_mobility

    robot = _chain(5, prismatic=0 if case == "prismatic" else None)
    if case == "tilted":
        tilt = pin.rpy.rpyToMatrix(0.4, -0.7, 1.1)
        first = replace(robot.joints[0], origin_rotation=tuple(map(tuple, tilt)), origin_translation=(0.1, -0.2, 0.3))
        robot = replace(robot, joints=(first, *robot.joints[1:]))
    t = derive_robot(robot, "position")

    def J_at(q_at):
        return ca.substitute(t.sx["J"], t.q, q_at)

    assert turned_mobility(J_at, t.q, t.sx["D"]) is None  # no block here: the loop keeps the base frame
    M0, J0 = turned_mobility(J_at, t.q, t.sx["D"], require_block=False)
    wrong = ca.vertcat(t.q[0], 0, t.q[2:])
    turned = ca.Function("turned", [t.q], [M0, J0, ca.substitute(M0, t.q, wrong)])
    model, data = _pinocchio(robot)
    tool = pin.SE3(np.array(robot.tool_rotation, dtype=float), np.array(robot.tool_translation, dtype=float))
    frame = model.addFrame(pin.Frame("tool", model.njoints - 1, 0, tool, pin.FrameType.OP_FRAME))
    data = model.createData()
    rng = np.random.default_rng(5)
    worst_wrong = 0.0
    for _ in range(20):
        q = rng.uniform(-2, 2, robot.n)
        D = pin.crba(model, data, q)
        D = np.triu(D) + np.triu(D, 1).T
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        ref = np.linalg.eigvalsh(J @ np.linalg.solve(D, J.T))
        m0, j0, m_wrong = (np.asarray(x) for x in turned(q))
        assert np.abs(np.linalg.eigvalsh(m0) - ref).max() < 1e-12 * ref.max()
        assert np.linalg.det(j0 @ j0.T) == pytest.approx(np.linalg.det(J @ J.T), rel=1e-10)
        worst_wrong = max(worst_wrong, np.abs(np.linalg.eigvalsh(m_wrong) - ref).max() / ref.max())
    assert worst_wrong > 1e-3


def test_turned_mobility_splits_the_papers_arm():
    """The paper's arm (a yaw joint, then two pitch joints): in its first joint's frame the mobility is the
    azimuthal 1 × 1 beside the vertical plane's 2 × 2, by structure."""
    from tdcsym.robot import as_robot
    from tdcsym.terms import turned_mobility

    t = derive_robot(as_robot(tdcsym.ArmParameters()), "position")
    turned = turned_mobility(lambda q_at: ca.substitute(t.sx["J"], t.q, q_at), t.q, t.sx["D"])
    assert turned is not None and turned[0][0, 1].is_zero() and turned[0][1, 2].is_zero()


def test_float_constants_drop_only_sub_rounding_residue():
    """``kinematics.constants`` in floats makes a rotation's entries below 2⁻⁵³ zero (the Panda's Rx(π/2) carries
    cos(fl(π/2)) = 6.1e-17) and keeps every larger one (the UR5's origin rotations carry 4.9e-12, a real part of
    its model): the placements then only permute axes and flip signs, which the ABA applies for nothing."""
    panda = Robot.from_urdf(robots_dir() / "panda_description" / "urdf" / "panda.urdf", tip="panda_hand_tcp")
    ur5 = Robot.from_urdf(robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf")
    for robot in (panda, ur5):
        K = kin.constants(robot, False)
        for j, R in zip(robot.joints, K.R0):
            given = np.asarray(j.origin_rotation)
            expected = np.where(np.abs(given) < 2.0 ** -53, 0.0, given)
            assert np.array_equal(np.asarray(R, dtype=float), expected)
    tiny = [abs(x) for j in panda.joints for x in np.ravel(j.origin_rotation) if 0 < abs(x) < 1e-15]
    assert tiny and all(kin._is_signed_permutation(R) for R in kin.constants(panda, False).R0)
    kept = [x for R in kin.constants(ur5, False).R0 for x in R.ravel() if 0 < abs(x) < 1e-9]
    assert kept and not all(kin._is_signed_permutation(R) for R in kin.constants(ur5, False).R0)
