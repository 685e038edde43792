"""The shape of one equation of the paper, and the symbols every section shares.

Signals at t and t−T are distinct symbols (``X_dd`` and ``X_dd_prev``); ``delayed(expr)`` maps the
first to the second. Matrices are generic n×n (``tdcsym.algebra``), so each proof holds for every n.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from tdcsym.algebra import I, Rule, inv, matrices, scalars, vectors

KINDS = ("definition", "identity", "approximation", "condition")

# --- symbols (paper names; *_prev is the value at t − T) ----------------------------------------
(D, J, J_T, J_dot, D_star, D_star_prev, D_hat, D_hat_prev, D_bar, K_P, K_D, K_T,
 M_KT, M_KT_prev) = matrices(
    "D J J_T J_dot D_star D_star_prev D_hat D_hat_prev D_bar K_P K_D K_T M_KT M_KT_prev")
(q_d, q_dd, tau, tau_u, tau_dis, C, G, X_d, X_dd, X_dd_prev, F, F_prev, F_u, F_dis, C_star, G_star,
 H_star, H_star_prev, F_ud, F_ud_prev, V, V_prev, X_dd_d, e, e_d, e_dd, F_bar, F_hat_ud,
 F_hat_ud_prev, F_tilde, F_est, F_est_prev, H_hat, H_hat_prev, H_bar, H_bar_prev, H_bar_hat,
 zeta, zeta_prev, r, F_eff, F_eff_prev) = vectors(
    "q_d q_dd tau tau_u tau_dis C G X_d X_dd X_dd_prev F F_prev F_u F_dis C_star G_star H_star "
    "H_star_prev F_ud F_ud_prev V V_prev X_dd_d e e_d e_dd F_bar F_hat_ud F_hat_ud_prev F_tilde "
    "F_est F_est_prev H_hat H_hat_prev H_bar H_bar_prev H_bar_hat zeta zeta_prev r F_eff F_eff_prev")
alpha, k_T = scalars("alpha k_T")

# t ↦ t − T for every signal that has a delayed twin
SHIFT = {X_dd: X_dd_prev, F: F_prev, D_star: D_star_prev, D_hat: D_hat_prev, H_star: H_star_prev,
         F_ud: F_ud_prev, V: V_prev, F_hat_ud: F_hat_ud_prev, F_est: F_est_prev, H_hat: H_hat_prev,
         H_bar: H_bar_prev, zeta: zeta_prev, M_KT: M_KT_prev, F_eff: F_eff_prev}
SWAP_T = {**SHIFT, **{v: k for k, v in SHIFT.items()}}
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
    "F_eff_prev": r"F_{eff}(t-T)", "alpha": r"\alpha^{*}", "k_T": r"k_T",
}


def delayed(expr: sp.Expr) -> sp.Expr:
    """The delayed version of ``expr``: every signal at t replaced by its value at t − T.

    Only one delay is modelled (there are no t − 2T symbols): delaying an expression that already
    holds a delayed signal is an error, not a silent identity on that signal."""
    expr = sp.sympify(expr)
    already = sorted(str(x) for x in expr.free_symbols if x in DELAYED)
    if already:
        raise ValueError(f"delayed({expr}): {', '.join(already)} are already at t − T (t − 2T is not modelled)")
    return expr.xreplace(SHIFT)


@dataclass(frozen=True)
class Use:
    """A citation: equation ``number`` (its statement or, if ``delayed``, its value at t − T),
    used as the rewrite rule that eliminates ``solve_for`` (default: its left-hand side)."""

    number: str
    solve_for: sp.Symbol | None = None
    delayed: bool = False


@dataclass(frozen=True)
class Assumption:
    """A named hypothesis: ``atom = expr`` (used as the rule atom → expr), e.g. D̂*(t−T) = D̂*(t)."""

    name: str
    atom: sp.Symbol
    expr: sp.Expr
    why: str = ""

    def rule(self) -> Rule:
        return Rule(self.atom, sp.sympify(self.expr), self.name)

    def latex(self) -> str:
        return f"{latex(self.atom)} = {latex(self.expr)}"


@dataclass(frozen=True)
class Equation:
    """One numbered equation (or one line of it, e.g. ``"32a"``) of the paper, as data.

    ``kind`` is one of KINDS. For identities and approximations, ``uses`` are the cited
    equations and ``assumptions`` the named hypotheses under which the statement follows;
    ``design`` are substitutions the paper makes by choice (e.g. D̂* := D̄*), not approximations.
    """

    number: str
    section: str
    lhs: sp.Expr
    rhs: sp.Expr
    kind: str
    uses: tuple[Use, ...] = ()
    assumptions: tuple[Assumption, ...] = ()
    design: tuple[Assumption, ...] = ()
    paper: str = ""
    note: str = ""
    instance: bool = True  # also check with the arm's D*(q), H*(q, q̇)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"equation {self.number}: kind {self.kind!r} not in {KINDS}")

    @property
    def statement(self) -> sp.Eq:
        return sp.Eq(self.lhs, self.rhs, evaluate=False)

    def latex(self) -> str:
        return f"{latex(self.lhs)} = {latex(self.rhs)}"


def latex(expr: sp.Expr) -> str:
    """LaTeX with the paper's notation for the symbols (``LATEX``)."""
    expr = sp.sympify(expr)
    names = {x: LATEX[x.name] for x in expr.free_symbols if x.name in LATEX}
    return sp.latex(expr, symbol_names=names)


@dataclass
class Section:
    """An ordered list of equations; ``by_number`` resolves citations inside the paper."""

    name: str
    equations: list[Equation] = field(default_factory=list)

    def add(self, *args, **kwargs) -> Equation:
        eq = Equation(args[0], self.name, *args[1:], **kwargs)
        self.equations.append(eq)
        return eq


__all__ = [name for name in dir() if not name.startswith("_")] + ["I", "inv"]
