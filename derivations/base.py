"""The symbols every section of the paper shares, declared with ``tdcsym.derivation.Symbols``.

Signals at t and t−T are distinct symbols (``X_dd`` and ``X_dd_prev``), declared as pairs; ``delayed(expr)``
maps the first to the second. Matrices are generic n×n (``tdcsym.algebra``), so each proof holds for every n.
"""

from __future__ import annotations

import sympy as sp

from tdcsym.algebra import I, inv  # noqa: F401 (re-exported for the sections)
from tdcsym.derivation import KINDS, Assumption, Equation, Section, Symbols, Use  # noqa: F401

# --- symbols (paper names; *_prev is the value at t − T) ----------------------------------------
SYMBOLS = Symbols()
(D, J, J_T, J_dot, D_bar, K_P, K_D, K_T) = SYMBOLS.matrices("D J J_T J_dot D_bar K_P K_D K_T")
D_star, D_star_prev, D_hat, D_hat_prev, M_KT, M_KT_prev = SYMBOLS.signals("D_star D_hat M_KT", kind="matrix")
(q_d, q_dd, tau, tau_u, tau_dis, C, G, X_d, F_u, F_dis, C_star, G_star, X_dd_d, e, e_d, e_dd, F_bar,
 F_tilde, H_bar_hat, r) = SYMBOLS.vectors(
    "q_d q_dd tau tau_u tau_dis C G X_d F_u F_dis C_star G_star X_dd_d e e_d e_dd F_bar F_tilde H_bar_hat r")
(X_dd, X_dd_prev, F, F_prev, H_star, H_star_prev, F_ud, F_ud_prev, V, V_prev, F_hat_ud, F_hat_ud_prev, F_est,
 F_est_prev, H_hat, H_hat_prev, H_bar, H_bar_prev, zeta, zeta_prev, F_eff, F_eff_prev) = SYMBOLS.signals(
    "X_dd F H_star F_ud V F_hat_ud F_est H_hat H_bar zeta F_eff")
F_a, F_a_prev = SYMBOLS.signal("F_a")  # the force the plant receives, when the computation delays it
F_prev2, X_dd_prev2 = SYMBOLS.vectors("F_prev2 X_dd_prev2")  # values at t − 2T (for the delayed loop only)
alpha, k_T = SYMBOLS.scalars("alpha k_T")
# K_T is a joint-space diagonal of positive torque constants (Sec. V), in every numeric cross-check
SYMBOLS.samplers[K_T] = lambda rng: sp.diag(*[sp.Rational(rng.randint(5, 30), 10) for _ in range(3)])

# t ↦ t − T for every signal that has a delayed twin
SHIFT = SYMBOLS.shift
SWAP_T = SYMBOLS.swap_t
DELAYED = frozenset(SHIFT.values())

LATEX = {
    "D_star": r"D^{*}(t)", "D_star_prev": r"D^{*}(t-T)", "D_hat": r"\hat D^{*}(t)",
    "D_hat_prev": r"\hat D^{*}(t-T)", "D_bar": r"\bar D^{*}", "J_T": r"J^{T}", "J_dot": r"\dot J",
    "X_dd": r"\ddot X(t)", "X_dd_prev": r"\ddot X(t-T)", "X_dd_d": r"\ddot X_d(t)", "q_d": r"\dot q",
    "q_dd": r"\ddot q", "F_prev": r"F(t-T)", "V_prev": r"V(t-T)", "e_d": r"\dot e", "e_dd": r"\ddot e",
    "F_bar": r"\bar F(t)", "F_hat_ud": r"\hat F_{ud}(t)", "F_hat_ud_prev": r"\hat F_{ud}(t-T)",
    "F_tilde": r"\tilde F(t)", "F_est": r"F_{est}(t)", "F_est_prev": r"F_{est}(t-T)",
    "H_star": r"H^{*}(t)", "H_star_prev": r"H^{*}(t-T)", "H_hat": r"\hat H^{*}(t)",
    "H_hat_prev": r"\hat H^{*}(t-T)", "H_bar": r"\bar H^{*}(t)", "H_bar_prev": r"\bar H^{*}(t-T)",
    "H_bar_hat": r"\hat{\bar H}^{*}(t)", "zeta": r"\zeta(t)", "zeta_prev": r"\zeta(t-T)",
    "C_star": r"C^{*}(t)", "G_star": r"G^{*}(t)", "tau_u": r"\tau_u", "tau_dis": r"\tau_{dis}",
    "F_u": r"F_u(t)", "F_dis": r"F_{dis}(t)", "F_ud": r"F_{ud}(t)", "F_ud_prev": r"F_{ud}(t-T)",
    "M_KT": r"J^{-T}K_TJ^{T}(t)", "M_KT_prev": r"J^{-T}K_TJ^{T}(t-T)", "F_eff": r"F_{eff}(t)",
    "F_eff_prev": r"F_{eff}(t-T)", "alpha": r"\alpha^{*}", "k_T": r"k_T", "F_a": r"F_a(t)",
    "F_a_prev": r"F_a(t-T)", "F_prev2": r"F(t-2T)", "X_dd_prev2": r"\ddot X(t-2T)",
}


SYMBOLS.latex_names.update(LATEX)
delayed = SYMBOLS.delayed
latex = SYMBOLS.latex

__all__ = [name for name in dir() if not name.startswith("_")] + ["I", "inv"]
