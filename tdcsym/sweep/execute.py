"""Running a sweep's chunks: in SIMD lanes within a chunk, over a local process pool or a Dask cluster; results
saved chunk by chunk; failures retried once, then recorded; an interruption stops every worker at once."""

from __future__ import annotations

import os
import signal
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace
from pathlib import Path

from .. import stability
from ..simulator import precompile, simulate_batch
from ..simulator.inputs import check_reachable
from ..simulator.lanes import LANES, lane_runner, simulate_lanes
from ..simulator.run import _progress
from ..simulator.structure import structure_of
from ..stability import sampled_stability
from .plan import Chunk, plan, span
from .plot import heat_map
from .spec import SweepSpec, config
from .store import failed_rows, is_failed, read_chunk, row, write_chunk, write_results


def run_chunk(chunk: Chunk, threads: int = 2, lanes: bool = True) -> list[dict]:
    """Simulate one chunk and return its rows (with the robot's name and description hash when the sweep is on
    a robot; with the sampled-data test when the chunk asks for it, or the test alone for ``predict``): with
    ``lanes``, LANES runs at a time in lockstep (``simulator.lanes``; results equal to ``simulate()``'s to
    rounding), split over ``threads`` threads; otherwise one compiled call per run."""
    configs = [config(s, chunk.robot) for s in chunk.settings]
    tests = ([sampled_stability(c, chunk.points, floquet=None if chunk.floquet else False) for c in configs]
             if chunk.points else [None] * len(configs))
    if chunk.predict:
        return [row(s, None, None, chunk.robot, t) for s, t in zip(chunk.settings, tests)]
    if not lanes or any(c.physics == "mujoco" for c in configs):  # the lanes step tdcsym's plant only
        results = simulate_batch(configs, threads)
    elif threads <= 1 or len(configs) < 2 * LANES:
        results = simulate_lanes(configs, metrics_only=True)
    else:
        from concurrent.futures import ThreadPoolExecutor

        half = (len(configs) + 1) // 2
        with ThreadPoolExecutor(2) as pool:
            parts = list(pool.map(lambda cs: simulate_lanes(cs, metrics_only=True), (configs[:half], configs[half:])))
        results = parts[0] + parts[1]
    return [row(s, r, None, chunk.robot, t) for s, r, t in zip(chunk.settings, results, tests)]


@dataclass(frozen=True)
class Pace:
    """A sweep's time as measured here before it runs (``measure``): ``compile_seconds`` to build (or load) its
    compiled objects, ``seconds`` for ``runs`` runs of its first chunk (``steps`` plant steps) on one core."""

    compile_seconds: float
    seconds: float
    runs: int
    steps: float

    def projected(self, size) -> float:
        """The whole sweep's wall time on ``size.workers`` processes: the measured seconds per plant step (per run
        for ``predict``) times the estimate's plant steps (runs), plus the compile.

        Args:
            size: the plan's ``Estimate``.
        """
        per = self.seconds / self.steps if self.steps else self.seconds / self.runs
        work = size.plant_steps if self.steps else size.runs
        return self.compile_seconds + per * work / size.workers

    def line(self, size) -> str:
        """The measured figures and the projection, as the sweep prints them.

        Args:
            size: the plan's ``Estimate`` (its plant steps and workers).
        """
        return (f"measured: compile {self.compile_seconds:.1f} s, {1e3 * self.seconds / self.runs:.3g} ms per run "
                f"({self.runs} runs of the first chunk on one core); projected {span(self.projected(size))} on "
                f"{size.workers} process{'es' if size.workers > 1 else ''} (the progress line's ETA follows the "
                "chunks as they finish)")


