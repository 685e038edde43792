"""The sweep's heat map: a metric over two axes, each run's verdict marked, failed runs shown, the (41) boundary."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .spec import LABELS, UNITS, SweepSpec


def _key(v):
    """A cell value as a dict key (vectors come back from Parquet as lists)."""
    return tuple(_key(x) for x in v) if isinstance(v, (tuple, list)) else v


def _axis(spec: SweepSpec, name: str) -> tuple[list, np.ndarray, bool]:
    """(values, plot coordinates, numeric?): numeric axes at their values, others (strings, vectors)
    categorical at 0, 1, 2, … with the values as tick labels."""
    values = list(spec.axes[name])
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    coords = np.asarray(values, dtype=float) if numeric else np.arange(len(values), dtype=float)
    return values, coords, numeric


# verdict → (marker, colour); "tracks" cells carry no mark, only their colour
MARKS = {"drifts": ("^", "orange"), "chatters": ("o", "white"), "saturated": ("x", "red"), "lost": ("s", "0.45"),
         "failed": ("X", "magenta")}


def heat_map(rows: list[dict], spec: SweepSpec, path: Path) -> list[str]:
    """Draw to ``path`` and return the legend's labels. The chosen metric over (x, y), other axes at their first
    value; lost (unstable) cells grey, chattering, saturated and failed runs marked (markers sized to the cells,
    so that large grids keep their colours), the legend counting every verdict; the (41) boundary
    max_k ‖A_k‖₂ = 1 drawn as a labelled contour.

    Args:
        rows: the sweep's rows.
        spec: the sweep (its map axes and metric).
        path: the figure's file.
    """
    import matplotlib
    from matplotlib.figure import Figure  # saved without pyplot: the user's backend is left alone
    from matplotlib.patches import Patch

    x, y, m = spec.map_x, spec.map_y, spec.map_metric
    others = {n: vals[0] for n, vals in spec.axes.items() if n not in (x, y)}
    sel = [r for r in rows if all(_key(r[n]) == _key(v) for n, v in others.items())]
    xs, xc, x_num = _axis(spec, x)
    ys, yc, y_num = _axis(spec, y)
    xi, yi = {_key(v): j for j, v in enumerate(xs)}, {_key(v): i for i, v in enumerate(ys)}
    Z = np.full((len(ys), len(xs)), np.nan)
    B = np.full_like(Z, np.nan)
    R = np.full_like(Z, np.nan)
    verdicts = np.full(Z.shape, None, dtype=object)
    for r in sel:
        i, j = yi[_key(r[y])], xi[_key(r[x])]
        Z[i, j] = np.nan if r[m] is None else r[m]
        B[i, j] = np.nan if r["bound_max"] is None else r["bound_max"]
        R[i, j] = np.nan if r.get("rho_max") is None else r["rho_max"]
        verdicts[i, j] = "failed" if str(r.get("reason") or "").startswith("error:") else r.get("verdict")
    fig = Figure(figsize=(9.6, 5.2))
    ax = fig.subplots()
    X, Y = np.meshgrid(xc, yc)
    logz = m in ("rms_paper", "rms", "max_error", "chatter", "orientation_rms", "rho_max") and np.nanmin(
        Z, initial=np.inf) > 0
    data = np.log10(Z) if logz else Z
    pc = ax.pcolormesh(X, Y, data, shading="nearest", cmap="viridis")
    fig.colorbar(pc, label=f"log10 {UNITS[m]}" if logz else UNITS[m])
    ax.pcolormesh(X, Y, np.where(verdicts == "lost", 1.0, np.nan), shading="nearest", cmap="Greys", vmin=0, vmax=2)
    # a marker about half a cell wide: ~14 pt² on a 10×10 grid, a dot on 200×200
    cell_pt = 72 * 4.6 / max(len(xs), len(ys))
    size, width = min(14.0, (0.5 * cell_pt) ** 2), min(0.8, 0.12 * cell_pt)
    simulated = any(r.get("verdict") for r in sel)
    tracks = int(np.sum(verdicts == "tracks"))
    handles = [Patch(facecolor=matplotlib.colormaps["viridis"](0.6), label=f"tracks ({tracks})")] if simulated else []
    for v, (marker, color) in MARKS.items():
        ii, jj = np.nonzero(verdicts == v)
        if (v == "failed" or not simulated) and not len(ii):
            continue
        hollow = marker in "os^"
        handles.append(ax.scatter(xc[jj], yc[ii], marker=marker, s=size, linewidths=width,
                                  facecolors="none" if hollow else color, edgecolors=color if hollow else None,
                                  label=f"{v} ({len(ii)})"))
    from matplotlib.lines import Line2D

    for field, color, style, text in ((B, "r", "solid", "(41): max‖A‖₂ = 1"),
                                      (R, "deepskyblue", "dashed", "sampled-data test: ρ_max = 1")):
        if np.isfinite(field).sum() > 3 and np.nanmin(field) < 1 < np.nanmax(field):
            cs = ax.contour(X, Y, field, levels=[1.0], colors=color, linewidths=1.5, linestyles=style)
            for label in ax.clabel(cs, fmt={1.0: text}, fontsize=7, colors="k"):
                label.set_bbox({"facecolor": "white", "alpha": 0.85, "edgecolor": "none", "pad": 1.0})
            handles.append(Line2D([], [], color=color, linestyle=style, label=text))
    for name, vals, numeric, set_scale, set_ticks in ((x, xs, x_num, ax.set_xscale, ax.set_xticks),
                                                      (y, ys, y_num, ax.set_yscale, ax.set_yticks)):
        if numeric and name in spec.log_axes:
            set_scale("log")
        elif not numeric:
            set_ticks(np.arange(len(vals)), [str(v) for v in vals], fontsize=7)
    title = f"{UNITS[m]}" + (f"; {others}" if others else "")
    ax.set(xlabel=LABELS.get(x, x), ylabel=LABELS.get(y, y), title=title)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.32, 1.0), fontsize=8,
              title="verdict" if simulated else "predicted (no simulation)",
              facecolor="0.6", framealpha=1.0)  # a grey frame, so that the white markers show
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return [h.get_label() for h in handles]
