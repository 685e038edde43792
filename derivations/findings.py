"""What the mechanical reading of the paper found: typos, sign conventions, unstated assumptions.

Each finding cites the text and, where it can be checked, carries the check that confirms it
(a check that returns False marks the finding *not confirmed* and fails ``python -m tdcsym.prove``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from tdcsym.algebra import Rule, prove

from . import EQUATIONS
from .base import (
    Assumption,
    D_bar,
    D_hat,
    D_star,
    F,
    F_dis,
    F_eff_prev,
    F_est,
    F_hat_ud,
    F_prev,
    F_tilde,
    F_u,
    F_ud,
    H_bar,
    H_hat,
    H_hat_prev,
    H_star,
    V,
    X_dd,
    k_T,
)


@dataclass(frozen=True)
class Finding:
    """What the mechanical reading found in the paper (a typo, a sign convention, a missing 1/N), with its check."""

    id: str
    """A short name."""
    equation: str
    """The paper's equation it is about."""
    text: str
    """The finding in one sentence."""
    check: Callable[[dict], bool] | None = None
    """Decides it from the entries (None: a reading only)."""
    method: str = "reading"
    """How it was checked."""
    cites: tuple[str, ...] = ()
    """The entries the check reads (so a wrong entry makes the finding fail)."""

    def evaluate(self, eqs: dict | None = None) -> dict:
        """The finding as a report row, with ``confirmed`` its check's answer on ``eqs`` (default the paper's
        entries).
        """
        confirmed = True if self.check is None else bool(self.check(EQUATIONS if eqs is None else eqs))
        return {"id": self.id, "equation": self.equation, "text": self.text, "confirmed": confirmed,
                "method": self.method}


def _rules(eqs: dict, number: str):
    from tdcsym.prove import rules_for

    return rules_for(eqs[number], eqs)


def _fhat_sign(eqs: dict) -> bool:
    """With an exact model (D̂* = D*, Ĥ* = H*), (5), (10), (11) give F̂_ud = −F_ud, not F_ud."""
    given = [Rule(F_hat_ud, eqs["10"].rhs), Rule(F_est, eqs["11"].rhs), Rule(D_hat, D_star), Rule(H_hat, H_star),
             Rule.solve(eqs["5"].statement, F)]
    return prove(F_hat_ud, -F_ud, given).holds is True and prove(F_hat_ud, F_ud, given).holds is False


def _sign_of_9(eqs: dict) -> bool:
    """With F̃ driving the rigid body (Fig. 1: D*Ẍ + H* = F̃), (5) and (9) force F_ud = 0; with
    F_ud = F − F̃ instead they agree."""
    plant = Rule(F_tilde, D_star * X_dd + H_star)
    eq5, eq9 = Rule.solve(eqs["5"].statement, F), sp.Eq(eqs["9"].lhs, eqs["9"].rhs)
    fixed = sp.Eq(F_ud, F - F_tilde)
    return (prove(2 * F_ud, 0, [eq5, eq9, plant]).holds is True
            and prove(F_ud, 0, [eq5, fixed, plant]).holds is False)


def _fd_typo(eqs: dict) -> bool:
    """(22) follows from (4) with H̄* = H* + F_u − F_dis and is refuted with + F_dis."""
    eq22 = eqs["22"]
    wrong = Assumption("H̄* := H* + F_u + F_dis", H_bar, H_star + F_u + F_dis)
    rules = [r for r in _rules(eqs, "22") if r.atom != H_bar] + [wrong.rule()]
    return prove(eq22.lhs, eq22.rhs, _rules(eqs, "22")).holds is True and \
        prove(eq22.lhs, eq22.rhs, rules).holds is False


def _dob_vs_tdc(eqs: dict) -> bool:
    eq = eqs["14 vs 26"]
    rules = _rules(eqs, "14 vs 26")
    return prove(eq.lhs, eq.rhs, rules).holds is True and prove(eq.lhs, 0, rules).holds is False and \
        prove(eq.lhs, 0, rules + [Rule(H_hat_prev, H_hat)]).holds is True


