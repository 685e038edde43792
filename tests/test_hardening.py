"""What a run means, its limits and the one-line errors of the simulate CLI (the hardening issue)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from tdcsym import SimConfig, simulate
from tdcsym.simulator import CHATTER_LIMIT, SATURATION_LIMIT, verdict


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "tdcsym.simulate", *args], capture_output=True, text=True,
                          timeout=300)


@pytest.mark.parametrize("args, needle", [
    (["--T", "1e6"], "at least 2 are needed"),           # was: 24 GB allocated, killed
    (["--period", "1e5"], "exceed max_samples"),          # was: 2.2 GiB allocation failure
    (["--T", "20"], "at least 2 are needed"),             # was: a CasADi assertion traceback
    (["--T", "10"], "gives 1 sample"),                    # was: 'stable, rms 0', NaN in JSON
    (["--plot", "runfile"], "unknown file type"),         # was: wrote runfile.png, said runfile
    (["--plot", "/nonexistent/x.png"], "does not exist"),  # was: a traceback after the run
    (["--kT", "1", "2"], "kT must be a number or 3 numbers"),
])
def test_bad_input_is_one_line_before_the_work(args, needle):
    proc = _cli(*args)
    assert proc.returncode == 2 and needle in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_saturated_run_is_not_called_tracking():
    proc = _cli("--T", "0.01", "--alpha", "4", "--kT", "10", "--period", "2")
    assert proc.returncode == 5 and proc.stdout.startswith("saturated:")  # exit code 5: saturated
    data = json.loads(_cli("--T", "0.01", "--alpha", "4", "--kT", "10", "--period", "2", "--json").stdout)
    assert data["verdict"] == "saturated" and data["stable"] is True


def test_json_has_no_nan_even_for_a_lost_run():
    proc = _cli("--T", "0.01", "--alpha", "0.01", "--json")
    data = json.loads(proc.stdout, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert data["verdict"] == "lost" and data["stable"] is False


def test_verdict_thresholds():
    assert verdict(False, None, None) == "lost"
    assert verdict(True, 0.0, SATURATION_LIMIT + 0.01) == "saturated"
    assert verdict(True, CHATTER_LIMIT * 2, 0.0) == "chatters"
    assert verdict(True, CHATTER_LIMIT / 2, SATURATION_LIMIT / 2) == "tracks"
    good = simulate(SimConfig(T=0.01, alpha=1.0, period=2.0))
    assert good.verdict == "tracks" and good.summary()["verdict"] == "tracks"


def test_numbers_and_array_likes_are_accepted():
    c = SimConfig(T=np.float64(0.001), alpha=np.float32(1.0), kT=np.array([1, 2, 3]), Kp=np.int64(100))
    assert c.kT == (1.0, 2.0, 3.0) and isinstance(c.alpha, float) and c.Kp == 100.0
    assert SimConfig(kT=[2]).kT == 2.0
    hash(c)  # still a valid key


@pytest.mark.parametrize("bad", [dict(mass_error=True), dict(alpha=True), dict(alpha=math.nan),
                                 dict(kT="1"), dict(max_samples=1.5), dict(T=0.001, period=1e4)])
def test_bad_config_names_the_field(bad):
    with pytest.raises(ValueError, match="SimConfig"):
        SimConfig(**bad)


def test_limits_can_be_raised():
    c = SimConfig(T=0.001, period=2000.0, max_samples=3_000_000, max_memory_mb=10_000)
    assert c.samples == 2_000_000 and c.estimated_mb > 100


# --- the CLI a user expects (hardening 2) ----------------------------------------------------------------------

def test_exit_code_says_the_verdict():
    from tdcsym.simulator.cli import EXIT_CODES

    assert EXIT_CODES == {"tracks": 0, "drifts": 3, "chatters": 4, "saturated": 5, "lost": 6}
    assert _cli("--T", "0.01", "--alpha", "0.01", "--period", "2").returncode == 6  # lost
    assert _cli("--T", "0.01", "--alpha", "1.0", "--period", "2").returncode == 0


def test_q0_plant_dt_and_duration_options():
    base = ["--T", "0.001", "--period", "1", "--json"]
    one = json.loads(_cli(*base).stdout)
    longer = json.loads(_cli(*base, "--duration", "1.5").stdout)
    assert longer["config"]["t_end"] == 1.5 and one["config"]["t_end"] is None
    assert one["rms_paper"] < longer["rms_paper"]  # (42) sums over 1.5 × the samples
    fine = json.loads(_cli("--T", "0.00001", "--plant-dt", "0.00001", "--period", "0.05", "--json").stdout)
    assert fine["config"]["plant_dt"] == 1e-5 and fine["stable"]
    q0 = json.loads(_cli(*base, "--q0", "0.7", "0.8", "-1.4").stdout)
    assert q0["rms_paper"] != one["rms_paper"]
    bad = _cli(*base, "--q0", "0.7", "0.8")
    assert bad.returncode == 2 and "--q0" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    fails = _cli("--T", "0.00001")
    assert fails.returncode == 2 and "plant_dt" in fails.stderr


def test_q0_option_moves_a_robot_off_its_singular_default(tmp_path):
    """The Kinova's default q0 sits on a singular set (the circle is refused there); --q0 moves it."""
    from oracle import robots_dir

    urdf = robots_dir() / "kinova_description" / "robots" / "kinova.urdf"
    refused = _cli("--urdf", str(urdf), "--radius", "0.05", "--period", "1", "--T", "0.001")
    assert refused.returncode == 2 and "singular" in refused.stderr
    assert refused.stderr.splitlines()[0].startswith("robot kinova: 6 joints")  # the chain is named
    moved = _cli("--urdf", str(urdf), "--radius", "0.05", "--period", "1", "--T", "0.001", "--alpha", "0.05",
                 "--q0", "0", "2.9", "1.3", "-2.07", "1.4", "0", "--json", "--no-stability")
    assert moved.returncode != 2, moved.stderr
    assert json.loads(moved.stdout)["config"]["robot"]["name"] == "kinova"


