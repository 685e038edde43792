"""``python -m tdcsym.simulate``: one run from the command line, its verdict, the bound and an optional figure."""

from __future__ import annotations

import sys

import numpy as np

from .. import cache
from ..control import CONTROLLERS, KT_ON
from ..kinematics import TASKS
from ..params import ArmParameters
from ..robot import Robot
from .config import ACCEL, PHYSICS, SimConfig
from .dispatch import simulate
from .result import SimResult

# --- command line ----------------------------------------------------------------------------------

def scene_frame(result: SimResult) -> np.ndarray | str:
    """An offscreen frame (H, W, 3) of a MuJoCo run's scene at its last sample, or one line saying why there is
    none (no OpenGL for MuJoCo here: ``MUJOCO_GL=egl`` or ``osmesa`` picks a headless one).

    Args:
        result: a run with ``physics="mujoco"``.
    """
    from .._mjcf import mujoco_module
    from .mujoco_loop import mujoco_model

    mujoco = mujoco_module()
    model, qadr, _ = mujoco_model(result.config)
    data = mujoco.MjData(model)
    data.qpos[qadr] = result.q[-1]
    mujoco.mj_forward(model, data)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = np.mean(result.X_d[:, :3], axis=0)
    camera.distance = 4 * float(np.ptp(result.X_d[:, :3], axis=0).max()) + 0.5
    camera.azimuth, camera.elevation = 135, -25
    try:
        with mujoco.Renderer(model, 300, 400) as renderer:
            renderer.update_scene(data, camera=camera)
            return renderer.render()
    except Exception as err:  # noqa: BLE001 — GL fails in many ways (no display, no EGL, no OSMesa): say which, go on
        why = " ".join(str(err).split())[:160]
        return f"scene not rendered ({type(err).__name__}: {why}); MUJOCO_GL=egl or osmesa picks a headless OpenGL"


def plot(result: SimResult, path: str) -> None:
    """The paper's Figs. 6/7/11 for one run (circle tracking, joint torques, axis errors), saved to ``path``.

    Args:
        result: the run.
        path: the figure's file (its suffix picks the format).
    """
    from matplotlib.figure import Figure  # saved without pyplot: the user's backend is left alone

    c = result.config
    frame = scene_frame(result) if c.physics == "mujoco" else None
    if isinstance(frame, str):
        print(frame, file=sys.stderr)
        frame = None
    panels = 3 if frame is None else 4
    fig = Figure(figsize=(13 if frame is None else 17, 4.2))
    ax = fig.add_subplot(1, panels, 1, projection="3d")
    ax.plot(*result.X_d.T, "k--", lw=1, label="desired")
    ax.plot(*result.X.T, "C0", lw=1.2, label="actual")
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title="circle tracking")
    ax.legend(fontsize=8, loc="upper right")  # "best" searches every point of a long run, and warns
    ax2 = fig.add_subplot(1, panels, 2)
    ax2.plot(result.t, result.tau, lw=0.8)
    ax2.set(xlabel="t (s)", ylabel="τ (N m or N)", title="joint torques")
    ax2.legend([f"τ{i + 1}" for i in range(result.tau.shape[1])], fontsize=8, loc="upper right")
    ax3 = fig.add_subplot(1, panels, 3)
    ax3.plot(result.t, result.X_d - result.X, lw=0.8)
    ax3.set(xlabel="t (s)", ylabel="error (m)", title="axis errors")
    ax3.legend(["x", "y", "z"], fontsize=8, loc="upper right")
    status = (f"{result.verdict}, rms_paper = {result.rms_paper:.4f}" if result.stable
              else f"UNSTABLE at t = {result.t_unstable:.2f} s ({result.reason})")
    if result.orientation_rms is not None:
        status += f", orientation rms = {result.orientation_rms:.4f} rad"
    if frame is not None:
        ax4 = fig.add_subplot(1, panels, 4)
        ax4.imshow(frame)
        ax4.set_axis_off()
        ax4.set_title(f"MuJoCo scene at t = {result.t[len(result.q) - 1]:.2f} s")
    fig.suptitle(f"{c.controller}: T = {c.T:g} s, α* = {c.alpha}, k_T = {c.kT}; {status}"
                 + (" (MuJoCo plant)" if c.physics == "mujoco" else ""))
    fig.tight_layout()
    fig.savefig(path, dpi=110)


