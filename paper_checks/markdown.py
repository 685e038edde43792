"""REPORT.md: the report's text, its tables and the figures' captions."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from tdcsym.simulator.config import TRACK_FRACTION

from .analysis import claims, consistency, fmt, within
from .assumptions import (
    CANDIDATES,
    CHATTER_THRESHOLD,
    KT_TABLES,
    WHY,
    Assumptions,
)
from .checks import (
    PAPER,
    TABLES,
    alpha_grid,
)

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
    """Section 4b: the four predictions against the simulations, per case, with their confusion counts and their
    agreement with runs started on the orbit."""
    def show(i):
        return f"[{i[0]:g}, {i[1]:g}]" if i else "none"

    lines = ["| case | simulated good | predictor | stable for α* in | agreement | stable & good | stable & not "
             "good | unstable & good | unstable & not good | agreement with orbit starts |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for case, c in tested.items():
        for name in ("(41)", "sampled-data test", "frozen profile", "41L formula and (41)"):
            p = c[name]
            k = p["confusion"]
            orbit = "—" if p["orbit_agree"] is None else f"{p['orbit_agree']:.2f}"
            lines.append(f"| {case} | {show(c['simulated'])} | {name} | {show(p['interval'])} | {p['agree']:.2f} | "
                         f"{k['stable & good']} | {k['stable & not good']} | {k['unstable & good']} | "
                         f"{k['unstable & not good']} | {orbit} |")
    lines += ["", "Runs started on the orbit (three turns) are good for α* in: "
              + ", ".join(f"{case} {show(c['orbit'])}" for case, c in tested.items() if c["orbit"] is not None)
              + "; what decided the test: "
              + ", ".join(f"{case} {'/'.join(c['methods'])}" for case, c in tested.items())
              + ".", "", "The lag formula's lower limit (41L, α* > (K_P/K_D)·T·λ_max(D*)/k_T on the desired path): "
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
          "AD (`tdcsym.stability`). The sampled-data test's verdict is periodic: the one-turn transition "
          "(monodromy) along the loop's own periodic orbit, found by shooting, stable where its spectral radius is "
          "< 1 and no deviation grows 10⁶-fold within the turn. The frozen profile alone (max_k ρ(∂Φ_k/∂x) < 1 at "
          "50 points of the desired path) is the earlier test. 'Good' is the paper's rule as above (follows the "
          "circle, no chatter), from the rest start; the last column scores each prediction against runs started "
          "on the orbit instead (the loop without its start-up).", ""]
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
