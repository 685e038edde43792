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

Runs of one structure (``simulator._structure``) are split into chunks, each run as one compiled
call (``simulate_batch``: the loop mapped over the chunk's runs, 2 threads). A chunk's results are
written to ``DIR/chunks/<id>.parquet`` as soon as it finishes, ``id`` a hash of its runs and of the
code, so re-running an interrupted sweep computes only what is missing (resume is the default,
``--no-resume`` recomputes). A chunk that fails (exception, killed worker) is retried once and then
recorded with its error, never dropped. Without ``--scheduler`` the chunks run in a local process
pool; with it, on a Dask distributed cluster. Either way: ``DIR/results.parquet`` (one row per run)
and ``DIR/map.png`` (the chosen metric over two axes, the (41) boundary max‖A_k‖₂ = 1 on top).
"""

from __future__ import annotations

import argparse
import hashlib
import io
import itertools
import os
import sys
import tomllib
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from .cache import atomic_write_bytes
from .params import ArmParameters
from .simulator import _CODE_HASH, SimConfig, SimResult, _progress, _structure, precompile, simulate_batch

__all__ = ["SweepSpec", "load_spec", "plan", "run_sweep", "main"]

METRICS = ("rms_paper", "rms", "max_error", "chatter", "saturation", "bound_max", "alpha_max", "t_unstable")
_SIM_FIELDS = {f.name for f in fields(SimConfig)} - {"params"}
_ARM_FIELDS = {"mass_model"}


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

    def configs(self) -> list[SimConfig]:
        names = list(self.axes)
        return [_config({**self.fixed, **dict(zip(names, combo))})
                for combo in itertools.product(*(self.axes[n] for n in names))]


def _config(values: dict) -> SimConfig:
    settings = dict(values)
    arm = {k: settings.pop(k) for k in list(settings) if k in _ARM_FIELDS}
    if "kT" in settings and isinstance(settings["kT"], list):
        settings["kT"] = tuple(settings["kT"])
    if "normal" in settings:
        settings["normal"] = tuple(settings["normal"])
    return SimConfig(**settings, params=ArmParameters(**arm))


def _axis_values(name: str, raw) -> tuple:
    if isinstance(raw, list):
        values = tuple(raw)
    elif isinstance(raw, dict):
        unknown = set(raw) - {"start", "stop", "num", "scale"}
        if unknown:
            raise ValueError(f"sweep spec: axes.{name} has unknown keys {sorted(unknown)}")
        try:
            start, stop, num = float(raw["start"]), float(raw["stop"]), int(raw["num"])
        except KeyError as err:
            raise ValueError(f"sweep spec: axes.{name} needs start, stop and num (missing {err})") from None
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
    allowed = _SIM_FIELDS | _ARM_FIELDS
    for name in axes_raw:
        if name not in allowed:
            raise ValueError(f"sweep spec: unknown axis {name!r}; axes can be {sorted(allowed)}")
    axes = {name: _axis_values(name, v) for name, v in axes_raw.items()}
    chunk = sweep.pop("chunk", 50)
    metrics = tuple(sweep.pop("metrics", ("rms_paper", "chatter", "bound_max")))
    bad = [m for m in metrics if m not in METRICS]
    if bad:
        raise ValueError(f"sweep spec: unknown metric(s) {bad}; known: {list(METRICS)}")
    mp = sweep.pop("map", {}) or {}
    fixed = sweep
    for name in fixed:
        if name not in allowed:
            raise ValueError(f"sweep spec: unknown setting sweep.{name}; settings can be {sorted(allowed)}")
        if name in axes:
            raise ValueError(f"sweep spec: {name!r} is both an axis and a fixed setting")
    if not isinstance(chunk, int) or chunk < 1:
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
    spec = SweepSpec(axes, fixed, chunk, metrics, map_x, map_y, map_metric)
    try:  # every value must make a valid SimConfig: check the corners of the grid up front
        for name in names:
            for v in (axes[name][0], axes[name][-1]):
                _config({**fixed, **{n: axes[n][0] for n in names}, name: v})
    except (ValueError, TypeError) as err:
        raise ValueError(f"sweep spec: {err}") from None
    return spec


# --- chunks ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Chunk:
    id: str
    settings: tuple  # one dict of SimConfig settings per run


def _settings(c: SimConfig, names) -> dict:
    d = {n: getattr(c, n) for n in names if n != "mass_model"}
    if "mass_model" in names:
        d["mass_model"] = c.params.mass_model
    return d


def plan(spec: SweepSpec) -> list[Chunk]:
    """The chunks of a sweep: runs grouped by structure, ``spec.chunk`` per chunk, content-addressed."""
    names = list(spec.axes)
    keys = list(spec.fixed) + names
    configs = spec.configs()
    groups: dict = {}
    for c in configs:
        groups.setdefault(_structure(c), []).append(_settings(c, keys))
    chunks = []
    for runs in groups.values():
        for i in range(0, len(runs), spec.chunk):
            part = tuple(runs[i:i + spec.chunk])
            digest = hashlib.sha256(repr((part, _CODE_HASH)).encode()).hexdigest()[:24]
            chunks.append(Chunk(digest, part))
    return chunks


def _row(settings: dict, res: SimResult | None, error: str | None) -> dict:
    row = {k: (str(v) if isinstance(v, tuple) else v) for k, v in settings.items()}
    if res is None:
        row.update(stable=None, reason=f"error: {error}", **{m: None for m in METRICS})
        return row
    row.update(stable=res.stable, reason=res.reason, rms_paper=res.rms_paper, rms=res.rms, max_error=res.max_error,
               chatter=res.chatter, saturation=res.saturation, bound_max=res.bound_max,
               alpha_max=res.alpha_range[1], t_unstable=res.t_unstable)
    return row


def run_chunk(chunk: Chunk, threads: int = 2) -> list[dict]:
    """Simulate one chunk (one compiled batched call on ``threads`` threads) and return its rows."""
    results = simulate_batch([_config(s) for s in chunk.settings], threads)
    return [_row(s, r, None) for s, r in zip(chunk.settings, results)]


def _write_chunk(folder: Path, chunk: Chunk, rows: list[dict]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pylist(rows), buf)
    atomic_write_bytes(folder / f"{chunk.id}.parquet", buf.getvalue())


def _read_chunk(path: Path) -> list[dict] | None:
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path).to_pylist()
    except Exception:  # a damaged chunk file counts as missing: it is recomputed
        return None


def run_sweep(spec: SweepSpec, out: Path, scheduler: str | None = None, workers: int | None = None,
              resume: bool = True, progress: bool = True, client=None) -> dict:
    """Run (or resume) a sweep; returns {"rows": [...], "computed": n_chunks_run, "reused": n_chunks_read}."""
    out = Path(out)
    folder = out / "chunks"
    folder.mkdir(parents=True, exist_ok=True)
    chunks = plan(spec)
    done: dict[str, list[dict]] = {}
    if resume:
        for ch in chunks:
            rows = _read_chunk(folder / f"{ch.id}.parquet") if (folder / f"{ch.id}.parquet").exists() else None
            if rows is not None:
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
            _run_dask(todo, scheduler, client, finished)
        else:
            _run_local(todo, workers, finished)
    rows = [r for ch in chunks for r in done[ch.id]]
    _write_results(out, rows, spec)
    return {"rows": rows, "computed": len(todo), "reused": len(chunks) - len(todo)}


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
    with ProcessPoolExecutor(workers) as pool:
        pending = {pool.submit(run_chunk, ch, 1): ch for ch in todo}
        while pending:
            ready, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in ready:
                ch = pending.pop(fut)
                try:
                    finished(ch, fut.result())
                except Exception as err:
                    tries[ch.id] += 1
                    if tries[ch.id] < 2:
                        pending[pool.submit(run_chunk, ch, 1)] = ch
                    else:
                        finished(ch, _failed_rows(ch, err))


def _run_dask(todo: list[Chunk], scheduler: str | None, client, finished) -> None:
    from dask.distributed import Client, as_completed

    own = client is None
    client = client or Client(scheduler)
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


def heat_map(rows: list[dict], spec: SweepSpec, path: Path) -> None:
    """The chosen metric over (x, y), other axes at their first value; unstable cells hatched grey;
    the (41) boundary max_k ‖A_k‖₂ = 1 drawn as a contour."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, y, m = spec.map_x, spec.map_y, spec.map_metric
    others = {n: vals[0] for n, vals in spec.axes.items() if n not in (x, y)}
    sel = [r for r in rows if all(r[n] == (str(v) if isinstance(v, tuple) else v) for n, v in others.items())]
    xs, ys = list(spec.axes[x]), list(spec.axes[y])
    Z = np.full((len(ys), len(xs)), np.nan)
    B = np.full_like(Z, np.nan)
    for r in sel:
        i, j = ys.index(r[y]), xs.index(r[x])
        Z[i, j] = np.nan if r[m] is None else r[m]
        B[i, j] = np.nan if r["bound_max"] is None else r["bound_max"]
    fig, ax = plt.subplots(figsize=(7, 5))
    X, Y = np.meshgrid(xs, ys)
    logz = m in ("rms_paper", "rms", "max_error", "chatter")
    data = np.log10(Z) if logz else Z
    pc = ax.pcolormesh(X, Y, data, shading="nearest", cmap="viridis")
    fig.colorbar(pc, label=f"log10 {m}" if logz else m)
    ax.pcolormesh(X, Y, np.where(np.isnan(Z), 1.0, np.nan), shading="nearest", cmap="Greys", vmin=0, vmax=2)
    if np.isfinite(B).sum() > 3 and np.nanmin(B) < 1 < np.nanmax(B):
        cs = ax.contour(X, Y, B, levels=[1.0], colors="r", linewidths=1.5)
        ax.clabel(cs, fmt={1.0: "(41): max‖A‖₂ = 1"}, fontsize=7)
    for name in (x, y):
        vals = np.asarray(spec.axes[name], dtype=float)
        if vals.min() > 0 and vals.max() / vals.min() > 20:
            (ax.set_xscale if name == x else ax.set_yscale)("log")
    title = f"{m} over ({x}, {y})" + (f"; {others}" if others else "") + " — grey: unstable"
    ax.set(xlabel=x, ylabel=y, title=title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tdcsym.sweep", description=__doc__.splitlines()[0])
    ap.add_argument("spec", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--scheduler", help="Dask scheduler address (tcp://host:port); default: a local process pool")
    ap.add_argument("--workers", type=int, default=None, help="local processes (default 2)")
    ap.add_argument("--resume", dest="resume", action="store_true", default=True,
                    help="reuse finished chunks (default)")
    ap.add_argument("--no-resume", dest="resume", action="store_false", help="recompute every chunk")
    a = ap.parse_args(argv)
    if not a.spec.exists():
        ap.error(f"spec file not found: {a.spec}")
    try:
        spec = load_spec(a.spec)
    except ValueError as err:
        ap.error(str(err))
    res = run_sweep(spec, a.out, a.scheduler, a.workers, a.resume)
    n_bad = sum(1 for r in res["rows"] if r["stable"] is None)
    print(f"{len(res['rows'])} runs ({res['computed']} chunks computed, {res['reused']} reused); "
          f"{sum(1 for r in res['rows'] if r['stable'])} stable; {n_bad} failed; wrote {a.out / 'results.parquet'}"
          + (f" and {a.out / 'map.png'}" if spec.map_x and spec.map_y else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
