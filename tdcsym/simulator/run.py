"""Running simulations: one (``simulate_one``), a batch on threads, many with a progress bar and processes.

``tdcsym.simulate`` (``simulator.dispatch``) is the one entry for one configuration or many; it picks among these
and the SIMD lanes.
"""

from __future__ import annotations

import os
import sys
from concurrent.futures import ProcessPoolExecutor

from .config import SimConfig
from .inputs import check_reachable
from .loop import _loop_only, _runner
from .nominal import feed
from .result import SimResult, _result
from .structure import structure_of


def _run(config: SimConfig) -> SimResult:
    check_reachable(config)
    fed = feed(config)
    return _result(config, fed[0], fed[1], _plant_loop(config, fed).T)


def _plant_loop(config: SimConfig, fed: tuple):
    """The run on tdcsym's plant (``loop._loop_only``) or MuJoCo's (``mujoco_loop``; ``SimConfig.physics``)."""
    if config.physics == "mujoco":
        from .mujoco_loop import mujoco_runner  # MuJoCo is optional: loaded only for its runs

        _, _, refs, par, x0 = fed
        return mujoco_runner(config)(x0, refs, par, config.substeps, config.plant_dt)
    return _loop_only(config, fed)


def simulate_one(config: SimConfig) -> SimResult:
    """Run one closed-loop simulation: PD, TDC (27) or a DOB (14), (18)–(20) on the paper's arm or any robot.

    The loop is compiled once per structure (law, options, plant) and cached; T, the run length, the gains, α*, k_T,
    the path and the disturbance samples are inputs, so a new value never recompiles.

    Args:
        config: the run (validated when it was built).

    Returns:
        The arrays per sample, the metrics (P_error of (42), rms, max error, chatter, saturation), the bound (41)
        along the run and the verdict (``SimResult.verdict``).

    Raises:
        TypeError: ``config`` is not a ``SimConfig``.
        ValueError: the desired path leaves the workspace or crosses the singular set (checked before the run).
    """
    if not isinstance(config, SimConfig):
        raise TypeError(f"simulate expects a SimConfig or a sequence of them, got {type(config).__name__}")
    return _run(config)


def simulate_batch(configs: list[SimConfig], threads: int = 2) -> list[SimResult]:
    """Many runs on threads (the compiled loop releases the GIL); any mix of structures.

    Args:
        configs: the runs, one or many.
        threads: threads at once (1: one after the other).

    Returns:
        One ``SimResult`` per configuration, in order.

    Raises:
        TypeError: an item is not a ``SimConfig``.
    """
    configs = list(configs)
    for c in configs:
        if not isinstance(c, SimConfig):
            raise TypeError(f"simulate_batch expects SimConfigs, got {type(c).__name__}")
    if threads <= 1 or len(configs) <= 1:
        return [_run(c) for c in configs]
    precompile(configs)
    from concurrent.futures import ThreadPoolExecutor

    # inputs and results in this thread (they use the shared numeric() buffers); only the runs in threads
    feeds = [feed(c) for c in configs]
    with ThreadPoolExecutor(threads) as pool:
        outs = list(pool.map(_plant_loop, configs, feeds))
    return [_result(c, f[0], f[1], o.T) for c, f, o in zip(configs, feeds, outs)]


def _progress(iterable, total: int, desc: str):
    try:
        from tqdm import tqdm

        return tqdm(iterable, total=total, desc=desc, file=sys.stderr, disable=None)
    except ImportError:  # tqdm is optional: plain counter on stderr
        def gen():
            for i, item in enumerate(iterable, 1):
                print(f"\r{desc}: {i}/{total}", end="" if i < total else "\n", file=sys.stderr)
                yield item
        return gen()


def precompile(configs) -> None:
    """Compile (or load from the cache) the loop of every structure among ``configs`` once, e.g. before a process
    pool forks.
    """
    for structure in {structure_of(c) for c in configs}:
        _runner(structure)


def simulate_many(configs: list[SimConfig], workers: int | None = None, desc: str = "simulate") -> list[SimResult]:
    """Many runs with a progress bar on stderr.

    Args:
        configs: the runs.
        workers: processes (> 1: a process pool); default 1 below 8 runs, else min(2, cores).
        desc: the progress bar's label.

    Returns:
        One ``SimResult`` per configuration, in order.
    """
    configs = list(configs)
    precompile(configs)
    workers = workers if workers is not None else (1 if len(configs) < 8 else min(2, os.cpu_count() or 1))
    if workers <= 1:
        return list(_progress(map(simulate_one, configs), len(configs), desc))
    with ProcessPoolExecutor(workers) as pool:
        return list(_progress(pool.map(simulate_one, configs, chunksize=4), len(configs), desc))
