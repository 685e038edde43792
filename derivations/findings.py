"""What the mechanical reading of the paper found: typos, sign conventions, unstated assumptions.

Each finding cites the text and, where it can be checked, carries the check that confirms it
(a check that returns False marks the finding *not confirmed* and fails ``python -m tdcsym.prove``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from tdcsym.algebra import Rule, prove

from . import EQUATIONS
from .base import (
    Assumption,
    D_hat,
    D_star,
    F,
    F_dis,
    F_est,
    F_hat_ud,
    F_u,
    F_ud,
    H_bar,
    H_hat,
    H_hat_prev,
    H_star,
    k_T,
)


@dataclass(frozen=True)
class Finding:
    id: str
    equation: str
    text: str
    check: Callable[[], bool] | None = None
    method: str = "reading"

    def evaluate(self) -> dict:
        confirmed = True if self.check is None else bool(self.check())
        return {"id": self.id, "equation": self.equation, "text": self.text, "confirmed": confirmed,
                "method": self.method}


def _fhat_sign() -> bool:
    """With an exact model (D̂* = D*, Ĥ* = H*), (5), (10), (11) give F̂_ud = −F_ud, not F_ud."""
    given = [Rule(F_hat_ud, EQUATIONS["10"].rhs), Rule(F_est, EQUATIONS["11"].rhs),
             Rule(D_hat, D_star), Rule(H_hat, H_star),
             Rule.solve(EQUATIONS["5"].statement, F)]
    return prove(F_hat_ud, -F_ud, given).holds is True and prove(F_hat_ud, F_ud, given).holds is False


def _fd_typo() -> bool:
    """(22) follows from (4) with H̄* = H* + F_u − F_dis and is refuted with + F_dis."""
    from tdcsym.prove import rules_for

    eq22 = EQUATIONS["22"]
    wrong = Assumption("H̄* := H* + F_u + F_dis", H_bar, H_star + F_u + F_dis)
    rules = [r for r in rules_for(eq22, EQUATIONS) if r.atom != H_bar] + [wrong.rule()]
    return prove(eq22.lhs, eq22.rhs, rules_for(eq22, EQUATIONS)).holds is True and \
        prove(eq22.lhs, eq22.rhs, rules).holds is False


def _dob_vs_tdc() -> bool:
    eq = EQUATIONS["14 vs 26"]
    from tdcsym.prove import rules_for

    rules = rules_for(eq, EQUATIONS)
    return prove(eq.lhs, eq.rhs, rules).holds is True and prove(eq.lhs, 0, rules).holds is False and \
        prove(eq.lhs, 0, rules + [Rule(H_hat_prev, H_hat)]).holds is True


def _kt_product() -> bool:
    """(37k) holds, and the recursion with D̄* alone (k_T dropped) is refuted for k_T ≠ 1."""
    from tdcsym.prove import rules_for

    eq = EQUATIONS["37k"]
    rules = rules_for(eq, EQUATIONS)
    wrong = eq.rhs.xreplace({k_T: 1})
    return prove(eq.lhs, eq.rhs, rules).holds is True and prove(eq.lhs, wrong, rules).holds is False


def _estimate_exact_only_with_model() -> bool:
    from tdcsym.prove import rules_for

    eq = EQUATIONS["23"]
    rules = [r for r in rules_for(eq, EQUATIONS) if r.atom != D_hat]
    return prove(eq.lhs, eq.rhs, rules).holds is False and \
        prove(eq.lhs, eq.rhs, rules + [Rule(D_hat, D_star)]).holds is True


def _model_dob_approx_needs_F() -> bool:
    """(16) from (14) needs F(t) ≈ F(t−T) of (15): without it the step is refuted."""
    from tdcsym.prove import rules_for

    eq = EQUATIONS["16"]
    rules = [r for r in rules_for(eq, EQUATIONS) if "F(t)" not in r.label]
    return prove(eq.lhs, eq.rhs, rules).holds is False


FINDINGS = [
    Finding("sign-Fud", "9-10",
            "F̂_ud of (10) estimates −F_ud, not F_ud: with an exact model, (5), (10), (11) give F̂_ud = −F_ud "
            "(and (9) makes F̃ = F + F_ud, while by (5) the rigid body is driven by F − F_ud). The law (7) "
            "F = F̄ − F̂_ud(t−T) is nonetheless right: it adds F_ud(t−T), which cancels F_ud.",
            _fhat_sign, "free-algebra proof + refutation"),
    Finding("typo-Fd", "22", "(22) writes H̄* = H* + F_u − F_d; F_d is undefined: F_dis is meant "
            "(the step from (4) is proved with F_dis and refuted with + F_dis).", _fd_typo,
            "free-algebra proof + refutation"),
    Finding("dob-vs-tdc", "14 vs 26", "The model-based DOB (14) and the model-based TDC (26) are not the same "
            "law: (14) − (26) = Ĥ*(t) − Ĥ*(t−T) exactly, which vanishes only when Ĥ* does not change over a "
            "sample (Ĥ* ≡ 0, the nonmodel case). Only the nonmodel versions (21) and (27) coincide.",
            _dob_vs_tdc, "free-algebra proof + refutation"),
    Finding("kT-product", "37k", "With τ = k_T JᵀF the recursion is (37) with D̄* replaced by k_T·D̄*: k_T and "
            "α* act only through the product k_T α* (saturation aside). Tables 4/6 (k_T = 10) and 3/5/8/9 "
            "(k_T = 1) can then be compared cell by cell at equal k_T α* (paper_checks).", _kt_product,
            "free-algebra proof + refutation"),
    Finding("estimate-23", "23", "(23) 'H̄* = F − D̂*Ẍ' is exact only if D̂* = D*; otherwise it is off by "
            "(D* − D̂*)Ẍ. The TDC's estimate error enters the stability analysis through r(t), not here.",
            _estimate_exact_only_with_model, "free-algebra proof + refutation"),
    Finding("assume-F", "15-16", "(16) needs F(t) ≈ F(t−T) from (15): without it the step is refuted; with it, "
            "(16) is (14) with every difference dropped (D̂*(V − Ẍ(t−T)) equals F − F(t−T) − (Ĥ* − Ĥ*(t−T)) "
            "− (D̂* − D̂*(t−T))Ẍ(t−T) exactly). (17) further needs Ẍ(t) ≈ Ẍ(t−T), stated after it.",
            _model_dob_approx_needs_F, "free-algebra refutation"),
    Finding("unstated-F", "3", "(3) needs F = J⁻ᵀτ, F_u = J⁻ᵀτ_u and F_dis = J⁻ᵀτ_dis, which the paper never "
            "states (only τ = JᵀF, (28), later)."),
    Finding("typo-38", "38", "The last term of (38) writes D*⁻¹ without its argument; it is D*⁻¹(t) (as in (36))."),
    Finding("ref-29", "29", "'Combining (22) and (25) yields the acceleration error as in (16)': the error ζ is "
            "defined by (29), and the TDC law used in (31) is (27), not (25)."),
    Finding("bound-41", "41", "(41) ignores r(t): with ‖A(k)‖ ≤ γ < 1 it gives bounded ζ (‖ζ‖ ≤ γᵏ‖ζ(0)‖ + "
            "Σγʲ‖r‖), not ζ → 0, and it is sufficient, not necessary. For D̄* = αI and D* symmetric, A(k) is "
            "symmetric, so ‖A(k)‖₂ = ρ(A(k)) and (41) ⇔ 0 < α* < 2λ_min(D*(k)); for a non-scalar D̄* a "
            "pointwise spectral-radius test is not sufficient (lemma counterexample)."),
    Finding("rms-42", "42", "(42) is called an RMS error but has no 1/N: it grows as √N, so T = 0.001 s and "
            "T = 0.01 s runs over the same circle differ by √10 for equal tracking."),
    Finding("case4", "27", "Section V.C.4 is headed 'Case 4: T = 0.001s and k_T = 10' but Table 6 and Table 7 "
            "say T = 0.01 s."),
]
