"""What a new user hit (issue 39), each as the user met it: the CLI as a subprocess, Python as a script."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time

LONG = ["--duration", "990", "--plant-dt", "0.00001", "--no-stability", "--no-bound"]


def _simulate(*args, **kw):
    return subprocess.run([sys.executable, "-m", "tdcsym.simulate", *args], capture_output=True, text=True, **kw)


def test_ctrl_c_stops_a_single_simulation_within_a_second(tmp_path):
    """SIGINT 3 s into a run that takes ~25 s: exit 130 within a second, the plot and JSON never written (the whole
    compiled run used to finish first)."""
    assert _simulate("--duration", "0.01", "--no-stability", "--no-bound").returncode in (0, 3, 4)  # now compiled
    plot, js = tmp_path / "run.png", tmp_path / "run.json"
    proc = subprocess.Popen([sys.executable, "-m", "tdcsym.simulate", *LONG, "--plot", str(plot), "--json"],
                            stdout=open(js, "w"), stderr=subprocess.PIPE, text=True)
    time.sleep(3)
    assert proc.poll() is None, "the run ended before the signal"
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    waited = time.monotonic() - t0
    assert proc.returncode == 130 and waited < 1.0, (proc.returncode, waited, err)
    assert err.strip().endswith("interrupted") and "Traceback" not in err
    assert not plot.exists() and js.read_text() == ""


def test_ctrl_c_raises_keyboard_interrupt_from_python(tmp_path):
    """The same from Python: simulate() raises KeyboardInterrupt within a second, and the next run is whole (the stop
    flag is cleared)."""
    script = tmp_path / "run.py"
    script.write_text(textwrap.dedent("""\
        import os, signal, threading, time
        import numpy as np
        import tdcsym
        short = tdcsym.simulate(tdcsym.SimConfig(t_end=0.05))
        threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        t0 = time.monotonic()
        try:
            tdcsym.simulate(tdcsym.SimConfig(t_end=990, plant_dt=1e-5))
            print("not interrupted")
        except KeyboardInterrupt:
            print(f"interrupted after {time.monotonic() - t0:.2f}")
        again = tdcsym.simulate(tdcsym.SimConfig(t_end=0.05))
        print("same", bool(np.array_equal(again.q, short.q)))
        """))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    lines = out.stdout.split("\n")
    assert lines[0].startswith("interrupted after"), out.stdout + out.stderr
    assert float(lines[0].split()[-1]) < 2.0 and lines[1] == "same True"


def test_bad_paths_of_the_papers_arm_are_refused_before_the_run():
    """--radius 5 ran and ended 'lost (unstable) … t = 0.303 s' (rc 6); --q0 0 0 0 ended 'lost … singular': now one
    line, rc 2, as for a URDF robot, with what would fit."""
    proc = _simulate("--radius", "5")
    assert proc.returncode == 2 and proc.stdout == ""
    line = proc.stderr.strip().splitlines()[-1]
    assert "leaves the reachable set" in line and "the same circle fits up to --radius 0.3" in line
    proc = _simulate("--q0", "0", "0", "0")
    assert proc.returncode == 2 and proc.stdout == ""
    assert "starts on the singular set" in proc.stderr.strip().splitlines()[-1]


def test_every_simconfig_field_has_its_option():
    """Each SimConfig field is set by an option of `simulate` (named here where the name differs), so 'every knob is
    an option' holds; --center and --waypoints reach the run."""
    import dataclasses

    from tdcsym import SimConfig
    from tdcsym.simulator.cli import build_parser

    options = {a.dest for a in build_parser()._actions}
    other = {"params": "mass_model", "robot": "urdf", "trajectory": "waypoints", "t_end": "duration",
             "disturbance": "step", "kT_on": "kT_on"}
    missing = [f.name for f in dataclasses.fields(SimConfig) if other.get(f.name, f.name) not in options]
    assert missing == [], missing
    assert {"q0", "sine", "chirp", "task_space"} <= options


