"""What the runs say against the paper: the rows of the cells, the paper's internal consistency, the claims
checked, the readings of k_T compared."""

from __future__ import annotations

import math

from tdcsym import SimResult

from .assumptions import (
    CHATTER_THRESHOLD,
    KT_TABLES,
    Assumptions,
    follows,
    with_choice,
)
from .checks import (
    PAPER,
    TABLES,
    Cell,
    bound_intervals,
    cells,
    run_cells,
    sweep,
    table7_from_sweep,
)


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
