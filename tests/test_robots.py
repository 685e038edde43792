"""Any serial robot (``tdcsym.Robot``): its compiled terms against Pinocchio built from the same URDF (and from
the paper's parameters), against robotics-toolbox-python for DH robots, and exactly against the arm's
Euler–Lagrange derivation; the exact instance checks, shown able to fail; the descriptions refused."""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from oracle import pinocchio_arm, pinocchio_chain, pinocchio_state, robots_dir

import tdcsym
from tdcsym import ArmParameters, Robot, SingularConfigurationError
from tdcsym import kinematics as kin
from tdcsym.terms import exact, exact_checks

DATA = Path(__file__).parent / "data"
STATES = 100


def _urdf_cases():
    erd = robots_dir()
    return {
        "ur5": (erd / "ur_description" / "urdf" / "ur5_robot.urdf", None, "pose"),
        "panda": (erd / "panda_description" / "urdf" / "panda.urdf", "panda_hand_tcp", "pose"),
        "rpr": (DATA / "rpr_arm.urdf", None, "position"),
    }


def _close(ours, theirs, what: str) -> None:
    ours, theirs = np.asarray(ours, dtype=float), np.asarray(theirs, dtype=float)
    scale = max(1.0, float(np.abs(theirs).max()))
    err = float(np.abs(ours - theirs).max()) / scale
    assert err <= 1e-10, f"{what}: relative error {err:.2e}"


def _states(robot: Robot, rng, count: int = STATES):
    lo = np.array([max(j.lower, -np.pi) for j in robot.joints])
    hi = np.array([min(j.upper, np.pi) for j in robot.joints])
    for _ in range(count):
        yield rng.uniform(lo, hi), rng.uniform(-2, 2, robot.n)


def _compare(num, model, data, frame, task: str, seed: int) -> int:
    rng = np.random.default_rng(seed)
    checked = 0
    for q, qd in _states(num.robot, rng):
        ref = pinocchio_state(model, data, frame, q, qd, task)
        D, C, G = num.dynamics(q, qd)
        _close(D, ref["D"], "D")
        _close(C + G, ref["C+G"], "C + G")
        _close(num.G(q), ref["G"], "G")
        _close(num.fk(q), ref["fk"], "fk")
        _close(num.orientation(q), ref["orientation"], "orientation")
        _close(num.J(q), ref["J"], "J")
        _close(num.Jdot(q, qd) @ qd, ref["Jdot qd"], "Jdot qd")
        _close(num.C_mat(q, qd) @ qd, ref["C+G"] - ref["G"], "C_mat qd")
        if num.manipulability(q) > 1e-3:  # Λ's conditioning: compare away from the singular set
            _close(num.Lambda(q), ref["Lambda"], "Lambda")
            _close(num.task_bias(q, qd), ref["task_bias"], "task_bias")
            _close(num.J_bar(q), ref["J_bar"], "J_bar")
            checked += 1
    return checked


@pytest.mark.parametrize("name", ["ur5", "panda", "rpr"])
def test_urdf_robots_against_pinocchio(name):
    path, tip, task = _urdf_cases()[name]
    robot = Robot.from_urdf(path, tip=tip)
    model, data, frame = pinocchio_chain(path, robot)
    assert model.nq == robot.n
    num = tdcsym.numeric(robot, task)
    assert _compare(num, model, data, frame, task, seed=1) >= STATES // 2


@pytest.mark.parametrize("source", ["exact derivation", "chain"])
@pytest.mark.parametrize("mass_model", ["rod", "point"])
def test_table1_arm_against_pinocchio(mass_model, source):
    """Both term sources of the arm against Pinocchio: ``Robot.from_params`` (the exact derivation) and the same
    chain without its parameters (the kinematic core)."""
    params = ArmParameters(mass_model=mass_model)
    model, data, frame = pinocchio_arm(params)
    robot = Robot.from_params(params)
    num = tdcsym.numeric(robot if source == "exact derivation" else replace(robot, params=None))
    assert _compare(num, model, data, frame, "position", seed=2) >= STATES // 2


