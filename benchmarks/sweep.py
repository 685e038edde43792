"""A 2,000-run (α*, k_T) map at T = 0.01 s: batched sweep vs one simulate() per run vs a process pool.

All three in one process run, the same runs; printed as runs/second and ratios. The batched sweep is
``tdcsym.sweep.run_sweep`` (chunks of one compiled, 2-thread mapped call each, 2 processes).
Run: ``python benchmarks/sweep.py [--runs 2000]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from multiprocessing import Pool

import numpy as np

from tdcsym import simulate
from tdcsym import sweep as sw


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
    for c in configs:
        simulate(c)
    t_loop = time.perf_counter() - t0
    t0 = time.perf_counter()
    with Pool(2) as pool:
        pool.map(simulate, configs, chunksize=25)
    t_pool = time.perf_counter() - t0
    n = len(configs)
    print(f"{n} runs, T = 0.01 s, 10 s circle each (10⁵ RK4 steps per run):")
    print(f"  batched sweep      {n / t_batch:7.1f} runs/s  ({t_batch:.1f} s)")
    print(f"  simulate() loop    {n / t_loop:7.1f} runs/s  ({t_loop:.1f} s)  batched {t_loop / t_batch:.2f}x faster")
    print(f"  Pool(2) simulate   {n / t_pool:7.1f} runs/s  ({t_pool:.1f} s)  batched {t_pool / t_batch:.2f}x faster")


if __name__ == "__main__":
    main()
