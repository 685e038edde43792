"""Sweeps: spec validation, batching, resume, failures recorded, and the same sweep on a Dask cluster."""

import threading
import time

import numpy as np
import pytest

from tdcsym import SimConfig, simulate
from tdcsym import sweep as sw
from tdcsym.simulator import simulate_batch
from tdcsym.sweep import execute as ex

SPEC = """
[sweep]
controller = "tdc"
T = 0.01
period = 1.0
chunk = 4
map = { x = "alpha", y = "kT", metric = "rms" }

[axes]
alpha = { start = 0.2, stop = 2.0, num = 5, scale = "log" }
kT = [1, 2, 4]
"""


def _key(rows):
    return sorted((r["alpha"], r["kT"], r["stable"], r["rms"], r["bound_max"]) for r in rows)


@pytest.mark.parametrize("text, needle", [
    (SPEC.replace('kT = [1, 2, 4]', 'gain = [1, 2]'), "unknown axis 'gain'"),
    (SPEC.replace("num = 5", "num = 0"), "axes.alpha is an empty range"),
    (SPEC.replace("T = 0.01", "T = -0.01"), "SimConfig.T"),
    (SPEC.replace("kT = [1, 2, 4]", "kT = []"), "axes.kT is empty"),
    (SPEC.replace('controller = "tdc"', 'controller = "tdc"\nwobble = 1'), "sweep.wobble"),
    (SPEC.replace('metric = "rms"', 'metric = "speed"'), "map.metric"),
    ("[axes", "not valid TOML"),
])
def test_malformed_spec_is_refused_naming_the_field(text, needle):
    with pytest.raises(ValueError) as err:
        sw.load_spec(text)
    assert needle in str(err.value)


def test_batched_equals_single_runs():
    cfgs = [SimConfig(T=0.01, period=1.0, alpha=a, kT=k) for a in (0.3, 1.0, 2.5) for k in (1.0, 3.0)]
    batch = simulate_batch(cfgs)
    for c, b in zip(cfgs, batch):
        s = simulate(c)
        assert s.stable == b.stable and np.array_equal(s.X, b.X) and s.bound_max == b.bound_max


def test_local_sweep_writes_results_and_map_and_resumes(tmp_path):
    spec = sw.load_spec(SPEC)
    first = sw.run_sweep(spec, tmp_path, workers=2, progress=False)
    assert len(first["rows"]) == 15 and first["computed"] == 4 and first["reused"] == 0
    assert (tmp_path / "results.parquet").exists() and (tmp_path / "map.png").stat().st_size > 5000
    chunks = sorted((tmp_path / "chunks").glob("*.parquet"))
    stamps = {p.name: p.stat().st_mtime_ns for p in chunks}
    chunks[1].unlink()  # an interrupted sweep: one chunk never finished
    again = sw.run_sweep(spec, tmp_path, workers=1, progress=False)
    assert again["computed"] == 1 and again["reused"] == 3
    assert _key(again["rows"]) == _key(first["rows"])
    for p in chunks:
        if p != chunks[1]:
            assert p.stat().st_mtime_ns == stamps[p.name]  # finished chunks were not recomputed


def test_failing_chunk_is_retried_then_recorded(tmp_path, monkeypatch):
    calls = []

    def flaky(configs, threads=2, **kwargs):
        calls.append(len(configs))
        raise RuntimeError("boom")

    monkeypatch.setattr(ex, "simulate_batch", flaky)
    monkeypatch.setattr(ex, "simulate_lanes", flaky)  # the sweep's default path
    spec = sw.load_spec(SPEC.replace("chunk = 4", "chunk = 15"))
    res = sw.run_sweep(spec, tmp_path, workers=1, progress=False)
    assert len(calls) == 2  # tried, retried
    assert len(res["rows"]) == 15 and all(r["stable"] is None and "RuntimeError: boom" in r["reason"]
                                          for r in res["rows"])


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("dask.distributed")
    # ":0": any free port (None still serves the scheduler's HTTP routes, on 8787, and warns when it is taken)
    cl = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
    client = distributed.Client(cl)
    yield cl, client
    client.close()
    cl.close()


