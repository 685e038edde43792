"""The data types of a serial chain (``Body``, ``Joint``) and their validation: a leaf module that ``robot`` (the
``Robot``, its constructors) and ``_urdf`` (the URDF reader) both build on, so neither imports the other.

Conventions: those of ``tdcsym.robot`` (URDF's and Pinocchio's)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Body", "JOINT_TYPES", "Joint"]

JOINT_TYPES = ("revolute", "prismatic")
Vec = tuple[float, float, float]
Mat3 = tuple[Vec, Vec, Vec]
_EYE: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
_ZERO: Vec = (0.0, 0.0, 0.0)


def _vec(x, what: str) -> Vec:
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be 3 finite numbers, got {x!r}")
    return tuple(float(v) for v in a)


def _mat3(x, what: str) -> Mat3:
    a = np.asarray(x, dtype=float)
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be a finite 3x3 matrix, got {x!r}")
    return tuple(tuple(float(v) for v in row) for row in a)


def _rotation(x, what: str) -> Mat3:
    R = np.asarray(_mat3(x, what))
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0:
        raise ValueError(f"{what} is not a rotation matrix (RᵀR = I, det R = 1): {R.tolist()}")
    return _mat3(R, what)


@dataclass(frozen=True)
class Body:
    """A rigid body: ``mass`` (kg), ``com`` (m) and ``inertia`` about the com (kg m²), in its own frame.

    The inertia must be symmetric positive semidefinite (semidefinite, not definite: the paper's slender rods
    have no moment about their own axis). The triangle inequality of the principal moments is not required:
    published models lump rotor inertias into links (Armstrong et al.'s Puma 560 has a massless link 1 with
    I_yy = 0.35 kg m²)."""

    mass: float = 0.0
    """kg."""
    com: Vec = _ZERO
    """The centre of mass in the body's frame (m)."""
    inertia: Mat3 = ((0.0,) * 3,) * 3
    """The inertia about the com, in the body's frame (kg m²), symmetric positive semidefinite."""
    name: str = ""
    """The link's name (from the URDF or DH row)."""

    def __post_init__(self) -> None:
        label = f"link {self.name!r}" if self.name else "body"
        if not isinstance(self.mass, (int, float)) or not math.isfinite(self.mass) or self.mass < 0:
            raise ValueError(f"{label}: mass must be a finite number >= 0, got {self.mass!r}")
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "com", _vec(self.com, f"{label}: com"))
        I = np.asarray(_mat3(self.inertia, f"{label}: inertia"))
        scale = max(1.0, np.abs(I).max())
        if np.abs(I - I.T).max() > 1e-12 * scale:
            raise ValueError(f"{label}: inertia is not symmetric: {I.tolist()}")
        I = (I + I.T) / 2
        eig = np.linalg.eigvalsh(I)
        tol = 1e-12 * scale
        if eig[0] < -tol:
            raise ValueError(f"{label}: inertia is not positive semidefinite (eigenvalues {eig.tolist()})")
        object.__setattr__(self, "inertia", _mat3(I, f"{label}: inertia"))

    def moved(self, R: np.ndarray, p: np.ndarray) -> Body:
        """This body expressed in a frame where its own frame sits at rotation R, translation p."""
        com = p + R @ np.asarray(self.com)
        return Body(self.mass, com, R @ np.asarray(self.inertia) @ R.T, self.name)

    def __add__(self, other: Body) -> Body:
        """Two bodies in the same frame as one (parallel-axis theorem)."""
        m = self.mass + other.mass
        if m == 0:
            return Body(0.0, _ZERO, np.zeros((3, 3)), self.name)
        c1, c2 = np.asarray(self.com), np.asarray(other.com)
        com = (self.mass * c1 + other.mass * c2) / m

        def shifted(b: Body, c: np.ndarray) -> np.ndarray:
            d = c - com
            return np.asarray(b.inertia) + b.mass * (d @ d * np.eye(3) - np.outer(d, d))

        return Body(m, com, shifted(self, c1) + shifted(other, c2), self.name)