def measure(chunks: list[Chunk], runs: int = 2 * LANES, tries: int = 3) -> Pace | None:
    """Build what the sweep's structures need (timed: a cold cache compiles), then run the first ``runs`` runs of
    its first chunk (timed), so that the sweep is sized by this machine, not by a model; None where the first
    ``tries`` chunks fail (their runs fail again in the sweep, and are recorded there).

    Args:
        chunks: the plan.
        runs: how many runs to time.
        tries: chunks to try.
    """
    t0 = time.perf_counter()
    _prepare(chunks)
    t1 = time.perf_counter()
    for chunk in chunks[:tries]:
        probe = replace(chunk, settings=chunk.settings[:runs])
        start = time.perf_counter()
        try:
            run_chunk(probe, threads=1)
        except Exception:  # e.g. a path out of reach: the sweep records it; time another chunk
            continue
        steps = 0.0 if probe.predict else sum(
            c.samples * c.substeps for c in (config(s, probe.robot) for s in probe.settings))
        return Pace(t1 - t0, time.perf_counter() - start, len(probe.settings), steps)
    return None


def _prepare(todo: list[Chunk]) -> None:
    """Compile (or load) every structure's loop, lanes and test once, here (not once per worker process)."""
    firsts = [config(ch.settings[0], ch.robot) for ch in todo]  # each chunk holds one structure
    for c in {(c.plant, c.task): c for c in firsts}.values():
        try:
            check_reachable(c)  # builds the path check's kinematics
        except ValueError:  # a path out of reach: its runs fail and are recorded as such in the sweep
            pass
    if not all(ch.predict for ch in todo):
        precompile(firsts)
        for structure in {structure_of(c) for c in firsts}:
            lane_runner(structure)
    if any(ch.points for ch in todo):
        stability.precompile(firsts)


def run_sweep(spec: SweepSpec, out: Path, scheduler: str | None = None, workers: int | None = None,
              resume: bool = True, progress: bool = True, client=None, keep_failed: bool = False,
              worker_timeout: float = 60.0) -> dict:
    """Run (or resume) a sweep; returns {"rows": [...], "computed": n_chunks_run, "reused": n_chunks_read,
    "retried": failed chunks recomputed on resume, "rejected": chunk files that did not match the plan,
    "results": the results file, "map": the heat map or None}.

    Args:
        spec: the sweep (``load_spec``).
        out: the output folder (chunks, results, map).
        scheduler: a Dask scheduler's address (tcp://host:port); None: a local process pool.
        workers: local processes (default min(2, cores)).
        resume: reuse finished chunks.
        progress: a progress bar on stderr.
        client: an existing Dask client instead of ``scheduler``.
        keep_failed: on resume, do not retry chunks that failed.
        worker_timeout: seconds to wait for a Dask worker.
    """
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
            rows = read_chunk(path, ch)
            if rows is None:
                rejected += 1
            elif is_failed(rows) and not keep_failed:
                retried += 1
            else:
                done[ch.id] = rows
    todo = [ch for ch in chunks if ch.id not in done]
    bar = _progress(range(len(todo)), len(todo), "sweep chunks") if progress and todo else None
    ticks = iter(bar) if bar is not None else None

    def finished(ch: Chunk, rows: list[dict]) -> None:
        write_chunk(folder, ch, rows)
        done[ch.id] = rows
        if ticks is not None:
            next(ticks, None)

    if todo:
        if scheduler is not None or client is not None:
            _run_dask(todo, scheduler, client, finished, worker_timeout)
        else:
            _run_local(todo, workers, finished)
    rows = [r for ch in chunks for r in done[ch.id]]
    results = write_results(out, rows)
    picture = None
    if spec.map_x and spec.map_y:
        picture = out / "map.png"
        heat_map(rows, spec, picture)
    return {"rows": rows, "computed": len(todo), "reused": len(chunks) - len(todo), "retried": retried,
            "rejected": rejected, "results": results, "map": picture}