def test_dask_cluster_equals_local_run(tmp_path, cluster):
    _, client = cluster
    spec = sw.load_spec(SPEC)
    local = sw.run_sweep(spec, tmp_path / "local", workers=1, progress=False)
    remote = sw.run_sweep(spec, tmp_path / "dask", client=client, progress=False)
    assert _key(remote["rows"]) == _key(local["rows"])


@pytest.mark.slow
def test_killing_a_worker_mid_sweep_still_completes(tmp_path, cluster):
    cl, client = cluster
    spec = sw.load_spec(SPEC.replace("chunk = 4", "chunk = 1").replace("period = 1.0", "period = 10.0"))
    out = {}
    th = threading.Thread(target=lambda: out.update(sw.run_sweep(spec, tmp_path, client=client, progress=False)))
    th.start()
    deadline = time.time() + 120
    while time.time() < deadline and not list((tmp_path / "chunks").glob("*.parquet")):
        time.sleep(0.05)
    finished_before = len(list((tmp_path / "chunks").glob("*.parquet")))
    nanny = next(iter(cl.workers.values()))
    nanny.process.process.kill()  # the worker dies with tasks in flight; the nanny starts a new one
    th.join(timeout=300)
    assert not th.is_alive()
    assert 1 <= finished_before < 15  # the kill really happened mid-sweep
    assert len(out["rows"]) == 15 and all(r["stable"] is not None for r in out["rows"])


# --- sweeps lose nothing ------------------------------------------------------------------------------

@pytest.mark.parametrize("text, needle", [
    (SPEC.replace("num = 5", "num = 2.9"), "axes.alpha.num must be an integer"),
    (SPEC.replace("kT = [1, 2, 4]", "kT = [1, -2, 4]"), "axes.kT = -2"),  # a middle value, not a corner
    (SPEC.replace('metric = "rms"', 'metric = "rms", colour = "red"'), "sweep.map takes x, y and metric"),
    (SPEC.replace("chunk = 4", "chunk = 2.5"), "sweep.chunk"),
    (SPEC.replace("chunk = 4", "chunk = true"), "sweep.chunk"),
])
def test_every_value_is_validated(text, needle):
    with pytest.raises(ValueError) as err:
        sw.load_spec(text)
    assert needle in str(err.value)


def _killer_chunk(chunk, threads=2):
    """run_chunk, except that the worker running the 'alpha = 2' runs dies the first time."""
    import os
    from pathlib import Path

    flag = Path(os.environ["TDCSYM_TEST_FLAG"])
    if any(s["alpha"] == 2.0 for s in chunk.settings) and not flag.exists():
        flag.write_text("killed")
        os._exit(9)
    return ex._real_run_chunk(chunk, threads)


def test_killed_local_worker_is_retried(tmp_path, monkeypatch):
    """A dead process breaks a ProcessPoolExecutor: the pool is restarted and the lost chunks rerun."""
    monkeypatch.setenv("TDCSYM_TEST_FLAG", str(tmp_path / "flag"))
    monkeypatch.setattr(ex, "_real_run_chunk", ex.run_chunk, raising=False)
    monkeypatch.setattr(ex, "run_chunk", _killer_chunk)
    spec = sw.load_spec(SPEC)
    res = sw.run_sweep(spec, tmp_path / "out", workers=2, progress=False)
    assert (tmp_path / "flag").exists()  # a worker really died
    assert len(res["rows"]) == 15 and all(r["stable"] is not None for r in res["rows"])


