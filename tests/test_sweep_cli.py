"""The sweep as a user runs it: ``python -m tdcsym.sweep`` as a subprocess, against separately started
``dask scheduler`` / ``dask worker`` processes (loopback), the plan and its size limits, the exit codes, Ctrl-C and
SIGTERM leaving no process behind, the JSON summary, and what the table and the map show."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from test_sweep import SPEC  # the same small spec as the in-process tests

from tdcsym import sweep as sw
from tdcsym.sweep.spec import log_spaced

DATA = Path(__file__).parent / "data"



def _sweep(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "tdcsym.sweep", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd)


def _rows(folder: Path) -> list[dict]:
    return pq.read_table(folder / "results.parquet").to_pylist()


def _robot_spec(tmp_path: Path) -> Path:
    """A sweep on a robot whose URDF the workers never see (they run in another folder)."""
    urdf = tmp_path / "arm.urdf"
    shutil.copy(DATA / "rpr_arm.urdf", urdf)
    spec = tmp_path / "robot.toml"
    spec.write_text(f'[sweep]\nrobot = "{urdf}"\ncontroller = "tdc"\nT = 0.01\nperiod = 1.0\nradius = 0.02\n'
                    'chunk = 2\n[axes]\nalpha = [0.5, 1.0, 2.0]\n')
    return spec


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """``dask scheduler`` and ``dask worker --nworkers 2`` as separate processes, the workers in a folder of
    their own (so that nothing is found by a relative path)."""
    dask = Path(sys.executable).with_name("dask")
    if not dask.exists():
        pytest.skip("the dask command is not installed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    elsewhere = tmp_path_factory.mktemp("worker-cwd")
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    deadline = time.time() + 60
    while time.time() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            time.sleep(0.2)
    procs.append(subprocess.Popen([str(dask), "worker", address, "--nworkers", "2", "--nthreads", "1",
                                   "--no-dashboard"], cwd=elsewhere, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL))
    yield address
    for p in reversed(procs):
        p.terminate()
    for p in procs:
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()


def _key(rows):
    keep = ("alpha", "kT", "physics", "stable", "verdict", "rms", "rms_paper", "bound_max", "chatter", "robot_digest")
    return sorted(tuple(str(r.get(k)) for k in keep) for r in rows)


@pytest.mark.parametrize("which", ["arm", "robot", "mujoco"])
def test_cli_on_a_real_dask_cluster_equals_the_local_run(tmp_path, dask_cluster, which):
    """The same rows from separately started workers as locally: the arm, a robot whose URDF the workers never
    see, and physics as an axis (MuJoCo on the workers)."""
    if which == "mujoco":
        pytest.importorskip("mujoco")
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC if which != "mujoco" else
                    '[sweep]\ncontroller = "tdc"\nT = 0.01\nperiod = 1.0\nchunk = 2\n[axes]\nalpha = [0.5, 1.0]\n'
                    'physics = ["tdcsym", "mujoco"]\n')
    spec = spec if which != "robot" else _robot_spec(tmp_path)
    remote = _sweep(spec, "--out", tmp_path / "dask", "--scheduler", dask_cluster, "--json")
    assert remote.returncode == 0, remote.stderr[-2000:]
    summary = json.loads(remote.stdout)
    assert summary["failed"] == 0 and summary["runs"] == {"arm": 15, "robot": 3, "mujoco": 4}[which]
    local = _sweep(spec, "--out", tmp_path / "local", "--workers", "2")
    assert local.returncode == 0, local.stderr[-2000:]
    assert _key(_rows(tmp_path / "dask")) == _key(_rows(tmp_path / "local"))  # row for row


def test_failed_runs_exit_non_zero_and_show_on_the_map(tmp_path):
    """A radius the robot cannot reach: those runs fail (recorded, never dropped); the command says how many and
    the first error, exits 1, and the map counts the failed cells."""
    spec = _robot_spec(tmp_path)
    spec.write_text(spec.read_text().replace("radius = 0.02\n", "").replace("chunk = 2", "chunk = 1")
                    + "radius = [0.02, 5.0]\n")
    proc = _sweep(spec, "--out", tmp_path / "o", "--json")
    assert proc.returncode == 1, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["failed"] == 3 and summary["runs"] == 6 and "ValueError" in summary["first_error"]
    last = proc.stderr.strip().splitlines()[-1]
    assert "3 of 6 runs failed; first error: ValueError" in last
    rows = _rows(tmp_path / "o")
    assert sum(r["verdict"] is None for r in rows) == 3
    labels = sw.heat_map(rows, sw.load_spec(spec), tmp_path / "map.png")
    assert "failed (3)" in labels and any(label.startswith("tracks (") for label in labels)


def test_plan_is_printed_and_big_sweeps_need_yes(tmp_path):
    spec = tmp_path / "big.toml"
    spec.write_text(SPEC.replace("num = 5", "num = 1000").replace("kT = [1, 2, 4]",
                                                                  'kT = { start = 0.5, stop = 10, num = 1000 }'))
    start = time.time()
    proc = _sweep(spec, "--out", tmp_path / "o")
    assert proc.returncode == 2 and "1000000 runs" in proc.stderr and "--yes" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert time.time() - start < 60 and not (tmp_path / "o").exists()  # refused before any work
    dry = _sweep(spec, "--out", tmp_path / "o", "--dry-run", "--json")
    assert dry.returncode == 0 and json.loads(dry.stdout)["plan"]["runs"] == 1_000_000
    assert not (tmp_path / "o").exists()
    small = tmp_path / "small.toml"
    small.write_text(SPEC)
    proc = _sweep(small, "--out", tmp_path / "s", "--no-progress")
    assert proc.returncode == 0
    assert "plan: 15 runs in ≥ 4 chunks" in proc.stderr.splitlines()[0]


def _children(pid: int) -> set[int]:
    out = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        text = (task / "children").read_text() if (task / "children").exists() else ""
        out |= {int(c) for c in text.split()}
    return out | {g for c in out for g in _children(c)}


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] not in "ZX"
    except (FileNotFoundError, IndexError):
        return False


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_stops_within_seconds_and_leaves_no_process(tmp_path, sig, code):
    spec = tmp_path / "s.toml"
    # ~300 runs of 10 s at T = 1 ms, two per chunk on two workers: minutes of work left when the signal arrives
    spec.write_text(SPEC.replace("period = 1.0", "period = 10.0").replace("chunk = 4", "chunk = 2")
                    .replace("T = 0.01", "T = 0.001").replace("num = 5", "num = 100"))
    # as from a shell: SIGINT at its default (a test process may inherit it ignored, and so would the child)
    proc = subprocess.Popen([sys.executable, "-m", "tdcsym.sweep", str(spec), "--out", str(tmp_path / "o"),
                             "--workers", "2"], stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while time.time() < deadline and not list((tmp_path / "o" / "chunks").glob("*.parquet")):
        time.sleep(0.05)
    workers = _children(proc.pid)
    assert workers, "the sweep started no worker"
    sent = time.time()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert time.time() - sent < 10
    assert proc.returncode == code and "Traceback" not in err, err[-2000:]
    assert "chunks are saved" in err and "resume" in err
    time.sleep(0.5)
    assert not [p for p in workers if _alive(p)]


_IDLE_POOL = """
import os, signal, time
from concurrent.futures import ProcessPoolExecutor
from tdcsym.cli import _terminate
from tdcsym.sweep.execute import _stop, _worker_start
signal.signal(signal.SIGTERM, _terminate)  # what guard() installs before a sweep starts its pool
pool = ProcessPoolExecutor(2, initializer=_worker_start, initargs=(os.getpid(),))
assert list(pool.map(abs, [-1, -2])) == [1, 2]
time.sleep(0.5)  # both workers now wait in the pool's queue read
_stop(pool)
"""


def test_stopping_idle_workers_prints_no_traceback():
    # the stopping parent terminates its workers; a worker waiting for its next chunk inherited the parent's
    # SIGTERM handler and raised in the queue's lock (a flaky CI failure of the test above, made certain here)
    out = subprocess.run([sys.executable, "-c", _IDLE_POOL], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "Traceback" not in out.stderr, out.stderr[-2000:]


def test_rows_keep_vectors_as_lists_and_the_map_legend_counts_tracks(tmp_path):
    text = SPEC.split("[axes]")[0].replace('map = { x = "alpha", y = "kT", metric = "rms" }', "")
    spec = sw.load_spec(text + "[axes]\nkT = [[1, 1, 1], [2, 2, 2]]\nalpha = [0.5, 1.0]")
    res = sw.run_sweep(spec, tmp_path, workers=1, progress=False)
    assert all(isinstance(r["kT"], list) and len(r["kT"]) == 3 for r in res["rows"])
    again = sw.run_sweep(spec, tmp_path, workers=1, progress=False)
    assert again["computed"] == 0  # list cells match the plan on resume
    labels = sw.heat_map(res["rows"], spec, tmp_path / "m.png")
    n = sum(r["verdict"] == "tracks" for r in res["rows"])
    assert f"tracks ({n})" in labels


def test_log_spaced_list_axes_are_drawn_on_a_log_scale():
    assert log_spaced([0.5, 1, 2, 5, 10]) and log_spaced([0.01, 0.1, 1.0])
    assert not log_spaced([1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]) and not log_spaced([1, 2, 4])  # not a decade
    assert not log_spaced([-1, 1, 10, 100]) and not log_spaced(["rod", "point", "x"])
    spec = sw.load_spec(SPEC.replace("kT = [1, 2, 4]", "kT = [0.5, 1, 2, 5, 10]"))
    assert spec.log_axes == {"alpha", "kT"}
    assert sw.load_spec(SPEC).log_axes == {"alpha"}


def test_orientation_rms_is_a_metric_of_pose_sweeps():
    with pytest.raises(ValueError, match="orientation_rms.*pose"):
        sw.load_spec(SPEC.replace("chunk = 4", 'chunk = 4\nmetrics = ["orientation_rms"]'))
    ur5 = Path(__import__("oracle").robots_dir()) / "ur_description" / "urdf" / "ur5_robot.urdf"
    spec = sw.load_spec(f'[sweep]\nrobot = "{ur5}"\ntask = "pose"\nT = 0.001\nperiod = 1.0\nradius = 0.05\n'
                        'metrics = ["orientation_rms"]\n[axes]\nalpha = [0.02]\n')
    rows = sw.run_chunk(sw.plan(spec)[0], threads=1)
    assert rows[0]["stable"] and rows[0]["orientation_rms"] is not None and rows[0]["orientation_rms"] >= 0


def test_main_is_importable_for_workers():
    """What the pool and the cluster receive is a function of an importable module, never of ``__main__``."""
    import pickle

    assert sw.run_chunk.__module__ == "tdcsym.sweep.execute"
    assert pickle.loads(pickle.dumps(sw.run_chunk)) is sw.run_chunk
    assert os.path.basename(sw.__file__) == "__init__.py"


def test_predict_sweep_runs_only_the_sampled_data_test(tmp_path):
    from tdcsym import SimConfig
    from tdcsym.stability import sampled_stability

    spec_file = tmp_path / "p.toml"
    spec_file.write_text(SPEC.replace("chunk = 4", "chunk = 4\npredict = true").replace('metric = "rms"',
                                                                                      'metric = "rho_max"'))
    proc = _sweep(spec_file, "--out", tmp_path / "o", "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["failed"] == 0 and sum(summary["verdicts"].values()) == 0  # nothing simulated
    assert summary["predicted"]["stable"] + summary["predicted"]["unstable"] == 15
    rows = _rows(tmp_path / "o")
    assert all(r["reason"] == "predicted" and r["verdict"] is None and r["rms"] is None for r in rows)
    for r in rows[::5]:
        test = sampled_stability(SimConfig(T=0.01, period=1.0, alpha=r["alpha"], kT=float(r["kT"])))
        assert r["rho_max"] == pytest.approx(test.rho_max, rel=1e-12) and r["predicted_stable"] is test.stable
        assert r["bound_max"] == pytest.approx(test.bound41_max, rel=1e-12)
    with pytest.raises(ValueError, match="predict = true simulates nothing"):
        sw.load_spec(SPEC.replace("chunk = 4", 'chunk = 4\npredict = true\nmetrics = ["rms"]'))
    assert sw.load_spec(SPEC.replace("chunk = 4", "chunk = 4\npredict = true").replace(
        'map = { x = "alpha", y = "kT", metric = "rms" }', "")).map_metric == "rho_max"


def test_simulated_sweep_with_the_test_and_both_contours(tmp_path):
    spec = sw.load_spec(SPEC.replace("chunk = 4", 'chunk = 4\nmetrics = ["rms", "rho_max", "growth"]')
                        .replace("num = 5", "num = 8").replace("kT = [1, 2, 4]", "kT = [0.5, 1, 2, 4, 8]")
                        .replace("start = 0.2", "start = 0.05"))
    res = sw.run_sweep(spec, tmp_path, workers=1, progress=False)
    rows = res["rows"]
    assert all(r["verdict"] is not None and r["rho_max"] is not None for r in rows)
    labels = sw.heat_map(rows, spec, tmp_path / "m.png")
    assert "sampled-data test: ρ_max = 1" in labels and "(41): max‖A‖₂ = 1" in labels
    # a run the test calls unstable that (41) calls stable exists on this grid: the lower α* limit
    assert any(r["bound_max"] < 1 and not r["predicted_stable"] for r in rows)
