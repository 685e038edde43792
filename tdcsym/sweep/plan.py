"""A sweep's plan: its runs grouped by compiled structure into content-addressed chunks, and an estimate of its
size (runs, chunks, time, disk) made before anything is built."""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

from ..build import CODE_HASH
from ..robot import Robot
from ..simulator.structure import structure_of
from .spec import MAX_HOURS, MAX_RUNS, SweepSpec, config, sampled

# Measured on the 2-core development machine (benchmarks/sweep.py, the 480-run example spec): the lanes spend
# about 1e-7 core-seconds per RK4 plant step of the paper's arm, growing ~n² for n joints; a run's rows take
# about 150 bytes of Parquet (results and chunk files together). An estimate, printed as one.
SECONDS_PER_STEP = 1.0e-7
PREDICT_SECONDS = 3e-3  # the sampled-data test of one run of the paper's arm (50 points, the path's flow shared)
BYTES_PER_RUN = 150


@dataclass(frozen=True)
class Chunk:
    """One task: ``settings`` (one dict of SimConfig settings per run, as the spec gives them), ``id`` (a hash of
    them, of the code, of the robot's description and of what is computed) and the parsed ``robot`` they run on,
    if any; ``predict``, ``points`` and ``floquet`` as the spec's."""

    id: str
    settings: tuple
    robot: Robot | None = None
    predict: bool = False  # the sampled-data test only, no simulation
    points: int = 0  # points of the sampled-data test (0: no test)
    floquet: bool = True  # the test's periodic part, for a periodic path


def _settings(c, names, fixed: dict, raw: dict) -> dict:
    """One run's settings as stored: the configuration's own values (normalised), the spec's for the settings
    that are not SimConfig fields (``raw``: the spec's values of this run)."""
    d = {n: getattr(c, n) if hasattr(c, n) else raw[n] for n in names if n not in ("mass_model", "robot", "tip")}
    if "mass_model" in names:
        d["mass_model"] = c.params.mass_model
    for n in ("robot", "tip"):  # as the spec gives them (a path and a link name)
        if n in fixed:
            d[n] = fixed[n]
    return d


def plan(spec: SweepSpec) -> list[Chunk]:
    """The chunks of a sweep: runs grouped by structure, ``spec.chunk`` per chunk, content-addressed."""
    names = list(spec.axes)
    keys = list(spec.fixed) + names
    robot = spec.robot
    raws = spec.settings()
    try:
        configs = [config(raw, robot) for raw in raws]
    except (ValueError, TypeError) as err:
        raise ValueError(f"sweep spec: {err}") from None
    groups: dict = {}
    for c, raw in zip(configs, raws):
        groups.setdefault(structure_of(c), []).append(_settings(c, keys, spec.fixed, raw))
    # the robot's description itself (not only its path) addresses the chunks: an edited URDF is recomputed
    digest_robot = robot.digest() if robot is not None else None
    chunks = []
    for runs in groups.values():
        for i in range(0, len(runs), spec.chunk):
            part = tuple(runs[i:i + spec.chunk])
            what = (spec.predict, spec.points, spec.floquet) if spec.stability else ()
            digest = hashlib.sha256(repr((part, CODE_HASH, digest_robot, *what)).encode()).hexdigest()[:24]
            chunks.append(Chunk(digest, part, robot, spec.predict, spec.points if spec.stability else 0,
                                spec.floquet))
    return chunks


def span(t: float) -> str:
    """A duration as people read it (s, min or h).

    Args:
        t: seconds.
    """
    if t < 120:
        return f"{t:.2g} s" if t < 10 else f"{t:.0f} s"
    return f"{t / 60:.0f} min" if t < 7200 else f"{t / 3600:.1f} h"


@dataclass(frozen=True)
class Estimate:
    """A sweep's size before it runs: ``runs``, at least ``chunks`` chunks, ``plant_steps`` RK4 steps in all,
    ``seconds`` of wall time on ``workers`` local processes (an estimate from ``SECONDS_PER_STEP``) and
    ``disk_bytes``; ``too_big`` when it exceeds ``MAX_RUNS`` runs or ``MAX_HOURS`` hours."""

    runs: int
    chunks: int
    plant_steps: float
    seconds: float
    disk_bytes: int
    workers: int

    @property
    def too_big(self) -> bool:
        return self.runs > MAX_RUNS or self.seconds > 3600 * MAX_HOURS

    def line(self) -> str:
        """The plan in one line (runs, chunks, estimated time and disk), as the sweep prints it first."""
        return (f"{self.runs} runs in ≥ {self.chunks} chunks, {self.plant_steps:.2g} plant steps; estimated "
                f"{span(self.seconds)} on {self.workers} process{'es' if self.workers > 1 else ''} "
                f"({span(self.seconds * self.workers)} on one core; a model's figure, without the compile) and "
                f"{self.disk_bytes / 1e6:.2g} MB on disk")

    def as_dict(self) -> dict:
        """The estimate as JSON-ready numbers (``--dry-run --json``)."""
        return {"runs": self.runs, "chunks_at_least": self.chunks, "plant_steps": self.plant_steps,
                "estimated_seconds": self.seconds, "workers": self.workers, "disk_bytes": self.disk_bytes}


def estimate(spec: SweepSpec, workers: int = 2) -> Estimate:
    """The size of ``spec`` without building its runs: the plant steps per run at the axes' first values, scaled
    by each axis's mean over its values (exact where the axes act as factors, as T, period and plant_dt do; a long
    axis's mean over ``spec.sampled`` of its values). The time is a model's (``SECONDS_PER_STEP``); the sweep
    measures its own (``execute.measure``) before it runs.

    Args:
        spec: the sweep.
        workers: processes the time is divided among.
    """
    names = list(spec.axes)
    first = {n: spec.axes[n][0] for n in names}
    robot = spec.robot

    def steps(values: dict) -> float:
        c = config({**spec.fixed, **values}, robot)
        return c.samples * c.substeps

    base = steps(first)
    per_run = base
    for n in names:
        values = spec.axes[n]
        if len(values) > 1:
            some = sampled(values)
            per_run *= sum(steps({**first, n: v}) for v in some) / len(some) / base
    runs = spec.runs
    joints = 3 if robot is None else robot.n
    if spec.predict:  # the test: ~3 ms per run of the paper's arm (benchmarks/stability.py), no simulation
        per_run = 0.0
    seconds = (per_run * SECONDS_PER_STEP + PREDICT_SECONDS * spec.stability) * runs * (joints / 3) ** 2 / workers
    return Estimate(runs, math.ceil(runs / spec.chunk), per_run * runs, seconds, runs * BYTES_PER_RUN, workers)
