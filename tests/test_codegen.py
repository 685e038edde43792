"""The standalone C export: compiles with a plain C harness and replays a simulation exactly."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tdcsym import SimConfig, simulate
from tdcsym.codegen import export, main
from tdcsym.simulator import trajectory

HERE = Path(__file__).parent

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")


def test_export_compiles_and_replays_the_simulation(tmp_path):
    export(tmp_path)
    exe = tmp_path / "harness"
    subprocess.run(["cc", "-O2", "-std=c99", "-I", str(tmp_path), str(HERE / "c" / "tdc_harness.c"),
                    str(tmp_path / "tdcsym_arm.c"), "-o", str(exe), "-lm"], check=True)
    cfg = SimConfig(controller="tdc", T=0.001, alpha=1.1, kT=(1.0, 1.5, 2.0), period=1.0)
    res = simulate(cfg)
    Xd, Xd_d, Xd_dd = trajectory(cfg, res.t)
    lines = ["1.1 1.0 1.5 2.0 100 20 0.001 50"]
    lines += [" ".join(f"{v:.17g}" for v in np.concatenate([res.q[k], res.qd[k], Xd[k], Xd_d[k], Xd_dd[k]]))
              for k in range(len(res.t))]
    out = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
    tau_c = np.array([[float(v) for v in line.split()] for line in out.stdout.splitlines()])
    assert tau_c.shape == res.tau.shape
    assert np.abs(tau_c - res.tau).max() <= 1e-9 * max(1.0, np.abs(res.tau).max())


def test_export_compiles_clean_with_all_warnings(tmp_path):
    export(tmp_path)
    proc = subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-c", str(tmp_path / "tdcsym_arm.c"),
                           "-o", str(tmp_path / "x.o")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[:2000]
    readme = (tmp_path / "README.md").read_text()
    header = (tmp_path / "tdcsym_arm.c").read_text()
    body = header[header.index("int arm_tdc_step_work("):]
    sz_w = int(body.split("*sz_w = ")[1].split(";")[0])
    assert f"sz_w={sz_w}" in readme and f"sz_w = {sz_w}" in readme  # the README states what the code returns


def test_cli_out_is_checked_first(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    proc = subprocess.run([sys.executable, "-m", "tdcsym.codegen", "--out", str(f)], capture_output=True, text=True)
    assert proc.returncode == 2 and "is a file" in proc.stderr and "Traceback" not in proc.stderr


def test_cli_writes_files(tmp_path, capsys):
    assert main(["--out", str(tmp_path / "x")]) == 0
    assert {p.name for p in (tmp_path / "x").iterdir()} == {"tdcsym_arm.c", "tdcsym_arm.h", "README.md"}
    assert "1 kHz" in (tmp_path / "x" / "README.md").read_text()
    proc = subprocess.run([sys.executable, "-m", "tdcsym.codegen"], capture_output=True, text=True)
    assert proc.returncode == 2 and "--out" in proc.stderr


@pytest.mark.parametrize("name,task", [("ur5", "pose"), ("panda", "position")])
def test_robot_export_replays_the_simulation_and_compiles_clean(tmp_path, name, task):
    """python -m tdcsym.codegen --urdf: the exported tdc_step, driven from a plain C harness with the run's
    measurements, gives the simulator's torques; the export compiles with -Wall -Wextra -Werror."""
    from oracle import robots_dir

    from tdcsym import Robot
    from tdcsym.simulator.inputs import _orientation_target
    from tdcsym.trajectory import Circle

    urdf, tip = {"ur5": (robots_dir() / "ur_description/urdf/ur5_robot.urdf", None),
                 "panda": (robots_dir() / "panda_description/urdf/panda.urdf", "panda_hand_tcp")}[name]
    args = ["--out", str(tmp_path), "--urdf", str(urdf), "--task", task] + (["--tip", tip] if tip else [])
    assert main(args) == 0
    robot = Robot.from_urdf(urdf, tip=tip)
    header = f"tdcsym_{robot.name}"
    n, m = robot.n, 3 if task == "position" else 6
    proc = subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-c", str(tmp_path / f"{header}.c"),
                           "-o", str(tmp_path / "x.o")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[:2000]
    # the README's loop snippet (every argument of tdc_step in its order) compiles clean against the export
    readme = (tmp_path / "README.md").read_text()
    (tmp_path / "loop.c").write_text(readme.split("```c\n")[1].split("```")[0])
    proc = subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-I", str(tmp_path), "-c",
                           str(tmp_path / "loop.c"), "-o", str(tmp_path / "loop.o")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[:2000]
    assert ("R_d[3*j + i]" in readme) == (task == "pose") and ("K_null" in readme) == (n > m)
    exe = tmp_path / "harness"
    subprocess.run(["cc", "-O2", "-std=c99", f'-DHEADER="{header}.h"', f"-DPREFIX={robot.name}_", f"-DN={n}",
                    f"-DM={m}", f"-DPOSE={int(m == 6)}", f"-DREDUNDANT={int(n > m)}", "-I", str(tmp_path),
                    str(HERE / "c" / "robot_step_harness.c"), str(tmp_path / f"{header}.c"), "-o", str(exe), "-lm"],
                   check=True)
    alpha = (1.0, 1.0, 1.0, 0.01, 0.01, 0.01) if m == 6 else 0.5
    cfg = SimConfig(robot=robot, task=task, controller="tdc", T=0.001, alpha=alpha, kT=1.2,
                    trajectory=Circle(radius=0.1, period=2.0))  # slow enough to follow within 2.5 cm
    res = simulate(cfg)
    assert res.verdict == "tracks"
    Xd, Xd_d, Xd_dd = trajectory(cfg, res.t)
    par = [*cfg.alpha_vector, *cfg.kT_vector, cfg.Kp, cfg.Kd, cfg.T, *cfg.tau_max_vector]
    if n > m:
        par += [cfg.K_null, cfg.k_q, *robot.q0]
    rows = []
    for k in range(len(res.t)):
        if m == 6:
            R_d = _orientation_target(cfg).reshape(-1, order="F")
            ref = [*Xd[k], *R_d, *Xd_d[k], 0, 0, 0, *Xd_dd[k], 0, 0, 0]
        else:
            ref = [*Xd[k], *Xd_d[k], *Xd_dd[k]]
        rows.append(" ".join(f"{v:.17g}" for v in [*res.q[k], *res.qd[k], *ref]))
    text = " ".join(f"{v:.17g}" for v in par) + "\n" + "\n".join(rows) + "\n"
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    tau_c = np.array([[float(v) for v in line.split()] for line in out.stdout.splitlines()])
    assert tau_c.shape == res.tau.shape
    assert np.abs(tau_c - res.tau).max() <= 1e-9 * max(1.0, np.abs(res.tau).max())


