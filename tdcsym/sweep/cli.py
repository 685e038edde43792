"""``python -m tdcsym.sweep SPEC.toml --out DIR``: plan, size check, run (local or Dask), one-line summary or JSON."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..cli import Parser, Terminated, UsageError, check_dir, guard, prog
from ..simulator import VERDICTS
from .execute import check_address, connect, measure, run_sweep
from .plan import estimate, plan, span
from .spec import MAX_HOURS, MAX_PLAN_RUNS, MAX_RUNS, load_spec
from .store import claim_out, failed, path_done


def build_parser() -> Parser:
    """The parser of ``python -m tdcsym.sweep`` (``--help`` and the documentation's CLI reference)."""
    from . import __doc__ as doc

    name = prog("tdcsym.sweep")
    ap = Parser(prog=name, description=doc.splitlines()[0],
                epilog="Exit codes: 0 every run done; 1 some runs failed (count and first error on stderr); 2 a bad "
                       "spec or option; 130 Ctrl-C; 143 SIGTERM. Example spec: sweep_spec.toml, copied with the other "
                       "examples by python -m tdcsym.examples --out DIR (examples/ in the source tree).")
    ap.add_argument("spec", type=Path, help="the sweep's TOML spec ([sweep] settings, [axes])")
    ap.add_argument("--out", type=Path, required=True, help="output folder (created if missing)")
    ap.add_argument("--scheduler", help="Dask scheduler address (tcp://host:port); default: a local process pool")
    ap.add_argument("--workers", type=int, default=None, help="local processes (default: min(2, cores))")
    ap.add_argument("--worker-timeout", type=float, default=60.0, help="seconds to wait for a Dask worker")
    ap.add_argument("--resume", dest="resume", action="store_true", default=True,
                    help="reuse finished chunks")
    ap.add_argument("--no-resume", dest="resume", action="store_false", help="recompute every chunk")
    ap.add_argument("--keep-failed", action="store_true", help="on resume, do not retry chunks that failed")
    ap.add_argument("--dry-run", action="store_true", help="print the plan (size, time, disk) and stop")
    ap.add_argument("--yes", action="store_true",
                    help=f"run a sweep above {MAX_RUNS} runs or {MAX_HOURS:g} estimated hours")
    ap.add_argument("--overwrite", action="store_true",
                    help="replace the results of another spec in --out (refused without it)")
    ap.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    ap.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar on stderr")
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 done, 1 some runs failed, 2 a user error, 130/143 stopped).

    Args:
        argv: the arguments (default ``sys.argv[1:]``).
    """
    ap = build_parser()
    name = ap.prog
    a = ap.parse_args(argv)

    def work() -> int:
        if not a.spec.is_file():
            raise UsageError(f"spec file not found: {a.spec}")
        if a.workers is not None and a.workers < 1:
            raise UsageError(f"--workers must be ≥ 1, got {a.workers}")
        if not a.worker_timeout > 0:
            raise UsageError(f"--worker-timeout must be > 0, got {a.worker_timeout}")
        try:
            if a.scheduler is not None:
                check_address(a.scheduler)
            spec = load_spec(a.spec)
            size = estimate(spec, a.workers or 2)
        except ValueError as err:
            raise UsageError(str(err)) from None
        if a.dry_run:
            print(json.dumps({"plan": size.as_dict()}, indent=1) if a.json else f"plan: {size.line()} (--dry-run "
                  "builds nothing: a run measures its own time first)")
            return 0
        if size.runs > MAX_PLAN_RUNS:
            raise UsageError(f"{size.runs} runs ({' × '.join(f'{n} {len(v)}' for n, v in spec.axes.items())}) are "
                             f"more than the {MAX_PLAN_RUNS} a plan can hold here, even with --yes: split the sweep "
                             "or coarsen an axis")
        if size.too_big and not a.yes:
            raise UsageError(f"{size.runs} runs, estimated {size.seconds / 3600:.2g} h, exceed the limit of "
                             f"{MAX_RUNS} runs or {MAX_HOURS:g} h; pass --yes to run it (or --dry-run to see the plan)")
        try:
            chunks = plan(spec)
        except ValueError as err:
            raise UsageError(str(err)) from None
        check_dir(str(a.out), "--out")
        try:
            claim_out(a.out, spec, a.overwrite)
        except ValueError as err:
            raise UsageError(str(err)) from None
        client = None
        if a.scheduler is not None:
            try:
                client = connect(a.scheduler, a.worker_timeout)
            except ValueError as err:
                raise UsageError(str(err)) from None
        if spec.robot is not None:
            print(f"{name}: robot {spec.robot.chain()}", file=sys.stderr)
        print(f"{name}: plan: {size.line()}", file=sys.stderr)  # every user error is refused before this line
        todo = [ch for ch in chunks if not (a.resume and path_done(a.out, ch))]
        if client is None and todo:  # sized by this machine before the runs (a cluster's ETA: its progress)
            pace = measure(todo)
            if pace is not None:
                print(f"{name}: {pace.line(size)}", file=sys.stderr)
            if pace is not None and pace.projected(size) > 3600 * MAX_HOURS and not a.yes:
                raise UsageError(f"measured here, the sweep would take {span(pace.projected(size))} (over "
                                 f"{MAX_HOURS:g} h): pass --yes to run it")
        try:
            res = run_sweep(spec, a.out, None, a.workers, a.resume, progress=a.progress, client=client,
                            keep_failed=a.keep_failed)
        except KeyboardInterrupt as stop:
            saved = len(list((a.out / "chunks").glob("*.parquet")))
            why = "terminated" if isinstance(stop, Terminated) else "interrupted"
            print(f"{name}: {why}; {saved} of {len(chunks)} chunks are saved in {a.out / 'chunks'}; "
                  "run the same command again to resume", file=sys.stderr)
            return 143 if isinstance(stop, Terminated) else 130
        finally:
            if client is not None:
                client.close()
        return _report(res, size, a.json, name)

    code = guard(name, work)
    if argv is None and code in (130, 143):
        _leave(code)
    return code


def _leave(code: int) -> None:
    """End a stopped command-line sweep now (its chunks are saved): a worker terminated while sending its result can
    leave the process pool's manager thread waiting for the rest for ever, and the interpreter joins that thread at
    exit. Our exit handlers run; that join does not (``concurrent.futures`` registers it with ``threading``)."""
    import atexit
    import os

    sys.stdout.flush()
    sys.stderr.flush()
    atexit._run_exitfuncs()
    os._exit(code)


def _report(res: dict, size, as_json: bool, name: str) -> int:
    rows = res["rows"]
    bad = [r for r in rows if failed(r)]
    counts = {v: sum(1 for r in rows if r.get("verdict") == v) for v in VERDICTS}
    first_error = bad[0]["reason"].removeprefix("error: ") if bad else None
    predicted = {"stable": sum(r.get("predicted_stable") is True for r in rows),
                 "unstable": sum(r.get("predicted_stable") is False for r in rows)}
    tested = f"; sampled-data test: {predicted['stable']} stable, {predicted['unstable']} unstable" if any(
        r.get("predicted_stable") is not None for r in rows) else ""
    if as_json:
        print(json.dumps({"runs": len(rows), "verdicts": counts, "predicted": predicted, "failed": len(bad),
                          "first_error": first_error,
                          "chunks": {k: res[k] for k in ("computed", "reused", "retried", "rejected")},
                          "results": str(res["results"]), "map": None if res["map"] is None else str(res["map"]),
                          "plan": size.as_dict()}, indent=1))
    else:
        print(f"{len(rows)} runs ({res['computed']} chunks computed, {res['reused']} reused, {res['retried']} failed "
              f"chunks retried, {res['rejected']} chunk files not matching the plan recomputed); "
              + (", ".join(f"{n} {v}" for v, n in counts.items()) if any(r.get("verdict") for r in rows)
                 else "nothing simulated (predict)")
              + f"{tested}; {len(bad)} failed; wrote {res['results']}"
              + (f" and {res['map']}" if res["map"] is not None else ""))
    if bad:
        print(f"{name}: {len(bad)} of {len(rows)} runs failed; first error: {first_error}", file=sys.stderr)
        return 1
    return 0
