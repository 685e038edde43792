"""Errors raised by tdcsym with the offending values in the message."""

from __future__ import annotations

import numpy as np


class SingularConfigurationError(ValueError):
    """A Cartesian term was asked for where det J = 0 (eq. 3 needs J⁻¹), or, for any robot, where the
    manipulability √det(J Jᵀ) is below the threshold (Λ needs (J D⁻¹ Jᵀ)⁻¹)."""

    def __init__(self, q, det: float, rows: list[int] | None = None, measure: str = "det J",
                 singular_set: str = "sin q3 = 0 or l2 cos q2 + l3 cos(q2+q3) = 0"):
        """Args:
            q: the configuration (rad or m).
            det: the measure's value there.
            rows: for a batch, the singular rows.
            measure: what was measured (``"det J"``, or the manipulability).
            singular_set: where the robot is singular, in words.
        """
        self.q = np.asarray(q, dtype=float)
        self.det = det
        self.rows = rows
        where = "" if rows is None else f"batch rows {rows[:10]}{' …' if len(rows) > 10 else ''} singular, first "
        super().__init__(
            f"{where}singular configuration q = {np.array2string(self.q, precision=6)}: "
            f"{measure} = {det:.3e} (singular set: {singular_set})"
            + ("; pass on_singular='nan' to get NaN rows instead" if rows is not None else "")
        )
