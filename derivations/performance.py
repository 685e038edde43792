"""Section V.A, the performance measure: eq. (42)."""

import sympy as sp

from .base import SYMBOLS, Section

section = Section("performance measure (42)", SYMBOLS)

P_error, e_k = sp.symbols("P_error e_k", real=True)
k, N = sp.symbols("k N", integer=True, positive=True)
section.add("42", P_error, sp.sqrt(sp.Sum(e_k**2, (k, 1, N))), "definition",
            paper="P_error = √Σ((x_d − x)² + (y_d − y)² + (z_d − z)²), called 'RMS'", instance=False,
            note="Finding: no 1/N under the root, so it is not a root mean square; it grows as √N "
                 "(lemma '42: P_error grows as √N').")
