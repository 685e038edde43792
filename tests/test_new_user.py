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