def test_help_documents_every_option_with_its_default():
    import re

    for module in ("tdcsym.simulate", "tdcsym.sweep", "tdcsym.codegen", "tdcsym.prove", "tdcsym.paper_checks"):
        text = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True,
                              timeout=120).stdout
        description = text.split("\n\n")[1]
        assert description.rstrip().endswith("."), (module, description)  # not cut mid-sentence
        options = re.findall(r"^  (--[\w-]+)", text, re.MULTILINE)
        assert options, module
        for name in options:
            if name == "--help":
                continue
            block = text[text.index(f"  {name}"):].split("\n  -")[0]
            assert len(" ".join(block.split()[1:])) > 10, (module, name, block)  # every option has its help
    sim = subprocess.run([sys.executable, "-m", "tdcsym.simulate", "--help"], capture_output=True, text=True).stdout
    for option, default in (("--T", "0.001"), ("--period", "10.0"), ("--accel", "difference"),
                            ("--memory", "commanded"), ("--plant-dt", "0.0001")):
        block = sim[sim.index(f"  {option} "):].split("\n  -")[0]
        assert f"(default: {default})" in " ".join(block.split()), (option, block)


def test_bound_line_digits_pd_and_redundant():
    from tdcsym.simulator.cli import bound_line

    near = bound_line(simulate(SimConfig(T=0.01, alpha=0.05, kT=0.5)))
    assert "= 0.99999" in near and "(< 1)" in near and "1.0000 (" not in near
    assert bound_line(simulate(SimConfig(controller="pd", kT=20, period=2.0))) is None
    assert "bound (41)" not in _cli("--controller", "pd", "--kT", "20", "--period", "2").stdout
    from oracle import robots_dir

    from tdcsym import Robot

    panda = Robot.from_urdf(robots_dir() / "panda_description" / "urdf" / "panda.urdf")
    line = bound_line(simulate(SimConfig(robot=panda, T=0.001, alpha=0.5, period=1.0, radius=0.05)))
    assert "J D⁻¹K_T Jᵀ" in line and "J⁻ᵀ" not in line  # a redundant robot has no J⁻ᵀ


def test_truncated_urdf_is_one_line(tmp_path):
    from pathlib import Path

    text = (Path(__file__).parent / "data" / "rpr_arm.urdf").read_text()
    bad = tmp_path / "cut.urdf"
    bad.write_text(text[:1500])
    proc = _cli("--urdf", str(bad))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]  # was: two lines of parser noise first
    assert "cannot read URDF" in proc.stderr and "line 41" in proc.stderr  # the parser's own diagnosis


