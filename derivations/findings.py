"""What the mechanical reading of the paper found: typos, sign conventions, unstated assumptions — as data.

Each finding cites the text and, where it can be decided, the claims that decide it (``tdcsym.derivation.Claim``:
proved or refuted by ``python -m tdcsym.prove`` from the entries themselves, so that a wrong entry makes the finding
*not confirmed* and fails the run).
"""

from __future__ import annotations

import sympy as sp

from tdcsym.derivation import Claim, Finding, Side, StepOf

from .base import (
    Assumption,
    D_bar,
    D_hat,
    D_star,
    F,
    F_dis,
    F_eff_prev,
    F_hat_ud,
    F_prev,
    F_tilde,
    F_u,
    F_ud,
    H_bar,
    H_hat,
    H_hat_prev,
    H_star,
    Use,
    V,
    X_dd,
    k_T,
)


def _step(number: str, *given, holds: bool = True, rhs=None, **drop) -> Claim:
    """Entry ``number``'s statement (or its lhs = ``rhs``) from its own step's hypotheses (``drop``: some left out)
    and ``given`` besides; ``holds=False``: it must be refuted."""
    return Claim(Side(number, "lhs"), Side(number) if rhs is None else rhs, (StepOf(number, **drop), *given), holds)


# F̂_ud of (10) with an exact model: (5) solved for F, (10), (11), D̂* = D*, Ĥ* = H*
_EXACT_MODEL = (Use("10"), Use("11"), Assumption("D̂* = D*", D_hat, D_star), Assumption("Ĥ* = H*", H_hat, H_star),
                Use("5", solve_for=F))
# Fig. 1: F̃ is the force that drives the rigid body
_PLANT = Assumption("Fig. 1: D*Ẍ + H* = F̃", F_tilde, D_star * X_dd + H_star)
_D_INV = sp.Pow(D_star, -1)

FINDINGS = [
    Finding("sign-Fud", "9-10",
            "F̂_ud of (10) estimates −F_ud, not F_ud: with an exact model, (5), (10), (11) give F̂_ud = −F_ud "
            "(and (9) makes F̃ = F + F_ud, while by (5) the rigid body is driven by F − F_ud). The law (7) "
            "F = F̄ − F̂_ud(t−T) is nonetheless right: it adds F_ud(t−T), which cancels F_ud.",
            claims=(Claim(F_hat_ud, -F_ud, _EXACT_MODEL), Claim(F_hat_ud, F_ud, _EXACT_MODEL, holds=False)),
            method="free-algebra proof + refutation", cites=("5", "10", "11")),
    Finding("sign-9", "9", "(9) F_ud = F̃ − F contradicts (5) if F̃ is the force that drives the rigid body "
            "(Fig. 1): together they force F_ud = 0. With F_ud = F − F̃ (the sign (5) implies) they agree.",
            claims=(Claim(2 * F_ud, 0, (Use("5", solve_for=F), Use("9"), _PLANT)),
                    Claim(F_ud, 0, (Use("5", solve_for=F), Assumption("F_ud = F − F̃", F_ud, F - F_tilde), _PLANT),
                          holds=False)),
            method="free-algebra proof + refutation", cites=("5", "9")),
    Finding("typo-Fd", "22", "(22) writes H̄* = H* + F_u − F_d; F_d is undefined: F_dis is meant "
            "(the step from (4) is proved with F_dis and refuted with + F_dis).",
            claims=(_step("22"), _step("22", Assumption("H̄* := H* + F_u + F_dis", H_bar, H_star + F_u + F_dis),
                                        holds=False, drop=(H_bar,))),
            method="free-algebra proof + refutation", cites=("22",)),
    Finding("dob-vs-tdc", "14 vs 26", "The model-based DOB (14) and the model-based TDC (26) are not the same "
            "law: (14) − (26) = Ĥ*(t) − Ĥ*(t−T) exactly, which vanishes only when Ĥ* does not change over a "
            "sample (Ĥ* ≡ 0, the nonmodel case). Only the nonmodel versions (21) and (27) coincide.",
            claims=(_step("14 vs 26"), _step("14 vs 26", rhs=0, holds=False),
                    _step("14 vs 26", Assumption("Ĥ*(t−T) = Ĥ*(t)", H_hat_prev, H_hat), rhs=0)),
            method="free-algebra proof + refutation", cites=("14 vs 26",)),
    Finding("kT-product", "37k", "With τ = k_T JᵀF the recursion is (37) with D̄* replaced by k_T·D̄*: k_T and "
            "α* act only through the product k_T α* (saturation aside), provided the law remembers its own "
            "F(t−T), i.e. J⁻ᵀτ(t−T)/k_T; a law that stores J⁻ᵀτ(t−T) without dividing by k_T breaks the product "
            "law (refuted). Tables 4/6 (k_T = 10) and 3/5/8/9 (k_T = 1) can then be compared cell by cell at "
            "equal k_T α* (paper_checks).",
            claims=(_step("37k"), _step("37k", rhs=Side("37k", subs=((k_T, 1),)), holds=False),
                    _step("37k", Assumption("the law stores J⁻ᵀτ(t−T)", F_prev, F_eff_prev), holds=False,
                          drop_labels=("memory",))),
            method="free-algebra proof + refutation", cites=("37k",)),
    Finding("kT-command", "37c", "With k_T on the commanded acceleration instead (27k: F = F(t−T) + "
            "D̄*(k_T V − Ẍ(t−T)), τ = JᵀF), the recursion is ζ(t) = [I − D*⁻¹D̄*]ζ(t−T) + r(t) + (k_T − 1)D*⁻¹D̄*V(t): "
            "the matrix of (41) has no k_T (the bound and the chattering onset do not move with k_T), and k_T ≠ 1 "
            "leaves a forcing ∝ (k_T − 1) that no α* removes.",
            claims=(_step("37c"),
                    _step("37c", rhs=Side("37c", subs=((D_bar, k_T * D_bar),),
                                          plus=-(k_T**2 - k_T) * _D_INV * D_bar * V), holds=False),
                    _step("37c", rhs=Side("37c", plus=-(k_T - 1) * _D_INV * D_bar * V), holds=False)),
            method="free-algebra proof + refutation", cites=("37c", "27k")),
    Finding("estimate-23", "23", "(23) 'H̄* = F − D̂*Ẍ' is exact only if D̂* = D*; otherwise it is off by "
            "(D* − D̂*)Ẍ. The TDC's estimate error enters the stability analysis through r(t), not here.",
            claims=(_step("23", holds=False, drop=(D_hat,)),
                    _step("23", Assumption("D̂* = D*", D_hat, D_star), drop=(D_hat,))),
            method="free-algebra proof + refutation", cites=("23",)),
    Finding("assume-F", "15-16", "(16) needs F(t) ≈ F(t−T) from (15): without it the step is refuted; with it, "
            "(16) is (14) with every difference dropped (D̂*(V − Ẍ(t−T)) equals F − F(t−T) − (Ĥ* − Ĥ*(t−T)) "
            "− (D̂* − D̂*(t−T))Ẍ(t−T) exactly). (17) further needs Ẍ(t) ≈ Ẍ(t−T), stated after it.",
            claims=(_step("16"), _step("16", holds=False, drop_labels=("F(t)",))),
            method="free-algebra proof + refutation", cites=("16",)),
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