def test_center_and_waypoints_options_reach_the_config(tmp_path):
    from tdcsym.simulator.cli import build_parser, config_from_args

    csv = tmp_path / "path.csv"
    csv.write_text("t,x,y,z\n0,0.1,0.2,0.3\n2,0.1,0.25,0.3\n")
    a = build_parser().parse_args(["--center", "0.1", "0.3", "0.5", "--metric-dt", "0.01"])
    c = config_from_args(a)
    assert c.center == (0.1, 0.3, 0.5) and c.metric_dt == 0.01
    c = config_from_args(build_parser().parse_args(["--waypoints", str(csv)]))
    assert c.trajectory.t == (0.0, 2.0) and c.trajectory.X[1] == (0.1, 0.25, 0.3)
    bad = tmp_path / "bad.csv"
    bad.write_text("0,1,2\n")
    proc = _simulate("--waypoints", str(bad))
    assert proc.returncode == 2 and "--waypoints" in proc.stderr and "t,x,y,z" in proc.stderr


def _sweep(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tdcsym.sweep", *args], capture_output=True, text=True, cwd=cwd)


SPEC = """\
[sweep]
controller = "tdc"
T = 0.01
chunk = 4
metrics = ["rms_paper"]
[axes]
alpha = {{ start = 0.5, stop = 1.5, num = {a} }}
kT = {{ start = 1.0, stop = 2.0, num = {k} }}
"""


def test_a_sweep_too_large_to_plan_is_one_line_at_once(tmp_path):
    """num = 1e11 gave a traceback (745 GiB) even with --dry-run; 400 M runs took 22 s to plan before refusing: the
    first is refused as read, the second in seconds and even with --yes."""
    huge = tmp_path / "huge.toml"
    huge.write_text(SPEC.format(a=100_000_000_000, k=2))
    for extra in (("--dry-run",), ()):
        proc = _sweep(str(huge), "--out", str(tmp_path / "o"), *extra)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr and len(proc.stderr.splitlines()) == 1
        assert "axes.alpha.num = 100000000000" in proc.stderr
    big = tmp_path / "big.toml"
    big.write_text(SPEC.format(a=20_000, k=20_000))
    t0 = time.monotonic()
    proc = _sweep(str(big), "--out", str(tmp_path / "o"), "--yes")
    assert proc.returncode == 2 and "400000000 runs (alpha 20000 × kT 20000)" in proc.stderr
    assert time.monotonic() - t0 < 8 and not (tmp_path / "o").exists()
    assert _sweep(str(big), "--out", str(tmp_path / "o"), "--dry-run").returncode == 0


def test_a_sweep_is_sized_by_a_measured_first_chunk_and_owns_its_out(tmp_path):
    """The run measures the compile and its first runs and projects the sweep from them; a different spec into the
    same --out is refused unless --overwrite (which removes the stale chunks); results.parquet has the umask's mode;
    the same spec resumes."""
    import os

    spec, other, out = tmp_path / "a.toml", tmp_path / "b.toml", tmp_path / "out"
    spec.write_text(SPEC.format(a=2, k=4))
    other.write_text(SPEC.format(a=2, k=2))
    proc = _sweep(str(spec), "--out", str(out), "--no-progress")
    assert proc.returncode == 0, proc.stderr
    line = next(x for x in proc.stderr.splitlines() if "measured:" in x)
    assert "compile" in line and "ms per run" in line and "projected" in line
    old = os.umask(0)
    os.umask(old)
    assert (out / "results.parquet").stat().st_mode & 0o777 == 0o666 & ~old
    assert len(list((out / "chunks").glob("*.parquet"))) == 2
    proc = _sweep(str(other), "--out", str(out))
    assert proc.returncode == 2 and "holds another spec's results" in proc.stderr and "--overwrite" in proc.stderr
    proc = _sweep(str(other), "--out", str(out), "--overwrite", "--no-progress")
    assert proc.returncode == 0 and len(list((out / "chunks").glob("*.parquet"))) == 1
    proc = _sweep(str(other), "--out", str(out), "--no-progress")  # the same spec: resumed, nothing measured
    assert proc.returncode == 0 and "1 reused" in proc.stdout and "measured:" not in proc.stderr


def test_a_specs_robot_path_is_read_from_the_specs_folder(tmp_path):
    import shutil
    from pathlib import Path

    folder = tmp_path / "study"
    folder.mkdir()
    shutil.copy(Path(__file__).parent / "data" / "rpr_arm.urdf", folder / "arm.urdf")
    (folder / "spec.toml").write_text('[sweep]\nrobot = "arm.urdf"\ncontroller = "tdc"\nT = 0.01\nradius = 0.02\n'
                                      '[axes]\nalpha = [0.5, 1.0]\n')
    proc = _sweep("spec.toml", "--out", str(tmp_path / "o"), "--dry-run", cwd=folder)
    assert proc.returncode == 0, proc.stderr
    proc = _sweep(str(folder / "spec.toml"), "--out", str(tmp_path / "o"), "--dry-run", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr


def test_the_sites_markdown_keeps_starred_names_stars():
    """The site's Markdown (mkdocs.yml's extensions, tdcsym.docs.mathstar among them) renders the README, the guide
    pages and every public docstring with no emphasis made of a starred name; without the extension the README and
    28 docstrings had it (so the check can fail)."""
    import importlib
    import inspect
    import pkgutil
    import re
    from pathlib import Path

    import markdown
    import yaml

    import tdcsym
    from tdcsym.docs.mathstar import MathStarExtension, escape_stars

    root = Path(__file__).resolve().parents[1]
    assert "tdcsym.docs.mathstar" in yaml.safe_load((root / "mkdocs.yml").read_text())["markdown_extensions"]
    garbled = re.compile(r"(?<![A-Za-z])[A-Za-zα-ωΛμ][\u0300-\u036f]*<em>|<em>[⁻¹²]")
    texts = [p.read_text() for p in (root / "README.md", *sorted((root / "docs").glob("*.md")))]
    for m in pkgutil.walk_packages(tdcsym.__path__, "tdcsym."):
        if not m.name.endswith("__main__"):
            mod = importlib.import_module(m.name)
            texts += [inspect.getdoc(o) for o in vars(mod).values() if (inspect.isfunction(o) or inspect.isclass(o))
                      and o.__module__ == m.name and inspect.getdoc(o)]

    def render(text, ext):
        return markdown.markdown(text, extensions=["tables", "fenced_code", *ext])

    assert sum(bool(garbled.search(render(t, []))) for t in texts) >= 10
    assert [t[:60] for t in texts if garbled.search(render(t, [MathStarExtension()]))] == []
    # emphasis, bold, code and math are left as they are
    out = render("*A Title* keeps I − D*⁻¹D̄*, **bold** and `D*x*`", [MathStarExtension()])
    assert "<em>A Title</em>" in out and "D*⁻¹D̄*" in out and "<strong>bold</strong>" in out
    assert "<code>D*x*</code>" in out
    assert escape_stars("α* and k_T α*, $D^{*} x*$") == "α\\* and k_T α\\*, $D^{*} x*$"  # math: arithmatex's


def test_a_wheel_ships_the_examples_and_runs_them_alone(tmp_path):
    """Built as a wheel and imported from it alone (no source tree, no editable finder: python -S with only the
    wheel and the dependencies on the path), `tdcsym.examples --out` copies the derivations, the sweep spec and the
    notebooks, and `prove --derivation` decides the copied example."""
    import shutil
    import site
    import zipfile

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    src = tmp_path / "src"  # a copy: building writes build/ and an egg-info beside the sources
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE", "tdcsym", "derivations", "paper_checks", "examples",
                 "notebooks"):
        (shutil.copytree if (root / name).is_dir() else shutil.copy)(root / name, src / name)
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps",
                            "-w", str(tmp_path / "dist"), "-q"], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[-2000:]
    (wheel,) = (tmp_path / "dist").glob("tdcsym-*.whl")
    unpacked = tmp_path / "wheel"
    zipfile.ZipFile(wheel).extractall(unpacked)
    deps = [p for p in site.getsitepackages() if "site-packages" in p]
    boot = (f"import sys; sys.path[:0] = [{str(unpacked)!r}, *{deps!r}]; import tdcsym; "
            f"assert tdcsym.__file__.startswith({str(unpacked)!r}), tdcsym.__file__; ")
    out = tmp_path / "mine"
    run = subprocess.run([sys.executable, "-S", "-c", boot + f"from tdcsym.examples import main; "
                          f"sys.exit(main(['--out', {str(out)!r}]))"], capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-2000:]
    assert (out / "sweep_spec.toml").is_file() and (out / "derivations" / "joint_space_tdc.py").is_file()
    assert len(list((out / "notebooks").glob("*.ipynb"))) >= 10
    prove = subprocess.run([sys.executable, "-S", "-c", boot + "from tdcsym.prove.cli import main; "
                            f"sys.exit(main(['--derivation', {str(out / 'derivations' / 'joint_space_tdc.py')!r}, "
                            "'--no-instance']))"], capture_output=True, text=True, cwd=tmp_path)
    assert prove.returncode == 0 and prove.stdout.strip().endswith("0 failed"), prove.stderr[-2000:]