def test_batches_equal_single_calls():
    path, tip, task = _urdf_cases()["panda"]
    num = tdcsym.numeric(Robot.from_urdf(path, tip=tip), task)
    rng = np.random.default_rng(3)
    Q, QD = rng.uniform(-1, 1, (50, 7)), rng.uniform(-1, 1, (50, 7))
    D, C, G = num.dynamics(Q, QD)
    assert D.shape == (50, 7, 7) and C.shape == (50, 7)
    for k in range(0, 50, 7):
        np.testing.assert_array_equal(D[k], num.D(Q[k]))
        np.testing.assert_array_equal(num.Lambda(Q)[k], num.Lambda(Q[k]))


@pytest.mark.parametrize("mass_model", ["rod", "point"])
@pytest.mark.parametrize("params", [ArmParameters(), ArmParameters(masses=(7, 2, 5), lengths=(0.45, 0.35, 0.25))],
                         ids=["table1", "other"])
def test_generic_core_is_the_arms_euler_lagrange_derivation_exactly(mass_model, params):
    """Jacobian sums (kinematics) and the Lagrangian trig polynomials (model) are two derivations: equal as
    exact rationals at rational points of the torus."""
    import sympy as sp

    from tdcsym.ring import c, qd, s

    params = ArmParameters(**{**params.as_dict(), "mass_model": mass_model})
    arm = tdcsym.derive(params)
    robot = Robot.from_params(params)
    rng = np.random.default_rng(4)
    for _ in range(5):
        t = [Fraction(int(rng.integers(-9, 10)), int(rng.integers(1, 9))) for _ in range(3)]
        v = [Fraction(int(rng.integers(-9, 10)), 7) for _ in range(3)]
        e = exact(robot, "position", t, v)
        cs, ss = kin.torus_point(t)
        subs = {**{c[i]: sp.Rational(cs[i].numerator, cs[i].denominator) for i in range(3)},
                **{s[i]: sp.Rational(ss[i].numerator, ss[i].denominator) for i in range(3)},
                **{qd[i]: sp.Rational(v[i].numerator, v[i].denominator) for i in range(3)}}
        for name in ("D", "C", "G", "fk", "J", "Jdot", "D_star", "H_star"):
            ref = np.array(arm.cs[name].xreplace(subs), dtype=object)
            ours = np.asarray(e[name], dtype=object).reshape(ref.shape)
            diff = [sp.Rational(ours[i].numerator, ours[i].denominator) - ref[i] for i in np.ndindex(ref.shape)]
            assert all(d == 0 for d in diff), f"{name} differs at t = {t}"


def test_table1_expressions_unchanged():
    """The arm's stored expressions, hashed: the digests at commit 8963872, before any-robot support."""
    from tdcsym.model import derivation_digest

    assert derivation_digest(ArmParameters()) == RECORDED["rod"]
    assert derivation_digest(ArmParameters(mass_model="point")) == RECORDED["point"]


RECORDED = {"rod": "e955ac8b0fbd0b21e0a6562b88b9ea34d1f05fe031463965283cc6f473f11512",
            "point": "a875f22b0956f5799108d66c63acf61c1e7cf276894e2c892f36e3396790d01d"}  # at 8963872


@pytest.mark.parametrize("name", ["ur5", "panda", "rpr", "arm"])
def test_exact_checks_hold(name):
    if name == "arm":
        robot, task = Robot.from_params(), "position"
    else:
        path, tip, task = _urdf_cases()[name]
        robot = Robot.from_urdf(path, tip=tip)
    rows = exact_checks(robot, task, points=2)
    assert rows and all(ok for _, ok, _ in rows), rows
    expected = {"D symmetric", "D positive definite", "Ddot - 2 C_mat skew", "C = C_mat qd", "Jdot = dJ/dt",
                "G = dV/dq", "J D^-1 (I - J^T J_bar^T) = 0"}
    if robot.n == (3 if task == "position" else 6):
        expected |= {"eq. (3): D* Xdd + H* = J^-T tau", "Lambda = D*", "task_bias = H*"}
    assert {r[0] for r in rows} == expected


