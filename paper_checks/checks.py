"""The reproduction: cells, the decision among assumptions, sweeps, the bound against simulations.

Everything here is computed; the paper's numbers come only from ``paper_values.toml``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from tdcsym import SimResult, simulate_many

from .assumptions import (
    CANDIDATES,
    DEFAULT_EVIDENCE,
    EVIDENCE,
    JOINT,
    KT_JOINT,
    KT_TABLES,
    Assumptions,
    chatters,
    follows,
    options,
    with_choice,
)

PAPER = tomllib.loads((Path(__file__).with_name("paper_values.toml")).read_text())
TABLES = ("table2", "table3", "table4", "table5", "table6", "table8", "table9")
MISS = math.log(10)  # a verdict mismatch (one unstable, one not) counts as a factor-10 miss


@dataclass(frozen=True)
class Cell:
    """One cell of the paper's Tables 2–9: its set-up and the printed value."""
    table: str
    """The table (``table2`` … ``table9``)."""
    key: str
    """The column header's value as printed."""
    controller: str
    """The law."""
    T: float
    """The sampling time (s)."""
    alpha: float
    """α*."""
    kT: float
    """k_T."""
    paper: float | None
    """The printed value; None where it prints "Unstable"."""


def cells(tables=TABLES, reduced: bool = False, pd_T: float = 0.001) -> list[Cell]:
    """The cells of ``tables`` (all, or every third with ``reduced``), the PD table at ``pd_T``."""
    out = []
    for name in tables:
        t = PAPER[name]
        items = list(t["values"].items())
        if reduced:
            items = items[:: max(1, len(items) // 3)]
        for key, v in items:
            x = float(key)
            alpha = t.get("alpha", x if t["axis"] == "alpha" else 1.0)
            kT = t.get("kT", x if t["axis"] == "kT" else 1.0)
            T = t.get("T", pd_T)
            out.append(Cell(name, key, t["controller"], T, alpha, kT, None if v == "Unstable" else float(v)))
    return out


def run_cells(cs: list[Cell], a: Assumptions, desc: str = "cells") -> list[SimResult]:
    """The runs of the cells ``cs`` under the reading ``a`` (``desc`` labels the progress bar)."""
    return simulate_many([a.config(c.controller, c.T if c.table != "table2" else a.pd_T, c.alpha, c.kT)
                          for c in cs], desc=desc)


def cell_miss(c: Cell, ours: float | None) -> float:
    """|ln(ours/paper)|, or ln 10 for a verdict mismatch, 0 when both are 'Unstable'.

    Args:
        c: the cell.
        ours: our value, or None for 'Unstable'.
    """
    if c.paper is None or ours is None:
        return 0.0 if c.paper is None and ours is None else MISS
    return abs(math.log(ours / c.paper))


def score(cs: list[Cell], results: list[SimResult], a: Assumptions) -> float:
    """The mean ``cell_miss`` of the cells ``cs`` with their ``results`` under the reading ``a``: its distance to
    the
    paper.
    """
    return float(np.mean([cell_miss(c, a.value(r)) for c, r in zip(cs, results)]))


@dataclass
class Decision:
    """The reading chosen on evidence, and the evidence."""
    chosen: Assumptions
    """The chosen ``Assumptions``."""
    scores: dict = field(default_factory=dict)
    """Item → {candidate: score}."""
    evidence: dict = field(default_factory=dict)
    """Item → the tables used."""
    moves: dict = field(default_factory=dict)
    """Item → {candidate: how Tables 3 and 5 move}."""
    readings: dict = field(default_factory=dict)
    """k_T reading → (its best set's score, that set)."""


def decide(reduced: bool = False) -> Decision:
    """Choose the unspecified items on evidence, once, for all tables.

    1. The items that shape the k_T = 1 Tables 3 and 5 (``JOINT``) are searched jointly over all their
       combinations (the metric needs no extra run); 2. the PD runs' sampling time on Table 2;
    3. the reading of k_T jointly with the period, mass model and metric on every k_T table and
    Tables 3/5 (``_decide_kT``: this may revise step 1's period, mass model and metric); 4. the rest one
    at a time, each on its own evidence (``EVIDENCE``). Ties keep the earlier candidate.

    Args:
        reduced: a few cells on a coarse grid (the test suite's run).
    """
    import itertools

    d = Decision(Assumptions())
    cs = cells(DEFAULT_EVIDENCE, reduced)
    sims = [i for i in JOINT if i != "metric"]
    joint = {}
    for combo in itertools.product(*(options(i, reduced) for i in sims)):
        base = Assumptions(**dict(zip(sims, combo)))
        res = run_cells(cs, base, desc="decide " + ", ".join(f"{i}={v}" for i, v in zip(sims, combo)))
        for metric in CANDIDATES["metric"]:
            trial = with_choice(base, "metric", metric)
            joint[(*combo, metric)] = (score(cs, res, trial), {(c.table, c.key): trial.value(r)
                                                               for c, r in zip(cs, res)})
    best = min(joint, key=lambda k: joint[k][0])
    a = Assumptions(**dict(zip((*sims, "metric"), best)))
    for item in JOINT:  # each joint item's candidates with the others at the chosen values
        idx = (*sims, "metric").index(item)
        d.evidence[item] = DEFAULT_EVIDENCE
        d.scores[item] = {o: joint[tuple(o if j == idx else v for j, v in enumerate(best))][0]
                          for o in options(item, reduced)}
        d.moves[item] = {o: joint[tuple(o if j == idx else v for j, v in enumerate(best))][1]
                         for o in options(item, reduced)}
    a = _decide_one(d, a, "pd_T", reduced)
    a = _decide_kT(d, a, joint, (*sims, "metric"), cs, reduced)
    for item in CANDIDATES:
        if item in JOINT or item in KT_JOINT or item == "pd_T":
            continue
        a = _decide_one(d, a, item, reduced)
    d.chosen = a
    d.joint_best = joint[best][0]
    return d


def _decide_one(d: Decision, a: Assumptions, item: str, reduced: bool) -> Assumptions:
    """One item on its own evidence, the others fixed; the baseline stays unless beaten by more than noise."""
    opts = options(item, reduced)
    tables = EVIDENCE.get(item, DEFAULT_EVIDENCE)
    ecs = cells(tables, reduced)
    d.evidence[item] = tables
    d.scores[item], d.moves[item] = {}, {}
    for option in opts:
        trial = with_choice(a, item, option)
        res = run_cells(ecs, trial, desc=f"decide {item}={option}")
        d.scores[item][option] = score(ecs, res, trial)
        d.moves[item][option] = {(c.table, c.key): trial.value(r) for c, r in zip(ecs, res)}
    best_option = min(opts, key=lambda o: d.scores[item][o])
    if d.scores[item][opts[0]] - d.scores[item][best_option] > 1e-3:
        a = with_choice(a, item, best_option)
    return a


def _decide_kT(d: Decision, a: Assumptions, joint: dict, joint_items: tuple, cs35: list[Cell],
               reduced: bool) -> Assumptions:
    """The reading of k_T jointly with the period, the mass model and the metric (``KT_JOINT``), on the
    k_T tables and Tables 3/5 together (the joint search above already holds Tables 3/5's runs for every
    period and mass model, at the chosen normal and acceleration). One score per combination: the mean
    miss over all those cells. Each reading's own best combination is kept for the report."""
    import itertools

    kcs = cells(KT_TABLES, reduced)
    n35, nk = len(cs35), len(kcs)
    sims = ("kT_placement", "period", "mass_model")
    total: dict = {}
    moves: dict = {}
    for combo in itertools.product(*(options(i, reduced) for i in sims)):
        trial = replace(a, **dict(zip(sims, combo)))
        res = run_cells(kcs, trial, desc="decide " + ", ".join(f"{i}={v}" for i, v in zip(sims, combo)))
        for metric in CANDIDATES["metric"]:
            t = with_choice(trial, "metric", metric)
            key35 = tuple(getattr(t, i) for i in joint_items)
            miss_k = sum(cell_miss(c, t.value(r)) for c, r in zip(kcs, res))
            total[(*combo, metric)] = (n35 * joint[key35][0] + miss_k) / (n35 + nk)
            moves[(*combo, metric)] = {(c.table, c.key): t.value(r) for c, r in zip(kcs, res)}
    best = min(total, key=total.get)
    items = (*sims, "metric")
    chosen = replace(a, **dict(zip(items, best)))
    for j, item in enumerate(items):  # each item's candidates with the others at the chosen values
        d.evidence[item] = KT_TABLES + DEFAULT_EVIDENCE
        opts = options(item, reduced)
        d.scores[item] = {o: total[tuple(o if k == j else v for k, v in enumerate(best))] for o in opts}
        if item == "kT_placement":
            d.moves[item] = {o: moves[tuple(o if k == j else v for k, v in enumerate(best))] for o in opts}
    for reading in options("kT_placement", reduced):
        own = min((k for k in total if k[0] == reading), key=total.get)
        d.readings[reading] = (total[own], replace(a, **dict(zip(items, own))))
    return chosen


def alpha_grid(reduced: bool = False) -> np.ndarray:
    """α* from 0.01 to 8 (beyond 2 λ_min(D*) for both mass models at k_T = 1), log-spaced.

    Args:
        reduced: 12 points instead of 72.
    """
    n = 12 if reduced else 72
    return np.round(np.geomspace(0.01, 8.0, n), 4)


CASES = {"case1": (0.001, 1.0), "case2": (0.001, 10.0), "case3": (0.01, 1.0), "case4": (0.01, 10.0)}


def sweep(a: Assumptions, reduced: bool = False, cases=tuple(CASES)) -> dict:
    """For each case of Table 7, a fine α* grid: our value, follows, chatters, the bound along the run.

    Args:
        a: the reading.
        reduced: the coarse grid.
        cases: the Table 7 cases to run.
    """
    grid = alpha_grid(reduced)
    out = {}
    for case in cases:
        T, kT = CASES[case]
        res = simulate_many([a.config("tdc", T, float(al), kT) for al in grid], desc=f"sweep {case}")
        out[case] = {"alpha": grid, "results": res, "T": T, "kT": kT}
    return out


def table7_from_sweep(sw: dict, a: Assumptions) -> dict:
    """The paper's rule: lower limit = smallest α* that follows the circle; upper = last α* before chattering.

    Args:
        sw: the sweep (``sweep``).
        a: the reading (its value of (42)).
    """
    rows = {}
    for case, s in sw.items():
        ok = [follows(r) and not chatters(r) for r in s["results"]]
        alphas = s["alpha"]
        vals = [a.value(r) if o else None for r, o in zip(s["results"], ok)]
        good = [i for i, o in enumerate(ok) if o]
        if not good:
            rows[case] = dict(best_alpha=None, rms=None, lower=None, upper=None)
            continue
        first = good[0]
        last = first
        while last + 1 < len(ok) and ok[last + 1]:
            last += 1
        best = min(range(first, last + 1), key=lambda i: vals[i])
        rows[case] = dict(best_alpha=float(alphas[best]), rms=vals[best], lower=float(alphas[first]),
                          upper=float(alphas[last]), upper_is_grid_end=last == len(ok) - 1)
    return rows


def _interval(mask, alphas) -> tuple[float, float] | None:
    idx = np.nonzero(mask)[0]
    return (float(alphas[idx[0]]), float(alphas[idx[-1]])) if idx.size else None


def bound_intervals(sw: dict) -> dict:
    """Per case: the α* set where (41) holds along the run (max‖A_k‖₂ < 1) vs where the run is good.

    Args:
        sw: the sweep.
    """
    out = {}
    for case, s in sw.items():
        alphas = s["alpha"]
        bound = np.array([r.bound_max for r in s["results"]])
        pred = bound < 1
        good = np.array([follows(r) and not chatters(r) for r in s["results"]])
        lam = [float(np.min(r.bound["lambda_min_D_star"])) for r in s["results"] if r.stable]

        out[case] = dict(predicted=_interval(pred, alphas), simulated=_interval(good, alphas), bound=bound,
                         lam_min=min(lam) if lam else float("nan"), kT=s["kT"],
                         agree=float(np.mean(pred == good)))
    return out


def test_intervals(sw: dict) -> dict:
    """Per case, four predictions of where the run is good (follows the circle, no chatter) against the
    simulations on the same α* grid: (41) along the run, the sampled-data test (``tdcsym.stability``, no
    simulation: its periodic verdict, the one-turn transition along the loop's own orbit, and its frozen profile
    alone, max_k ρ < 1 at 50 points of the desired path) and the lag formula 41L with (41)'s upper end; each as the
    α* interval it calls stable, its agreement with the simulation, and its confusion counts (predicted ×
    simulated). Each is also scored against runs started on the orbit (``start="orbit"``, three turns: the loop
    without the rest start's start-up) where the path is periodic in whole samples.

    Args:
        sw: the sweep.
    """
    from dataclasses import replace

    from tdcsym import simulate
    from tdcsym.stability import sampled_stability

    out = {}
    for case, s in sw.items():
        alphas, results = s["alpha"], s["results"]
        good = np.array([follows(r) and not chatters(r) for r in results])
        tests = [sampled_stability(r.config) for r in results]
        periodic = (results[0].config.period_samples or (0,))[0] == 1  # start = "orbit" needs it
        orbit = (np.array([follows(o) and not chatters(o) for o in simulate(
            [replace(r.config, start="orbit", t_end=3 * r.config.path.period) for r in results])])
            if periodic else None)
        bound = np.array([r.bound_max for r in results]) < 1
        low = tests[0].alpha_lower
        formula = bound & (alphas > low)
        preds = {"(41)": bound, "sampled-data test": np.array([t.stable for t in tests]),
                 "frozen profile": np.array([t.rho_max < 1 for t in tests]), "41L formula and (41)": formula}

        def score(p: np.ndarray, truth: np.ndarray) -> dict:
            return dict(agree=float(np.mean(p == truth)),
                        confusion={"stable & good": int(np.sum(p & truth)),
                                   "stable & not good": int(np.sum(p & ~truth)),
                                   "unstable & good": int(np.sum(~p & truth)),
                                   "unstable & not good": int(np.sum(~p & ~truth))})

        out[case] = dict(simulated=_interval(good, alphas), lower_formula=low, kT=s["kT"], T=s["T"],
                         orbit=None if orbit is None else _interval(orbit, alphas),
                         methods=sorted({t.method for t in tests}),
                         seconds=float(np.median([t.seconds for t in tests])),
                         **{name: dict(interval=_interval(p, alphas), **score(p, good),
                                       orbit_agree=None if orbit is None else score(p, orbit)["agree"])
                            for name, p in preds.items()})
    return out


def sensitivity(cs: list[Cell], a: Assumptions, reduced: bool = False) -> dict:
    """Each cell's value under every single-item alternative to the chosen set: an error bar.

    Args:
        cs: the cells.
        a: the chosen reading.
        reduced: fewer candidates.
    """
    spread = {(c.table, c.key): [] for c in cs}
    for item in CANDIDATES:
        for option in options(item, reduced):
            if option == getattr(a, item):
                continue
            trial = with_choice(a, item, option)
            res = run_cells(cs, trial, desc=f"sensitivity {item}={option}")
            for c, r in zip(cs, res):
                spread[(c.table, c.key)].append((item, option, trial.value(r)))
    return spread
