"""``python -m tdcsym.paper_checks`` (from any folder; ``python -m paper_checks`` in the repository): writes
REPORT.md, results.csv and figures to ``--out`` (default ``./paper_checks_output``); ``--update-report``
regenerates the committed ``paper_checks/report/``.

Exit status is non-zero only if something could not run; a mismatch with the paper is a result.
``--reduced`` runs a few cells on a coarse grid (what the test suite runs).
"""

from __future__ import annotations

import csv
import json
import math
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from tdcsym import SimResult
from tdcsym.simulator.config import TRACK_FRACTION

from . import figures
from .assumptions import (
    CANDIDATES,
    CHATTER_THRESHOLD,
    KT_TABLES,
    WHY,
    Assumptions,
    follows,
    with_choice,
)
from .checks import (
    PAPER,
    TABLES,
    Cell,
    alpha_grid,
    bound_intervals,
    cells,
    decide,
    run_cells,
    sensitivity,
    sweep,
    table7_from_sweep,
    test_intervals,
)

OUT = Path(__file__).parent / "report"  # the committed report: written only with --update-report
DEFAULT_OUT = "paper_checks_output"


def fmt(v) -> str:
    """A table cell's text: ``"Unstable"`` for None, 4 decimals for a float ``v``."""
    if v is None:
        return "Unstable"
    return f"{v:.4f}" if isinstance(v, float) else str(v)


def cell_rows(cs: list[Cell], res: list[SimResult], a: Assumptions, spread: dict | None) -> list[dict]:
    """One report row per cell of ``cs`` with its run in ``res``: the paper's value, ours under the reading ``a``,
    their ratio, the range over the single-item alternatives ``spread`` (or None), the verdict's facts.
    """
    rows = []
    for c, r in zip(cs, res):
        ours = a.value(r)
        alts = [v for *_, v in (spread or {}).get((c.table, c.key), [])]
        nums = [v for v in alts + [ours] if v is not None]
        rows.append(dict(table=c.table, key=c.key, controller=c.controller, T=r.config.T, alpha=c.alpha, kT=c.kT,
                         paper=c.paper, ours=ours, ratio=(ours / c.paper) if ours and c.paper else None,
                         low=min(nums) if nums else None, high=max(nums) if nums else None,
                         n_unstable_alt=sum(v is None for v in alts), stable=r.stable, reason=r.reason,
                         follows=follows(r),
                         chatter=r.chatter, max_error=r.max_error, rms=r.rms, bound_max=r.bound_max))
    return rows


def consistency(t7_ours: dict) -> list[tuple[str, str, str]]:
    """The paper against itself: (check, what the paper prints, verdict).

    Args:
        t7_ours: our Table 7 (``table7_from_sweep``).
    """
    v = {t: PAPER[t]["values"] for t in TABLES}
    t7 = PAPER["table7"]
    out = [
        ("Table 3 α* = 1.0 vs Table 8 k_T = 1 (same run)", f"{v['table3']['1.0']} vs {v['table8']['1']}",
         "consistent" if v["table3"]["1.0"] == v["table8"]["1"] else "inconsistent"),
        ("Table 5 α* = 1.0 vs Table 9 k_T = 1 (same run)", f"{v['table5']['1.0']} vs {v['table9']['1']}",
         "consistent" if v["table5"]["1.0"] == v["table9"]["1"] else "inconsistent"),
    ]
    for case, table in (("case1", "table3"), ("case2", "table4"), ("case3", "table5"), ("case4", "table6")):
        row = t7[case]
        printed = v[table].get(f"{row['best_alpha']:.1f}", v[table].get(f"{row['best_alpha']}"))
        best_in_region = min((float(x) for k, x in v[table].items() if x != "Unstable"
                              and row["region"][0] <= float(k) <= row["region"][1]))
        verdict = "consistent" if printed == row["rms"] and row["rms"] == best_in_region else "inconsistent"
        out.append((f"Table 7 {case} best α* = {row['best_alpha']} (RMS {row['rms']}) vs {table}",
                    f"{table} at α* = {row['best_alpha']}: {printed}; smallest value inside the stated region "
                    f"{row['region_text']}: {best_in_region}", verdict))
    out.append(("Case 2 text 'the best performance is realized when α* = 0.5' vs Table 7 'best α* = 1.0'",
                f"Table 4: {v['table4']['0.5']} at 0.5, {v['table4']['1.0']} at 1.0", "inconsistent"))
    out.append(("Section V.C.4 heading 'Case 4: T = 0.001s and k_T = 10' vs Table 6 / Table 7",
                "Table 6 and Table 7 case 4: T = 0.01 s", "inconsistent (typo in the heading)"))
    for (ta, ka), (tb, kb) in ((("table6", "0.1"), ("table9", "1")), (("table4", "0.1"), ("table3", "1.0")),
                               (("table9", "1.5"), ("table5", "1.5")), (("table8", "0.5"), ("table3", "0.5")),
                               (("table6", "0.5"), ("table9", "5"))):
        pa, pb = v[ta][ka], v[tb][kb]
        close = pa != "Unstable" and pb != "Unstable" and abs(math.log(pa / pb)) < math.log(1.2)
        out.append((f"k_T·α* product law (37k): {ta} {ka} vs {tb} {kb} (equal k_T α*)", f"{pa} vs {pb}",
                    "consistent" if close else "inconsistent: k_T and α* do not act as a product in the paper"))
    out.append(("Missing cells", "Table 3 α* = 1.5 and Table 4 α* = 1.2 have no printed value", "incomplete"))
    return out


