"""A 2,000-run (α*, k_T) map at T = 0.01 s: the sweep, simulate() per run, a process pool, threads,
against the 2-core scalar floor (the hand-written plain-C closed loop of benchmarks/c/arm_floor.c, one run per core).

All in one process run, the same runs; printed as runs/second and ratios. The sweep is
``tdcsym.sweep.run_sweep`` (chunks, 2 processes, one thread each, LANES runs per SIMD lane group:
``simulate_lanes``); ``simulate_batch`` runs on 2 threads (the compiled loop releases the GIL);
``simulate_lanes`` alone on one core. Run: ``python benchmarks/sweep.py [--runs 2000]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from tdcsym import simulate
from tdcsym import sweep as sw
from tdcsym.simulator import LANES, simulate_batch, simulate_lanes
from tdcsym.simulator.inputs import _inputs

sys.path.insert(0, str(Path(__file__).resolve().parent))
from simulate import build_hand_floor  # noqa: E402  (the plain-C closed loop)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=2000)
    a = ap.parse_args()
    n_k = 20
    n_a = a.runs // n_k
    alphas = np.geomspace(0.05, 4.0, n_a)
    kTs = np.geomspace(0.5, 10.0, n_k)
    spec = sw.load_spec({"sweep": {"controller": "tdc", "T": 0.01, "chunk": 50},
                         "axes": {"alpha": [float(x) for x in alphas], "kT": [float(x) for x in kTs]}})
    configs = spec.configs()
    simulate(configs[0])  # compile once (cached) outside every timing
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        sw.run_sweep(spec, tmp, workers=2, resume=False, progress=False)
    t_batch = time.perf_counter() - t0
    t0 = time.perf_counter()
    scalar = [simulate(c) for c in configs]
    t_loop = time.perf_counter() - t0
    t0 = time.perf_counter()
    with Pool(2) as pool:
        pool.map(simulate, configs, chunksize=25)
    t_pool = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate_batch(configs, threads=2)
    t_threads = time.perf_counter() - t0
    simulate_lanes(configs[:LANES])  # compile the lanes outside the timing
    t0 = time.perf_counter()
    lanes = simulate_lanes(configs)
    t_lanes = time.perf_counter() - t0
    differ = sum(a.verdict != b.verdict for a, b in zip(lanes, scalar))
    rel = [abs(a.rms_paper - b.rms_paper) / b.rms_paper for a, b in zip(lanes, scalar) if b.verdict == "tracks"]
    with tempfile.TemporaryDirectory() as tmp:
        floor = build_hand_floor(configs[0].params, Path(tmp))
        sample = configs[:: max(1, len(configs) // 100)]
        feeds = [(c, np.ascontiguousarray(_inputs(c)[2]), np.empty((c.samples, 20))) for c in sample]
        t0 = time.perf_counter()
        for c, refs, buf in feeds:
            floor(c, refs, buf)
        per_run = (time.perf_counter() - t0) / len(feeds)
    floor_rate = 2 / per_run  # two cores, one scalar run each, no overhead at all
    n = len(configs)
    print(f"{n} runs, T = 0.01 s, 10 s circle each (10⁵ RK4 steps per run):")
    for label, t in (("sweep (2 processes)", t_batch), ("simulate() loop", t_loop), ("Pool(2) of simulate", t_pool),
                     ("simulate_batch, 2 threads", t_threads), ("simulate_lanes, 1 core", t_lanes)):
        print(f"  {label:26s} {n / t:7.1f} runs/s  ({t:.1f} s)  {n / t / floor_rate:.2f} of the 2-core floor")
    print(f"  2-core scalar floor        {floor_rate:7.1f} runs/s  (plain C, {per_run * 1e3:.1f} ms per run, "
          f"{len(feeds)} runs timed)")
    print(f"  lanes against simulate(): {differ} of {n} verdicts differ; P_error of the {len(rel)} tracking runs "
          f"agrees to {max(rel, default=0):.1e} relative (max)")


if __name__ == "__main__":
    main()