def _mutated(monkeypatch, change):
    real = kin.terms

    def wrong(*args, **kwargs):
        out = real(*args, **kwargs)
        change(out)
        return out

    monkeypatch.setattr(kin, "terms", wrong)


@pytest.mark.parametrize("mutation,fails", [
    ("C_mat transposed", "C = C_mat qd"),  # transposing keeps Ḋ − 2C_mat skew: C = C_mat q̇ sees it
    ("C_mat doubled", "Ddot - 2 C_mat skew"),
    ("Jdot dropped", "Jdot = dJ/dt"),
    ("G halved", "G = dV/dq"),
    ("D not symmetric", "D symmetric"),
    ("D indefinite", "D positive definite"),
    ("G of the wrong sign in H*", "eq. (3): D* Xdd + H* = J^-T tau"),
])
def test_exact_checks_fail_on_wrong_terms(monkeypatch, mutation, fails):
    import tdcsym.terms as terms

    real_terms, real_op = kin.terms, terms.operational

    def wrong_terms(*args, **kwargs):
        out = real_terms(*args, **kwargs)
        if mutation == "C_mat transposed":
            out["C_mat"] = out["C_mat"].T
        elif mutation == "C_mat doubled":
            out["C_mat"] = 2 * out["C_mat"]
        elif mutation == "Jdot dropped":
            out["Jdot"] = out["Jdot"] * 0
        elif mutation == "D not symmetric":
            out["D"][0, 1] = out["D"][0, 1] + Fraction(1, 1000)
        elif mutation == "G halved":
            out["G"] = out["G"] / 2
        elif mutation == "D indefinite":
            out["D"] = out["D"] - 100 * np.eye(3, dtype=int).astype(object)
        return out

    def wrong_op(D, C, G, J, Jdot, qd, solve, square):
        return real_op(D, C, -G if mutation.startswith("G of") else G, J, Jdot, qd, solve, square)

    monkeypatch.setattr(kin, "terms", wrong_terms)
    monkeypatch.setattr(terms, "operational", wrong_op)
    rows = {name: ok for name, ok, _ in exact_checks(Robot.from_params(), "position", points=1)}
    assert rows[fails] is False
    assert sum(not ok for ok in rows.values()) >= 1


def test_ur5_wrist_singularity_is_refused():
    path, tip, task = _urdf_cases()["ur5"]
    robot = Robot.from_urdf(path, tip=tip)
    num = tdcsym.numeric(robot, task)
    q = np.array([0.3, -1.0, 1.2, 0.4, 0.0, 0.5])  # q5 = 0: wrist axes 4 and 6 aligned
    assert num.manipulability(q) < 1e-12
    with pytest.raises(SingularConfigurationError, match="manipulability"):
        num.Lambda(q)
    with pytest.raises(SingularConfigurationError):
        num.D_star(q)
    out = num.H_star(np.array([q, robot.q0]), np.zeros((2, 6)), on_singular="nan")
    assert np.isnan(out[0]).all() and np.isfinite(out[1]).all()


# --- DH robots against robotics-toolbox-python ----------------------------------------------------------

def _from_rtb(rtb_robot, convention: str) -> Robot:
    rows = []
    for L in rtb_robot.links:
        rows.append(tdcsym.DHLink(a=L.a, alpha=L.alpha, d=L.d, offset=L.offset, mass=L.m, com=tuple(L.r),
                                  inertia=np.asarray(L.I), armature=float(L.Jm * L.G**2),
                                  lower=float(L.qlim[0]), upper=float(L.qlim[1])))
    robot = Robot.from_dh(rows, convention=convention, name=rtb_robot.name, gravity=(0, 0, -9.81))
    # the toolbox's tool frame, appended to the last link's frame (its base is the identity in both models)
    assert np.allclose(rtb_robot.base.A, np.eye(4))
    R_last, p_last = np.asarray(robot.tool_rotation), np.asarray(robot.tool_translation)
    tool = rtb_robot.tool.A
    return replace(robot, tool_rotation=R_last @ tool[:3, :3], tool_translation=p_last + R_last @ tool[:3, 3])


