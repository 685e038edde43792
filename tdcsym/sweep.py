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
carry ``robot_name`` and ``robot_digest``, and the chunks are addressed by the description, not the path.

Runs of one structure (``simulator.loop._structure``) are split into chunks, each run as one compiled
call (``simulate_batch``: the loop mapped over the chunk's runs, 2 threads). A chunk's results are
written to ``DIR/chunks/<id>.parquet`` as soon as it finishes, ``id`` a hash of its runs and of the
code, so re-running an interrupted sweep computes only what is missing (resume is the default,
``--no-resume`` recomputes). A chunk that fails (exception, killed worker) is retried once and then
recorded with its error, never dropped; a local worker that dies takes the pool down, which is
restarted and its lost chunks retried. On resume, a chunk file is reused only if its rows match the
plan (count and key columns), and chunks recorded as failed are retried (``--keep-failed`` keeps
them). Without ``--scheduler`` the chunks run in a local process pool; with it, on a Dask
distributed cluster (connection and the first worker awaited with a timeout). Either way:
``DIR/results.parquet`` (one row per run, with the run's ``verdict``: tracks, chatters, saturated,
lost) and ``DIR/map.png`` (the chosen metric over two axes, numeric or categorical, verdicts marked,
the (41) boundary max‖A_k‖₂ = 1 on top). Ctrl-C stops with one line saying what was saved.
"""

from __future__ import annotations

import hashlib
import io
import itertools
import os
import sys
import tomllib
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, fields
from functools import lru_cache
from pathlib import Path

import numpy as np

from .cache import atomic_write_bytes
from .params import ArmParameters
from .simulator import SimConfig, precompile, simulate_batch, verdict
from .simulator.lanes import LANES, simulate_lanes
from .simulator.loop import _CODE_HASH, _structure
from .simulator.result import RunMetrics
from .simulator.run import _progress

__all__ = ["SweepSpec", "load_spec", "plan", "run_sweep", "main"]

METRICS = ("rms_paper", "rms", "max_error", "chatter", "saturation", "bound_max", "alpha_max", "t_unstable")
UNITS = {"rms_paper": "P_error of (42), m", "rms": "RMS error, m", "max_error": "max error, m",
         "chatter": "chatter, mean |Δτ| / τ_max", "saturation": "saturation, fraction of samples at ±τ_max",
         "bound_max": "(41): max_k ‖A_k‖₂", "alpha_max": "admissible α* < 2λ_min(D*)/k_T, kg",
         "t_unstable": "time of instability, s"}
LABELS = {"alpha": "α* (kg)", "kT": "k_T", "T": "T (s)", "period": "period (s)", "radius": "radius (m)",
          "Kp": "K_P (1/s²)", "Kd": "K_D (1/s)", "mass_model": "mass model", "plant_dt": "plant step (s)"}
_SIM_FIELDS = {f.name for f in fields(SimConfig)} - {"params", "trajectory"}
_ARM_FIELDS = {"mass_model"}
_ROBOT_FIELDS = {"robot", "tip"}  # robot = "path.urdf" (relative to the working directory), tip = "LINK"


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: axes (name → tuple of values), fixed settings, chunk size, metrics, map."""

    axes: dict
    fixed: dict
    chunk: int = 50
    metrics: tuple = ("rms_paper", "chatter", "bound_max")
    map_x: str | None = None
    map_y: str | None = None
    map_metric: str = "rms_paper"
    log_axes: frozenset = frozenset()  # axes given as log-spaced ranges

    def configs(self) -> list[SimConfig]:
        names = list(self.axes)
        return [_config({**self.fixed, **dict(zip(names, combo))})
                for combo in itertools.product(*(self.axes[n] for n in names))]


@lru_cache(maxsize=16)
def _robot(path: str, tip: str | None):
    from .robot import Robot

    return Robot.from_urdf(path, tip=tip)


def _config(values: dict) -> SimConfig:
    settings = dict(values)
    arm = {k: settings.pop(k) for k in list(settings) if k in _ARM_FIELDS}
    robot, tip = settings.pop("robot", None), settings.pop("tip", None)
    if robot is not None:
        if arm:
            raise ValueError("sweep spec: mass_model is the paper's arm's; it does not apply to a robot")
        settings["robot"] = _robot(str(robot), tip)
    elif tip is not None:
        raise ValueError("sweep spec: tip needs robot = \"path.urdf\"")
    for name in ("kT", "alpha"):
        if name in settings and isinstance(settings[name], list):
            settings[name] = tuple(settings[name])
    if "normal" in settings:
        settings["normal"] = tuple(settings["normal"])
    return SimConfig(**settings, params=ArmParameters(**arm))


def _axis_values(name: str, raw) -> tuple:
    if isinstance(raw, list):
        # vector values (kT per joint, normal) as SimConfig stores them: tuples of floats
        values = tuple(tuple(float(x) for x in v) if isinstance(v, list) else v for v in raw)
    elif isinstance(raw, dict):
        unknown = set(raw) - {"start", "stop", "num", "scale"}
        if unknown:
            raise ValueError(f"sweep spec: axes.{name} has unknown keys {sorted(unknown)}")
        try:
            start, stop, num = raw["start"], raw["stop"], raw["num"]
        except KeyError as err:
            raise ValueError(f"sweep spec: axes.{name} needs start, stop and num (missing {err})") from None
        if isinstance(num, bool) or not isinstance(num, int):
            raise ValueError(f"sweep spec: axes.{name}.num must be an integer, got {num!r}")
        for key, v in (("start", start), ("stop", stop)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise ValueError(f"sweep spec: axes.{name}.{key} must be a finite number, got {v!r}")
        start, stop = float(start), float(stop)
        scale = raw.get("scale", "linear")
        if scale not in ("linear", "log"):
            raise ValueError(f"sweep spec: axes.{name}.scale must be 'linear' or 'log', got {scale!r}")
        if num < 1:
            raise ValueError(f"sweep spec: axes.{name} is an empty range (num = {num})")
        if scale == "log" and (start <= 0 or stop <= 0):
            raise ValueError(f"sweep spec: axes.{name} log range needs positive start and stop")
        grid = np.geomspace(start, stop, num) if scale == "log" else np.linspace(start, stop, num)
        values = tuple(float(v) for v in grid)
    else:
        values = (raw,)
    if not values:
        raise ValueError(f"sweep spec: axes.{name} is empty")
    return values


def load_spec(source: str | Path | dict) -> SweepSpec:
    """Parse and validate a spec (a TOML path, TOML text, or the parsed dict); errors name the field."""
    if isinstance(source, dict):
        raw = source
    else:
        text = Path(source).read_text() if Path(str(source)).exists() else str(source)
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ValueError(f"sweep spec: not valid TOML ({err})") from None
    unknown_top = set(raw) - {"sweep", "axes"}
    if unknown_top:
        raise ValueError(f"sweep spec: unknown section(s) {sorted(unknown_top)}")
    sweep = dict(raw.get("sweep", {}))
    axes_raw = raw.get("axes", {})
    if not axes_raw:
        raise ValueError("sweep spec: [axes] is missing or empty")
    allowed = _SIM_FIELDS | _ARM_FIELDS | _ROBOT_FIELDS
    for name in axes_raw:
        if name in _ROBOT_FIELDS:
            raise ValueError(f"sweep spec: {name!r} must be a fixed setting in [sweep], not an axis")
        if name not in allowed:
            raise ValueError(f"sweep spec: unknown axis {name!r}; axes can be {sorted(allowed)}")
    axes = {name: _axis_values(name, v) for name, v in axes_raw.items()}
    chunk = sweep.pop("chunk", 50)
    metrics = tuple(sweep.pop("metrics", ("rms_paper", "chatter", "bound_max")))
    bad = [m for m in metrics if m not in METRICS]
    if bad:
        raise ValueError(f"sweep spec: unknown metric(s) {bad}; known: {list(METRICS)}")
    mp = sweep.pop("map", {}) or {}
    if not isinstance(mp, dict) or set(mp) - {"x", "y", "metric"}:
        raise ValueError(f"sweep spec: sweep.map takes x, y and metric, got {mp!r}")
    fixed = sweep
    for name in fixed:
        if name not in allowed:
            raise ValueError(f"sweep spec: unknown setting sweep.{name}; settings can be {sorted(allowed)}")
        if name in axes:
            raise ValueError(f"sweep spec: {name!r} is both an axis and a fixed setting")
    if "robot" in fixed:
        try:
            _robot(str(fixed["robot"]), fixed.get("tip"))
        except (ValueError, OSError) as err:
            raise ValueError(f"sweep spec: sweep.robot = {fixed['robot']!r}: {err}") from None
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise ValueError(f"sweep spec: sweep.chunk must be a positive integer, got {chunk!r}")
    names = list(axes)
    map_x = mp.get("x", names[0])
    map_y = mp.get("y", names[1] if len(names) > 1 else None)
    for key, v in (("x", map_x), ("y", map_y)):
        if v is not None and v not in axes:
            raise ValueError(f"sweep spec: map.{key} = {v!r} is not an axis")
    map_metric = mp.get("metric", metrics[0])
    if map_metric not in METRICS:
        raise ValueError(f"sweep spec: map.metric {map_metric!r} unknown; known: {list(METRICS)}")
    log_axes = frozenset(n for n, v in axes_raw.items() if isinstance(v, dict) and v.get("scale") == "log")
    spec = SweepSpec(axes, fixed, chunk, metrics, map_x, map_y, map_metric, log_axes)
    # every value of every axis must make a valid SimConfig (the others at their first value); the
    # combinations of axes that only fail together (e.g. T and period) are caught when the plan is made
    for name in names:
        for v in axes[name]:
            try:
                _config({**fixed, **{n: axes[n][0] for n in names}, name: v})
            except (ValueError, TypeError) as err:
                raise ValueError(f"sweep spec: axes.{name} = {v!r}: {err}") from None
    return spec


# --- chunks ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Chunk:
    id: str
    settings: tuple  # one dict of SimConfig settings per run


def _settings(c: SimConfig, names, fixed: dict) -> dict:
    d = {n: getattr(c, n) for n in names if n not in ("mass_model", "robot", "tip")}
    if "mass_model" in names:
        d["mass_model"] = c.params.mass_model
    for n in ("robot", "tip"):  # as the spec gives them (a path and a link name), so a chunk can be rebuilt
        if n in fixed:
            d[n] = fixed[n]
    return d


def plan(spec: SweepSpec) -> list[Chunk]:
    """The chunks of a sweep: runs grouped by structure, ``spec.chunk`` per chunk, content-addressed."""
    names = list(spec.axes)
    keys = list(spec.fixed) + names
    try:
        configs = spec.configs()
    except (ValueError, TypeError) as err:
        raise ValueError(f"sweep spec: {err}") from None
    groups: dict = {}
    for c in configs:
        groups.setdefault(_structure(c), []).append(_settings(c, keys, spec.fixed))
    # the robot's description itself (not only its path) addresses the chunks: an edited URDF is recomputed
    robot = configs[0].robot.digest() if configs and configs[0].robot is not None else None
    chunks = []
    for runs in groups.values():
        for i in range(0, len(runs), spec.chunk):
            part = tuple(runs[i:i + spec.chunk])
            digest = hashlib.sha256(repr((part, _CODE_HASH, robot)).encode()).hexdigest()[:24]
            chunks.append(Chunk(digest, part))
    return chunks


def _row(settings: dict, res: RunMetrics | None, error: str | None) -> dict:
    row = {k: (str(v) if isinstance(v, tuple) else v) for k, v in settings.items()}
    if "robot" in settings:  # which robot, by name and by the hash of its description
        robot = _robot(str(settings["robot"]), settings.get("tip"))
        row.update(robot_name=robot.name, robot_digest=robot.digest())
    if res is None:
        row.update(stable=None, verdict=None, reason=f"error: {error}", **{m: None for m in METRICS})
        return row
    row.update(stable=res.stable, verdict=verdict(res.stable, res.chatter, res.saturation), reason=res.reason,
               rms_paper=res.rms_paper, rms=res.rms, max_error=res.max_error,
               chatter=res.chatter, saturation=res.saturation, bound_max=res.bound_max,
               alpha_max=res.alpha_range[1], t_unstable=res.t_unstable)
    return row


def run_chunk(chunk: Chunk, threads: int = 2, lanes: bool = True) -> list[dict]:
    """Simulate one chunk and return its rows (with the robot's name and description hash when the sweep is on
    a robot): with ``lanes``, LANES runs at a time in lockstep (``simulator.lanes``; results equal to
    ``simulate()``'s to rounding), split over ``threads`` threads; otherwise one compiled call per run."""
    configs = [_config(s) for s in chunk.settings]
    if not lanes:
        results = simulate_batch(configs, threads)
    elif threads <= 1 or len(configs) < 2 * LANES:
        results = simulate_lanes(configs, metrics_only=True)
    else:
        from concurrent.futures import ThreadPoolExecutor

        half = (len(configs) + 1) // 2
        with ThreadPoolExecutor(2) as pool:
            parts = list(pool.map(lambda cs: simulate_lanes(cs, metrics_only=True), (configs[:half], configs[half:])))
        results = parts[0] + parts[1]
    return [_row(s, r, None) for s, r in zip(chunk.settings, results)]


def _write_chunk(folder: Path, chunk: Chunk, rows: list[dict]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pylist(rows), buf)
    atomic_write_bytes(folder / f"{chunk.id}.parquet", buf.getvalue())


def _read_chunk(path: Path, chunk: Chunk) -> list[dict] | None:
    """The chunk's stored rows if the file is readable and matches the plan (one row per run, in
    order, with the run's settings as key columns); None otherwise (then it is recomputed)."""
    import pyarrow.parquet as pq

    try:
        rows = pq.read_table(path).to_pylist()
    except Exception:  # a damaged chunk file counts as missing: it is recomputed
        return None
    if len(rows) != len(chunk.settings):
        return None
    for row, settings in zip(rows, chunk.settings):
        if any(row.get(k) != (str(v) if isinstance(v, tuple) else v) for k, v in settings.items()):
            return None
    return rows


def _failed(rows: list[dict]) -> bool:
    return any(r.get("stable") is None for r in rows)


def run_sweep(spec: SweepSpec, out: Path, scheduler: str | None = None, workers: int | None = None,
              resume: bool = True, progress: bool = True, client=None, keep_failed: bool = False,
              worker_timeout: float = 60.0) -> dict:
    """Run (or resume) a sweep; returns {"rows": [...], "computed": n_chunks_run, "reused": n_chunks_read,
    "retried": failed chunks recomputed on resume, "rejected": chunk files that did not match the plan}."""
    out = Path(out)
    folder = out / "chunks"
    folder.mkdir(parents=True, exist_ok=True)
    chunks = plan(spec)
    done: dict[str, list[dict]] = {}
    retried = rejected = 0
    if resume:
        for ch in chunks:
            path = folder / f"{ch.id}.parquet"
            if not path.exists():
                continue
            rows = _read_chunk(path, ch)
            if rows is None:
                rejected += 1
            elif _failed(rows) and not keep_failed:
                retried += 1
            else:
                done[ch.id] = rows
    todo = [ch for ch in chunks if ch.id not in done]
    bar = _progress(range(len(todo)), len(todo), "sweep chunks") if progress and todo else None
    ticks = iter(bar) if bar is not None else None

    def finished(ch: Chunk, rows: list[dict]) -> None:
        _write_chunk(folder, ch, rows)
        done[ch.id] = rows
        if ticks is not None:
            next(ticks, None)

    if todo:
        if scheduler is not None or client is not None:
            _run_dask(todo, scheduler, client, finished, worker_timeout)
        else:
            _run_local(todo, workers, finished)
    rows = [r for ch in chunks for r in done[ch.id]]
    _write_results(out, rows, spec)
    return {"rows": rows, "computed": len(todo), "reused": len(chunks) - len(todo), "retried": retried,
            "rejected": rejected}


def _failed_rows(ch: Chunk, err: BaseException) -> list[dict]:
    return [_row(s, None, f"{type(err).__name__}: {err}") for s in ch.settings]


def _run_local(todo: list[Chunk], workers: int | None, finished) -> None:
    workers = workers or min(2, os.cpu_count() or 1)
    precompile(_config(ch.settings[0]) for ch in todo)  # each chunk holds one structure
    if workers <= 1:
        for ch in todo:
            try:
                rows = run_chunk(ch)
            except Exception:
                try:
                    rows = run_chunk(ch)  # one retry
                except Exception as err:
                    rows = _failed_rows(ch, err)
            finished(ch, rows)
        return
    # one thread per process when the processes already share out the cores
    tries = {ch.id: 0 for ch in todo}
    left = list(todo)
    while left:
        # a worker that dies (killed, out of memory) breaks the whole pool: start a new one and
        # retry the chunks it lost, each at most twice in all
        with ProcessPoolExecutor(workers) as pool:
            pending = {pool.submit(run_chunk, ch, 1): ch for ch in left}
            left = []
            while pending:
                ready, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in ready:
                    ch = pending.pop(fut)
                    try:
                        finished(ch, fut.result())
                    except Exception as err:
                        tries[ch.id] += 1
                        if tries[ch.id] >= 2:
                            finished(ch, _failed_rows(ch, err))
                        elif isinstance(err, BrokenProcessPool):
                            left.append(ch)
                        else:
                            try:
                                pending[pool.submit(run_chunk, ch, 1)] = ch
                            except BrokenProcessPool:
                                left.append(ch)
                if left and pending:  # the pool is broken: everything still pending is lost too
                    for fut, ch in pending.items():
                        fut.cancel()
                        tries[ch.id] += 1
                        (left.append(ch) if tries[ch.id] < 2 else
                         finished(ch, _failed_rows(ch, BrokenProcessPool("worker died"))))
                    pending = {}


def _connect(scheduler: str, worker_timeout: float):
    """A Dask client, or a one-line error: a malformed address, no scheduler there, no worker."""
    import re

    from dask.distributed import Client

    if not re.fullmatch(r"(tcp|tls|ws|wss|inproc|ucx)://[^\s/:]+(:\d+)?|[^\s/:]+:\d+", scheduler):
        raise ValueError(f"--scheduler {scheduler!r} is not an address like tcp://host:8786")
    try:
        client = Client(scheduler, timeout=min(10.0, worker_timeout))
    except (OSError, TimeoutError) as err:
        raise ValueError(f"--scheduler {scheduler!r}: no scheduler answers there ({type(err).__name__})") from None
    try:
        client.wait_for_workers(1, timeout=worker_timeout)
    except (TimeoutError, OSError):
        client.close()
        raise ValueError(f"--scheduler {scheduler!r}: no worker joined within {worker_timeout:g} s") from None
    return client


def _run_dask(todo: list[Chunk], scheduler: str | None, client, finished, worker_timeout: float = 60.0) -> None:
    from dask.distributed import as_completed

    own = client is None
    client = client or _connect(scheduler, worker_timeout)
    try:
        futures = {client.submit(run_chunk, ch, key=f"tdcsym-chunk-{ch.id}", retries=1, pure=False): ch
                   for ch in todo}
        for fut in as_completed(futures):
            ch = futures[fut]
            try:
                finished(ch, fut.result())
            except Exception as err:  # retried once by Dask already
                finished(ch, _failed_rows(ch, err))
    finally:
        if own:
            client.close()


def _write_results(out: Path, rows: list[dict], spec: SweepSpec) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pylist(rows), buf)
    atomic_write_bytes(out / "results.parquet", buf.getvalue())
    if spec.map_x and spec.map_y:
        heat_map(rows, spec, out / "map.png")


def _axis(spec: SweepSpec, name: str) -> tuple[list, np.ndarray, bool]:
    """(values, plot coordinates, numeric?): numeric axes at their values, others (strings, vectors)
    categorical at 0, 1, 2, … with the values as tick labels."""
    values = list(spec.axes[name])
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    coords = np.asarray(values, dtype=float) if numeric else np.arange(len(values), dtype=float)
    return values, coords, numeric


def heat_map(rows: list[dict], spec: SweepSpec, path: Path) -> None:
    """The chosen metric over (x, y), other axes at their first value; lost (unstable) cells grey,
    chattering and saturated runs marked; the (41) boundary max_k ‖A_k‖₂ = 1 drawn as a contour."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, y, m = spec.map_x, spec.map_y, spec.map_metric

    def key(v):
        return str(v) if isinstance(v, (tuple, list)) else v

    others = {n: vals[0] for n, vals in spec.axes.items() if n not in (x, y)}
    sel = [r for r in rows if all(r[n] == key(v) for n, v in others.items())]
    xs, xc, x_num = _axis(spec, x)
    ys, yc, y_num = _axis(spec, y)
    xi, yi = {key(v): j for j, v in enumerate(xs)}, {key(v): i for i, v in enumerate(ys)}
    Z = np.full((len(ys), len(xs)), np.nan)
    B = np.full_like(Z, np.nan)
    verdicts = np.full(Z.shape, None, dtype=object)
    for r in sel:
        i, j = yi[r[y]], xi[r[x]]
        Z[i, j] = np.nan if r[m] is None else r[m]
        B[i, j] = np.nan if r["bound_max"] is None else r["bound_max"]
        verdicts[i, j] = r.get("verdict")
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    X, Y = np.meshgrid(xc, yc)
    logz = m in ("rms_paper", "rms", "max_error", "chatter") and np.nanmin(Z, initial=np.inf) > 0
    data = np.log10(Z) if logz else Z
    pc = ax.pcolormesh(X, Y, data, shading="nearest", cmap="viridis")
    fig.colorbar(pc, label=f"log10 {UNITS[m]}" if logz else UNITS[m])
    ax.pcolormesh(X, Y, np.where(verdicts == "lost", 1.0, np.nan), shading="nearest", cmap="Greys", vmin=0, vmax=2)
    for v, marker, color in (("chatters", "o", "white"), ("saturated", "x", "red"), ("lost", "s", "0.5")):
        ii, jj = np.nonzero(verdicts == v)
        ax.scatter(xc[jj], yc[ii], marker=marker, s=14, facecolors="none" if marker in "os" else color,
                   edgecolors=color if marker in "os" else None, color=None if marker in "os" else color,
                   linewidths=0.8, label=f"{v} ({len(ii)})")
    if np.isfinite(B).sum() > 3 and np.nanmin(B) < 1 < np.nanmax(B):
        cs = ax.contour(X, Y, B, levels=[1.0], colors="r", linewidths=1.5)
        ax.clabel(cs, fmt={1.0: "(41): max‖A‖₂ = 1"}, fontsize=7)
    for name, vals, numeric, set_scale, set_ticks in ((x, xs, x_num, ax.set_xscale, ax.set_xticks),
                                                      (y, ys, y_num, ax.set_yscale, ax.set_yticks)):
        if numeric and name in spec.log_axes:
            set_scale("log")
        elif not numeric:
            set_ticks(np.arange(len(vals)), [str(v) for v in vals], fontsize=7)
    title = f"{UNITS[m]}" + (f"; {others}" if others else "")
    ax.set(xlabel=LABELS.get(x, x), ylabel=LABELS.get(y, y), title=title)
    ax.legend(loc="upper left", bbox_to_anchor=(1.25, 1.0), fontsize=8, title="verdict", facecolor="0.6",
              framealpha=1.0)  # a grey frame, so that the white markers show
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    from .cli import Parser, UsageError, check_dir, guard

    prog = "python -m tdcsym.sweep"
    ap = Parser(prog=prog, description=__doc__.splitlines()[0])
    ap.add_argument("spec", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--scheduler", help="Dask scheduler address (tcp://host:port); default: a local process pool")
    ap.add_argument("--workers", type=int, default=None, help="local processes (default 2)")
    ap.add_argument("--worker-timeout", type=float, default=60.0, help="seconds to wait for a Dask worker")
    ap.add_argument("--resume", dest="resume", action="store_true", default=True,
                    help="reuse finished chunks (default)")
    ap.add_argument("--no-resume", dest="resume", action="store_false", help="recompute every chunk")
    ap.add_argument("--keep-failed", action="store_true", help="on resume, do not retry chunks that failed")
    a = ap.parse_args(argv)

    def work() -> int:
        if not a.spec.is_file():
            raise UsageError(f"spec file not found: {a.spec}")
        if a.workers is not None and a.workers < 1:
            raise UsageError(f"--workers must be ≥ 1, got {a.workers}")
        if not a.worker_timeout > 0:
            raise UsageError(f"--worker-timeout must be > 0, got {a.worker_timeout}")
        try:
            spec = load_spec(a.spec)
            plan(spec)
        except ValueError as err:
            raise UsageError(str(err)) from None
        check_dir(str(a.out), "--out")
        client = None
        if a.scheduler is not None:
            try:
                client = _connect(a.scheduler, a.worker_timeout)
            except ValueError as err:
                raise UsageError(str(err)) from None
        try:
            res = run_sweep(spec, a.out, None, a.workers, a.resume, client=client, keep_failed=a.keep_failed)
        except KeyboardInterrupt:
            saved = len(list((a.out / "chunks").glob("*.parquet")))
            print(f"{prog}: interrupted; {saved} of {len(plan(spec))} chunks are saved in {a.out / 'chunks'}; "
                  "run the same command again to resume", file=sys.stderr)
            return 130
        finally:
            if client is not None:
                client.close()
        rows = res["rows"]
        n_bad = sum(1 for r in rows if r["stable"] is None)
        counts = {v: sum(1 for r in rows if r.get("verdict") == v) for v in ("tracks", "chatters", "saturated", "lost")}
        print(f"{len(rows)} runs ({res['computed']} chunks computed, {res['reused']} reused, {res['retried']} failed "
              f"chunks retried, {res['rejected']} chunk files not matching the plan recomputed); "
              + ", ".join(f"{n} {v}" for v, n in counts.items()) + f"; {n_bad} failed; "
              f"wrote {a.out / 'results.parquet'}" + (f" and {a.out / 'map.png'}" if spec.map_x and spec.map_y else ""))
        return 0

    return guard(prog, work)


if __name__ == "__main__":
    sys.exit(main())