def test_the_smaller_things_a_new_user_hit(tmp_path):
    """Each was silent or a traceback: now said, or refused in one line before the work."""
    from tdcsym import Robot, SimConfig, simulate
    from tdcsym.disturbance import Step

    for args, needle in ((["--step", "20:0,10,0"], "--step: it starts at t = 20 s, at or after the run's end"),
                         (["--mass-model", "point", "--urdf", "tests/data/rpr_arm.urdf"], "is the paper's arm's"),
                         (["--urdf", str(tmp_path / "none.urdf")], "URDF file not found")):
        proc = _simulate(*args, cwd=__import__("pathlib").Path(__file__).resolve().parents[1])
        assert proc.returncode == 2 and needle in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    proc = subprocess.run([sys.executable, "-m", "tdcsym.stability", "--points", "100000000"], capture_output=True,
                          text=True)
    assert proc.returncode == 2 and "more than the run's 9999 samples" in proc.stderr
    proc = _simulate("--payload", "2", "--duration", "0.2", "--no-stability")
    assert "payload 2 kg attached at t = 0 s" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "tdcsym.codegen", "--out", str(tmp_path / "out"), "--urdf",
                           str(tmp_path / "none.urdf")], capture_output=True, text=True)
    assert proc.returncode == 2 and not (tmp_path / "out").exists()  # no empty folder left behind
    try:
        Robot.from_urdf(tmp_path / "none.urdf")
    except FileNotFoundError as err:
        assert "not found" in str(err)
    else:
        raise AssertionError("a missing URDF must raise FileNotFoundError")
    # the API keeps them (a payload after the end shares one compiled loop between cases: notebook 10)
    assert SimConfig(disturbance=Step(12.0, 1.0), payload=(2.0, 1e3)).payload == (2.0, 1e3)
    proc = _simulate("--payload", "2:20")
    assert proc.returncode == 2 and "at or after the run's end" in proc.stderr
    text = repr(simulate(SimConfig(t_end=0.05)))
    assert text.startswith("SimResult(") and len(text) < 200 and "array" not in text
    assert "filtered" in subprocess.run([sys.executable, "-m", "tdcsym.simulate", "--help"], capture_output=True,
                                        text=True).stdout.split("--accel ")[1].split("--memory")[0]


def test_a_urdf_without_a_moving_joint_says_so(tmp_path):
    """It said 'the chain branches (moving leaves: none)'."""
    path = tmp_path / "fixed.urdf"
    path.write_text('<robot name="x"><link name="base"/><link name="a"/><joint name="j" type="fixed">'
                    '<parent link="base"/><child link="a"/></joint></robot>\n')
    proc = _simulate("--urdf", str(path))
    assert proc.returncode == 2 and "no moving joint below 'base'" in proc.stderr and "branches" not in proc.stderr