def _kt_product(eqs: dict) -> bool:
    """(37k) holds, and the recursion with D̄* alone (k_T dropped) is refuted for k_T ≠ 1; and the
    product law fails if the law remembers J⁻ᵀτ(t−T) itself (no division by k_T)."""
    eq = eqs["37k"]
    rules = _rules(eqs, "37k")
    wrong = eq.rhs.xreplace({k_T: 1})
    stores_tau = [r for r in rules if "memory" not in r.label] + [Rule(F_prev, F_eff_prev)]
    return (prove(eq.lhs, eq.rhs, rules).holds is True and prove(eq.lhs, wrong, rules).holds is False
            and prove(eq.lhs, eq.rhs, stores_tau).holds is False)


def _kt_on_command(eqs: dict) -> bool:
    """(37c) holds, its recursion matrix has no k_T (the product-law form is refuted), and without
    the forcing (k_T − 1)D*⁻¹D̄*V it is refuted."""
    eq = eqs["37c"]
    rules = _rules(eqs, "37c")
    product = eq.rhs.xreplace({D_bar: k_T * D_bar}) - (k_T**2 - k_T) * sp.Pow(D_star, -1) * D_bar * V
    no_bias = eq.rhs - (k_T - 1) * sp.Pow(D_star, -1) * D_bar * V
    return (prove(eq.lhs, eq.rhs, rules).holds is True and prove(eq.lhs, product, rules).holds is False
            and prove(eq.lhs, no_bias, rules).holds is False)


def _estimate_exact_only_with_model(eqs: dict) -> bool:
    eq = eqs["23"]
    rules = [r for r in _rules(eqs, "23") if r.atom != D_hat]
    return prove(eq.lhs, eq.rhs, rules).holds is False and \
        prove(eq.lhs, eq.rhs, rules + [Rule(D_hat, D_star)]).holds is True


def _model_dob_approx_needs_F(eqs: dict) -> bool:
    """(16) from (14) needs F(t) ≈ F(t−T) of (15): without it the step is refuted."""
    eq = eqs["16"]
    rules = [r for r in _rules(eqs, "16") if "F(t)" not in r.label]
    return prove(eq.lhs, eq.rhs, rules).holds is False