# 1: an internal failure, 2: a user error
EXIT_CODES = {"tracks": 0, "drifts": 3, "chatters": 4, "saturated": 5, "lost": 6}


def bound_line(res: SimResult, alpha_lower: float | None = None) -> str | None:
    """The bound (41) of the run ``res`` as one line (None for PD, which has no D̄*).

    Enough digits to tell a value just below 1 from 1; the paper's J⁻ᵀ form for a square Jacobian, J D⁻¹ K_T Jᵀ for
    a redundant robot; with ``alpha_lower`` the lag model's lower α* limit (entry 41L) beside it.
    """
    cfg = res.config
    if cfg.controller == "pd":
        return None
    if not cfg.bound:
        return "bound (41): not computed (--no-bound)"
    b = res.bound_max
    gap = abs(b - 1) if np.isfinite(b) else 1.0  # 0.99999756 must not print as 1.0000
    digits = 4 if gap >= 1e-3 else min(12, 2 - int(np.floor(np.log10(gap or 1e-16))))
    square = cfg.n == cfg.m
    form = "‖I − D*⁻¹J⁻ᵀK_TJᵀD̄*‖₂" if square else "‖I − J D⁻¹K_T Jᵀ D̄*‖₂ (Λ⁻¹ = J D⁻¹ Jᵀ)"
    verdict41 = "< 1" if b < 1 else "≥ 1" if b >= 1 else "not computed"
    head = f"bound (41): max {form} = {b:.{digits}f} ({verdict41}); "
    model = f" (of the controller's model: the {cfg.payload[0]:g} kg payload is not in it)" if cfg.payload else ""
    if not isinstance(cfg.alpha, tuple):
        # d samples of delay: z^(d+1) − z^d + c, Schur stable iff c < 2 sin(π/(2(2d+1))) (lemma 41d); d = 0 is (41)
        high = res.alpha_range[1] * np.sin(np.pi / (2 * (2 * cfg.delay + 1)))
        which = f"with {cfg.delay} sample(s) of delay (lemma 41d)" if cfg.delay else "for the whole run"
        low = f"{alpha_lower:.4f} (lag model, 41L)" if alpha_lower is not None else "0"
        if alpha_lower is not None and alpha_lower >= high:
            return head + (f"no α* is admissible {which}: the lag model's lower limit {alpha_lower:.4f} (41L) is above "
                           f"the upper {high:.4f}{model}")
        return head + f"α* admissible {which}: {low} < α* < {high:.4f}{model}"
    lam = res.bound["lambda_min_D_star"]
    low = f"{np.nanmin(lam):.4f}" if np.isfinite(lam).any() else "not computed"
    return head + f"min λ_min(D*) over the run {low} (D̄* diagonal)"


