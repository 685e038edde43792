"""Robot.from_mjcf / Robot.to_mjcf (issue 42): the chain read from MuJoCo's compiled model has MuJoCo's dynamics
— D against mj_fullM, C + G against qfrc_bias, the tool's position and J against site_xpos and mj_jac — at random
states; URDFs loaded through MuJoCo give the chain from_urdf gives; to_mjcf round trips; bad input is one line."""

import re

import numpy as np
import pytest

from tdcsym import ArmParameters, Robot
from tdcsym.compiled import numeric

mujoco = pytest.importorskip("mujoco")

from pathlib import Path  # noqa: E402

from oracle import robots_dir  # noqa: E402

HERE = Path(__file__).resolve().parent
CHAIN = HERE / "data" / "mjcf_chain.xml"


def _mujoco_terms(model, robot: Robot, q: np.ndarray, qd: np.ndarray, site: str | None):
    """MuJoCo's D, C + G, tool position and translational J of the chain's joints at (q, q̇) — every other joint
    (a finger) at its reference, at rest."""
    data = mujoco.MjData(model)
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j.name) for j in robot.joints]
    qpos, dofs = [model.jnt_qposadr[i] for i in ids], [model.jnt_dofadr[i] for i in ids]
    data.qpos[:] = model.qpos0
    data.qpos[qpos], data.qvel[dofs] = q, qd
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    if site is not None:
        k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
        point, body = data.site_xpos[k].copy(), model.site_bodyid[k]
    else:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, robot.tip_name)
        point = data.xpos[body].copy()
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jac(model, data, jacp, None, point, body)
    return M[np.ix_(dofs, dofs)], data.qfrc_bias[dofs].copy(), point, jacp[:, dofs]


def _agree(robot: Robot, model, site: str | None, states: int = 20, seed: int = 0) -> float:
    """The largest relative difference of D, C + G, X and J between tdcsym and MuJoCo over random states."""
    num = numeric(robot, "position", ("fk", "J", "dynamics"))
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(states):
        lo = np.array([max(j.lower, -2.0) for j in robot.joints])
        hi = np.array([min(j.upper, 2.0) for j in robot.joints])
        q, qd = rng.uniform(lo, hi), rng.uniform(-2, 2, robot.n)
        D, C, G = (np.asarray(v) for v in num.dynamics(q, qd))
        M, bias, X, J = _mujoco_terms(model, robot, q, qd, site)
        for ours, theirs in ((D, M), (C + G, bias), (num.fk(q), X), (num.J(q), J)):
            worst = max(worst, float(np.abs(ours - theirs).max() / max(1.0, np.abs(theirs).max())))
    return worst


def test_a_chain_with_every_feature_has_mujocos_dynamics():
    """hinge and slide, anchors off the origin, a reference angle, rotated body and inertial frames (quat and
    fullinertia), armature, a welded body on the chain, two joints in one body, a finger off the chain, a site."""
    robot = Robot.from_mjcf(CHAIN, tip="tool")
    assert [j.type for j in robot.joints] == ["revolute", "revolute", "prismatic", "revolute", "revolute"]
    assert [j.armature for j in robot.joints] == [0.05, 0.02, 0.5, 0.0, 0.01]
    assert [j.viscous for j in robot.joints][:3] == [0.4, 0.1, 2.0] and robot.joints[0].coulomb == 0.2
    # effort: gear × ctrlrange (motor), forcerange (it wins over the motor's ctrlrange), a position servo's
    # forcerange, a motor's ctrlrange, none
    assert [j.effort for j in robot.joints] == [80.0, 40.0, 150.0, 12.0, np.inf]
    assert (robot.joints[0].lower, robot.joints[0].upper) == (-2.5, 2.5)
    assert _agree(robot, mujoco.MjModel.from_xml_path(str(CHAIN)), "tool") < 1e-12