@pytest.mark.parametrize("model,convention", [("Puma560", "standard"), ("Panda", "modified")])
def test_dh_robots_against_robotics_toolbox(model, convention):
    rtb = pytest.importorskip("roboticstoolbox")
    ref = getattr(rtb.models.DH, model)()
    assert ref.mdh == (convention == "modified")
    robot = _from_rtb(ref, convention)
    num = tdcsym.numeric(robot)
    plain = ref.nofriction(coulomb=True, viscous=True)
    rng = np.random.default_rng(5)
    for q, qd in _states(robot, rng, 30):
        _close(num.D(q), ref.inertia(q), "D (inertia)")
        _close(num.G(q), ref.gravload(q, gravity=[0, 0, -9.81]), "G (gravload)")
        _close(num.C(q, qd), plain.rne(q, qd, np.zeros(robot.n), gravity=[0, 0, 0]), "C (rne at g = 0)")
        _close(num.C(q, qd), ref.coriolis(q, qd) @ qd, "C (coriolis)")
        _close(num.fk(q), ref.fkine(q).t, "fk")
        _close(num.J(q), ref.jacob0(q)[:3], "J (jacob0)")


# --- descriptions refused, one message naming the culprit ------------------------------------------------

def _urdf(tmp_path, body: str) -> Path:
    path = tmp_path / "bad.urdf"
    path.write_text(f'<?xml version="1.0"?><robot name="bad">{body}</robot>')
    return path


_LINK = ('<link name="{n}"><inertial><mass value="1"/><inertia ixx="{i}" ixy="0" ixz="0" iyy="0.1" iyz="0" '
         'izz="0.1"/></inertial></link>')


def _joint(name, kind, parent, child):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>')


@pytest.mark.parametrize("body,match", [
    ('<link name="a"/>' + _LINK.format(n="b", i=0.1) + _LINK.format(n="c", i=0.1)
     + _joint("j1", "revolute", "a", "b") + _joint("j2", "revolute", "a", "c"), "branches"),
    ('<link name="a"/>' + _LINK.format(n="b", i=0.1) + _joint("p", "planar", "a", "b"), "'p'.*planar"),
    ('<link name="a"/>' + _LINK.format(n="b", i=0.1) + _joint("f", "floating", "a", "b"), "'f'.*floating"),
    ('<link name="a"/><link name="b"/>' + _joint("j", "revolute", "a", "b"), "'b'.*no <inertial>"),
    ('<link name="a"/>' + _LINK.format(n="b", i=-0.1) + _joint("j", "revolute", "a", "b"),
     "'b'.*positive semidefinite"),
    ('<link name="a"/>' + _LINK.format(n="b", i=0.1) + _joint("j", "helical", "a", "b"), "unknown joint type|'j'"),
])
def test_bad_urdf_raises_naming_the_culprit(tmp_path, body, match):
    with pytest.raises(ValueError, match=match):
        Robot.from_urdf(_urdf(tmp_path, body))


def test_bad_tip_and_file(tmp_path):
    path, _, _ = _urdf_cases()["panda"]
    with pytest.raises(ValueError, match="tip link 'nope'"):
        Robot.from_urdf(path, tip="nope")
    with pytest.raises(FileNotFoundError, match="not found"):  # the error a missing file raises (issue 39)
        Robot.from_urdf(tmp_path / "missing.urdf")
    (tmp_path / "junk.urdf").write_text("<robot")
    with pytest.raises(ValueError, match="cannot read URDF"):
        Robot.from_urdf(tmp_path / "junk.urdf")
    with pytest.raises(ValueError, match="q0 of joint"):
        Robot.from_urdf(path, tip="panda_hand", q0=[0, 0, 0, 0, 0, 0, 0])  # joint 4 ∈ [−3.07, −0.07]


