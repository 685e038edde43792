"""Errors raised by tdcsym with the offending values in the message."""

from __future__ import annotations

import numpy as np


class SingularConfigurationError(ValueError):
    """A Cartesian term was asked for where det J = 0 (eq. 3 needs J⁻¹)."""

    def __init__(self, q, det: float):
        self.q = np.asarray(q, dtype=float)
        self.det = det
        super().__init__(
            f"singular configuration q = {np.array2string(self.q, precision=6)}: "
            f"det J = {det:.3e} (singular set: sin q3 = 0 or l2 cos q2 + l3 cos(q2+q3) = 0)"
        )