def parser(prog: str, description: str, epilog: str, plot: bool = True):
    """The options of one configuration (every ``SimConfig`` knob, its default in ``--help``), shared by
    ``simulate`` and ``stability``.

    Args:
        prog: the command's name.
        description: its description.
        epilog: its epilog (exit codes).
        plot: offer ``--plot FILE``.
    """
    from ..cli import PLOT_SUFFIXES, Parser

    d = SimConfig()
    ap = Parser(prog=prog, description=description, epilog=epilog)
    ap.add_argument("--controller", default=d.controller, choices=CONTROLLERS,
                    help="the law: pd, tdc (27), dob_nonmodel (18)-(20), dob_model (14), tdc_model (26)")
    ap.add_argument("--T", type=float, default=d.T, help="sampling time T (s); a whole multiple of --plant-dt")
    ap.add_argument("--alpha", type=float, nargs="+", default=[d.alpha],
                    help="constant inertia α* (kg), or m values: the diagonal of D̄* for a robot's task")
    ap.add_argument("--kT", type=float, nargs="+", default=[d.kT], help="torque constant k_T (1 or n values)")
    ap.add_argument("--Kp", type=float, default=d.Kp, help="proportional gain K_P (1/s²), eq. (6)")
    ap.add_argument("--Kd", type=float, default=d.Kd, help="derivative gain K_D (1/s), eq. (6)")
    ap.add_argument("--period", type=float, default=d.period, help="the circle's period (s): one turn")
    ap.add_argument("--radius", type=float, default=d.radius, help="the circle's radius (m)")
    ap.add_argument("--normal", type=float, nargs=3, default=list(d.normal), metavar=("NX", "NY", "NZ"),
                    help="the circle plane's normal")
    ap.add_argument("--center", type=float, nargs=3, default=None, metavar=("CX", "CY", "CZ"),
                    help="the circle's centre (m); default: the tool's start point minus radius along the plane")
    ap.add_argument("--waypoints", metavar="FILE.csv",
                    help="follow these waypoints instead of the circle: rows t,x,y,z (s, m; t from 0, increasing; "
                         "a header line allowed), joined by a clamped cubic spline")
    ap.add_argument("--ramp", type=float, default=d.ramp, help="seconds of constant angular acceleration at start")
    ap.add_argument("--duration", type=float, default=None,
                    help="the run's length (s); default one turn (period + ramp/2)")
    ap.add_argument("--plant-dt", type=float, default=d.plant_dt, help="the plant's RK4 step (s)")
    ap.add_argument("--track-tol", type=float, default=None,
                    help="the largest error (m) of a run that tracks; default a quarter of the path's radius")
    ap.add_argument("--accel", default=d.accel, choices=ACCEL,
                    help="Ẍ(t−T): the difference (Ẋ_k − Ẋ_k−1)/T, the plant's exact acceleration, or the difference "
                         "low-pass filtered (--accel-cutoff)")
    ap.add_argument("--memory", default=d.memory, choices=("commanded", "applied", "torque"),
                    help="the F(t−T) the law remembers: its own command, the applied (saturated) force, or "
                         "J⁻ᵀτ_applied (k_T compounds)")
    ap.add_argument("--start", default=d.start, choices=("zero", "gravity", "orbit"),
                    help="zero: at rest, F(−T) = 0 (the paper's); gravity: at rest, F(−T) holding gravity at q0; "
                         "orbit: on the path, at the loop's nominal state (a run without its start-up; a periodic "
                         "circle)")
    ap.add_argument("--kT-on", default=d.kT_on, choices=KT_ON, help="k_T on the torque (28k) or the command (27k)")
    ap.add_argument("--mass-model", default=d.params.mass_model, choices=("rod", "point"),
                    help="the paper's arm: uniform rods or point masses at the link ends")
    ap.add_argument("--mass-error", type=float, default=d.mass_error,
                    help="relative mass error of the model-based laws' nominal model")
    ap.add_argument("--q0", type=float, nargs="+", default=None,
                    help="start configuration (rad or m, one per joint); default Table 1's, or the robot's")
    ap.add_argument("--max-samples", type=int, default=d.max_samples, help="refuse longer runs")
    ap.add_argument("--max-substeps", type=int, default=d.max_substeps,
                    help="refuse a T / plant-dt ratio above this (RK4 steps per sample)")
    ap.add_argument("--max-memory-mb", type=float, default=d.max_memory_mb,
                    help="refuse a run whose recorded arrays would exceed this (MB)")
    ap.add_argument("--metric-dt", type=float, default=None,
                    help="the sampling of P_error (42) and the rms (s, a whole multiple of T); default T")
    ap.add_argument("--no-bound", dest="bound", action="store_false",
                    help="leave the bound (41) out of the loop (the same run; ~12%% faster)")
    ap.add_argument("--urdf", metavar="FILE", help="simulate this robot instead of the paper's arm")
    ap.add_argument("--tip", metavar="LINK", help="with --urdf or --mjcf: the chain's last link (default: the one "
                                                  "moving leaf, grippers skipped)")
    ap.add_argument("--physics", default=d.physics, choices=PHYSICS,
                    help="the plant: tdcsym's own equations, or MuJoCo stepping them (needs tdcsym[mujoco])")
    ap.add_argument("--mjcf", metavar="FILE",
                    help="a MuJoCo scene as the plant (implies --physics mujoco; its timestep must be --plant-dt); "
                         "without --urdf the robot is read from it too")
    ap.add_argument("--task", default=d.task, choices=TASKS, help="position (m = 3) or pose (m = 6)")
    dis = ap.add_argument_group("disturbances, measurement and computation (what a DOB is for)")
    dis.add_argument("--step", metavar="TIME:VALUE[,…]", action="append", default=[],
                     help="a step disturbance of VALUE (one, or one per joint / task coordinate) from TIME s on")
    dis.add_argument("--sine", metavar="AMPLITUDE[,…]:FREQ[:PHASE]", action="append", default=[],
                     help="a sinusoidal disturbance, FREQ in Hz, PHASE in rad")
    dis.add_argument("--chirp", metavar="AMPLITUDE[,…]:F0:F1:DURATION", action="append", default=[],
                     help="a linear chirp from F0 to F1 Hz over DURATION s")
    dis.add_argument("--task-space", action="store_true",
                     help="the disturbances are task forces F_dis (N; eq. 3), not joint torques τ_dis (N·m; eq. 1)")
    dis.add_argument("--payload", metavar="MASS:TIME", help="a point mass (kg) at the tool from TIME s on")
    dis.add_argument("--noise-q", type=float, nargs="+", default=[d.noise_q], metavar="STD",
                     help="Gaussian noise on the measured q (rad; 1 or n values)")
    dis.add_argument("--noise-qd", type=float, nargs="+", default=[d.noise_qd], metavar="STD",
                     help="Gaussian noise on the measured q̇ (rad/s; 1 or n values)")
    dis.add_argument("--quantization", type=int, default=d.quantization, metavar="COUNTS",
                     help="an encoder of COUNTS per revolution on the measured q")
    dis.add_argument("--delay", type=int, default=d.delay, metavar="SAMPLES",
                     help="computation delay: the torque reaches the plant SAMPLES samples late")
    dis.add_argument("--seed", type=int, default=d.seed, help="the noise's seed")
    dis.add_argument("--accel-cutoff", type=float, default=d.accel_cutoff, metavar="HZ",
                     help="with --accel filtered: the first-order low-pass cutoff of the Ẍ(t−T) estimate")
    ap.add_argument("--K-null", type=float, default=d.K_null, help="redundant robots: null-space posture gain")
    ap.add_argument("--k-q", type=float, default=d.k_q, help="redundant robots: null-space damping gain")
    if plot:
        ap.add_argument("--plot", metavar="FILE.png", help=f"write a figure ({', '.join(PLOT_SUFFIXES)})")
    ap.add_argument("--json", action="store_true", help="print the summary as JSON")
    if plot:  # simulate: the sampled-data test beside the run
        ap.add_argument("--no-stability", dest="stability", action="store_false",
                        help="skip the sampled-data stability test printed beside the run")
    return ap


