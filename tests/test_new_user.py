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
