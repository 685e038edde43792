"""Disturbances acting on the plant: joint torques τ_dis (the paper's (1)) or task forces F_dis (its (3)).

Each disturbance is sampled on the control grid and held over a sample (zero-order hold), like the torque;
the plant receives τ + τ_dis + Jᵀ(q)F_dis (with (1)'s sign: D q̈ + C + G = τ + τ_dis). ``value`` and
``amplitude`` are one number (every joint or task coordinate) or one per joint (``space="joint"``, n values)
or per task coordinate (``space="task"``, m values: 3 for the position task, 6 for the pose task, N and N·m).
Several disturbances in a tuple add up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Chirp", "Disturbance", "Samples", "Sine", "Step", "sampled"]

SPACES = ("joint", "task")


def _finite(name: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer) or not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {v!r}")
    return float(v)


def _values(name: str, v) -> tuple[float, ...]:
    """One number or a sequence of finite numbers, stored as a tuple."""
    if isinstance(v, int | float | np.floating | np.integer) and not isinstance(v, bool):
        return (_finite(name, v),)
    try:
        items = tuple(v)
    except TypeError:
        raise ValueError(f"{name} must be a number or one per joint, got {v!r}") from None
    if not items:
        raise ValueError(f"{name} must not be empty")
    return tuple(_finite(name, x) for x in items)


@dataclass(frozen=True)
class Disturbance:
    """Common to every disturbance: ``space`` ("joint": τ_dis; "task": F_dis)."""

    def __post_init__(self) -> None:
        if getattr(self, "space", "joint") not in SPACES:
            raise ValueError(f"{type(self).__name__}.space must be one of {SPACES}, got {self.space!r}")

    def _scale(self, name: str, width: int) -> np.ndarray:
        v = np.asarray(getattr(self, name), dtype=float)
        if v.size == 1:
            return np.full(width, v.item())
        if v.size != width:
            raise ValueError(f"{type(self).__name__}.{name} has {v.size} values; the {self.space} space has {width}")
        return v

    @property
    def onset(self) -> float:
        """When the disturbance starts acting, s: its ``start`` (0 for a sequence: it acts from its first sample)."""
        return getattr(self, "start", 0.0)

    def sample(self, t: np.ndarray, width: int) -> np.ndarray:  # pragma: no cover - every subclass has one
        """The disturbance at the sample times.

        Args:
            t: the sample times (s), shape (N,).
            width: the columns: n joint torques, or m task forces for ``space="task"``.

        Returns:
            An (N, ``width``) array.

        Raises:
            ValueError: a per-coordinate value has neither 1 nor ``width`` entries.
        """
        raise NotImplementedError


@dataclass(frozen=True)
class Step(Disturbance):
    """``value`` from ``time`` (s) on, 0 before."""

    time: float
    """When it starts (s)."""
    value: float | tuple[float, ...]
    """Its value: one number, or one per joint / task coordinate."""
    space: str = "joint"
    """Where it acts: ``"joint"`` (torques τ_dis, N·m) or ``"task"`` (forces F_dis, N and N·m)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", _finite("Step.time", self.time))
        object.__setattr__(self, "value", _values("Step.value", self.value))
        super().__post_init__()

    @property
    def onset(self) -> float:
        """When it starts acting (s): ``time``."""
        return self.time

    def sample(self, t: np.ndarray, width: int) -> np.ndarray:
        """``value`` from ``time`` on, zero before, at the times ``t``, as ``width`` columns
        (``Disturbance.sample``).
        """
        return (t[:, None] >= self.time) * self._scale("value", width)[None, :]


