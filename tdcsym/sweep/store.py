"""A sweep's rows and files: one row per run (settings, robot, verdict, metrics), chunk files written atomically
and read back only if they match the plan, and the results table."""

from __future__ import annotations

import io
from pathlib import Path

from ..cache import atomic_write_bytes
from ..simulator.result import RunMetrics
from .plan import Chunk
from .spec import METRICS


def cell(v):
    """A setting as a table cell: vectors (tuples) as lists of numbers, never as strings.

    Args:
        v: the setting's value.
    """
    return [cell(x) for x in v] if isinstance(v, (tuple, list)) else v


def row(settings: dict, res: RunMetrics | None, error: str | None, robot=None, test=None) -> dict:
    """One run's row: its settings, the robot, the verdict and every metric (None where not computed). ``res``
    None: a failed run, ``error`` its message (``reason`` = "error: …"), or with ``test`` (a ``SampledStability``)
    a predicted one (nothing simulated: ``reason`` = "predicted", ``bound_max`` (41) on the desired path)."""
    out = {k: cell(v) for k, v in settings.items()}
    if robot is not None:  # which robot, by name and by the hash of its description
        out.update(robot_name=robot.name, robot_digest=robot.digest())
    out.update(stable=None, verdict=None, reason="predicted" if error is None else f"error: {error}",
               predicted_stable=None, stability_method=None, **{m: None for m in METRICS})
    if res is not None:
        out.update(stable=res.stable, verdict=res.verdict, reason=res.reason, rms_paper=res.rms_paper, rms=res.rms,
                   max_error=res.max_error, chatter=res.chatter, saturation=res.saturation, bound_max=res.bound_max,
                   alpha_max=res.alpha_range[1], t_unstable=res.t_unstable, orientation_rms=res.orientation_rms,
                   torque_rms=res.torque_rms, settle_time=res.settle_time, branch_change=res.branch_change,
                   transient_peak=None if res.transient_peak is None else res.transient_peak[0])
        if res.rejection is not None:
            out.update(rejection_rms=res.rejection.rms, rejection_peak=res.rejection.peak,
                       settling=res.rejection.settling)
    elif test is not None:
        out.update(bound_max=test.bound41_max)
    if test is not None:
        out.update(rho_max=test.rho_max, fraction_unstable=test.fraction_unstable, growth=test.growth,
                   floquet_log=cell(test.floquet_log), turn_growth=cell(test.turn_growth),
                   predicted_stable=test.stable, stability_method=test.method)
    return out


def failed_rows(ch: Chunk, err: BaseException) -> list[dict]:
    """One row per run of chunk ``ch``, each recording ``err`` as its error (the chunk could not run)."""
    return [row(s, None, f"{type(err).__name__}: {err}", ch.robot) for s in ch.settings]


def failed(r: dict) -> bool:
    """A run that could not be computed (its reason is the error).

    Args:
        r: a row.
    """
    return str(r.get("reason") or "").startswith("error:")


def is_failed(rows: list[dict]) -> bool:
    """Whether any row of a chunk records an error (``failed``).

    Args:
        rows: a chunk's rows.
    """
    return any(failed(r) for r in rows)


def _parquet(rows: list[dict]) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pylist(rows), buf)
    return buf.getvalue()


def write_chunk(folder: Path, chunk: Chunk, rows: list[dict]) -> None:
    """Write ``chunk``'s ``rows`` to ``folder/ID.parquet`` atomically (a killed sweep leaves no half file)."""
    atomic_write_bytes(folder / f"{chunk.id}.parquet", _parquet(rows))


def read_chunk(path: Path, chunk: Chunk) -> list[dict] | None:
    """The chunk's stored rows if the file is readable and matches the plan (one row per run, in
    order, with the run's settings as key columns); None otherwise (then it is recomputed).

    Args:
        path: the chunk's file.
        chunk: its plan.
    """
    import pyarrow.parquet as pq

    try:
        rows = pq.read_table(path).to_pylist()
    except Exception:  # a damaged chunk file counts as missing: it is recomputed
        return None
    if len(rows) != len(chunk.settings):
        return None
    for r, settings in zip(rows, chunk.settings):
        if any(r.get(k) != cell(v) for k, v in settings.items()):
            return None
    return rows


def write_results(out: Path, rows: list[dict]) -> Path:
    """Write every row to ``out/results.parquet`` atomically and return its path.

    Args:
        out: the output folder.
        rows: every run's row.
    """
    path = out / "results.parquet"
    atomic_write_bytes(path, _parquet(rows), private=False)  # the user's file: their umask's mode
    return path


def path_done(out: Path, chunk: Chunk) -> bool:
    """Whether ``chunk``'s file is in ``out`` (resumable; its rows are checked when read).

    Args:
        out: the output folder.
        chunk: the chunk.
    """
    return (Path(out) / "chunks" / f"{chunk.id}.parquet").is_file()


def claim_out(out: Path, spec, overwrite: bool) -> None:
    """Record ``spec`` in ``out/spec.json``; refuse (ValueError) a folder that holds another spec's results, or
    with ``overwrite`` remove them (its chunks, results and map) first. The same spec resumes.

    Args:
        out: the output folder.
        spec: the sweep (``SweepSpec``).
        overwrite: replace another spec's results.
    """
    import json

    out = Path(out)
    mine = json.dumps({"axes": spec.axes, "fixed": spec.fixed, "chunk": spec.chunk, "metrics": spec.metrics,
                       "map": [spec.map_x, spec.map_y, spec.map_metric], "predict": spec.predict,
                       "points": spec.points}, sort_keys=True, default=str)
    record = out / "spec.json"
    held = record.read_text() if record.is_file() else None
    stale = [*(out / "chunks").glob("*.parquet"), *(p for p in (out / "results.parquet", out / "map.png")
                                                      if p.exists())]
    if held != mine and stale:
        if not overwrite:
            why = "another spec's results" if held is not None else "results of an unknown spec"
            raise ValueError(f"--out {str(out)!r} holds {why} ({len(stale)} files): pass --overwrite to replace "
                             "them, or choose another --out")
        for p in stale:
            p.unlink()
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(record, mine.encode(), private=False)
