"""``python -m tdcsym.paper_checks`` (from any folder; ``python -m paper_checks`` in the repository): writes
REPORT.md, results.csv and figures to ``--out`` (default ``./paper_checks_output``); ``--update-report``
regenerates the committed ``paper_checks/report/``.

Exit status is non-zero only if something could not run; a mismatch with the paper is a result.
``--reduced`` runs a few cells on a coarse grid (what the test suite runs).

Modules, in the order data flows: ``assumptions`` (the open items and their candidates) → ``checks`` (the cells run,
the sweeps, the decisions) → ``analysis`` (rows, the paper's consistency, the claims, the readings of k_T) →
``figures`` and ``markdown`` (REPORT.md's text) → ``report`` (this command: runs them and writes the files).
"""

from __future__ import annotations

import csv
import json
import sys
import time
from dataclasses import asdict
from pathlib import Path

from . import figures
from .analysis import cell_rows, compare_readings
from .assumptions import (
    CANDIDATES,
    with_choice,
)
from .checks import (
    PAPER,
    TABLES,
    bound_intervals,
    cells,
    decide,
    run_cells,
    sensitivity,
    sweep,
    table7_from_sweep,
    test_intervals,
)
from .markdown import markdown

OUT = Path(__file__).parent / "report"  # the committed report: written only with --update-report
DEFAULT_OUT = "paper_checks_output"


def write_csv(path: Path, rows: list[dict]) -> None:
    """Write the cell ``rows`` to ``path`` as CSV."""
    keys = sorted({k for r in rows for k in r})
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r[k]) for k in keys})