def test_failed_chunks_are_retried_on_resume(tmp_path, monkeypatch):
    spec = sw.load_spec(SPEC.replace("chunk = 4", "chunk = 15"))
    real = ex.simulate_lanes
    monkeypatch.setattr(ex, "simulate_lanes", lambda c, threads=2, **kw: (_ for _ in ()).throw(RuntimeError("boom")))
    first = sw.run_sweep(spec, tmp_path, workers=1, progress=False)
    assert all(r["stable"] is None for r in first["rows"])
    kept = sw.run_sweep(spec, tmp_path, workers=1, progress=False, keep_failed=True)
    assert kept["retried"] == 0 and kept["computed"] == 0
    monkeypatch.setattr(ex, "simulate_lanes", real)
    again = sw.run_sweep(spec, tmp_path, workers=1, progress=False)
    assert again["retried"] == 1 and again["computed"] == 1
    assert all(r["stable"] is not None for r in again["rows"])


def test_short_or_foreign_chunk_is_recomputed(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    spec = sw.load_spec(SPEC)
    first = sw.run_sweep(spec, tmp_path, workers=1, progress=False)
    chunks = sw.plan(spec)
    path = tmp_path / "chunks" / f"{chunks[0].id}.parquet"
    rows = pq.read_table(path).to_pylist()
    pq.write_table(pa.Table.from_pylist(rows[:-1]), path)  # one row short
    path2 = tmp_path / "chunks" / f"{chunks[1].id}.parquet"
    rows2 = pq.read_table(path2).to_pylist()
    rows2[0]["alpha"] = 99.0  # a row that is not the planned run
    pq.write_table(pa.Table.from_pylist(rows2), path2)
    again = sw.run_sweep(spec, tmp_path, workers=1, progress=False)
    assert again["rejected"] == 2 and again["computed"] == 2
    assert _key(again["rows"]) == _key(first["rows"])


def test_results_carry_the_verdict(tmp_path):
    spec = sw.load_spec(SPEC)
    res = sw.run_sweep(spec, tmp_path, workers=1, progress=False)
    for r in res["rows"]:
        cfg = SimConfig(T=0.01, period=1.0, alpha=r["alpha"], kT=float(r["kT"]))
        assert r["verdict"] == simulate(cfg).verdict


@pytest.mark.parametrize("axes", [
    '[axes]\nmass_model = ["rod", "point"]\nalpha = [0.5, 1.0]',
    '[axes]\nkT = [[1, 1, 1], [2, 2, 2]]\nalpha = [0.5, 1.0]',
])
def test_heat_map_on_categorical_axes(tmp_path, axes):
    text = SPEC.split("[axes]")[0].replace('map = { x = "alpha", y = "kT", metric = "rms" }', "") + axes
    spec = sw.load_spec(text)
    sw.run_sweep(spec, tmp_path, workers=1, progress=False)
    assert (tmp_path / "map.png").stat().st_size > 5000


def _cli(*args, timeout=120):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "tdcsym.sweep", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("extra, needle", [
    (["--scheduler", "not a url"], "not an address"),
    (["--scheduler", "tcp://127.0.0.1:9", "--worker-timeout", "2"], "no scheduler answers"),
    (["--workers", "0"], "--workers must be ≥ 1"),
])
def test_cli_errors_are_one_line(tmp_path, extra, needle):
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    proc = _cli(str(spec), "--out", str(tmp_path / "o"), *extra)
    assert proc.returncode == 2 and needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_cli_out_is_a_file(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    proc = _cli(str(spec), "--out", str(spec))
    assert proc.returncode == 2 and "is a file" in proc.stderr


def test_scheduler_without_workers_times_out(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    cl = distributed.LocalCluster(n_workers=0, dashboard_address=":0")
    try:
        spec = tmp_path / "s.toml"
        spec.write_text(SPEC)
        proc = _cli(str(spec), "--out", str(tmp_path / "o"), "--scheduler", cl.scheduler_address,
                    "--worker-timeout", "2")
        assert proc.returncode == 2 and "no worker joined within 2 s" in proc.stderr
    finally:
        cl.close()


def test_ctrl_c_is_one_line(tmp_path):
    import signal
    import subprocess
    import sys

    spec = tmp_path / "s.toml"
    # ~150 runs of 10 s at T = 1 ms, one per chunk: seconds of work left when the signal arrives
    spec.write_text(SPEC.replace("period = 1.0", "period = 10.0").replace("chunk = 4", "chunk = 1")
                    .replace("T = 0.01", "T = 0.001").replace("num = 5", "num = 50"))
    # as from a shell: SIGINT at its default (a test process may inherit it ignored, and so would the child)
    proc = subprocess.Popen([sys.executable, "-m", "tdcsym.sweep", str(spec), "--out", str(tmp_path / "o"),
                             "--workers", "1"], stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while time.time() < deadline and not list((tmp_path / "o" / "chunks").glob("*.parquet")):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err
    assert "chunks are saved" in err and "resume" in err


def test_sweep_on_a_robot_from_urdf(tmp_path):
    """robot = "path.urdf" in the spec: rows carry its name and hash; an edited URDF is a new plan."""
    import shutil
    from pathlib import Path

    from tdcsym.sweep import load_spec, plan, run_sweep

    urdf = tmp_path / "arm.urdf"
    shutil.copy(Path(__file__).parent / "data" / "rpr_arm.urdf", urdf)
    text = f"""
[sweep]
robot = "{urdf}"
controller = "tdc"
T = 0.01
period = 1.0
radius = 0.02
chunk = 2
[axes]
alpha = [0.5, 1.0, 2.0]
"""
    spec = load_spec(text)
    out = run_sweep(spec, tmp_path / "out", workers=1, progress=False)
    rows = out["rows"]
    assert len(rows) == 3 and {r["robot_name"] for r in rows} == {"rpr_arm"}
    assert len({r["robot_digest"] for r in rows}) == 1 and all(r["verdict"] for r in rows), rows
    again = run_sweep(spec, tmp_path / "out", workers=1, progress=False)
    before = {c.id for c in plan(spec)}
    assert again["computed"] == 0 and again["reused"] == len(before)
    urdf.write_text(urdf.read_text().replace('<mass value="0.8"/>', '<mass value="0.9"/>'))
    from tdcsym.sweep import spec as sp

    sp.robot_from.cache_clear()
    assert {c.id for c in plan(load_spec(text))}.isdisjoint(before)
    with pytest.raises(ValueError, match="sweep.robot"):
        load_spec(text.replace(str(urdf), str(tmp_path / "missing.urdf")))
    with pytest.raises(ValueError, match="fixed setting"):
        load_spec(text + 'robot = ["a.urdf"]\n')


def test_sweep_over_disturbance_amplitude_frequency_and_payload(tmp_path):
    """Axes over a sine's amplitude and frequency (dis_*), and over a payload mass: each row is the run that
    SimConfig gives for its settings, with the rejection metrics."""
    from tdcsym.disturbance import Sine
    from tdcsym.sweep.spec import load_spec

    spec = load_spec("""
[sweep]
T = 0.001
alpha = 1.0
t_end = 2.0
dis_kind = "sine"
dis_time = 1.0
metrics = ["rejection_rms", "torque_rms", "settling"]
[axes]
dis_value = [2.0, 10.0]
dis_frequency = [1.0, 4.0]
""")
    assert spec.configs()[1].disturbance == (Sine(2.0, 4.0, start=1.0),)
    rows = sw.run_sweep(spec, tmp_path / "out", workers=1, progress=False)["rows"]
    one = simulate(SimConfig(T=0.001, alpha=1.0, t_end=2.0, disturbance=Sine(10.0, 4.0, start=1.0)))
    (r,) = [r for r in rows if r["dis_value"] == 10.0 and r["dis_frequency"] == 4.0]
    # the sweep runs SIMD lanes (vector sin/cos): the same numbers to rounding
    assert r["rejection_rms"] == pytest.approx(one.rejection.rms, rel=1e-9)
    assert r["torque_rms"] == pytest.approx(one.torque_rms, rel=1e-9)
    heavy = load_spec("[sweep]\nT = 0.001\nt_end = 2.0\npayload_time = 1.0\n[axes]\npayload_mass = [0.5, 2.0]\n")
    assert [c.payload for c in heavy.configs()] == [(0.5, 1.0), (2.0, 1.0)]
    for bad, needle in (("dis_kind = \"pulse\"\ndis_value = 1.0", "dis_kind"),
                        ("dis_kind = \"sine\"\ndis_value = 1.0", "dis_frequency"),
                        ("payload_time = 1.0", "payload_time needs payload_mass")):
        with pytest.raises(ValueError, match=needle):
            load_spec(f"[sweep]\nT = 0.001\nt_end = 2.0\n{bad}\n[axes]\nalpha = [1.0, 1.1]\n")


def test_a_start_axis_and_the_start_up_in_the_rows(tmp_path):
    """start = ["zero", "orbit"] as an axis: each row carries its start-up (settle_time, transient_peak,
    branch_change) equal to the single run's; started on the orbit the start-up is gone."""
    spec = sw.load_spec("""
[sweep]
controller = "tdc"
T = 0.003
period = 9.0
kT = 1.0
chunk = 4
metrics = ["max_error", "settle_time", "transient_peak", "branch_change"]
map = { x = "alpha", y = "start", metric = "max_error" }

[axes]
alpha = [0.05, 1.0]
start = ["zero", "orbit"]
""")
    rows = sw.run_sweep(spec, tmp_path, workers=1, progress=False)["rows"]
    assert len(rows) == 4
    for r in rows:
        one = simulate(SimConfig(controller="tdc", T=0.003, period=9.0, kT=1.0, alpha=r["alpha"], start=r["start"]))
        peak = None if one.transient_peak is None else one.transient_peak[0]
        assert (r["settle_time"], r["branch_change"]) == (one.settle_time, one.branch_change)
        # the rows' outputs are strided views of the same numbers: the norm may round in another order
        assert r["transient_peak"] == (None if peak is None else pytest.approx(peak, rel=1e-14))
    drift = next(r for r in rows if r["alpha"] == 0.05 and r["start"] == "zero")
    assert drift["settle_time"] > 0.5 and drift["transient_peak"] > 0.05
    assert all(r["settle_time"] == 0.0 and r["transient_peak"] is None for r in rows if r["start"] == "orbit")


def test_physics_as_an_axis_locally_and_on_dask(tmp_path, cluster):
    """physics = ["tdcsym", "mujoco"]: the MuJoCo rows run on MuJoCo (not on the lanes, which step tdcsym's plant)
    and equal the single runs; the Dask workers give the same rows; the two engines' rms agree to 2 % (the arm's
    Coulomb friction is a constraint in MuJoCo)."""
    pytest.importorskip("mujoco")
    _, client = cluster
    spec = sw.load_spec(SPEC.replace('kT = [1, 2, 4]', 'physics = ["tdcsym", "mujoco"]')
                        .replace('y = "kT"', 'y = "physics"').replace("num = 5", "num = 2"))
    local = sw.run_sweep(spec, tmp_path / "local", workers=1, progress=False)["rows"]
    remote = sw.run_sweep(spec, tmp_path / "dask", client=client, progress=False)["rows"]
    key = lambda rows: sorted((r["alpha"], r["physics"], r["rms"], r["verdict"]) for r in rows)  # noqa: E731
    assert key(local) == key(remote) and len(local) == 4
    for r in local:
        one = simulate(SimConfig(controller="tdc", T=0.01, period=1.0, alpha=r["alpha"], physics=r["physics"]))
        assert r["rms"] == pytest.approx(one.rms, rel=1e-12) and r["verdict"] == one.verdict
    by = {(r["alpha"], r["physics"]): r["rms"] for r in local}
    for a in {r["alpha"] for r in local}:
        assert by[(a, "mujoco")] == pytest.approx(by[(a, "tdcsym")], rel=0.02)