def _worker_start(parent: int) -> None:
    """In each local worker: Ctrl-C is the parent's to handle (a terminal sends it to the whole group), and the
    worker dies with the parent, however the parent ends (Linux: PR_SET_PDEATHSIG). SIGTERM ends a worker at
    once: a forked worker inherits the parent's handler, which raises ``Terminated`` wherever the worker is — in
    the pool's queue read it printed a traceback when the stopping parent terminated its workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux: the parent's own cleanup has to do
        pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)


class _Deferred:
    """SIGINT and SIGTERM, while the block runs, only noted (in the main thread; elsewhere nothing changes); then
    ``raise_if_any`` raises them as KeyboardInterrupt / ``Terminated`` at a point the caller chose. An exception
    raised by a signal inside the process pool's own machinery (its locks, its queues) can leave its threads
    waiting for ever at exit."""

    def __enter__(self):
        import threading

        self.seen: list[int] = []
        self.saved = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.saved[sig] = signal.signal(sig, lambda signum, frame: self.seen.append(signum))
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self.saved.items():
            signal.signal(sig, handler)

    def raise_if_any(self) -> None:
        from ..cli import Terminated

        if signal.SIGTERM in self.seen:
            raise Terminated()
        if self.seen:
            raise KeyboardInterrupt()


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now: queued chunks cancelled, running workers terminated (their chunks are lost, not saved)."""
    processes = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        p.terminate()
    for p in processes:
        p.join(timeout=5)
        if p.is_alive():  # e.g. a worker forked with the parent's handler, before its initializer ran
            p.kill()
            p.join(timeout=5)


def _run_local(todo: list[Chunk], workers: int | None, finished) -> None:
    workers = workers or min(2, os.cpu_count() or 1)
    _prepare(todo)
    if workers <= 1:
        for ch in todo:
            try:
                rows = run_chunk(ch)
            except Exception:
                try:
                    rows = run_chunk(ch)  # one retry
                except Exception as err:
                    rows = failed_rows(ch, err)
            finished(ch, rows)
        return
    # one thread per process when the processes already share out the cores
    tries = {ch.id: 0 for ch in todo}
    left = list(todo)
    while left:
        # a worker that dies (killed, out of memory) breaks the whole pool: start a new one and
        # retry the chunks it lost, each at most twice in all
        pool = ProcessPoolExecutor(workers, initializer=_worker_start, initargs=(os.getpid(),))
        try:
            pending = {pool.submit(run_chunk, ch, 1): ch for ch in left}
            left = []
            while pending:
                with _Deferred() as signals:  # Ctrl-C / SIGTERM wait here, not inside the pool's own locks
                    ready, _ = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                signals.raise_if_any()
                for fut in ready:
                    ch = pending.pop(fut)
                    try:
                        finished(ch, fut.result())
                    except Exception as err:
                        tries[ch.id] += 1
                        if tries[ch.id] >= 2:
                            finished(ch, failed_rows(ch, err))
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
                         finished(ch, failed_rows(ch, BrokenProcessPool("worker died"))))
                    pending = {}
        except BaseException:  # Ctrl-C, SIGTERM: no worker outlives the sweep
            _stop(pool)
            raise
        pool.shutdown(wait=True)


def check_address(scheduler: str) -> None:
    """A ValueError unless ``scheduler`` looks like a Dask address (tcp://host:8786, host:8786, …)."""
    import re

    if not re.fullmatch(r"(tcp|tls|ws|wss|inproc|ucx)://[^\s/:]+(:\d+)?|[^\s/:]+:\d+", scheduler):
        raise ValueError(f"--scheduler {scheduler!r} is not an address like tcp://host:8786")


def connect(scheduler: str, worker_timeout: float):
    """A Dask client, or a one-line ValueError: a malformed address, no scheduler there, no worker.

    Args:
        scheduler: the address.
        worker_timeout: seconds to wait for a worker.
    """
    from dask.distributed import Client

    check_address(scheduler)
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
    client = client or connect(scheduler, worker_timeout)
    futures = {}
    try:
        futures = {client.submit(run_chunk, ch, key=f"tdcsym-chunk-{ch.id}", retries=1, pure=False): ch
                   for ch in todo}
        for fut in as_completed(futures):
            ch = futures[fut]
            try:
                finished(ch, fut.result())
            except Exception as err:  # retried once by Dask already
                finished(ch, failed_rows(ch, err))
    except BaseException:  # Ctrl-C, SIGTERM: the cluster stops working on this sweep
        client.cancel(list(futures), force=True)
        raise
    finally:
        if own:
            client.close()
