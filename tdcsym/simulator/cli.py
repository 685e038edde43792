"""``python -m tdcsym.simulate``: one run from the command line, its verdict, the bound and an optional figure."""

from __future__ import annotations

import sys

import numpy as np

from .. import cache
from ..control import CONTROLLERS, KT_ON
from ..kinematics import TASKS
from ..params import ArmParameters
from ..robot import Robot
from .config import SimConfig
from .result import SimResult
from .run import simulate

# --- command line ----------------------------------------------------------------------------------

def plot(result: SimResult, path: str) -> None:
    """The paper's Figs. 6/7/11 for one run: circle tracking, joint torques, axis errors."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = result.config
    fig = plt.figure(figsize=(13, 4.2))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    ax.plot(*result.X_d.T, "k--", lw=1, label="desired")
    ax.plot(*result.X.T, "C0", lw=1.2, label="actual")
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title="circle tracking")
    ax.legend(fontsize=8)
    ax2 = fig.add_subplot(1, 3, 2)
    ax2.plot(result.t, result.tau, lw=0.8)
    ax2.set(xlabel="t (s)", ylabel="τ (N m or N)", title="joint torques")
    ax2.legend([f"τ{i + 1}" for i in range(result.tau.shape[1])], fontsize=8)
    ax3 = fig.add_subplot(1, 3, 3)
    ax3.plot(result.t, result.X_d - result.X, lw=0.8)
    ax3.set(xlabel="t (s)", ylabel="error (m)", title="axis errors")
    ax3.legend(["x", "y", "z"], fontsize=8)
    status = (f"rms_paper = {result.rms_paper:.4f}" if result.stable
              else f"UNSTABLE at t = {result.t_unstable:.2f} s ({result.reason})")
    fig.suptitle(f"{c.controller}: T = {c.T:g} s, α* = {c.alpha}, k_T = {c.kT}; {status}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    import json

    from ..cli import PLOT_SUFFIXES, Parser, UsageError, check_file, guard

    prog = "python -m tdcsym.simulate"
    ap = Parser(prog=prog, description="Run one closed-loop simulation.")
    ap.add_argument("--controller", default="tdc", choices=CONTROLLERS)
    ap.add_argument("--T", type=float, default=0.001, help="sampling time (s)")
    ap.add_argument("--alpha", type=float, nargs="+", default=[1.0],
                    help="constant inertia α* (or m values: the diagonal of D̄* for a robot's task)")
    ap.add_argument("--kT", type=float, nargs="+", default=[1.0], help="torque constant (1 or 3 values)")
    ap.add_argument("--period", type=float, default=10.0)
    ap.add_argument("--accel", default="difference", choices=("difference", "exact"))
    ap.add_argument("--memory", default="commanded", choices=("commanded", "applied", "torque"))
    ap.add_argument("--kT-on", default="torque", choices=KT_ON, help="k_T on the torque (28k) or the command (27k)")
    ap.add_argument("--mass-model", default="rod", choices=("rod", "point"))
    ap.add_argument("--max-samples", type=int, default=SimConfig.max_samples, help="refuse longer runs")
    ap.add_argument("--urdf", metavar="FILE", help="simulate this robot instead of the paper's arm")
    ap.add_argument("--tip", metavar="LINK", help="with --urdf: the chain's last link")
    ap.add_argument("--task", default="position", choices=TASKS, help="position (m = 3) or pose (m = 6)")
    ap.add_argument("--radius", type=float, default=0.2, help="circle radius (m)")
    ap.add_argument("--plot", metavar="FILE.png", help=f"figure ({', '.join(PLOT_SUFFIXES)})")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)

    def work() -> int:
        if a.tip and not a.urdf:
            raise UsageError("--tip needs --urdf FILE")
        try:
            robot = Robot.from_urdf(a.urdf, tip=a.tip) if a.urdf else None
        except ValueError as err:
            raise UsageError(f"--urdf {a.urdf!r}: {err}") from None
        try:
            cfg = SimConfig(controller=a.controller, T=a.T, alpha=a.alpha[0] if len(a.alpha) == 1 else tuple(a.alpha),
                            kT=a.kT[0] if len(a.kT) == 1 else tuple(a.kT), period=a.period, accel=a.accel,
                            memory=a.memory, kT_on=a.kT_on, params=ArmParameters(mass_model=a.mass_model),
                            max_samples=a.max_samples, robot=robot, task=a.task, radius=a.radius)
        except ValueError as err:
            raise UsageError(str(err)) from None
        plot_path = check_file(a.plot, "--plot", PLOT_SUFFIXES) if a.plot else None
        cache.cache_dir()  # an unsafe cache is refused before the work
        try:
            res = simulate(cfg)
        except ValueError as err:  # the path leaves the workspace (checked before the run)
            raise UsageError(str(err)) from None
        summary = res.summary()
        if a.json:
            print(json.dumps(summary, indent=1, allow_nan=False))
        else:
            if res.stable:
                print(f"{res.verdict}: rms_paper (42) = {res.rms_paper:.5f}, rms = {res.rms:.6f} m, "
                      f"max error = {res.max_error:.5f} m, chatter = {res.chatter:.5f}, "
                      f"saturation = {res.saturation:.3f}")
            else:
                print(f"lost (unstable): {res.reason} at t = {res.t_unstable:.3f} s")
            scalar = not isinstance(cfg.alpha, tuple)
            print(f"bound (41): max ‖I − D*⁻¹J⁻ᵀK_TJᵀD̄*‖₂ = {res.bound_max:.4f} "
                  f"({'< 1' if res.bound_max < 1 else '≥ 1'}); "
                  + (f"α* admissible for the whole run: 0 < α* < {res.alpha_range[1]:.4f}" if scalar else
                     f"min λ_min(D*) over the run {np.nanmin(res.bound['lambda_min_D_star']):.4f} (D̄* diagonal)"))
        if plot_path:
            plot(res, str(plot_path))
            print(f"wrote {plot_path}", file=sys.stderr if a.json else sys.stdout)
        return 0

    return guard(prog, work)
