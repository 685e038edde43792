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
    body = header[header.index("int tdc_step_work("):]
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