def run(reduced: bool = False, out: Path = OUT) -> Path:
    """The whole reproduction: decide the reading, run every cell and sweep, write REPORT.md, results.csv and the
    figures into ``out``; ``reduced`` a few cells on a coarse grid. Returns the report's path.
    """
    t0 = time.perf_counter()

    def stage(k: int, what: str) -> None:  # progress on stderr: the run takes minutes
        print(f"paper_checks: [{k}/7] {what} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)

    out.mkdir(parents=True, exist_ok=True)
    stage(1, "deciding the assumptions on evidence")
    d = decide(reduced)
    a = d.chosen
    cs = cells(TABLES, reduced)
    stage(2, f"the {len(cs)} table cells")
    res = run_cells(cs, a, desc="all cells")
    stage(3, "the sensitivity to each alternative")
    spread = sensitivity(cs, a, reduced)
    rows = cell_rows(cs, res, a, spread)
    stage(4, "the α* sweeps of Table 7")
    sw = sweep(a, reduced)
    t7 = table7_from_sweep(sw, a)
    intervals = bound_intervals(sw)
    tested = test_intervals(sw)
    # the mass model decides λ_min(D*), hence the (41) upper limit: Table 7 under the other one too
    other = with_choice(a, "mass_model", next(m for m in CANDIDATES["mass_model"] if m != a.mass_model))
    sw_other = sweep(other, reduced)
    t7_other, intervals_other = table7_from_sweep(sw_other, other), bound_intervals(sw_other)
    stage(5, "the readings of k_T")
    readings = compare_readings(a, d, rows, sw, reduced)
    stage(6, "the figures")
    figs = make_figures(a, d, sw, intervals, rows, out, reduced)
    stage(7, "the report")
    sweep_rows = [dict(table=f"sweep_{case}", key=f"{al:g}", controller="tdc", T=s["T"], alpha=float(al), kT=s["kT"],
                       paper=None, ours=a.value(r), stable=r.stable, reason=r.reason, chatter=r.chatter,
                       max_error=r.max_error, rms=r.rms, bound_max=r.bound_max)
                  for case, s in sw.items() for al, r in zip(s["alpha"], s["results"])]
    write_csv(out / "results.csv", rows + sweep_rows)
    (out / "chosen.json").write_text(json.dumps(asdict(a), indent=1) + "\n")
    extra = dict(other=other, t7_other=t7_other, intervals_other=intervals_other, readings=readings, tested=tested)
    (out / "REPORT.md").write_text(markdown(a, d, rows, t7, intervals, figs, reduced, extra))
    print(f"paper_checks: {time.perf_counter() - t0:.0f} s", file=sys.stderr)  # not in the report: it is deterministic
    return out / "REPORT.md"


def make_figures(a, d, sw, intervals, rows, out: Path, reduced: bool) -> dict:
    """Every figure of the report into ``out`` (reading ``a``, decision ``d``, sweep ``sw``, its ``intervals``, the
    cell ``rows``; ``reduced`` the coarse run); returns their paths by name.
    """
    figs = {}
    f = PAPER["figures"]
    figures.assumptions_moves(d, PAPER, out / "assumptions.png")
    figs["assumptions"] = "assumptions.png"
    for T in (0.001, 0.01):
        name = f"bound_T{T:g}.png"
        figures.bound_vs_sim(sw, intervals, T, out / name)
        figs[name] = name
    figures.ours_vs_paper(rows, out / "cells.png")
    figs["cells"] = "cells.png"
    if reduced:
        return figs
    from tdcsym import simulate_many

    fig5 = simulate_many([a.config("pd", a.pd_T, 1.0, float(k)) for k in f["fig5"]["kT"]], desc="fig5")
    figures.tracking(fig5, "kT", f"Fig. 5 (ours): {f['fig5']['caption']}, T = {a.pd_T:g} s", out / "fig5.png")
    for n in ("fig6", "fig8", "fig9"):
        rs = simulate_many([a.config("tdc", f[n]["T"], al, f[n]["kT"]) for al in f[n]["alpha"]], desc=n)
        figures.tracking(rs, "alpha", f"{n.replace('fig', 'Fig. ')} (ours): {f[n]['caption']}", out / f"{n}.png")
    for n in ("fig7", "fig10"):
        rs = simulate_many([a.config("tdc", f[n]["T"], al, f[n]["kT"]) for al in f[n]["alpha"]], desc=n)
        figures.torques(rs, f"{n.replace('fig', 'Fig. ')} (ours): {f[n]['caption']}", out / f"{n}.png")
    r11 = simulate_many([a.config("tdc", f["fig11"]["T"], 1.1, 1.0)], desc="fig11")[0]
    figures.axis_errors(r11, f"Fig. 11 (ours): {f['fig11']['caption']}", out / "fig11.png")
    figs.update({n: f"{n}.png" for n in ("fig5", "fig6", "fig7", "fig8", "fig9", "fig10", "fig11")})
    return figs


def build_parser():
    """The parser of ``python -m tdcsym.paper_checks`` (``--help`` and the documentation's CLI reference)."""
    from tdcsym.cli import command

    ap = command("tdcsym.paper_checks",
                 "Reproduce the paper's Tables 2-9 and Figs. 5-11 side by side with its printed values, "
                 "under one assumption set decided on evidence; writes REPORT.md, results.csv and the "
                 "figures (about 2 minutes on 2 cores).",
                 "Exit codes: 0 written (a distance to the paper is reported, not an error); 1 a part could "
                 "not run; 2 a bad option or value (one line on stderr, before the work); 130 interrupted.")
    ap.add_argument("--reduced", action="store_true", help="a few cells on a coarse grid (fast)")
    ap.add_argument("--out", type=Path, default=None,
                    help=f"output folder (default: ./{DEFAULT_OUT}, never the source tree)")
    ap.add_argument("--update-report", action="store_true",
                    help=f"regenerate the committed report in {OUT} (deliberately)")
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run ``python -m tdcsym.paper_checks`` with ``argv``; returns the exit code (0 written, 1 could not run, 2 a bad
    option or value)."""
    from tdcsym.cli import UsageError, check_dir, guard

    ap = build_parser()
    prog = ap.prog
    args = ap.parse_args(argv)

    def work() -> int:
        if args.update_report and args.out is not None:
            raise UsageError("give either --out or --update-report, not both")
        out = OUT if args.update_report else check_dir(str(args.out or DEFAULT_OUT), "--out")
        try:
            path = run(args.reduced, out)
        except Exception as err:  # something could not run: that, not a mismatch, is a failure
            print(f"{prog}: error: could not run: {type(err).__name__}: {err}", file=sys.stderr)
            return 1
        print(f"wrote {path}")
        return 0

    return guard(prog, work)
