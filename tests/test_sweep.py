"""Sweeps: spec validation, batching, resume, failures recorded, and the same sweep on a Dask cluster."""

import threading
import time

import numpy as np
import pytest

from tdcsym import SimConfig, simulate
from tdcsym import sweep as sw
from tdcsym.simulator import simulate_batch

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

    def flaky(configs, threads=2):
        calls.append(len(configs))
        raise RuntimeError("boom")

    monkeypatch.setattr(sw, "simulate_batch", flaky)
    spec = sw.load_spec(SPEC.replace("chunk = 4", "chunk = 15"))
    res = sw.run_sweep(spec, tmp_path, workers=1, progress=False)
    assert len(calls) == 2  # tried, retried
    assert len(res["rows"]) == 15 and all(r["stable"] is None and "RuntimeError: boom" in r["reason"]
                                          for r in res["rows"])


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("dask.distributed")
    cl = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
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
