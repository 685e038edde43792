"""``simulate``: the one entry for one configuration or many, choosing how they run (``engine``).

One ``SimConfig`` gives one ``SimResult``; a sequence gives a list of the same length and order (a batch of one is
a list of one). The engines: ``"single"`` one call after the other; ``"threads"`` the compiled loop on threads (it
releases the GIL), results identical to single calls; ``"lanes"`` LANES runs in lockstep, one per SIMD lane, where
runs share a structure and their timing (results equal to single calls to rounding: 1e-9 relative on non-chaotic
runs, ``simulator.lanes``); ``"processes"`` a process pool with a progress bar. ``"auto"``: a single call for one
configuration, the lanes from 2·LANES runs on, else threads.
"""

from __future__ import annotations

from collections.abc import Sequence

from .config import SimConfig
from .lanes import LANES, simulate_lanes
from .result import SimResult
from .run import simulate_batch, simulate_many, simulate_one

__all__ = ["ENGINES", "simulate"]

ENGINES = ("auto", "single", "threads", "lanes", "processes")


def simulate(config: SimConfig | Sequence[SimConfig], engine: str = "auto",
             workers: int | None = None) -> SimResult | list[SimResult]:
    """Run one closed-loop simulation, or many: PD, TDC (27) or a DOB (14), (18)–(20) on the paper's arm or any
    robot.

    The loop is compiled once per structure (law, options, plant) and cached; T, the run length, the gains, α*,
    k_T, the path and the disturbance samples are inputs, so a new value never recompiles.

    Args:
        config: one run, or a sequence of runs (any mix of structures).
        engine: how many runs are run: ``"auto"``, ``"single"``, ``"threads"``, ``"lanes"`` or ``"processes"``
            (module docstring); one configuration always runs as a single call.
        workers: threads or processes (default 2, or min(2, cores) for processes).

    Returns:
        A ``SimResult`` for one configuration: the arrays per sample, the metrics (P_error of (42), rms, max error,
        chatter, saturation), the bound (41) along the run and the verdict (``SimResult.verdict``); a list of
        them, in order, for a sequence.

    Raises:
        TypeError: ``config`` is neither a ``SimConfig`` nor a sequence of them.
        ValueError: an unknown ``engine`` or ``workers`` < 1 (before any run); a desired path that leaves the
            workspace or crosses the singular set (checked before its run).
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers must be an integer ≥ 1, got {workers!r}")
    if isinstance(config, SimConfig):
        return simulate_one(config)
    if isinstance(config, str | bytes) or not isinstance(config, Sequence):
        raise TypeError(f"simulate expects a SimConfig or a sequence of them, got {type(config).__name__}")
    configs = list(config)
    for c in configs:
        if not isinstance(c, SimConfig):
            raise TypeError(f"simulate expects SimConfigs, got an item of type {type(c).__name__}")
    mujoco = any(c.physics == "mujoco" for c in configs)  # the lanes step tdcsym's plant only
    if engine == "auto":
        engine = "lanes" if len(configs) >= 2 * LANES and not mujoco else "threads"
    if engine == "lanes" and mujoco:
        raise ValueError("engine 'lanes' steps tdcsym's plant: runs with physics = 'mujoco' take 'threads', "
                         "'single' or 'processes'")
    if engine == "single":
        return [simulate_one(c) for c in configs]
    if engine == "threads":
        return simulate_batch(configs, workers or 2)
    if engine == "lanes":
        return simulate_lanes(configs)
    return simulate_many(configs, workers)