def claims(rows: list[dict], t7: dict, intervals: dict, tested: dict | None = None) -> list[tuple[str, str, str]]:
    """The paper's claims, each with what we find and a verdict: from the cell ``rows``, our Table 7 ``t7``, the
    bound's ``intervals`` and, if given, the ``tested`` predictions of the sampled-data test.
    """
    by = {(r["table"], r["key"]): r for r in rows}

    def best(table):
        cand = [(r["ours"], r["key"]) for r in rows if r["table"] == table and r["ours"] is not None
                and not (r["chatter"] or 0) > CHATTER_THRESHOLD]
        return min(cand) if cand else (None, None)

    out = []
    v, k = best("table2")
    out.append(("PD is best at k_T = 21 (Table 2)", f"ours: best k_T = {k} ({fmt(v)})",
                "supported" if k == "21" else "not supported"))
    tdc_best = min((r["ours"] for r in rows if r["controller"] == "tdc" and r["ours"] is not None
                    and r["T"] == 0.01), default=None)
    pd_best = best("table2")[0]
    out.append(("TDC beats PD (same sampling time, T = 0.01 s)", f"ours: best TDC {fmt(tdc_best)} vs best PD "
                f"{fmt(pd_best)}", "supported" if tdc_best and pd_best and tdc_best < pd_best else "not supported"))
    pairs = [(by.get(("table3", a)), by.get(("table5", a))) for a in ("0.5", "0.8", "1.0", "1.1")]
    faster = [p for p in pairs if p[0] and p[1] and p[0]["rms"] and p[1]["rms"]]
    ok = all(p[0]["rms"] < p[1]["rms"] for p in faster) and faster
    out.append(("Faster sampling is better (T = 0.001 vs 0.01 s, k_T = 1)", "ours, true RMS at α* = 0.5…1.1: " +
                ", ".join(f"{p[0]['rms']:.5f} vs {p[1]['rms']:.5f}" for p in faster),
                "supported" if ok else "not supported"))
    v8, k8 = best("table8")
    out.append(("At T = 0.001 s the best k_T is 1 ('tuning k_T is unnecessary', Table 8)",
                f"ours: best k_T = {k8} ({fmt(v8)})", "supported" if k8 == "1" else "not supported"))
    v9, k9 = best("table9")
    r3, r1 = by.get(("table9", "3")), by.get(("table9", "1"))
    if r3 and r1:
        better = r3["ours"] is not None and (r1["ours"] is None or r3["ours"] < r1["ours"])
        out.append(("At T = 0.01 s, k_T = 3 beats k_T = 1 (Table 9)", f"ours: best k_T = {k9} ({fmt(v9)}); "
                    f"k_T = 3: {fmt(r3['ours'])}, k_T = 1: {fmt(r1['ours'])}",
                    "supported" if better else "not supported"))
    else:
        out.append(("At T = 0.01 s, k_T = 3 beats k_T = 1 (Table 9)", "cells not run (reduced run)", "not run"))
    ups = {c: r["upper"] for c, r in t7.items()}
    spread = [u for u in ups.values() if u]
    same = spread and max(spread) / min(spread) < 1.3
    out.append(("The upper limit of α* is about the same (≈ 1.1) in every case (Table 7)",
                "ours: " + ", ".join(f"{c} {fmt(u)}" for c, u in ups.items()),
                "supported" if same else "not supported"))
    c3, c4 = t7.get("case3", {}), t7.get("case4", {})
    out.append(("At T = 0.01 s a higher k_T improves tracking (case 4 vs case 3)",
                f"ours: best {fmt(c4.get('rms'))} (k_T = 10) vs {fmt(c3.get('rms'))} (k_T = 1)",
                "supported" if c4.get("rms") and c3.get("rms") and c4["rms"] < c3["rms"] else "not supported"))
    agree = {c: i["agree"] for c, i in intervals.items()}
    out.append(("'Consistency of the stability bounds [(41)] has been observed in numerical studies'",
                "ours: fraction of α* grid where (41) and the simulation agree: " +
                ", ".join(f"{c} {x:.2f}" for c, x in agree.items()) +
                ("; the sampled-data test (4b) instead: " + ", ".join(
                    f"{c} {t['sampled-data test']['agree']:.2f}" for c, t in tested.items()) if tested else ""),
                "supported" if min(agree.values()) > 0.9 else "not supported"))
    r01 = by.get(("table3", "0.01"))
    out.append(("α* = 0.01 is unstable at T = 0.001 s, k_T = 1",
                f"ours: {fmt(r01['ours']) if r01 else 'not run'} ({r01['reason'] if r01 else ''})",
                "supported" if r01 and r01["ours"] is None else "not supported"))
    out.append(("Experiment: TDC RMS 0.0841 on the two-arm mobile manipulator (Sec. VI)", "hardware",
                "not testable here"))
    return out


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


