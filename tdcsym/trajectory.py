"""Desired tool paths for the simulator: ``Circle`` (the paper's experiment) and ``Waypoints``.

Both give X_d, Ẋ_d, Ẍ_d at sample times (arrays (N, 3)), and a fixed or given orientation R_d for the pose
task. ``check_path`` validates a path against a robot's workspace before a run: it follows the path with an
inverse-kinematics continuation from q0 and reports, in one line, the first time where the path leaves the
reachable set (no joint configuration within the limits reaches it) or crosses the singular set
(manipulability below ``MIN_MANIPULABILITY``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Circle", "Waypoints", "check_path", "follow_path", "MIN_MANIPULABILITY"]

MIN_MANIPULABILITY = 1e-4


def _vec3(v, what: str) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be 3 finite numbers, got {v!r}")
    return tuple(float(x) for x in a)


@dataclass(frozen=True)
class Circle:
    """A circle of ``radius`` (m) in the plane with unit normal ``normal``, one turn in ``period`` (s), through the
    start point X0 at t = 0: with a reference point p (the shoulder), u = normalize((X0 − p) − ((X0 − p)·n) n),
    w = n × u, centre c = X0 − ρu (or ``center``), θ(t) = 2πt/P, X_d = c + ρ(cos θ u + sin θ w); ``ramp`` seconds
    of constant angular acceleration at the start (the turn then lasts P + ramp/2)."""

    radius: float = 0.2
    normal: tuple[float, float, float] = (1.0, 1.0, 1.0)
    period: float = 10.0
    center: tuple[float, float, float] | None = None
    ramp: float = 0.0

    def __post_init__(self) -> None:
        for name in ("radius", "period"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"Circle.{name} must be a positive finite number, got {v!r}")
        n = np.asarray(_vec3(self.normal, "Circle.normal"))
        if np.linalg.norm(n) == 0:
            raise ValueError(f"Circle.normal must be a nonzero 3-vector, got {self.normal!r}")
        object.__setattr__(self, "normal", _vec3(self.normal, "Circle.normal"))
        if self.center is not None:
            object.__setattr__(self, "center", _vec3(self.center, "Circle.center"))
        if isinstance(self.ramp, bool) or not isinstance(self.ramp, (int, float)) or not math.isfinite(self.ramp) \
                or self.ramp < 0:
            raise ValueError(f"Circle.ramp must be a finite number >= 0, got {self.ramp!r}")

    @property
    def duration(self) -> float:
        return self.period + self.ramp / 2

    @property
    def size(self) -> float:
        """The path's radius (m): what "follows the path" is measured against."""
        return float(self.radius)

    def sample(self, t: np.ndarray, X0: np.ndarray, anchor: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """X_d, Ẋ_d, Ẍ_d at times ``t`` for a start point X0 and the reference point ``anchor``."""
        n = np.asarray(self.normal, dtype=float) / np.linalg.norm(self.normal)
        rel = X0 - anchor
        u = rel - (rel @ n) * n
        if np.linalg.norm(u) < 1e-12:
            raise ValueError(f"Circle.normal = {self.normal!r} is parallel to X0 − shoulder: no circle direction")
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
        rho = self.radius
        c = np.asarray(self.center, dtype=float) if self.center is not None else X0 - rho * u
        omega = 2 * math.pi / self.period
        t = np.asarray(t, dtype=float)
        if self.ramp > 0:
            a = omega / self.ramp
            in_ramp = t < self.ramp
            th = np.where(in_ramp, a * t**2 / 2, omega * (t - self.ramp / 2))
            thd = np.where(in_ramp, a * t, omega)
            thdd = np.where(in_ramp, a, 0.0)
        else:
            th, thd, thdd = omega * t, np.full_like(t, omega), np.zeros_like(t)
        # on (3, N) arrays, returned as (N, 3) views: numpy's loops then run along N, not along an axis of 3
        cs, sn = np.cos(th), np.sin(th)
        radial = np.multiply.outer(u, cs)
        radial += np.multiply.outer(w, sn)  # cos θ u + sin θ w
        tangent = np.multiply.outer(w, cs)
        tangent -= np.multiply.outer(u, sn)  # −sin θ u + cos θ w
        Xd = c[:, None] + rho * radial
        Xd_d = (rho * thd) * tangent
        Xd_dd = (rho * thdd) * tangent - (rho * thd**2) * radial
        return Xd.T, Xd_d.T, Xd_dd.T


@dataclass(frozen=True)
class Waypoints:
    """Positions ``X`` (K × 3, m) at increasing times ``t`` (K, s, t[0] = 0), joined by a cubic spline with zero
    velocity at both ends (clamped), so X_d is C², Ẋ_d continuous and Ẍ_d piecewise linear. ``R`` (3 × 3, optional)
    is the orientation held for the pose task (default: the tool's orientation at q0). The first waypoint should
    be where the tool is at q0 (``check_path`` says if it is not)."""

    t: tuple[float, ...]
    X: tuple[tuple[float, float, float], ...]
    R: tuple[tuple[float, float, float], ...] | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).reshape(-1)
        X = np.asarray(self.X, dtype=float)
        if t.size < 2 or X.shape != (t.size, 3) or not (np.all(np.isfinite(t)) and np.all(np.isfinite(X))):
            raise ValueError(f"Waypoints: t must be K >= 2 finite times and X K × 3 finite positions, got t of "
                             f"shape {t.shape} and X of shape {X.shape}")
        if t[0] != 0 or np.any(np.diff(t) <= 0):
            raise ValueError(f"Waypoints.t must start at 0 and increase strictly, got {t.tolist()}")
        object.__setattr__(self, "t", tuple(float(v) for v in t))
        object.__setattr__(self, "X", tuple(tuple(float(v) for v in row) for row in X))
        if self.R is not None:
            R = np.asarray(self.R, dtype=float)
            if R.shape != (3, 3) or np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0:
                raise ValueError(f"Waypoints.R must be a rotation matrix, got {self.R!r}")
            object.__setattr__(self, "R", tuple(tuple(float(v) for v in row) for row in R))

    @property
    def duration(self) -> float:
        return self.t[-1]

    @property
    def size(self) -> float:
        """The path's radius (m): the largest distance of a waypoint from their centroid."""
        X = np.asarray(self.X)
        return float(np.linalg.norm(X - X.mean(axis=0), axis=1).max())

    def _moments(self) -> np.ndarray:
        """Second derivatives at the knots of the clamped cubic spline (zero end slopes), per axis."""
        t, X = np.asarray(self.t), np.asarray(self.X)
        h = np.diff(t)
        K = len(t)
        A = np.zeros((K, K))
        rhs = np.zeros((K, 3))
        A[0, 0], A[0, 1] = 2 * h[0], h[0]
        rhs[0] = 6 * ((X[1] - X[0]) / h[0])
        A[-1, -2], A[-1, -1] = h[-1], 2 * h[-1]
        rhs[-1] = -6 * ((X[-1] - X[-2]) / h[-1])
        for i in range(1, K - 1):
            A[i, i - 1], A[i, i], A[i, i + 1] = h[i - 1], 2 * (h[i - 1] + h[i]), h[i]
            rhs[i] = 6 * ((X[i + 1] - X[i]) / h[i] - (X[i] - X[i - 1]) / h[i - 1])
        return np.linalg.solve(A, rhs)

    def sample(self, t: np.ndarray, X0: np.ndarray | None = None, anchor: np.ndarray | None = None):
        """X_d, Ẋ_d, Ẍ_d at times ``t`` (held at the last waypoint after its time); ``X0`` and ``anchor`` are unused
        (the waypoints are absolute), accepted so that every path samples alike.
        """
        knots, X = np.asarray(self.t), np.asarray(self.X)
        M = self._moments()
        t = np.clip(np.asarray(t, dtype=float), knots[0], knots[-1])
        i = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
        h = (knots[i + 1] - knots[i])[:, None]
        a, b = (knots[i + 1][:, None] - t[:, None]), (t[:, None] - knots[i][:, None])
        Mi, Mj, Xi, Xj = M[i], M[i + 1], X[i], X[i + 1]
        Xd = (Mi * a**3 + Mj * b**3) / (6 * h) + (Xi / h - Mi * h / 6) * a + (Xj / h - Mj * h / 6) * b
        Xd_d = (-Mi * a**2 + Mj * b**2) / (2 * h) - (Xi / h - Mi * h / 6) + (Xj / h - Mj * h / 6)
        Xd_dd = (Mi * a + Mj * b) / h
        return Xd, Xd_d, Xd_dd