@dataclass(frozen=True)
class Joint:
    """One moving joint of the chain and the body it moves (see the module docstring for the frames).

    ``lower``/``upper`` (rad or m), ``effort`` (N m or N, the torque limit), ``velocity``: ±inf where not
    given; ``coulomb`` and ``viscous`` friction coefficients (τ_f = coulomb·sign(q̇) + viscous·q̇);
    ``armature``: the rotor inertia reflected at the joint (J_m·G², added to D's diagonal, as Pinocchio's
    ``model.armature``)."""

    name: str
    """The joint's name."""
    type: str
    """``"revolute"`` or ``"prismatic"``."""
    axis: Vec
    """The motion's axis in the joint's frame (unit vector)."""
    body: Body
    """The body it moves."""
    origin_rotation: Mat3 = _EYE
    """The joint frame's rotation in the parent body's frame."""
    origin_translation: Vec = _ZERO
    """The joint frame's origin in the parent body's frame (m)."""
    lower: float = -math.inf
    """Lower limit (rad or m); −inf where not given."""
    upper: float = math.inf
    """Upper limit (rad or m)."""
    effort: float = math.inf
    """The torque (N m) or force (N) limit, τ_max."""
    velocity: float = math.inf
    """The velocity limit (rad/s or m/s)."""
    coulomb: float = 0.0
    """Coulomb friction: τ_f = coulomb·sign(q̇) + viscous·q̇."""
    viscous: float = 0.0
    """Viscous friction coefficient."""
    armature: float = 0.0
    """The rotor inertia reflected at the joint (J_m·G²), added to D's diagonal."""

    def __post_init__(self) -> None:
        if self.type not in JOINT_TYPES:
            raise ValueError(f"joint {self.name!r}: type must be one of {JOINT_TYPES}, got {self.type!r}")
        axis = np.asarray(_vec(self.axis, f"joint {self.name!r}: axis"))
        norm = np.linalg.norm(axis)
        if norm < 1e-9:
            raise ValueError(f"joint {self.name!r}: axis must be nonzero, got {self.axis!r}")
        object.__setattr__(self, "axis", _vec(axis / norm, "axis"))
        object.__setattr__(self, "origin_rotation", _rotation(self.origin_rotation, f"joint {self.name!r}: origin"))
        object.__setattr__(self, "origin_translation", _vec(self.origin_translation, f"joint {self.name!r}: origin"))
        for name in ("lower", "upper", "effort", "velocity", "coulomb", "viscous", "armature"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or math.isnan(v):
                raise ValueError(f"joint {self.name!r}: {name} must be a number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.lower > self.upper:
            raise ValueError(f"joint {self.name!r}: lower limit {self.lower} > upper limit {self.upper}")
        for name in ("effort", "velocity", "coulomb", "viscous", "armature"):
            v = getattr(self, name)
            if v < 0 or (name in ("coulomb", "viscous", "armature") and not math.isfinite(v)):
                raise ValueError(f"joint {self.name!r}: {name} must be >= 0 (and finite for friction and "
                                 f"armature), got {v!r}")
        if self.effort == 0:
            raise ValueError(f"joint {self.name!r}: effort limit 0 leaves the joint without torque")


def _compose(a: tuple, b: tuple) -> tuple:
    """Frames as (R, p): a then b."""
    return a[0] @ b[0], a[1] + a[0] @ b[1]


def existing_file(path, kind: str) -> Path:
    """``path`` as a Path, or the one-line error a robot reader raises: ``kind`` file not found, or not a file.

    Args:
        path: the file.
        kind: what it should be ("URDF", "MJCF").

    Raises:
        FileNotFoundError: no such file.
        ValueError: it is not a file.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{kind} file not found: {str(path)!r}")
    if not path.is_file():
        raise ValueError(f"{kind} {str(path)!r} is not a file")
    return path


def is_gripper(*names: str) -> bool:
    """A gripper's or a finger's joint (by its name or its body's): never taken as an arm joint by default (its
    bodies are merged at their neutral position, as every body beyond the tip)."""
    return bool(re.search("gripper|finger", " ".join(names), re.IGNORECASE))


def _default_q0(lower: float, upper: float) -> float:
    """The middle of the limits (0 without limits), moved off 0 where it is 0 (straight arms are singular)."""
    mid = 0.0 if not (math.isfinite(lower) and math.isfinite(upper)) else (lower + upper) / 2
    if abs(mid) < 1e-9:
        mid = min(0.3, upper) if upper > 0 else mid
    return mid