@dataclass(frozen=True)
class Sine(Disturbance):
    """``amplitude`` · sin(2π ``frequency`` t + ``phase``), from ``start`` (s) on."""

    amplitude: float | tuple[float, ...]
    """One number, or one per joint / task coordinate."""
    frequency: float
    """Hz."""
    phase: float = 0.0
    """rad."""
    space: str = "joint"
    """Where it acts: ``"joint"`` (torques τ_dis, N·m) or ``"task"`` (forces F_dis, N and N·m)."""
    start: float = 0.0
    """When it starts (s); zero before."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", _values("Sine.amplitude", self.amplitude))
        for name in ("frequency", "phase", "start"):
            object.__setattr__(self, name, _finite(f"Sine.{name}", getattr(self, name)))
        if self.frequency < 0:
            raise ValueError(f"Sine.frequency must be ≥ 0 Hz, got {self.frequency}")
        super().__post_init__()

    def sample(self, t: np.ndarray, width: int) -> np.ndarray:
        """``amplitude``·sin(2π ``frequency`` t + ``phase``) from ``start`` on, at the times ``t``, as ``width``
        columns (``Disturbance.sample``).
        """
        wave = np.sin(2 * np.pi * self.frequency * t + self.phase) * (t >= self.start)
        return wave[:, None] * self._scale("amplitude", width)[None, :]


@dataclass(frozen=True)
class Chirp(Disturbance):
    """A linear chirp: ``amplitude`` · sin(2π(f0 τ + (f1 − f0) τ²/(2·duration))), τ = t − start, for
    0 ≤ τ ≤ ``duration``; 0 outside."""

    amplitude: float | tuple[float, ...]
    """One number, or one per joint / task coordinate."""
    f0: float
    """The start frequency (Hz)."""
    f1: float
    """The end frequency (Hz)."""
    duration: float
    """Seconds from ``f0`` to ``f1``; zero after."""
    space: str = "joint"
    """Where it acts: ``"joint"`` (torques τ_dis, N·m) or ``"task"`` (forces F_dis, N and N·m)."""
    start: float = 0.0
    """When it starts (s)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", _values("Chirp.amplitude", self.amplitude))
        for name in ("f0", "f1", "duration", "start"):
            object.__setattr__(self, name, _finite(f"Chirp.{name}", getattr(self, name)))
        if self.f0 < 0 or self.f1 < 0 or self.duration <= 0:
            raise ValueError(f"Chirp needs f0, f1 ≥ 0 Hz and duration > 0 s, got {self.f0}, {self.f1}, {self.duration}")
        super().__post_init__()

    def sample(self, t: np.ndarray, width: int) -> np.ndarray:
        """A linear chirp from ``f0`` to ``f1`` Hz over ``duration`` s from ``start``, at the times ``t``, as
        ``width`` columns (``Disturbance.sample``).
        """
        tau = t - self.start
        on = (tau >= 0) & (tau <= self.duration)
        wave = np.sin(2 * np.pi * (self.f0 * tau + (self.f1 - self.f0) * tau**2 / (2 * self.duration))) * on
        return wave[:, None] * self._scale("amplitude", width)[None, :]


@dataclass(frozen=True)
class Samples(Disturbance):
    """Any sequence on the control grid: ``values`` (N,) or (N, width), sample k acting over [kT, (k+1)T);
    past its end, 0."""

    values: tuple
    """(N,) or (N, width): sample k acts over [kT, (k+1)T)."""
    space: str = "joint"
    """Where it acts: ``"joint"`` (torques τ_dis, N·m) or ``"task"`` (forces F_dis, N and N·m)."""

    def __post_init__(self) -> None:
        v = np.asarray(self.values, dtype=float)
        if v.ndim not in (1, 2) or v.shape[0] == 0 or not np.all(np.isfinite(v)):
            raise ValueError(f"Samples.values must be a non-empty finite (N,) or (N, width) array, got shape {v.shape}")
        object.__setattr__(self, "values", tuple(map(tuple, v.reshape(v.shape[0], -1))))
        super().__post_init__()

    def sample(self, t: np.ndarray, width: int) -> np.ndarray:
        """``values`` row by row (sample k over [kT, (k+1)T)), zero past their end, at the times ``t``, as ``width``
        columns (``Disturbance.sample``).
        """
        v = np.asarray(self.values, dtype=float)
        if v.shape[1] not in (1, width):
            raise ValueError(f"Samples.values has {v.shape[1]} columns; the {self.space} space has {width}")
        out = np.zeros((len(t), width))
        k = min(len(t), v.shape[0])
        out[:k] = v[:k] if v.shape[1] == width else v[:k, :1]
        return out


def sampled(disturbances: tuple[Disturbance, ...], t: np.ndarray, n: int, m: int,
            space: str) -> np.ndarray | None:
    """The sum of the disturbances of one space at the sample times.

    Args:
        disturbances: the configuration's disturbances.
        t: the sample times (s), shape (N,).
        n: the robot's joints.
        m: the task's dimension.
        space: ``"joint"`` (columns n) or ``"task"`` (columns m).

    Returns:
        (N, n) joint torques or (N, m) task forces, or None if none acts in ``space``.
    """
    mine = [d for d in disturbances if d.space == space]
    if not mine:
        return None
    width = n if space == "joint" else m
    return sum(d.sample(np.asarray(t, dtype=float), width) for d in mine)