def follow_path(num, q0: np.ndarray, X_d: np.ndarray, R_d: np.ndarray | None, t: np.ndarray,
                lower: np.ndarray, upper: np.ndarray, label: str) -> np.ndarray:
    """The joint path that follows X_d (and R_d, for the pose task) by damped Newton steps from q0.

    Args:
        num: compiled numerics with ``fk``, ``J`` and, for the pose task, ``orientation``.
        q0: the start configuration.
        X_d: the desired positions (K, 3).
        R_d: the desired rotations (K, 3, 3), or None for the position task.
        t: the times (s), for the error message.
        lower: the joint lower limits.
        upper: the joint upper limits.
        label: names the path in the error message.

    Returns:
        The joint path (K, n).

    Raises:
        ValueError: at the first time the path cannot be reached within the joint limits, or only at a
            manipulability below MIN_MANIPULABILITY (the singular set; ``num.manipulability``, or |det J| for the
            paper's arm).
    """
    q = np.array(q0, dtype=float)
    pose = R_d is not None
    measure = num.manipulability
    path = np.empty((len(t), len(q)))
    for k in range(len(t)):
        for _ in range(50):
            e = X_d[k] - num.fk(q)
            if pose:
                Re = R_d @ num.orientation(q).T
                e = np.concatenate([e, 0.5 * np.array([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]])])
            if np.linalg.norm(e) < 1e-9:
                break
            J = num.J(q)
            step = J.T @ np.linalg.solve(J @ J.T + 1e-8 * np.eye(len(e)), e)
            q = np.clip(q + step, lower, upper)
        else:
            raise ValueError(f"{label}: the path leaves the reachable set at t = {t[k]:.3f} s (X_d = "
                             f"{np.array2string(X_d[k], precision=4)}; residual {np.linalg.norm(e):.2e} after "
                             "50 Newton steps within the joint limits)")
        w = measure(q)
        if not w >= MIN_MANIPULABILITY:  # NaN too: the arm's measure where J is exactly singular
            where = "starts on the singular set" if k == 0 else f"crosses the singular set at t = {t[k]:.3f} s"
            raise ValueError(f"{label}: the path {where} (manipulability {w if w == w else 0.0:.2e} < "
                             f"{MIN_MANIPULABILITY:g} at q = {np.array2string(q, precision=4)})"
                             + ("; move q0 off it" if k == 0 else ""))
        path[k] = q
    return path


def check_path(num, q0: np.ndarray, X_d: np.ndarray, R_d: np.ndarray | None, t: np.ndarray,
               lower: np.ndarray, upper: np.ndarray, label: str) -> None:
    """``follow_path``'s checks alone (``num``, ``q0``, ``X_d``, ``R_d``, ``t``, ``lower``, ``upper``, ``label``
    as there).

    Raises:
        ValueError: where the path is unreachable or singular.
    """
    follow_path(num, q0, X_d, R_d, t, lower, upper, label)