def within(rows: list[dict], f: float) -> int:
    """How many cells with numbers on both sides have ours/paper within a factor f.

    Args:
        rows: the cell rows.
        f: the factor.
    """
    return sum(1 for r in rows if r["paper"] and r["ours"] and 1 / f <= r["ours"] / r["paper"] <= f)


def compare_readings(a: Assumptions, d, rows: list[dict], sw: dict, reduced: bool) -> dict:
    """Each reading of k_T with everything else as decided: its k_T-table cells, Table 7 (the k_T = 10
    cases rerun; the k_T = 1 cases are the same under every reading), the bound and the claims.

    Args:
        a: the chosen reading.
        d: the ``Decision``.
        rows: the cell rows.
        sw: the Table 7 sweep.
        reduced: the coarse run.
    """
    out = {}
    kcs = cells(KT_TABLES, reduced)
    others = [r for r in rows if r["table"] not in KT_TABLES]
    for reading, (own_score, own_set) in d.readings.items():
        ar = with_choice(a, "kT_placement", reading)
        if reading == a.kT_placement:
            krows, swr = [r for r in rows if r["table"] in KT_TABLES], sw
        else:
            krows = cell_rows(kcs, run_cells(kcs, ar, desc=f"reading {reading}"), ar, None)
            swr = {**sw, **sweep(ar, reduced, ("case2", "case4"))}
        t7, intervals = table7_from_sweep(swr, ar), bound_intervals(swr)
        out[reading] = dict(rows=krows, t7=t7, intervals=intervals, own_score=own_score, own_set=own_set,
                            claims=claims(others + krows, t7, intervals), within10=within(krows, 1.1),
                            within25=within(krows, 1.25), n=sum(1 for r in krows if r["paper"] and r["ours"]),
                            bias=_bias(krows))
    return out


