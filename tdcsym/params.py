"""Robot parameters of the paper's 3-link arm (Table 1), validated on construction."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

MASS_MODELS = ("rod", "point")


@dataclass(frozen=True)
class ArmParameters:
    """Parameters of the 3-link arm; the defaults are the paper's Table 1.

    Kinematics: joint 1 turns about the vertical z axis, link 1 is a vertical column of length l1,
    joints 2 and 3 are pitch joints, so that ``fk(q0) = (0.3, 0.3, 0.5)`` (Sec. V.A).

    ``mass_model`` is not stated by the paper: ``"rod"`` means uniform slender rods (centre of mass at
    mid-link, inertia m l^2/12 about the axes across the rod, none about the rod's own axis);
    ``"point"`` means point masses at the far ends of the links.
    """

    masses: tuple[float, float, float] = (10.0, 3.0, 3.0)
    """m1, m2, m3 (kg), Table 1."""
    lengths: tuple[float, float, float] = (0.5, 0.3, 0.3)
    """l1, l2, l3 (m), Table 1."""
    q0: tuple[float, float, float] = (math.pi / 4, math.pi / 4, -math.pi / 2)
    """The start configuration (rad); fk(q0) = (0.3, 0.3, 0.5) m."""
    coulomb: float = 0.5
    """Coulomb friction per joint (N m), Table 1."""
    viscous: float = 0.3
    """Viscous friction per joint (N m s/rad), Table 1."""
    tau_max: float = 50.0
    """The torque limit per joint (N m)."""
    gravity: float = 9.81
    """g (m/s²)."""
    mass_model: str = "rod"
    """``"rod"`` (uniform slender rods) or ``"point"`` (point masses at the link ends)."""

    def __post_init__(self) -> None:
        for name in ("masses", "lengths", "q0"):
            value = getattr(self, name)
            if not isinstance(value, tuple):
                # frozen: normalise lists etc. to tuples so instances hash and compare by value
                object.__setattr__(self, name, tuple(value))
            if len(getattr(self, name)) != 3:
                raise ValueError(f"ArmParameters.{name} must have 3 entries, got {value!r}")
        for name in ("masses", "lengths"):
            for i, v in enumerate(getattr(self, name)):
                if not _is_real(v) or not math.isfinite(v) or v <= 0:
                    raise ValueError(
                        f"ArmParameters.{name}[{i}] must be a positive finite number, got {v!r}"
                    )
        for i, v in enumerate(self.q0):
            if not _is_real(v) or not math.isfinite(v):
                raise ValueError(f"ArmParameters.q0[{i}] must be finite, got {v!r}")
        for name in ("coulomb", "viscous"):
            v = getattr(self, name)
            if not _is_real(v) or not math.isfinite(v) or v < 0:
                raise ValueError(f"ArmParameters.{name} must be a finite number >= 0, got {v!r}")
        for name in ("tau_max", "gravity"):
            v = getattr(self, name)
            if not _is_real(v) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"ArmParameters.{name} must be a positive finite number, got {v!r}")
        if self.mass_model not in MASS_MODELS:
            raise ValueError(
                f"ArmParameters.mass_model must be one of {MASS_MODELS}, got {self.mass_model!r}"
            )

    def key(self) -> str:
        """A stable text key of every field (used to key on-disk caches)."""
        return repr(sorted((f.name, getattr(self, f.name)) for f in fields(self)))

    def as_dict(self) -> dict:
        """The parameters as a plain dict (``dataclasses.asdict``), e.g. for a cache key or JSON."""
        return asdict(self)


def _is_real(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)
