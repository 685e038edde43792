"""The loop on MuJoCo's plant (issue 42): sim-to-sim against tdcsym's own plant for the paper's arm, the UR5 and
the Panda (every law), where the two plants differ (Coulomb friction: MuJoCo's frictionloss is a constraint),
TDC ≡ nonmodel DOB sample by sample on MuJoCo, a scene, and bad input refused before the run."""

import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tdcsym import ArmParameters, Robot, SimConfig, simulate

mujoco = pytest.importorskip("mujoco")

from oracle import robots_dir  # noqa: E402

HERE = Path(__file__).resolve().parent
SMOOTH = ArmParameters(coulomb=0.0)  # MuJoCo's dry friction is a constraint, tdcsym's sign(q̇): see below


def _same(config: SimConfig) -> tuple[float, float]:
    ours, theirs = simulate(config), simulate(replace(config, physics="mujoco"))
    assert ours.verdict == theirs.verdict and len(ours.q) == len(theirs.q) == config.samples
    return (float(np.abs(ours.q - theirs.q).max()),
            float(np.abs(ours.tau - theirs.tau).max() / np.abs(ours.tau).max()))


@pytest.mark.parametrize("controller", ["pd", "tdc", "dob_nonmodel", "dob_model", "tdc_model"])
def test_the_arm_on_mujoco_is_the_arm(controller):
    """The same compiled controller, MuJoCo's RK4 at plant_dt instead of tdcsym's: q within 1e-8 rad and τ within
    1e-8 relative over the paper's 10 s (measured ~1e-15 and ~1e-12)."""
    dq, dtau = _same(SimConfig(controller=controller, T=0.001, alpha=1.1, params=SMOOTH))
    assert dq < 1e-8 and dtau < 1e-8


def test_delay_noise_and_a_disturbance_on_mujoco():
    """q still within 1e-8 (measured 3.5e-11); τ within 1e-7 relative (measured 1.6e-8): TDC's Ẍ by a double
    difference of q multiplies a q difference by D*/T² = 10⁶·D*, and the step and the noise make the run's Ẍ
    rougher, so a 1e-11 rad difference of the engines' rounding reaches τ at 1e-8."""
    from tdcsym.disturbance import Step

    dq, dtau = _same(SimConfig(T=0.001, alpha=0.8, params=SMOOTH, delay=2, noise_q=1e-5, seed=3,
                               disturbance=Step(2.0, (5.0, -3.0, 2.0))))
    assert dq < 1e-8 and dtau < 1e-7


@pytest.mark.parametrize("name, tip", [("ur_description/urdf/ur5_robot.urdf", None),
                                       ("panda_description/urdf/panda.urdf", "panda_hand_tcp")])
def test_robots_on_mujoco_are_the_robots(name, tip):
    """The UR5 and the Panda over the 10 s circle: q within 1e-8 rad (measured 3.1e-15 and 3.0e-15)."""
    robot = Robot.from_urdf(robots_dir() / name, tip=tip)
    dq, dtau = _same(SimConfig(robot=robot, alpha=1.0, radius=0.1))
    assert dq < 1e-8 and dtau < 1e-8


def test_a_payload_on_mujoco():
    """A 2 kg payload attached at t = 3 s: on MuJoCo a body welded at the tool point whose mass the loop sets each
    sample (u = (τ, m_p)); the same run as tdcsym's point mass (measured 1.2e-15 rad); on a scene it is refused."""
    dq, dtau = _same(SimConfig(T=0.001, alpha=1.1, params=SMOOTH, payload=(2.0, 3.0)))
    assert dq < 1e-8 and dtau < 1e-8
    with pytest.raises(ValueError, match="weld the payload into the scene"):
        SimConfig(payload=(2.0, 3.0), mjcf="scene.xml")


def test_where_the_plants_differ_coulomb_friction():
    """With the paper's Coulomb friction (0.5 N·m) the engines differ: tdcsym integrates 0.5·sign(q̇), MuJoCo
    solves frictionloss as a constraint (it holds a joint at rest, smooths the reversal) — 4.6e-4 rad at most
    over 10 s, and both track."""
    dq, _ = _same(SimConfig(T=0.001, alpha=1.1))
    assert 1e-6 < dq < 1e-2


@pytest.mark.parametrize("params, tol", [(SMOOTH, 1e-12), (ArmParameters(), 1e-9)], ids=["smooth", "coulomb"])
def test_tdc_is_the_nonmodel_dob_on_mujoco(params, tol):
    """(27) ≡ (18)–(21) on another engine's plant: the torques of the two laws' runs to 1e-12 relative (measured
    2.7e-15); with frictionloss, MuJoCo's iterative constraint solver turns the laws' last-bit differences into
    1.6e-11 (tdcsym's own plant, the same friction: 2.5e-15)."""
    runs = [simulate(SimConfig(controller=c, T=0.001, alpha=1.1, physics="mujoco", params=params))
            for c in ("tdc", "dob_nonmodel")]
    assert np.abs(runs[0].tau - runs[1].tau).max() <= tol * np.abs(runs[0].tau).max()