def _bias(rows: list[dict]) -> dict | None:
    """Table 8 (T = 1 ms, α* = 1): the part of each k_T ≠ 1 error above the k_T = 1 error, ours and the
    paper's; their ratio, and the period at which a bias ∝ Ẍ_d ∝ (2π/P)² would match the paper's."""
    t8 = {r["key"]: r for r in rows if r["table"] == "table8"}
    base = t8.get("1")
    if not base or base["ours"] is None:
        return None
    out = {}
    for k, r in t8.items():
        if k == "1" or r["ours"] is None or r["paper"] is None:
            continue
        ours, paper = r["ours"] - base["ours"], r["paper"] - base["paper"]
        out[k] = dict(ours=ours, paper=paper, ratio=ours / paper if paper else None)
    return out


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


FIG_TEXT = {
    "fig5": "PD (Table 2's controller) at four torque constants: tracking degrades at small k_T (too little force) "
            "and is limited at large k_T by the ±50 Nm saturation.",
    "fig6": "TDC at T = 0.001 s, k_T = 1 for the paper's α* = 0.05, 1.1, 1.2, 1.5.",
    "fig7": "Joint torques at T = 0.001 s: whether they chatter at α* = 1.2 as the paper reports.",
    "fig8": "TDC at T = 0.001 s, k_T = 10 (panels chosen by us: the caption lists none).",
    "fig9": "TDC at T = 0.01 s, k_T = 1 (panels chosen by us).",
    "fig10": "Joint torques at T = 0.01 s (panels chosen by us): chattering above the (41) limit.",
    "fig11": "Axis errors at α* = 1.1, T = 0.01 s, the paper's 'optimal' value.",
}


