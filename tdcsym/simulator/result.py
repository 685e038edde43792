"""``SimResult``: one run's arrays and metrics, its verdict, P_error of (42) generated from the entry, and the bound
(41) per sample."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from functools import lru_cache

import numpy as np

from ..compiled import numeric
from ..control import NUMPY, diagonal_recursion, isotropic_recursion, recursion_matrix
from ..symeig import eigvalsh
from ..trajectory import follow_path
from .config import CHATTER_LIMIT, REASONS, SATURATION_LIMIT, SimConfig
from .inputs import KINEMATICS, _orientation_target, trajectory
from .layout import OUTPUT, _layouts, _split
from .structure import structure_of

REJECTION_WINDOW = 1.0  # s after a disturbance starts over which its rejection is measured


@dataclass(frozen=True)
class Rejection:
    """How a run rejects its disturbance (or payload change), from its ``onset`` (s) over the next ``window``
    (s, ``REJECTION_WINDOW`` or to the run's end): the Cartesian error's ``rms`` and ``peak`` there (m), the same
    rms over the window before the onset (``rms_before``, None at t = 0), and ``settling`` — the time (s) after
    the onset from which the error stays within the tracking tolerance (0 if it never leaves it; None if it has
    not come back by the window's end)."""

    onset: float
    """When the first disturbance (or the payload) starts (s)."""
    window: float
    """The window after the onset (s)."""
    rms: float
    """The Cartesian error's rms over the window (m)."""
    peak: float
    """Its largest value there (m)."""
    rms_before: float | None
    """The rms over the window before the onset (m); None at t = 0."""
    settling: float | None
    """Seconds after the onset from which the error stays within the tolerance (0: it never left; None: not back
    by the window's end)."""


@dataclass
class RunMetrics:
    """A run's scalar results (None if unstable) and its verdict: what a sweep keeps; ``SimResult`` adds the
    arrays per sample."""

    config: SimConfig
    """The configuration that ran."""
    stable: bool
    """Not lost (see ``verdict`` for what tracking means)."""
    reason: str
    """Why it was lost (``REASONS``), or empty."""
    t_unstable: float | None
    """When it was lost (s), or None."""
    rms_paper: float | None
    """P_error of (42) as printed: √Σ‖e_k‖² (no 1/N), over every sample or the ``metric_dt`` grid (m)."""
    rms: float | None
    """The true root mean square of ‖e_k‖ (m)."""
    max_error: float | None
    """The largest ‖e_k‖ (m)."""
    axis_rms: np.ndarray | None
    """The rms error per task coordinate."""
    chatter: float | None
    """Mean |τ_k − τ_{k−1}| / τ_max."""
    saturation: float | None
    """The fraction of joint samples at ±τ_max."""
    orientation_rms: float | None
    """The pose task's orientation error rms (rad), or None."""
    bound_max: float
    """The largest ‖I − D*⁻¹D̄*‖₂ of (41) along the run (NaN with ``bound=False``)."""
    alpha_range: tuple[float, float]
    """The α* interval (0, 2 λ_min(D*)/k_T) admissible by (41) for the whole run."""
    torque_rms: float | None
    """The torque's rms over joints and samples (N m): a law's noise sensitivity."""
    rejection: Rejection | None
    """How the disturbance is rejected (``Rejection``); None without one, or if unstable."""
    settle_time: float | None
    """From when on the position error stays within ``config.tolerance`` (s): 0.0 if it always does, None if it
    is outside at the run's end (or the run was lost)."""
    transient_peak: tuple[float, float] | None
    """(the largest position error before ``settle_time``, m; when, s): the start-up's worst, or the run's if it
    never settles; None for a run that stays within the tolerance throughout (or was lost)."""
    branch_change: float | None
    """The first time (s) the joints leave the branch of the desired path's inverse kinematics (continued from q0,
    at 200 points of the run; e.g. the mirrored elbow): farther than ``BRANCH_RAD`` from it in some joint. None if
    never, and for a redundant robot (its self-motion is no branch)."""

    @property
    def follows(self) -> bool:
        """Stable, and never farther from the path than ``config.tolerance`` (``SimConfig.track_tol``)."""
        return bool(self.stable and self.max_error is not None and self.max_error <= self.config.tolerance)

    @property
    def verdict(self) -> str:
        """"tracks", "drifts", "chatters", "saturated" or "lost" (thresholds in the package docstring)."""
        return verdict(self.stable, self.chatter, self.saturation, self.max_error, self.config.tolerance)


BRANCH_RAD = 0.5
"""How far (rad or m, in some joint) from the path's inverse kinematics a run counts as on another branch."""


@dataclass
class SimResult(RunMetrics):
    """Arrays per sample k (t, X, X_d, q, qd, tau, F, bound) and the metrics (None if unstable)."""

    t: np.ndarray
    """Sample times t_k (s), shape (N,)."""
    X: np.ndarray
    """Tool positions X_k (N, m)."""
    X_d: np.ndarray
    """Desired X_d(t_k) (N, m)."""
    q: np.ndarray
    """Joint positions (N, n)."""
    qd: np.ndarray
    """Joint velocities (N, n)."""
    tau: np.ndarray
    """Applied torques (N, n)."""
    F: np.ndarray
    """The law's Cartesian forces F_k (N, m)."""
    bound: dict
    """The bound (41) per sample by name: ``norm2`` (‖I − D*⁻¹D̄*‖₂), ``spectral_radius``, ``lambda_min_D_star``,
    ``alpha_max`` (2 λ_min(D*)/k_T), ``det_J``; NaN where not computed."""
    e_o: np.ndarray | None = None
    """The pose task's orientation error vex(R_d Rᵀ)/2 per sample, or None."""

    @property
    def position_error(self) -> np.ndarray:
        """‖X_d − X‖ of the tool position per sample (m), over the samples the run has (a lost run stops early)."""
        k = len(self.X)
        return np.linalg.norm(self.X_d[:k, :3] - self.X[:k, :3], axis=1)

    def startup_line(self) -> str | None:
        """The start-up in words, e.g. "start-up: 6.1 cm at 0.4 s, within 5 cm after 1.8 s"; None for a run that
        stays within the tolerance throughout (or was lost)."""
        if not self.stable:
            return None
        peak, tol = self.transient_peak, self.config.tolerance
        parts = []
        if peak is not None:
            settle = self.settle_time
            after = (f"within {100 * tol:.3g} cm after {settle:.2f} s" if settle is not None else
                     f"not back within {100 * tol:.3g} cm by the run's end")
            parts.append(f"start-up: {100 * peak[0]:.3g} cm at {peak[1]:.2f} s, {after}")
        if self.branch_change is not None:
            parts.append(f"the joints left the path's inverse-kinematics branch at t = {self.branch_change:.2f} s "
                         "(e.g. the mirrored elbow)")
        return "; ".join(parts) or None

    def __repr__(self) -> str:
        """One line: the verdict, the run's size and its main metrics (the arrays are attributes, not printed)."""
        c = self.config
        return (f"SimResult({self.verdict!r}, {c.controller} on {c.plant.name}, {len(self.t)} samples over "
                f"{c.duration:g} s, rms_paper={self.rms_paper!r}, max_error={self.max_error!r})")

    def summary(self) -> dict:
        """The run's metrics as plain JSON-able values (NaN and inf become None)."""
        keys = ("verdict", "follows", "stable", "reason", "t_unstable", "rms_paper", "rms", "max_error",
                "orientation_rms", "chatter", "saturation", "bound_max", "alpha_range", "torque_rms", "settle_time",
                "transient_peak", "branch_change")
        out = {k: getattr(self, k) for k in keys}
        out["rejection"] = None if self.rejection is None else asdict(self.rejection)
        c = self.config
        out["track_tol"] = c.tolerance
        skip = ("params", "robot", "trajectory", "disturbance")
        out["config"] = {k: getattr(c, k) for k in (f.name for f in fields(c)) if k not in skip}
        out["config"]["disturbance"] = None if c.disturbance is None else [
            {"kind": type(d).__name__, **asdict(d)} for d in c.disturbance]
        out["config"]["trajectory"] = None if c.trajectory is None else asdict(c.trajectory)
        if c.robot is None:
            out["config"]["mass_model"] = c.params.mass_model
        else:
            out["config"]["robot"] = {"name": c.robot.name, "digest": c.robot.digest(), "joints": c.robot.n}
        return _finite(out)


def verdict(stable: bool, chatter: float | None, saturation: float | None, max_error: float | None = None,
            track_tol: float | None = None) -> str:
    """The classification of a run, shared by the CLI, sweeps and paper_checks.

    Args:
        stable: not lost.
        chatter: mean |Δτ|/τ_max, or None.
        saturation: the fraction of samples at ±τ_max, or None.
        max_error: the largest Cartesian error (m), or None.
        track_tol: the tolerance of "tracks" (m); None: no "drifts".

    Returns:
        ``"lost"``, ``"saturated"``, ``"chatters"``, ``"drifts"`` (smooth but farther than ``track_tol`` from the
        path
        at some sample) or ``"tracks"``, in that order of precedence.
    """
    if not stable:
        return "lost"
    if saturation is not None and saturation > SATURATION_LIMIT:
        return "saturated"
    if chatter is not None and chatter > CHATTER_LIMIT:
        return "chatters"
    if max_error is not None and track_tol is not None and max_error > track_tol:
        return "drifts"
    return "tracks"


def _finite(x):
    """x with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.ndarray):
        return _finite(x.tolist())
    return x



@lru_cache(maxsize=1)
def _p_error_parts():
    """Entry 42 as code: the function of the sum and the summand (so the metric *is* the entry)."""
    import sympy as sp

    from tdcsym.derivations import EQUATIONS
    from tdcsym.derivations.performance import N, e_k

    rhs = EQUATIONS["42"].rhs
    (total,) = rhs.atoms(sp.Sum)
    s = sp.Dummy("s")
    return (sp.lambdify((s, N), rhs.xreplace({total: s}), "numpy"),
            sp.lambdify((e_k, N), total.function, "numpy"))


def p_error(e_norm: np.ndarray) -> float:
    """P_error of (42), generated from the entry (√Σ‖e_k‖², as printed: no 1/N).

    Args:
        e_norm: the samples' Cartesian error norms ‖X_d − X‖ (m).
    """
    outer, summand = _p_error_parts()
    n = len(e_norm)
    return float(outer(np.sum(summand(np.asarray(e_norm, dtype=float), n)), n))


def _metrics(config: SimConfig, t: np.ndarray, Xd: np.ndarray, y: dict) -> tuple[dict, dict]:
    """(the run's scalar results, the bound per sample) from the loop's outputs by name."""
    N = config.samples
    flags = y["flag"][:, 0].astype(int)
    bad = np.nonzero(flags)[0]
    stable = bad.size == 0
    k_bad = int(bad[0]) if bad.size else N
    bound = _bound(config, y)
    valid = slice(0, k_bad)
    err = Xd - y["X"]
    tmax = config.tau_max_vector
    metrics = dict(rms_paper=None, rms=None, max_error=None, axis_rms=None, chatter=None, saturation=None,
                   orientation_rms=None, torque_rms=None, rejection=None, settle_time=None,
                   transient_peak=None, branch_change=None)
    if stable:
        sq = np.sum(err**2, axis=1)
        dtau = np.abs(np.diff(y["tau"], axis=0))
        every = 1 if config.metric_dt is None else round(config.metric_dt / config.T)
        metrics.update(rms_paper=p_error(np.sqrt(sq[::every])), rms=float(np.sqrt(sq.mean())),
                       max_error=float(np.sqrt(sq.max())), axis_rms=np.sqrt(np.mean(err**2, axis=0)),
                       chatter=float(np.mean(dtau.mean(axis=0) / tmax)),
                       saturation=float(np.mean(np.abs(y["tau"]) >= tmax * (1 - 1e-12))))
        if "e_o" in y:
            metrics["orientation_rms"] = float(np.sqrt(np.mean(np.sum(y["e_o"] ** 2, axis=1))))
        metrics["torque_rms"] = float(np.sqrt(np.mean(y["tau"] ** 2)))
        metrics["rejection"] = rejection(config, t, np.sqrt(sq))
        metrics.update(_startup(config, t, Xd, y))
    metrics.update(stable=stable, reason="stable" if stable else REASONS[int(flags[k_bad])],
                   t_unstable=None if stable else float(t[k_bad]),
                   bound_max=float(np.max(bound["norm2"][valid])) if k_bad else float("nan"),
                   alpha_range=(0.0, float(np.min(bound["alpha_max"][valid]))) if k_bad else (0.0, float("nan")))
    return metrics, bound


def _startup(config: SimConfig, t: np.ndarray, Xd: np.ndarray, y: dict) -> dict:
    """The start-up of a stable run: ``settle_time``, ``transient_peak``, ``branch_change`` (RunMetrics)."""
    err = np.linalg.norm(Xd[:, :3] - y["X"][:, :3], axis=1)
    tol = config.tolerance
    outside = np.nonzero(err > tol)[0]
    settle = None if err[-1] > tol else (0.0 if len(outside) == 0 else float(t[outside[-1] + 1]))
    end = len(err) if settle is None else int(round(settle / config.T))
    k = int(np.argmax(err[:end])) if end else 0
    return dict(settle_time=settle, transient_peak=(float(err[k]), float(t[k])) if end else None,
                branch_change=_branch_change(config, t, y["q"]))


def _branch_change(config: SimConfig, t: np.ndarray, q: np.ndarray) -> float | None:
    if config.n != config.m:
        return None
    k = np.unique(np.linspace(0, len(t) - 1, 200).round().astype(int))
    path = _branch(config.plant, config.task, config.path, config.T, len(t),
                   None if config.task == "position" else tuple(_orientation_target(config).ravel()))
    if path is None:  # the desired path itself cannot be followed there: no branch to compare with
        return None
    off = np.nonzero(np.abs(q[k] - path).max(axis=1) > BRANCH_RAD)[0]
    return None if len(off) == 0 else float(t[k[off[0]]])


@lru_cache(maxsize=32)
def _branch(plant, task: str, path, T: float, N: int, R_d: tuple | None) -> np.ndarray | None:
    """The desired path's inverse kinematics (continued from q0) at the 200 points of a run of N samples that
    ``branch_change`` compares with: once per plant and path (a sweep's runs share it)."""
    k = np.unique(np.linspace(0, N - 1, 200).round().astype(int))
    t = k * T
    Xd = trajectory(SimConfig(robot=plant, task=task, trajectory=path, T=T, plant_dt=T), t)[0]
    num = numeric(plant, task, KINEMATICS)
    joints = plant.joints
    R = None if R_d is None else np.asarray(R_d).reshape(3, 3)
    try:
        return follow_path(num, np.asarray(plant.q0), Xd[:, :3], R, t, np.array([j.lower for j in joints]),
                           np.array([j.upper for j in joints]), "branch")
    except ValueError:
        return None


def onset(config: SimConfig) -> float | None:
    """When the first disturbance (or the payload) of ``config`` starts (s); None if it has none."""
    starts = [d.onset for d in config.disturbance or ()]
    if config.payload is not None:
        starts.append(config.payload[1])
    return min(starts) if starts else None


def rejection(config: SimConfig, t: np.ndarray, err: np.ndarray) -> Rejection | None:
    """The ``Rejection`` of a stable run.

    Args:
        config: the run's configuration (its disturbances and payload give the onset).
        t: the sample times (s).
        err: the Cartesian error norm per sample (m).

    Returns:
        None without a disturbance, or when it starts after the run's end.
    """
    t0 = onset(config)
    if t0 is None or t0 >= t[-1]:
        return None
    window = min(REJECTION_WINDOW, float(t[-1] - t0) + config.T)
    after = (t >= t0) & (t < t0 + window)
    before = (t < t0) & (t >= t0 - window)
    outside = np.nonzero(after & (err > config.tolerance))[0]
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == np.nonzero(after)[0][-1]:
        settling = None  # still outside the tolerance when the window ends
    else:
        settling = float(t[outside[-1] + 1] - t0)
    return Rejection(onset=float(t0), window=float(window), rms=float(np.sqrt(np.mean(err[after] ** 2))),
                     peak=float(err[after].max()), rms_before=float(np.sqrt(np.mean(err[before] ** 2)))
                     if before.any() else None, settling=settling)


def _result(config: SimConfig, t: np.ndarray, Xd: np.ndarray, out: np.ndarray) -> SimResult:
    y = _split_rows(out, _layouts(config.n, config.m, config.bound)["output"])
    metrics, bound = _metrics(config, t, Xd, y)
    return SimResult(config=config, t=t, X=y["X"], X_d=Xd, q=y["q"], qd=y["qd"], tau=y["tau"], F=y["F"],
                     bound=bound, e_o=y.get("e_o"), **metrics)


def _run_metrics(config: SimConfig, t: np.ndarray, Xd: np.ndarray, out: np.ndarray) -> RunMetrics:
    """The metrics-only path: the same numbers as ``_result``, from views of the outputs (nothing copied)."""
    layout = _layouts(config.n, config.m, config.bound)["output"]
    y = {name: rows.T for name, rows in _split(out, layout).items()}
    return RunMetrics(config=config, **_metrics(config, t, Xd, y)[0])


def _bound(config: SimConfig, y: dict) -> dict[str, np.ndarray]:
    """The bound (41) per sample: ‖A‖₂, ρ(A), λ_min(D*) (λ_min(Λ) for any robot), α*'s upper limit
    2 λ_min / max k_T and det J (the manipulability for a robot) — from the loop's closed forms (m = 3), or
    from its J D⁻¹ Jᵀ and J D⁻¹ K_T Jᵀ by ``symeig.eigvalsh`` (m = 6; numpy's ``eigvals`` for a general A)."""
    kT = config.kT_torque
    if not config.bound:  # not asked for: NaN, never a number that was not computed
        nan = np.full(len(y["det_J"]), np.nan)
        return {"norm2": nan, "spectral_radius": nan.copy(), "lambda_min_D_star": nan.copy(), "alpha_max": nan.copy(),
                "det_J": y["det_J"][:, 0]}
    if "lam_min" in y:
        lam, norm2, rho = y["lam_min"][:, 0], y["norm2"][:, 0], y["rho"][:, 0]
    else:
        m = config.m
        M = y["mobility"].reshape(-1, m, m).transpose(0, 2, 1)  # CasADi's column-major blocks
        B = y["gain"].reshape(-1, m, m).transpose(0, 2, 1)
        ok = np.isfinite(M).all(axis=(1, 2)) & np.isfinite(B).all(axis=(1, 2))
        lam, norm2, rho = (np.full(len(M), np.nan) for _ in range(3))
        mu = eigvalsh((M[ok] + M[ok].transpose(0, 2, 1)) / 2)
        lam[ok] = 1 / mu[:, -1]
        alpha = config.alpha_vector
        if structure_of(config).isotropic and isotropic_recursion(m):
            # as the loop's m = 3: A = I − α*k_T J D⁻¹ Jᵀ is symmetric, ‖A‖₂ = ρ(A) = max |1 − α*k_T μ| (one
            # symmetric eigenproblem per sample instead of three general ones)
            c = alpha[0] * kT[0]
            norm2[ok] = rho[ok] = np.maximum(np.abs(1 - c * mu[:, 0]), np.abs(1 - c * mu[:, -1]))
        else:
            A = recursion_matrix(B[ok], np.diag(alpha), m, NUMPY)  # I − B D̄*, D̄* = diag(α)
            # ‖A‖₂ = √λ_max(AᵀA) (σ_max to rounding: its square's error is ε relative); for a symmetric B and
            # A = I − B D̄* (checked on the entry), ρ(A) from the symmetric D̄*^½ B D̄*^½
            norm2[ok] = np.sqrt(np.maximum(eigvalsh(A.transpose(0, 2, 1) @ A)[:, -1], 0))
            if np.all(kT == kT[0]) and diagonal_recursion(m):
                root = np.sqrt(alpha)
                S = root[:, None] * (B[ok] + B[ok].transpose(0, 2, 1)) / 2 * root[None, :]
                lam_S = eigvalsh(S)
                rho[ok] = np.maximum(np.abs(1 - lam_S[:, 0]), np.abs(1 - lam_S[:, -1]))
            else:
                rho[ok] = np.abs(np.linalg.eigvals(A)).max(axis=1)
    return {"norm2": norm2, "spectral_radius": rho, "lambda_min_D_star": lam, "alpha_max": 2 * lam / kT.max(),
            "det_J": y["det_J"][:, 0]}


def _split_rows(out: np.ndarray, layout=OUTPUT) -> dict[str, np.ndarray]:
    """The loop's outputs by name, one row per sample."""
    return {name: rows.T.copy() for name, rows in _split(out, layout).items()}
