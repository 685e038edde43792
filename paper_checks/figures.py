"""The report's figures: the paper's Figs. 5–11 from our runs, and the analysis plots."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # figures saved without pyplot: the user's backend is left alone

from .assumptions import chatters, follows


def _label(r, key: str) -> str:
    c = r.config
    tag = f"α* = {c.alpha:g}" if key == "alpha" else f"k_T = {c.kT:g}"
    if not r.stable:
        return f"{tag}: unstable ({r.reason})"
    return f"{tag}: RMS = {1e3 * r.rms:.2f} mm" + ("" if r.verdict == "tracks" else f" ({r.verdict})")


def tracking(results: list, key: str, title: str, path: Path) -> None:
    """The paper's tracking figure: the circle and each run's path (labelled by ``key``), titled ``title``, saved
    to ``path``; ``results`` the runs.
    """
    fig = Figure(figsize=(13, 3.9))
    for i, r in enumerate(results):
        ax = fig.add_subplot(1, len(results), i + 1, projection="3d")
        ax.plot(*r.X_d.T, "k--", lw=0.8, label="desired X_d")
        n = len(r.t) if r.stable else max(1, int(np.searchsorted(r.t, r.t_unstable)))
        ax.plot(*r.X[:n].T, "C0", lw=1, label="actual X")
        ax.set_title(_label(r, key), fontsize=8)
        ax.set_xlabel("x (m)", fontsize=7, labelpad=-2)
        ax.set_ylabel("y (m)", fontsize=7, labelpad=-2)
        ax.set_zlabel("z (m)", fontsize=7, labelpad=-2)
        ax.tick_params(labelsize=6, pad=0)
        if i == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def torques(results: list, title: str, path: Path) -> None:
    """The joint torques of each of ``results`` over time, titled ``title``, saved to ``path``."""
    fig = Figure(figsize=(5 * len(results), 3.2))
    axes = fig.subplots(1, len(results), squeeze=False)
    for ax, r in zip(axes[0], results):
        ax.plot(r.t, r.tau, lw=0.6)
        ax.set(title=_label(r, "alpha"), xlabel="t (s)", ylabel="τ (Nm)")
        ax.legend(["τ1", "τ2", "τ3"], fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def axis_errors(r, title: str, path: Path) -> None:
    """The per-axis tracking errors of the run ``r`` over time, titled ``title``, saved to ``path``."""
    fig = Figure(figsize=(7, 3.2))
    ax = fig.subplots()
    ax.plot(r.t, r.X_d - r.X, lw=0.8)
    ax.set(title=title, xlabel="t (s)", ylabel="error (m)")
    ax.legend(["x", "y", "z"], fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def assumptions_moves(decision, paper: dict, path: Path) -> None:
    """How Tables 3 and 5 move under each candidate of each jointly decided item.

    Args:
        decision: the ``Decision``.
        paper: the paper's printed values.
        path: the figure's file.
    """
    from .assumptions import JOINT

    fig = Figure(figsize=(3.8 * len(JOINT), 7))
    axes = fig.subplots(2, len(JOINT), squeeze=False)
    for j, item in enumerate(JOINT):
        for i, table in enumerate(("table3", "table5")):
            ax = axes[i][j]
            keys = [k for k, v in paper[table]["values"].items()]
            x = [float(k) for k in keys]
            py = [v if v != "Unstable" else np.nan for v in paper[table]["values"].values()]
            ax.plot(x, py, "ko-", lw=1.5, label="paper")
            for option, moves in decision.moves[item].items():
                y = [moves.get((table, k)) for k in keys]
                y = [np.nan if v is None else v for v in y]
                chosen = option == getattr(decision.chosen, item)
                ax.plot(x, y, ".-" if chosen else ".--", lw=1.4 if chosen else 0.8, label=str(option))
            ax.set_yscale("log")
            ax.set_title(f"{item}: {paper[table]['title']}", fontsize=9)
            ax.tick_params(labelsize=8)
            ax.set_xlabel("α* (kg)", fontsize=9)
            ax.set_ylabel("P_error of (42) (m), log", fontsize=9)
            ax.legend(fontsize=7, title="candidate", title_fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def bound_vs_sim(sweep: dict, intervals: dict, T: float, path: Path) -> None:
    """The bound (41) along each run of the ``sweep`` against the simulated verdicts, with the ``intervals`` each
    predicts, at sampling time ``T``; saved to ``path``.
    """
    cases = [c for c, s in sweep.items() if s["T"] == T]
    fig = Figure(figsize=(6 * len(cases), 3.6))
    axes = fig.subplots(1, len(cases), squeeze=False)
    for ax, case in zip(axes[0], cases):
        s = sweep[case]
        al = s["alpha"]
        bound = intervals[case]["bound"]
        good = np.array([follows(r) and not chatters(r) for r in s["results"]])
        ax.semilogx(al, bound, "C0.-", label="max_k ‖I − D*⁻¹J⁻ᵀK_TJᵀD̄*‖₂ (41)")
        ax.axhline(1, color="C0", ls=":")
        ax.fill_between(al, 0, 2.5, where=good, color="C2", alpha=0.2, label="simulated: follows, no chatter")
        ax.set(ylim=(0, 2.5), xlabel="α*", title=f"{case}: T = {T:g} s, k_T = {s['kT']:g}")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def ours_vs_paper(rows: list[dict], path: Path) -> None:
    """Our value against the paper's for every cell of ``rows`` (log-log, the diagonal and factor-2 bands), saved to
    ``path``.
    """
    fig = Figure(figsize=(5, 5))
    ax = fig.subplots()
    for table in sorted({r["table"] for r in rows}):
        pts = [(r["paper"], r["ours"]) for r in rows if r["table"] == table and r["paper"] and r["ours"]]
        if pts:
            ax.loglog(*zip(*pts), "o", ms=4, label=table)
    lim = (5e-3, 10)
    ax.plot(lim, lim, "k:", lw=0.8)
    ax.set(xlim=lim, ylim=lim, xlabel="paper (42)", ylabel="ours (42)", title="every cell: ours vs paper")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