def _disturbances(a) -> tuple:
    """The --step, --sine, --chirp options as ``tdcsym.disturbance`` objects, their fields in the metavars' order
    (a comma makes a value one per joint); ValueError names the option."""
    from ..disturbance import Chirp, Sine, Step

    def values(text: str) -> list:
        return [tuple(float(x) for x in part.split(",")) if "," in part else float(part) for part in text.split(":")]

    space = "task" if a.task_space else "joint"
    out = []
    for flag, texts, kind, form, parts in (("--step", a.step, Step, "TIME:VALUE", (2,)),
                                           ("--sine", a.sine, Sine, "AMPLITUDE:FREQ[:PHASE]", (2, 3)),
                                           ("--chirp", a.chirp, Chirp, "AMPLITUDE:F0:F1:DURATION", (4,))):
        for text in texts:
            try:
                if text.count(":") + 1 not in parts:
                    raise ValueError(f"expects {form}")
                out.append(kind(*values(text), space=space))
            except ValueError as err:
                raise ValueError(f"{flag} {text!r}: {err}") from None
    return tuple(out)


def _waypoints(path: str):
    """``--waypoints FILE.csv`` as ``Waypoints`` (rows t,x,y,z; a header line allowed); UsageError names the file."""
    from ..cli import UsageError
    from ..trajectory import Waypoints

    try:
        with open(path, encoding="utf-8") as fh:
            lines = [line.strip() for line in fh if line.strip()]
        rows = []
        for k, line in enumerate(lines):
            try:
                rows.append([float(v) for v in line.split(",")])
            except ValueError:
                if k:  # only the first line may be a header
                    raise ValueError(f"line {k + 1} is not t,x,y,z: {line!r}") from None
        if any(len(r) != 4 for r in rows):
            raise ValueError("every row must be t,x,y,z")
        return Waypoints(tuple(r[0] for r in rows), tuple(tuple(r[1:]) for r in rows))
    except (OSError, ValueError) as err:
        raise UsageError(f"--waypoints {path!r}: {err}") from None


