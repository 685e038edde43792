"""Stability maps at scale: ``python -m tdcsym.sweep SPEC.toml --out DIR [--scheduler ADDRESS]``.

A spec (TOML) names the axes and the fixed settings::

    [sweep]
    controller = "tdc"            # any SimConfig field, fixed for every run
    T = 0.01
    chunk = 50                    # runs per task
    metrics = ["rms_paper", "chatter", "bound_max"]
    map = { x = "alpha", y = "kT", metric = "rms_paper" }

    [axes]
    alpha = { start = 0.05, stop = 2.0, num = 40, scale = "log" }   # or "linear"
    kT = [0.5, 1, 2, 5, 10]

Any robot: ``robot = "ur5.urdf"`` (and ``tip = "LINK"``, ``task = "pose"``) among the fixed settings; its rows
carry ``robot_name`` and ``robot_digest``, the chunks are addressed by the description, not the path, and carry
the parsed robot with them (a worker on another machine needs no copy of the file).

Before any work the command prints the plan (runs, chunks, an estimate of the time and of the disk) and refuses a
sweep above ``MAX_RUNS`` runs or ``MAX_HOURS`` estimated hours unless ``--yes`` is given; ``--dry-run`` prints the
plan only. Runs of one structure are split into chunks, each simulated in SIMD lanes (``simulator.lanes``) on two
threads. A chunk's results are written to ``DIR/chunks/<id>.parquet`` as soon as it finishes, ``id`` a hash of its
runs and of the code, so re-running an interrupted sweep computes only what is missing (resume is the default,
``--no-resume`` recomputes). A chunk that fails (exception, killed worker) is retried once and then recorded with
its error, never dropped; a local worker that dies takes the pool down, which is restarted and its lost chunks
retried. On resume, a chunk file is reused only if its rows match the plan, and chunks recorded as failed are
retried (``--keep-failed`` keeps them). Without ``--scheduler`` the chunks run in a local process pool; with it,
on a Dask distributed cluster (separately started ``dask scheduler`` / ``dask worker`` processes; the work is sent
as importable functions of this package). Either way: ``DIR/results.parquet`` (one row per run, with its
``verdict``; vector settings as lists) and ``DIR/map.png`` (the chosen metric over two axes, verdicts and failed
runs marked, the (41) boundary max‖A_k‖₂ = 1 on top). Ctrl-C or SIGTERM stops within seconds with one line saying
what was saved, and leaves no worker process behind. Exit codes: 0 all runs done, 1 some runs failed (how many and
the first error on stderr), 2 a bad spec or option, 130 / 143 interrupted / terminated.

Modules, in the order data flows: ``spec`` (``load_spec``, ``SweepSpec``, the metrics) → ``plan`` (``Chunk``,
``plan``, ``estimate``) → ``store`` (rows, chunk files, results) → ``plot`` (``heat_map``) → ``execute``
(``run_chunk``, ``run_sweep``: local pool or Dask) → ``cli`` (``main``).
"""

from .cli import main
from .execute import run_chunk, run_sweep
from .plan import Chunk, Estimate, estimate, plan
from .plot import heat_map
from .spec import MAX_HOURS, MAX_RUNS, METRICS, SweepSpec, load_spec

__all__ = ["SweepSpec", "load_spec", "plan", "run_sweep", "main", "run_chunk", "heat_map", "Chunk", "Estimate",
           "estimate", "METRICS", "MAX_RUNS", "MAX_HOURS"]