def test_parsed_urdf_is_cached_and_revalidated(tmp_path, monkeypatch):
    """A warm from_urdf reads the chain from the cache (no parser); a tampered entry is a miss, not trusted."""
    import json

    from tdcsym import cache

    monkeypatch.setenv("TDCSYM_CACHE_DIR", str(tmp_path / "cache"))
    path = DATA / "rpr_arm.urdf"
    first = Robot.from_urdf(path)
    entries = list((tmp_path / "cache").glob("urdf-*.json"))
    assert len(entries) == 1
    import tdcsym._urdf as urdf

    monkeypatch.setattr(urdf, "chain_from_urdf", lambda *a: pytest.fail("parsed again"))
    assert Robot.from_urdf(path) == first
    # an entry whose numbers no longer describe a valid robot (negative mass) is rebuilt from the file
    blob = entries[0].read_bytes()
    payload = json.loads(blob[len(cache.MAGIC) + 32:])
    payload["joints"][0]["body"]["mass"] = -1.0
    cache.store(entries[0], payload)
    monkeypatch.undo()
    monkeypatch.setenv("TDCSYM_CACHE_DIR", str(tmp_path / "cache"))
    assert Robot.from_urdf(path) == first


def test_prove_urdf_cli(capsys):
    from tdcsym.prove import main

    assert main(["--urdf", str(DATA / "rpr_arm.urdf"), "--points", "2"]) == 0
    out = capsys.readouterr().out
    assert "rpr_arm: 3 joints" in out and "FAILED" not in out and "Ddot - 2 C_mat skew" in out
    path, _, _ = _urdf_cases()["panda"]
    # the hand's fingers are skipped: the default tip is the hand's TCP, and the chain is printed
    assert main(["--urdf", str(path), "--points", "1"]) == 0
    out = capsys.readouterr().out
    assert "panda: 7 joints" in out and "panda_hand_tcp" in out
    two_arms = DATA / "two_arms.urdf"
    assert main(["--urdf", str(two_arms)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "branches" in err and "--tip" in err
    assert main(["--urdf", str(path), "--tip", "panda_hand", "--points", "1"]) == 0
    assert main(["--tip", "panda_hand"]) == 2
    assert main(["--urdf", str(DATA / "rpr_arm.urdf"), "--points", "0"]) == 2


def test_arm_through_the_generic_core_matches_the_arm_pipeline():
    """The arm's chain through the kinematic core (Jacobian sums, QR solves; ``params=None``) and numeric(p)
    (Euler–Lagrange, adjugates) agree."""
    generic, exact_route = tdcsym.numeric(replace(Robot.from_params(), params=None)), tdcsym.numeric()
    rng = np.random.default_rng(6)
    for _ in range(50):
        q, qd = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2, 2, 3)
        if abs(exact_route.det_J(q)) < 1e-2:
            continue
        for name in ("D", "G", "fk", "J"):
            _close(getattr(generic, name)(q), getattr(exact_route, name)(q), name)
        _close(generic.C(q, qd), exact_route.C(q, qd), "C")
        _close(generic.Jdot(q, qd), exact_route.Jdot(q, qd), "Jdot")
        for name in ("D_star", "H_star"):
            args = (q,) if name == "D_star" else (q, qd)
            ours, ref = getattr(generic, name)(*args), getattr(exact_route, name)(*args)
            scale = max(1.0, np.abs(ref).max())
            assert np.abs(ours - ref).max() <= 1e-9 * scale, name  # J⁻¹ by QR vs by adjugate: conditioning


def test_malformed_urdfs_never_raise_anything_but_value_error(tmp_path):
    """Truncations and byte flips of a real URDF: either a Robot or one ValueError, never another exception."""
    text = (DATA / "rpr_arm.urdf").read_text()
    rng = np.random.default_rng(7)
    outcomes = {"robot": 0, "refused": 0}
    for k in range(40):
        if k % 2:
            broken = text[: int(rng.integers(10, len(text)))]
        else:
            chars = list(text)
            for i in rng.integers(0, len(chars), 5):
                chars[i] = chr(int(rng.integers(32, 127)))
            broken = "".join(chars)
        path = tmp_path / f"b{k}.urdf"
        path.write_text(broken)
        try:
            Robot.from_urdf(path)
            outcomes["robot"] += 1
        except ValueError as err:
            assert str(err) and "\n" not in str(err).strip()
            outcomes["refused"] += 1
    assert outcomes["refused"] > 0


@pytest.mark.parametrize("row,match", [
    (dict(type="helical"), "type"), (dict(a=float("nan")), "a must be"), (dict(d=0.1, type="prismatic"), "prismatic"),
    (dict(theta=0.2), "revolute row's theta"), (dict(mass=-1.0), "mass"),
    (dict(inertia=np.diag([1.0, -1.0, 1.0]), mass=1.0), "positive semidefinite"),
])
def test_bad_dh_rows_raise_naming_the_value(row, match):
    with pytest.raises(ValueError, match=match):
        Robot.from_dh([tdcsym.DHLink(**{"a": 0.3, "mass": 1.0, **row})])


def test_robot_descriptions_refused():
    good = Robot.from_urdf(DATA / "rpr_arm.urdf")
    j = good.joints[0]
    with pytest.raises(ValueError, match="q0 must be 3"):
        Robot(good.name, good.joints, (0.0, 0.0))
    with pytest.raises(ValueError, match="repeat"):
        Robot(good.name, (j, j, good.joints[2]), good.q0)
    with pytest.raises(ValueError, match="axis must be nonzero"):
        replace(j, axis=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="not a rotation"):
        replace(j, origin_rotation=((1, 0, 0), (0, 1, 0), (0, 0, 2)))
    with pytest.raises(ValueError, match="lower limit"):
        replace(j, lower=1.0, upper=-1.0)
    with pytest.raises(ValueError, match="no moving joint"):
        Robot("empty", (), ())


def test_a_folder_is_not_a_urdf(tmp_path):
    with pytest.raises(ValueError, match="is not a file"):
        Robot.from_urdf(tmp_path)


@pytest.mark.parametrize("urdf, joints, tip", [
    ("talos_data/robots/talos_left_arm.urdf", 6, "arm_left_7_link"),
    ("z1_description/urdf/z1.urdf", 6, "gripperStator"),
    ("panda_description/urdf/panda.urdf", 7, "panda_hand_tcp"),
    ("kinova_description/robots/kinova.urdf", 6, "j2s6s200_link_6"),
])
def test_default_tip_skips_grippers_and_fingers(urdf, joints, tip):
    """A gripper's joint is never taken as an arm joint by default (talos_left_arm and z1 had 7, the 7th the
    gripper's); the chain is named in one line."""
    robot = Robot.from_urdf(robots_dir() / urdf)
    assert robot.n == joints and robot.tip_name == tip
    assert not any("gripper" in j.name.lower() or "finger" in j.name.lower() for j in robot.joints)
    assert robot.chain().startswith(f"{robot.name}: {joints} joints (")


def test_from_dh_keeps_its_name():
    rows = [tdcsym.DHLink(a=0.3, mass=1.0), tdcsym.DHLink(a=0.2, mass=1.0)]
    assert Robot.from_dh(rows, name="x").name == "x"  # was: the last joint's name
    assert Robot.from_dh(rows).name == "dh_robot"


def test_the_arms_term_source_is_its_exact_derivation():
    """derive_robot(Robot.from_params()) takes D, C, G, fk, J, J̇, friction, D*, H* (= Λ, μ + p) from the exact
    derivation, bit for bit, and the chain's copy (params=None) is another robot with another code key whose
    terms agree to rounding."""
    import casadi as ca

    from tdcsym.casadi_backend import casadi_terms
    from tdcsym.terms import CLOSED_FORM, derive_robot

    params = ArmParameters(masses=(7, 2, 5))
    arm = Robot.from_params(params)
    chain = replace(arm, params=None)
    assert arm != chain and arm.digest() != chain.digest() and len({arm, chain}) == 2
    assert arm.with_q0((0.1, 0.2, 0.3)).digest() == arm.digest()  # q0 is still no part of the code's key
    ours, theirs = derive_robot(arm), derive_robot(chain)
    inp, ref = casadi_terms(params, (*CLOSED_FORM, "D_star", "H_star"))
    rng = np.random.default_rng(8)
    for _ in range(20):
        q, qd = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2, 2, 3)
        for name in (*CLOSED_FORM, "D_star", "H_star", "Lambda", "task_bias"):
            exact_form = ca.Function("f", [inp["q"], inp["qd"]], [ref[{"Lambda": "D_star", "task_bias": "H_star"}
                                                                      .get(name, name)]])
            want = np.asarray(exact_form(q, qd), dtype=float).reshape(np.shape(ours.evaluate(name, q, qd)))
            np.testing.assert_array_equal(ours.evaluate(name, q, qd), want, err_msg=name)
        for name in ours.names:
            a, b = ours.evaluate(name, q, qd), theirs.evaluate(name, q, qd)
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(b).max()), err_msg=name)