FINDINGS = [
    Finding("sign-Fud", "9-10",
            "F̂_ud of (10) estimates −F_ud, not F_ud: with an exact model, (5), (10), (11) give F̂_ud = −F_ud "
            "(and (9) makes F̃ = F + F_ud, while by (5) the rigid body is driven by F − F_ud). The law (7) "
            "F = F̄ − F̂_ud(t−T) is nonetheless right: it adds F_ud(t−T), which cancels F_ud.",
            _fhat_sign, "free-algebra proof + refutation", ("5", "10", "11")),
    Finding("sign-9", "9", "(9) F_ud = F̃ − F contradicts (5) if F̃ is the force that drives the rigid body "
            "(Fig. 1): together they force F_ud = 0. With F_ud = F − F̃ (the sign (5) implies) they agree.",
            _sign_of_9, "free-algebra proof + refutation", ("5", "9")),
    Finding("typo-Fd", "22", "(22) writes H̄* = H* + F_u − F_d; F_d is undefined: F_dis is meant "
            "(the step from (4) is proved with F_dis and refuted with + F_dis).", _fd_typo,
            "free-algebra proof + refutation", ("22",)),
    Finding("dob-vs-tdc", "14 vs 26", "The model-based DOB (14) and the model-based TDC (26) are not the same "
            "law: (14) − (26) = Ĥ*(t) − Ĥ*(t−T) exactly, which vanishes only when Ĥ* does not change over a "
            "sample (Ĥ* ≡ 0, the nonmodel case). Only the nonmodel versions (21) and (27) coincide.",
            _dob_vs_tdc, "free-algebra proof + refutation", ("14 vs 26",)),
    Finding("kT-product", "37k", "With τ = k_T JᵀF the recursion is (37) with D̄* replaced by k_T·D̄*: k_T and "
            "α* act only through the product k_T α* (saturation aside), provided the law remembers its own "
            "F(t−T), i.e. J⁻ᵀτ(t−T)/k_T; a law that stores J⁻ᵀτ(t−T) without dividing by k_T breaks the product "
            "law (refuted). Tables 4/6 (k_T = 10) and 3/5/8/9 (k_T = 1) can then be compared cell by cell at "
            "equal k_T α* (paper_checks).", _kt_product, "free-algebra proof + refutation", ("37k",)),
    Finding("kT-command", "37c", "With k_T on the commanded acceleration instead (27k: F = F(t−T) + "
            "D̄*(k_T V − Ẍ(t−T)), τ = JᵀF), the recursion is ζ(t) = [I − D*⁻¹D̄*]ζ(t−T) + r(t) + (k_T − 1)D*⁻¹D̄*V(t): "
            "the matrix of (41) has no k_T (the bound and the chattering onset do not move with k_T), and k_T ≠ 1 "
            "leaves a forcing ∝ (k_T − 1) that no α* removes.", _kt_on_command,
            "free-algebra proof + refutation", ("37c", "27k")),
    Finding("estimate-23", "23", "(23) 'H̄* = F − D̂*Ẍ' is exact only if D̂* = D*; otherwise it is off by "
            "(D* − D̂*)Ẍ. The TDC's estimate error enters the stability analysis through r(t), not here.",
            _estimate_exact_only_with_model, "free-algebra proof + refutation", ("23",)),
    Finding("assume-F", "15-16", "(16) needs F(t) ≈ F(t−T) from (15): without it the step is refuted; with it, "
            "(16) is (14) with every difference dropped (D̂*(V − Ẍ(t−T)) equals F − F(t−T) − (Ĥ* − Ĥ*(t−T)) "
            "− (D̂* − D̂*(t−T))Ẍ(t−T) exactly). (17) further needs Ẍ(t) ≈ Ẍ(t−T), stated after it.",
            _model_dob_approx_needs_F, "free-algebra refutation", ("16",)),
    Finding("unstated-F", "3", "(3) needs F = J⁻ᵀτ, F_u = J⁻ᵀτ_u and F_dis = J⁻ᵀτ_dis, which the paper never "
            "states (only τ = JᵀF, (28), later)."),
    Finding("typo-38", "38", "The last term of (38) writes D*⁻¹ without its argument; it is D*⁻¹(t) (as in (36))."),
    Finding("ref-29", "29", "'Combining (22) and (25) yields the acceleration error as in (16)': the error ζ is "
            "defined by (29), and the TDC law used in (31) is (27), not (25)."),
    Finding("bound-41", "41", "(41) ignores r(t): with ‖A(k)‖ ≤ γ < 1 it gives bounded ζ (‖ζ‖ ≤ γᵏ‖ζ(0)‖ + "
            "Σγʲ‖r‖), not ζ → 0, and it is sufficient, not necessary. For a symmetric positive definite D̄* "
            "(D̄* = α*I in particular) and symmetric D*(k), A(k) = I − D*⁻¹(k)D̄* is similar to the symmetric "
            "I − D̄*^½D*⁻¹(k)D̄*^½ by the *constant* D̄*^½, so a pointwise spectral radius ρ(A(k)) ≤ γ < 1 is "
            "sufficient too (‖Πₖ A(k)‖₂ ≤ κ(D̄*)^½ γᵏ), and for D̄* = α*I, (41) ⇔ 0 < α* < 2λ_min(D*(k)). Only "
            "for a non-symmetric D̄* is a pointwise spectral-radius test insufficient (lemma counterexample with "
            "SPD D*(k))."),
    Finding("rms-42", "42", "(42) is called an RMS error but has no 1/N: it grows as √N, so T = 0.001 s and "
            "T = 0.01 s runs over the same circle differ by √10 for equal tracking."),
    Finding("case4", "27", "Section V.C.4 is headed 'Case 4: T = 0.001s and k_T = 10' but Table 6 and Table 7 "
            "say T = 0.01 s."),
]