def _readings_lines(a: Assumptions, readings: dict) -> list[str]:
    """§1b: the three readings of k_T side by side (everything else as decided)."""
    names = list(readings)
    L = ["## 1b. Where k_T acts: three readings, side by side", "",
         "torque: τ = k_T JᵀF (28k); feedback: k_T scales K_P and K_D; command: k_T on the commanded acceleration, "
         "F = F(t−T) + D̄*(k_T V − Ẍ(t−T)), τ = JᵀF (27k; its recursion (37c) is proved in `tdcsym.prove`). "
         "Score: mean miss over the k_T tables (" + ", ".join(KT_TABLES) + ") and Tables 3/5, at each reading's "
         "own best (period, mass model, metric); the other columns hold everything else at the decided set.", "",
         "| reading | best score | its best set | k_T-table cells within 10 % | within 25 % |",
         "|---|---|---|---|---|"]
    for k, v in readings.items():
        own = v["own_set"]
        mark = " (decided)" if k == a.kT_placement else ""
        L.append(f"| {k}{mark} | {v['own_score']:.3f} | period {own.period:g} s, {own.mass_model}, metric "
                 f"{own.metric} | {v['within10']} of {v['n']} | {v['within25']} of {v['n']} |")
    L += ["", "Table 7 under each reading (k_T = 10 cases; cases 1 and 3 have k_T = 1):", "",
          "| case | paper | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
    for case in ("case2", "case4"):
        p = PAPER["table7"][case]

        def cell(t7, case=case):
            r = t7.get(case, {})
            return (f"best {fmt(r.get('best_alpha'))} ({fmt(r.get('rms'))}), {fmt(r.get('lower'))}–"
                    f"{fmt(r.get('upper'))}" if r.get("lower") else "none")
        L.append(f"| {case} | best {p['best_alpha']} ({p['rms']}), {p['region_text']} | "
                 + " | ".join(cell(v["t7"]) for v in readings.values()) + " |")
    L += ["", "The claims under each reading:", "", "| claim | " + " | ".join(names) + " |",
          "|---|" + "---|" * len(names)]
    first = next(iter(readings.values()))["claims"]
    for i, (claim, _, _) in enumerate(first):
        L.append(f"| {claim} | " + " | ".join(v["claims"][i][2] for v in readings.values()) + " |")
    cmd = readings.get("command", {}).get("bias")
    if cmd:
        L += ["", "Magnitudes under the command reading (Table 8, T = 1 ms, α* = 1): the error above the k_T = 1 "
              "error, which (37c) attributes to the bias (k_T − 1)D*⁻¹D̄*V:", "",
              "| k_T | ours | paper | ours / paper | period that would match (bias ∝ (2π/P)²) |",
              "|---|---|---|---|---|"]
        for k, b in cmd.items():
            implied = (f"{a.period * np.sqrt(b['ratio']):.2f} s" if b["ratio"] and b["ratio"] > 0 and b["paper"] > 0
                       else "—")
            L.append(f"| {k} | {b['ours']:+.4f} | {b['paper']:+.4f} | "
                     f"{b['ratio']:.2f} | {implied} |" if b["ratio"] is not None else f"| {k} | — | — | — | — |")
        wrong_sign = [k for k, b in cmd.items() if b["ratio"] is not None and b["ratio"] < 0]
        fits = [k for k, b in cmd.items() if b["ratio"] is not None and 0.8 <= b["ratio"] <= 1.25]
        L += ["", f"So the command reading fits the paper's Table 8 bias at k_T = {', '.join(fits) or 'none'} "
              "(within 25 %)" + (f"; at k_T = {', '.join(wrong_sign)} our error falls below the k_T = 1 error where "
                                  "the paper's rises (opposite sign): no Ẍ_d scaling can make those match" if wrong_sign
                                  else "") + ". Where the sign agrees, the last column is the period at which a "
              "bias ∝ Ẍ_d would have the paper's size."]
    return L


def _table7_lines(t7: dict) -> list[str]:
    lines = ["| case | paper best α* | ours | paper RMS | ours | paper region | ours |",
             "|---|---|---|---|---|---|---|"]
    for case, r in t7.items():
        p = PAPER["table7"][case]
        end = " (grid end: no chattering up to here)" if r.get("upper_is_grid_end") else ""
        region = f"{fmt(r['lower'])} ≤ α* ≤ {fmt(r['upper'])}{end}" if r["lower"] else "none"
        lines.append(f"| {case} | {p['best_alpha']} | {fmt(r['best_alpha'])} | {p['rms']} | {fmt(r['rms'])} | "
                     f"{p['region_text']} | {region} |")
    return lines


def _test_lines(tested: dict) -> list[str]:
    """Section 4b: the three predictions against the simulations, per case, with their confusion counts."""
    def show(i):
        return f"[{i[0]:g}, {i[1]:g}]" if i else "none"

    lines = ["| case | simulated good | predictor | stable for α* in | agreement | stable & good | stable & not "
             "good | unstable & good | unstable & not good |", "|---|---|---|---|---|---|---|---|---|"]
    for case, c in tested.items():
        for name in ("(41)", "sampled-data test", "41L formula and (41)"):
            p = c[name]
            k = p["confusion"]
            lines.append(f"| {case} | {show(c['simulated'])} | {name} | {show(p['interval'])} | {p['agree']:.2f} | "
                         f"{k['stable & good']} | {k['stable & not good']} | {k['unstable & good']} | "
                         f"{k['unstable & not good']} |")
    lines += ["", "The lag formula's lower limit (41L, α* > (K_P/K_D)·T·λ_max(D*)/k_T on the desired path): "
              + ", ".join(f"{case} {c['lower_formula']:.4g}" for case, c in tested.items())
              + "; the sampled-data test's median cost per α*: "
              + ", ".join(f"{case} {1e3 * c['seconds']:.1f} ms" for case, c in tested.items()) + "."]
    return lines


def _bound_lines(intervals: dict) -> list[str]:
    lines = ["| case | (41) holds along the run for α* in | simulated good (follows, no chatter) | agreement on "
             "the grid | min λ_min(D*) on the runs | 2 λ_min/k_T |", "|---|---|---|---|---|---|"]
    for case, i in intervals.items():
        pred = f"[{i['predicted'][0]:g}, {i['predicted'][1]:g}]" if i["predicted"] else "none"
        sim = f"[{i['simulated'][0]:g}, {i['simulated'][1]:g}]" if i["simulated"] else "none"
        lines.append(f"| {case} | {pred} | {sim} | {i['agree']:.2f} | {i['lam_min']:.3f} kg | "
                     f"{2 * i['lam_min'] / i['kT']:.3f} |")
    return lines


def markdown(a, d, rows, t7, intervals, figs, reduced, extra) -> str:
    """REPORT.md: the reading ``a`` and decision ``d``, the cell ``rows``, Table 7 ``t7``, the bound's
    ``intervals``,
    the figures ``figs``, whether ``reduced``, and the ``extra`` sections (readings, tested predictions).
    """
    L = ["# paper_checks: Jung & Lee's Tables 2–9 and Figs. 5–11, reproduced", ""]
    if reduced:
        L += ["**Reduced run** (a few cells, coarse grid): for the test suite, not for reading.", ""]
    stable_pairs = [r for r in rows if r["paper"] and r["ours"]]
    L += ["## Answers", "",
          f"- **Cells**: {len(rows)} printed cells of Tables 2–6, 8, 9; {len(stable_pairs)} have numbers on both "
          f"sides; {within(rows, 1.25)} of them within ±25 %, {within(rows, 2)} within a factor 2. Verdict mismatches "
          f"(one side 'Unstable'): {sum(1 for r in rows if (r['paper'] is None) != (r['ours'] is None))}.",
          "- **Per table** (median ratio ours/paper): " + ", ".join(
              f"{t} {np.median([r['ratio'] for r in stable_pairs if r['table'] == t]):.2f}"
              for t in TABLES if any(r["table"] == t for r in stable_pairs)) + ".",
          "- **k_T**: three readings weighed jointly with the period, mass model and metric on every k_T table "
          "(§1b): " + ", ".join(f"{k} {v['own_score']:.3f}" for k, v in extra["readings"].items()) +
          f" (best score each reading reaches); decided: **{a.kT_placement}**. With k_T on the torque, k_T and α* "
          "act only as the product k_T·α* (37k), which the paper's tables violate; with k_T on the commanded "
          "acceleration (37c) the bound does not move with k_T and k_T ≠ 1 leaves a bias ∝ (k_T − 1).",
          "- **Bound (41)**: upper end of the simulated good α* range / upper end of the (41) range: " + ", ".join(
              f"{c} {i['simulated'][1] / i['predicted'][1]:.2f}" for c, i in intervals.items()
              if i["simulated"] and i["predicted"]) + " (1 = the bound predicts the upper limit to grid "
          "resolution); lower ends: simulated " + ", ".join(
              f"{c} {i['simulated'][0]:g}" for c, i in intervals.items() if i["simulated"]) +
          " vs (41) " + ", ".join(f"{c} {i['predicted'][0]:g}" for c, i in intervals.items() if i["predicted"]) +
          " — (41) has no lower limit: there ‖A‖₂ → 1⁻ and r(t) of (38), which (41) drops, dominates.", "",
          ""]
    L += ["## 1. The unspecified parts, decided once on evidence", "",
          "Score = mean over the evidence cells of |ln(ours/paper)| (a verdict mismatch counts as ln 10). The "
          f"items that shape Tables 3 and 5 were searched jointly; the others one at a time. A run 'follows the "
          f"circle' if it is stable with max error ≤ the simulator's tolerance (a quarter of the radius, "
          f"{TRACK_FRACTION * 0.2:g} m: its 'tracks' and 'drifts' verdicts); it 'chatters' if mean |Δτ|/τ_max > "
          f"{CHATTER_THRESHOLD}.", "", "| item | why open | candidates (score) | chosen | evidence |",
          "|---|---|---|---|---|"]
    for item in CANDIDATES:
        sc = ", ".join(f"{o}: {v:.3f}" for o, v in d.scores[item].items())
        L.append(f"| {item} | {WHY[item]} | {sc} | **{getattr(a, item)}** | {', '.join(d.evidence[item])} |")
    L += ["", f"Chosen set: `{asdict(a)}`.", "", f"![how Tables 3 and 5 move]({figs['assumptions']})", ""]
    L += _readings_lines(a, extra["readings"])
    L += ["",
          "How Tables 3 and 5 move with each candidate of the jointly decided items (black: the paper).", ""]
    L += ["## 2. Every cell", "", "`range` is the spread of our value over every single-item alternative of "
          "section 1 (the honest error bar of the reproduction); `alt. unstable` counts alternatives that lose "
          "the circle.", ""]
    for t in TABLES:
        L += [f"### {t}: {PAPER[t]['title']}", "",
              "| cell | paper | ours | ratio | range | alt. unstable | chatter | follows |",
              "|---|---|---|---|---|---|---|---|"]
        for r in (r for r in rows if r["table"] == t):
            ratio = f"{r['ratio']:.2f}" if r["ratio"] else "—"
            rng = f"{fmt(r['low'])}–{fmt(r['high'])}" if r["low"] is not None else "—"
            ch = f"{r['chatter']:.4f}" if r["chatter"] is not None else "—"
            fol = "yes" if r["follows"] else "no"
            L.append(f"| {PAPER[t]['axis']} = {r['key']} | {fmt(r['paper'])} | {fmt(r['ours'])} | {ratio} | {rng} | "
                     f"{r['n_unstable_alt']} | {ch} | {fol} |")
        if "note" in PAPER[t]:
            L += ["", PAPER[t]["note"]]
        L.append("")
    L += [f"![every cell]({figs['cells']})", ""]
    L += ["## 3. Table 7 recomputed with the paper's rule", "",
          f"On a grid of {len(alpha_grid(reduced))} α* values from 0.01 to 8 per case. Lower limit: the smallest α* "
          f"that follows the circle; upper limit: the last α* before chattering (mean |Δτ|/τ_max > "
          f"{CHATTER_THRESHOLD}); best: the smallest (42) in between.", ""]
    L += _table7_lines(t7)
    L += ["", f"With the other mass model ({extra['other'].mass_model}), everything else as chosen:", ""]
    L += _table7_lines(extra["t7_other"])
    L += ["", "## 4. The stability bound against the simulations", ""]
    L += _bound_lines(intervals)
    L += ["", f"With the other mass model ({extra['other'].mass_model}):", ""]
    L += _bound_lines(extra["intervals_other"])
    L += ["", f"![bound, T = 0.001 s]({figs['bound_T0.001.png']})", "",
          f"![bound, T = 0.01 s]({figs['bound_T0.01.png']})",
          "", "Reading: (41) with D̄* = α*I and D* symmetric is 0 < k_T α* < 2 λ_min(D*) at every sample "
          "(proved in `tdcsym.prove`), so the predicted set is an interval whose upper end scales as 1/k_T and whose "
          "lower end is 0. The simulations' upper limit follows the bound; the lower limit (the robot loses the "
          "circle at small α*) has no counterpart in (41): there ‖A‖₂ → 1⁻ and the forcing r(t) of (38), which (41) "
          "drops, dominates. k_T enters only through k_T·α* (37k): the k_T = 10 cases are the k_T = 1 cases with α* "
          "scaled by 10.", ""]
    L += ["## 4b. Where TDC really goes unstable: the sampled-data test against the simulations", "",
          "The loop's own one-sample map (controller, saturation, zero-order hold, RK4 sub-steps), linearised by "
          "AD at 50 points of the desired path without simulating (`tdcsym.stability`): stable where "
          "max_k ρ(∂Φ_k/∂x) < 1. 'Good' is the paper's rule as above (follows the circle, no chatter).", ""]
    L += _test_lines(extra["tested"]) + [""]
    L += ["## 5. The paper's internal consistency", "", "| check | the paper prints | verdict |", "|---|---|---|"]
    L += [f"| {c} | {p} | {v} |" for c, p, v in consistency(t7)]
    L += ["", "## 6. The claims of Sections V–VII", "", "| claim | evidence | verdict |", "|---|---|---|"]
    L += [f"| {c} | {e} | {v} |" for c, e, v in claims(rows, t7, intervals, extra["tested"])]
    L += ["", "## 7. Figures", ""]
    for n in ("fig5", "fig6", "fig7", "fig8", "fig9", "fig10", "fig11"):
        if n in figs:
            L += [f"![{n}]({figs[n]})", "", FIG_TEXT[n], ""]
    return "\n".join(L) + "\n"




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