def test_scaled_arm_keeps_its_exact_derivation():
    """The nominal model of a mass error is the arm with scaled masses (its exact derivation), equal to the chain
    scaled by the kinematic core to rounding."""
    from tdcsym.terms import derive_robot

    arm = Robot.from_params()
    model = arm.scaled(1.25)
    assert model.params.masses == tuple(1.25 * m for m in arm.params.masses) and model.q0 == arm.q0
    assert model.name == "table1_rod*1.25"
    chain = replace(arm, params=None).scaled(1.25)
    assert chain.params is None
    rng = np.random.default_rng(9)
    for _ in range(10):
        q, qd = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2, 2, 3)
        for name in ("D", "C", "G", "Lambda", "task_bias"):
            a, b = derive_robot(model).evaluate(name, q, qd), derive_robot(chain).evaluate(name, q, qd)
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(b).max()), err_msg=name)


def test_operational_terms_are_derived_on_first_use():
    """``derive_robot``'s terms come in two groups: a TDC simulation (no model) reads the chain's terms only, and
    Λ, μ + p, J̄ are derived when first asked for — the same expressions as before, the names known up front."""
    from tdcsym.simulator import simulate
    from tdcsym.simulator.config import SimConfig
    from tdcsym.terms import BASE, OPERATIONAL, derive_robot
    from tdcsym.trajectory import Circle

    robot = Robot.from_dh([tdcsym.DHLink(a=0.35 - 0.05 * i, alpha=(-1) ** i * 1.5707963267948966, mass=1.0 + i,
                                         com=(-0.1, 0, 0), inertia=np.diag([0.01, 0.02, 0.02]), effort=50.0)
                           for i in range(4)],
                          name="lazy_probe")
    res = simulate(SimConfig(robot=robot, task="position", controller="tdc", T=0.002, alpha=0.5,
                             trajectory=Circle(radius=0.02, period=1.0), t_end=0.1))
    assert res.stable
    terms = derive_robot(robot, "position")
    assert terms.sx._built == 1  # the run never built the operational group
    assert terms.names == (*BASE, *OPERATIONAL) and "Lambda" in terms.sx and terms.sx._built == 1
    num = tdcsym.numeric(robot)
    q = np.array([0.3, -0.4, 0.5, 0.2])
    J, D = num.J(q), num.D(q)
    np.testing.assert_allclose(terms.evaluate("Lambda", q), np.linalg.inv(J @ np.linalg.solve(D, J.T)), rtol=1e-12)
    assert terms.sx._built == 2