def config_from_args(a) -> SimConfig:
    """The ``SimConfig`` of parsed ``parser`` options; a bad value raises ``UsageError`` (one line), before any
    work. A robot's chain is named on stderr."""
    from ..cli import UsageError

    if a.tip and not (a.urdf or a.mjcf):
        raise UsageError("--tip needs --urdf FILE or --mjcf FILE")
    if (a.urdf or a.mjcf) and a.mass_model != "rod":
        raise UsageError(f"--mass-model {a.mass_model} is the paper's arm's; a URDF robot's masses are its own")
    try:
        robot = Robot.from_urdf(a.urdf, tip=a.tip) if a.urdf else None
    except (ValueError, OSError) as err:
        raise UsageError(f"--urdf {a.urdf!r}: {err}") from None
    if a.mjcf and robot is None:
        try:
            robot = Robot.from_mjcf(a.mjcf, tip=a.tip)
        except (ValueError, OSError, ImportError) as err:
            raise UsageError(f"--mjcf {a.mjcf!r}: {err}") from None
    params = ArmParameters(mass_model=a.mass_model)
    try:
        if a.q0 is not None:
            if robot is not None:
                robot = robot.with_q0(a.q0)
            elif len(a.q0) != 3:
                raise ValueError(f"--q0 needs 3 values for the paper's arm, got {len(a.q0)}")
            else:
                params = ArmParameters(mass_model=a.mass_model, q0=tuple(a.q0))
    except ValueError as err:
        raise UsageError(f"--q0 {' '.join(map(str, a.q0))}: {err}") from None
    if robot is not None:
        print(f"robot {robot.chain()}", file=sys.stderr)
    try:
        disturbance = _disturbances(a) or None
        payload = None
        if a.payload is not None:
            mass, _, time = a.payload.partition(":")
            payload = (float(mass), float(time or 0.0))
            if not time:
                print(f"payload {float(mass):g} kg attached at t = 0 s (--payload MASS:TIME attaches it later)",
                      file=sys.stderr)
    except ValueError as err:
        raise UsageError(str(err) if str(err).startswith("--") else f"--payload {a.payload!r}: {err}") from None
    if not (a.step or a.sine or a.chirp) and a.task_space:
        raise UsageError("--task-space needs a --step, --sine or --chirp")
    path = _waypoints(a.waypoints) if a.waypoints else None
    try:
        config = SimConfig(controller=a.controller, T=a.T, alpha=a.alpha[0] if len(a.alpha) == 1 else tuple(a.alpha),
                           kT=a.kT[0] if len(a.kT) == 1 else tuple(a.kT), Kp=a.Kp, Kd=a.Kd, period=a.period,
                           radius=a.radius, normal=tuple(a.normal), ramp=a.ramp, t_end=a.duration,
                           track_tol=a.track_tol, plant_dt=a.plant_dt, accel=a.accel, memory=a.memory, start=a.start,
                           kT_on=a.kT_on,
                           mass_error=a.mass_error, params=params, max_samples=a.max_samples, bound=a.bound,
                           robot=robot, task=a.task, K_null=a.K_null, k_q=a.k_q, disturbance=disturbance,
                           payload=payload, noise_q=a.noise_q[0] if len(a.noise_q) == 1 else tuple(a.noise_q),
                           noise_qd=a.noise_qd[0] if len(a.noise_qd) == 1 else tuple(a.noise_qd),
                           quantization=a.quantization, delay=a.delay, seed=a.seed, accel_cutoff=a.accel_cutoff,
                           center=None if a.center is None else tuple(a.center), trajectory=path,
                           max_substeps=a.max_substeps, max_memory_mb=a.max_memory_mb, metric_dt=a.metric_dt,
                           physics=a.physics, mjcf=a.mjcf)
        if config.physics == "mujoco":  # the scene read and its joints matched before the run
            from .mujoco_loop import mujoco_model

            mujoco_model(config)
    except ValueError as err:
        raise UsageError(str(err)) from None
    # an option that would do nothing is a slip: refused (the API allows it, e.g. to share one compiled loop)
    for d in config.disturbance or ():
        if d.onset >= config.duration:
            raise UsageError(f"--{type(d).__name__.lower()}: it starts at t = {d.onset:g} s, at or after the run's "
                             f"end (t = {config.duration:g} s): it would do nothing")
    if config.payload is not None and config.payload[1] >= config.duration:
        raise UsageError(f"--payload {a.payload}: attached at t = {config.payload[1]:g} s, at or after the run's "
                         f"end (t = {config.duration:g} s): it would do nothing")
    return config


