"""Errors raised by tdcsym with the offending values in the message."""

from __future__ import annotations

import numpy as np


class SingularConfigurationError(ValueError):
    """A Cartesian term was asked for where det J = 0 (eq. 3 needs J⁻¹)."""

    def __init__(self, q, det: float, rows: list[int] | None = None):
        self.q = np.asarray(q, dtype=float)
        self.det = det
        self.rows = rows
        where = "" if rows is None else f"batch rows {rows[:10]}{' …' if len(rows) > 10 else ''} singular, first "
        super().__init__(
            f"{where}singular configuration q = {np.array2string(self.q, precision=6)}: "
            f"det J = {det:.3e} (singular set: sin q3 = 0 or l2 cos q2 + l3 cos(q2+q3) = 0)"
            + ("; pass on_singular='nan' to get NaN rows instead" if rows is not None else "")
        )
