"""The lemmas the paper's derivation carries behind (41) and (42), as data: each claim and the name of its check in
``tdcsym.prove.lemmas`` (which reads the matrix of (41), the recursion of (40) or the metric of (42) from the entries,
so that a wrong entry makes the lemma fail)."""

CLAIMS = {
    "3J̄: wide J: J D⁻¹(I − JᵀJ̄ᵀ) = 0 (null space leaves the task alone)": "null_space",
    "41: (41) bounds the matrix of the recursion (40)": "recursion_matrix",
    "41: norm bound ⇒ bounded ζ": "norm_bound_lemma",
    "41: ‖I − αD*⁻¹‖₂ < 1 ⇔ 0 < α < 2λ_min(D*)": "spd_lemma",
    "41: SPD D̄*: A(k) similar to symmetric by a constant": "symmetric_similarity",
    "41: non-symmetric D̄*: pointwise ρ < 1 not sufficient": "spectral_radius_counterexample",
    "41: (41) sufficient, not necessary": "not_necessary_example",
    "42: P_error grows as √N": "rms_without_mean",
    "41L: the lag inside the PD loop: α* > (K_P/K_D)·T·λ (Routh)": "lag_lower_limit",
    "41d: one-sample delay: 0 < α* < λ (Schur–Cohn)": "delay_condition",
}
# what each lemma is evidence of (tdcsym.prove's status words): these two sample their general claim (exactly for
# small k or n = 1, then at random states); the rest are symbolic proofs or exact (counter)examples, "proved"
LEMMA_EVIDENCE = {"41: norm bound ⇒ bounded ζ": "checked numerically",
                  "41: ‖I − αD*⁻¹‖₂ < 1 ⇔ 0 < α < 2λ_min(D*)": "checked numerically"}