def test_mjcf_text_and_the_default_tip():
    """The default tip: the one last moving body (a finger's joint does not count, as for a URDF), its site named
    tool the tool frame; a second arm makes the chain branch."""
    text = CHAIN.read_text()
    robot = Robot.from_mjcf(text)
    assert robot.tip_name == "wrist" and robot.n == 5
    assert _agree(robot, mujoco.MjModel.from_xml_string(text), "tool") < 1e-12
    twin = text.replace('<body name="l2"', '<body name="second" pos="0 0.1 0.1"><joint name="other" axis="0 0 1"/>'
                        '<geom size="0.01" mass="0.1"/></body><body name="l2"')
    with pytest.raises(ValueError, match="branches \\(moving leaves: second, wrist\\); pass tip=BODY"):
        Robot.from_mjcf(twin)


@pytest.mark.parametrize("robot", [Robot.from_params(), Robot.from_params(ArmParameters(mass_model="point")),
                                   Robot.from_urdf(HERE / "data" / "rpr_arm.urdf")], ids=["arm", "point", "rpr"])
def test_to_mjcf_round_trips(robot):
    """Any chain as MJCF: MuJoCo's dynamics of it are the chain's (the paper's rods and point masses get the
    1e-12 kg m² inertia bound MuJoCo requires: within 1e-10), and from_mjcf reads the same chain back."""
    text = robot.to_mjcf()
    model = mujoco.MjModel.from_xml_string(text)
    assert _agree(robot, model, "tool") < 1e-10
    back = Robot.from_mjcf(text)
    assert back.n == robot.n and back.q0 == pytest.approx(robot.q0)
    assert np.allclose(back.tool_translation, robot.tool_translation)
    assert _agree(back, model, "tool") < 1e-10
    for a, b in zip(robot.joints, back.joints):
        assert (a.type, a.lower, a.upper, a.effort, a.coulomb, a.viscous, a.armature) == \
            (b.type, a.lower, a.upper, b.effort, b.coulomb, b.viscous, b.armature)
        assert b.body.mass == pytest.approx(a.body.mass, rel=1e-12)


def _stripped_urdf(path: Path, tmp: Path) -> Path:
    """The URDF without visual and collision elements (MuJoCo would load their meshes)."""
    text = re.sub(r"<(visual|collision)\b.*?</\1>", "", path.read_text(), flags=re.S)
    out = tmp / path.name
    out.write_text(text)
    return out


@pytest.mark.parametrize("name, tip", [("ur_description/urdf/ur5_robot.urdf", None),
                                       ("panda_description/urdf/panda.urdf", "panda_link7")])
def test_urdfs_through_mujoco(tmp_path, name, tip):
    """A URDF compiled by MuJoCo (which fuses fixed links into their parents: the Panda's hand into link 7):
    from_mjcf's chain has MuJoCo's dynamics, and so has from_urdf's (yourdfpy's reading of the same file)."""
    path = _stripped_urdf(robots_dir() / name, tmp_path)
    model = mujoco.MjModel.from_xml_path(str(path))
    ours = Robot.from_mjcf(path, tip=tip)
    assert _agree(ours, model, None) < 1e-10
    urdf = Robot.from_urdf(robots_dir() / name, tip=tip)
    assert _agree(urdf, model, None) < 1e-9


@pytest.mark.parametrize("source, needle", [
    ("/no/such/file.xml", "MJCF file not found: '/no/such/file.xml'"),
    ("<mujoco><worldbody><body><joint type='free'/><geom size='.1'/></body></worldbody></mujoco>",
     "a free joint cannot be part of a serial chain"),
    ("<mujoco><worldbody><body><joint type='ball'/><geom size='.1'/></body></worldbody></mujoco>",
     "a ball joint cannot be part of a serial chain"),
    ("<mujoco><worldbody><body><joint/><geom size='.1'/></body><wrong/></worldbody></mujoco>",
     "MuJoCo cannot compile it"),
    ("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>", "no moving joint below body 'world'"),
])
def test_bad_models_are_one_line(source, needle):
    with pytest.raises((ValueError, FileNotFoundError)) as err:
        Robot.from_mjcf(source)
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_a_tip_that_is_not_a_body():
    with pytest.raises(ValueError, match="tip body \\(or site\\) 'hand' is not a body"):
        Robot.from_mjcf(CHAIN, tip="hand")