def build_parser():
    """The parser of ``python -m tdcsym.simulate`` (``--help`` and the documentation's CLI reference)."""
    from ..cli import prog

    return parser(prog("tdcsym.simulate"), "Run one closed-loop simulation (PD, TDC or a DOB in Cartesian space) of "
                  "the paper's arm or any URDF robot, and print its verdict and the bound (41).",
                  "Exit codes, by verdict: " + ", ".join(f"{c} {v}" for v, c in EXIT_CODES.items())
                  + "; 2 a bad option or value (one line on stderr, before the run); 130 interrupted.")


def main(argv: list[str] | None = None) -> int:
    """``python -m tdcsym.simulate``: parse ``argv`` (default ``sys.argv[1:]``), validate, run once, print; the
    exit code says the verdict (``EXIT_CODES``).
    """
    import json

    from ..cli import PLOT_SUFFIXES, UsageError, check_file, guard

    ap = build_parser()
    prog = ap.prog
    a = ap.parse_args(argv)

    def work() -> int:
        cfg = config_from_args(a)
        plot_path = check_file(a.plot, "--plot", PLOT_SUFFIXES) if a.plot else None
        cache.cache_dir()  # an unsafe cache is refused before the work
        try:
            res = simulate(cfg)
        except ValueError as err:  # the path leaves the workspace (checked before the run)
            raise UsageError(str(err)) from None
        summary = res.summary()
        test = None
        from ..stability import explain, path_lower_limit, sampled_stability

        if a.stability:
            try:
                test = sampled_stability(cfg)
            except ValueError as err:  # the desired path cannot be followed by inverse kinematics
                print(f"{prog}: sampled-data test skipped: {err}", file=sys.stderr)
        if test is not None:
            summary["sampled_stability"] = test.summary()
        if a.json:
            print(json.dumps(summary, indent=1, allow_nan=False))
        else:
            if res.stable:
                orientation = (f", orientation rms = {res.orientation_rms:.5f} rad"
                               if res.orientation_rms is not None else "")
                print(f"{res.verdict}: rms_paper (42) = {res.rms_paper:.5f}, rms = {res.rms:.6f} m, "
                      f"max error = {res.max_error:.5f} m{orientation}, chatter = {res.chatter:.5f}, "
                      f"saturation = {res.saturation:.3f}")
                startup = res.startup_line()
                if startup is not None:
                    print(startup)
            else:
                print(f"lost (unstable): {res.reason} at t = {res.t_unstable:.3f} s")
            rej = res.rejection
            if rej is not None:
                settle = "not back within tolerance" if rej.settling is None else f"settling {rej.settling:.3f} s"
                before = "" if rej.rms_before is None else f" (before: {rej.rms_before:.6f} m)"
                print(f"rejection from t = {rej.onset:g} s over {rej.window:g} s: rms = {rej.rms:.6f} m{before}, "
                      f"peak = {rej.peak:.5f} m, {settle}; torque rms = {res.torque_rms:.3f} N·m")
            # the lag model's lower limit at the test's own points: the same line with and without the test
            lower = test.alpha_lower if test is not None else (
                path_lower_limit(cfg) if cfg.bound and not cfg.extras.payload and res.stable else None)
            line = bound_line(res, lower)
            if line is not None:
                print(line)
            if test is not None:
                # the test linearises tdcsym's plant: on MuJoCo's it is a prediction for another engine's plant
                print(("on tdcsym's plant (the run is MuJoCo's): " if cfg.physics == "mujoco" else "") + test.line())
                why = explain(res, test)
                if why is not None:
                    print(why)
        if plot_path:
            plot(res, str(plot_path))
            print(f"wrote {plot_path}", file=sys.stderr if a.json else sys.stdout)
        return EXIT_CODES[res.verdict]

    return guard(prog, work)