def _scene(tmp_path, timestep=1e-4, extra_joint=False):
    """The paper's arm on a table (contacts on: the table sits below the arm's reach)."""
    text = Robot.from_params(SMOOTH).to_mjcf(timestep=timestep)
    table = '<geom name="table" type="box" pos="0.4 0 -0.05" size="0.5 0.5 0.05"/>'
    if extra_joint:
        text = text.replace('"j3"', '"elbow"')
    text = text.replace("<worldbody>", f"<worldbody>\n    {table}")
    path = tmp_path / "scene.xml"
    path.write_text(text)
    return path


def test_a_scene_as_the_plant(tmp_path):
    scene = _scene(tmp_path)
    res = simulate(SimConfig(T=0.001, alpha=1.1, params=SMOOTH, mjcf=str(scene)))
    assert res.config.physics == "mujoco" and res.verdict == "tracks"


def test_a_scenes_own_actuators_are_off(tmp_path):
    """A scene's actuators (here position servos, as a Menagerie arm has, which at ctrl = 0 pull each joint to 0)
    are switched off: the controller drives the joints. The same run as on the robot's own MJCF."""
    text = Robot.from_params(SMOOTH).to_mjcf(timestep=1e-4).replace(
        "</actuator>", '<position joint="j2" kp="500"/><position joint="j3" kp="500"/></actuator>')
    scene = tmp_path / "servos.xml"
    scene.write_text(text)
    config = SimConfig(T=0.001, alpha=1.1, params=SMOOTH, t_end=3.0)
    own, servos = simulate(replace(config, physics="mujoco")), simulate(replace(config, mjcf=str(scene)))
    assert np.abs(own.q - servos.q).max() < 1e-8


@pytest.mark.parametrize("kind, needle", [
    ("timestep", "its timestep 0.0002 is not plant_dt = 0.0001"),
    ("joints", "the robot's joint(s) j3 are not hinge joints of the scene (by name)"),
    ("missing", "MJCF file not found"),
])
def test_bad_scenes_are_refused_before_the_run(tmp_path, kind, needle):
    scene = (_scene(tmp_path, timestep=2e-4) if kind == "timestep" else
             _scene(tmp_path, extra_joint=True) if kind == "joints" else tmp_path / "nothing.xml")
    with pytest.raises((ValueError, FileNotFoundError), match=re.escape(needle)):
        simulate(SimConfig(T=0.001, params=SMOOTH, mjcf=str(scene)))
    out = tmp_path / "plot.png"
    # the CLI reads the robot from the scene unless --urdf names another: the arm's joints are j1, j2, j3
    robot = ["--urdf", str(HERE / "data" / "rpr_arm.urdf")] if kind == "joints" else []
    proc = subprocess.run([sys.executable, "-m", "tdcsym.simulate", "--mjcf", str(scene), *robot, "--plot", str(out)],
                          capture_output=True, text=True)
    lines = proc.stderr.strip().splitlines()
    want = "are not hinge or slide joints of the scene" if kind == "joints" else needle
    assert proc.returncode == 2 and want in lines[-1] and "Traceback" not in proc.stderr and not out.exists(), lines


@pytest.mark.parametrize("args", [["--physics", "mujoco"], ["--mjcf", "scene.xml"]])
def test_without_mujoco_one_line_names_the_extra(args):
    """MuJoCo made unimportable in the CLI's process: one line naming the extra, exit 2, before any work."""
    code = ("import sys; sys.modules['mujoco'] = None; from tdcsym.simulator.cli import main; "
            f"sys.exit(main({args!r}))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "pip install 'tdcsym[mujoco]'" in lines[0], proc.stderr


def test_the_cli_runs_on_mujoco_and_plots_the_scene(tmp_path):
    """The figure gets a fourth panel, the scene rendered offscreen (EGL on a machine without a display), or one
    line on stderr saying why not; the run and the figure either way."""
    out = tmp_path / "run.png"
    proc = subprocess.run([sys.executable, "-m", "tdcsym.simulate", "--physics", "mujoco", "--alpha", "1.1",
                           "--no-stability", "--plot", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.startswith("tracks"), proc.stdout + proc.stderr
    import matplotlib.image

    width = matplotlib.image.imread(out).shape[1]
    rendered = "scene not rendered" not in proc.stderr
    assert width == (17 if rendered else 13) * 110, (width, proc.stderr)


def test_a_scene_the_test_did_not_linearise_is_named(tmp_path):
    """Armature 0.5 kg m², 3 N·m of dry friction, 3× damping in the scene: at α* = 2.5 (T = 1 ms) the test of
    tdcsym's plant says unstable, the scene's run tracks (armature raises λ(D*)); the CLI's line says why."""
    import re as _re

    from tdcsym.stability import explain, sampled_stability

    text = Robot.from_params(SMOOTH).to_mjcf(timestep=1e-4)
    for attr, value in (("armature", 0.5), ("frictionloss", 3.0), ("damping", 0.9)):
        text = _re.sub(f'{attr}="[^"]*"', f'{attr}="{value}"', text)
    scene = tmp_path / "rough.xml"
    scene.write_text(text)
    config = SimConfig(T=0.001, alpha=2.5, params=SMOOTH)
    test, run = sampled_stability(config), simulate(replace(config, mjcf=str(scene)))
    assert not test.stable and run.verdict == "tracks"
    assert explain(run, test).startswith("why they differ: the test linearises tdcsym's plant")
    assert explain(simulate(config), test) is None  # on tdcsym's plant the two agree