def test_cli_urdf_errors_are_one_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "tdcsym.codegen", "--out", str(tmp_path), "--urdf",
                           str(tmp_path / "none.urdf")], capture_output=True, text=True)
    assert proc.returncode == 2 and "not found" in proc.stderr and proc.stderr.count("\n") == 1
    proc = subprocess.run([sys.executable, "-m", "tdcsym.codegen", "--out", str(tmp_path), "--tip", "x"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "--urdf" in proc.stderr


def test_two_exports_link_into_one_program(tmp_path):
    """Each export's names carry its prefix (default from the robot's name), so that the arm's and a robot's C
    exports link into one program; --prefix '' gives bare names; a prefix that is no C identifier is refused."""
    from tdcsym import Robot

    arm, rpr = tmp_path / "arm", tmp_path / "rpr"
    export(arm)
    assert main(["--out", str(rpr), "--urdf", str(HERE / "data" / "rpr_arm.urdf")]) == 0
    program = tmp_path / "both.c"
    program.write_text(
        '#include <stdio.h>\n#include "tdcsym_arm.h"\n#include "tdcsym_rpr_arm.h"\n'
        "int main(void) {\n"
        "  double q[3] = {0.7, 0.7, -1.5}, x1[3], x2[3]; double w[64]; casadi_int iw[64];\n"
        "  const double* arg[1] = {q}; double* r1[1] = {x1}; double* r2[1] = {x2};\n"
        "  if (arm_fk(arg, r1, iw, w, 0) || rpr_arm_fk(arg, r2, iw, w, 0)) return 1;\n"
        '  printf("%.17g %.17g %.17g %.17g %.17g %.17g\\n", x1[0], x1[1], x1[2], x2[0], x2[1], x2[2]);\n'
        "  return 0;\n}\n")
    exe = tmp_path / "both"
    proc = subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", "-I", str(arm), "-I", str(rpr), str(program),
                           str(arm / "tdcsym_arm.c"), str(rpr / "tdcsym_rpr_arm.c"), "-o", str(exe), "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[:2000]  # was: multiple definition of 'fk'
    values = np.array(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split(), float)
    import tdcsym

    q = np.array([0.7, 0.7, -1.5])
    np.testing.assert_allclose(values[:3], tdcsym.numeric().fk(q), rtol=1e-12)
    np.testing.assert_allclose(values[3:], tdcsym.numeric(Robot.from_urdf(HERE / "data" / "rpr_arm.urdf")).fk(q),
                               rtol=1e-12)
    bare = tmp_path / "bare"
    assert main(["--out", str(bare), "--prefix", ""]) == 0
    assert "int fk(" in (bare / "tdcsym_arm.c").read_text()
    proc = subprocess.run([sys.executable, "-m", "tdcsym.codegen", "--out", str(tmp_path / "x"), "--prefix", "9x"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "--prefix '9x'" in proc.stderr and proc.stderr.count("\n") == 1