def test_cold_compile_says_so_once(tmp_path):
    env = {**__import__("os").environ, "TDCSYM_CACHE_DIR": str(tmp_path / "cache")}
    # a one-function object (the message is the same for any object; the whole arm takes seconds to compile)
    code = "import numpy as np, tdcsym; print(tdcsym.numeric(functions=('D',)).D(np.zeros(3))[0, 0])"
    cold = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert cold.returncode == 0, cold.stderr
    lines = [line for line in cold.stderr.splitlines() if line.startswith("tdcsym: compiling")]
    assert len(lines) == 1 and "tdcsym_arm_rod" in lines[0] and "cached" in lines[0]
    warm = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert warm.returncode == 0 and "compiling" not in warm.stderr and warm.stdout == cold.stdout


@pytest.mark.parametrize("script, args, needle", [
    ("tdcsym-simulate", ["--T", "-1"], "SimConfig.T"),
    ("tdcsym-sweep", ["missing.toml", "--out", "o"], "spec file not found"),
    ("tdcsym-codegen", ["--out", "o", "--tip", "x"], "--urdf"),
    ("tdcsym-prove", ["--only", "x-y"], "x-y"),
    ("tdcsym-paper-checks", ["--out", "/nonexistent/x"], "does not exist"),
])
def test_console_scripts_share_one_error_style(tmp_path, script, args, needle):
    """Each command as a console script beside python -m, every user error as ``COMMAND: error: …`` on one line."""
    from pathlib import Path

    exe = Path(sys.executable).with_name(script)
    assert exe.exists(), f"{script} is not installed"
    proc = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2 and needle in proc.stderr, proc.stderr
    assert proc.stderr.startswith(f"{script}: error: ") and len(proc.stderr.strip().splitlines()) == 1
    help_text = subprocess.run([str(exe), "--help"], capture_output=True, text=True, timeout=120).stdout
    assert help_text.startswith(f"usage: {script}")


def test_paper_checks_runs_from_any_folder(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "tdcsym.paper_checks", "--help"], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120)
    assert proc.returncode == 0 and "python -m tdcsym.paper_checks" in proc.stdout


def test_license_and_citation():
    from pathlib import Path

    import yaml

    top = Path(__file__).parent.parent
    assert (top / "LICENSE").read_text().startswith("BSD 3-Clause License")
    cff = yaml.safe_load((top / "CITATION.cff").read_text())
    assert {"cff-version", "message", "title", "authors"} <= set(cff) and cff["license"] == "BSD-3-Clause"
    import tomllib

    project = tomllib.loads((top / "pyproject.toml").read_text())["project"]
    assert project["version"] == cff["version"] and project["license"] == cff["license"]
    from importlib.metadata import metadata

    assert metadata("tdcsym")["License-Expression"] == "BSD-3-Clause"  # what the installed package declares


def test_drifts_is_not_tracks():
    """A smooth, bounded run far off the path (the issue's rms 0.18 m on the 0.2 m circle) does not 'track'."""
    proc = _cli("--T", "0.01", "--alpha", "0.05", "--kT", "0.5")
    assert proc.stdout.startswith("drifts:") and proc.returncode == 3  # was: 'tracks … max error = 0.4447 m'
    res = simulate(SimConfig(T=0.01, alpha=0.05, kT=0.5))
    assert res.stable and not res.follows and res.max_error > res.config.tolerance == pytest.approx(0.05)
    assert res.summary()["verdict"] == "drifts" and res.summary()["track_tol"] == pytest.approx(0.05)
    good = simulate(SimConfig(T=0.001, alpha=1.1))
    assert good.verdict == "tracks" and good.follows and good.max_error <= 0.05
    loose = simulate(SimConfig(T=0.01, alpha=0.05, kT=0.5, track_tol=0.5))
    assert loose.verdict == "tracks"  # the tolerance is the user's to set
    assert verdict(True, 0.0, 0.0, 0.06, 0.05) == "drifts" and verdict(True, 0.0, 0.0, 0.04, 0.05) == "tracks"
    with pytest.raises(ValueError, match="track_tol"):
        SimConfig(track_tol=-1.0)
