"""The computation delay (not in the paper): what (37) becomes when the force reaches the plant one sample late.

The law (27) computes F(t) from the measurements at t, but the plant receives it only from t + T: F_a(t) = F(t−T)
(``SimConfig.delay = 1``). Exactly, the acceleration obeys a second-order recursion (37d); with D*, H̄* slow it is
Ẍ(t) = D*⁻¹D̄*V(t−T) + Ẍ(t−T) − D*⁻¹D̄*Ẍ(t−2T) (41d), whose characteristic polynomial per eigen-direction
(D̄* = α*I, D* symmetric with eigenvalue λ) is z² − z + α*/λ: Schur stable iff 0 < α* < λ — the delay halves the
admissible range 0 < α* < 2λ_min(D*) of (41) (lemma 41d; d samples: z^(d+1) − z^d + c, c < 2 sin(π/(2(2d+1))))."""

from .base import (
    SYMBOLS,
    Assumption,
    D_bar,
    D_star,
    D_star_prev,
    F_a,
    F_a_prev,
    F_prev,
    F_prev2,
    H_bar,
    H_bar_prev,
    Section,
    Use,
    V_prev,
    X_dd,
    X_dd_prev,
    X_dd_prev2,
    inv,
)

section = Section("computation delay (not in the paper)", SYMBOLS)
add = section.add

add("22d", D_star * X_dd + H_bar, F_a, "definition", paper="(22) with the force the plant receives, F_a(t)")
add("27d", F_a, F_prev, "definition", paper="a computation delay of one sample: F_a(t) = F(t−T)")
add("27d-", F_a_prev, F_prev2, "definition", paper="(27d) one sample earlier: F_a(t−T) = F(t−2T)")
add("27-", F_prev, D_bar * V_prev + F_prev2 - D_bar * X_dd_prev2, "definition",
    paper="(27) one sample earlier: F(t−T) = D̄*V(t−T) + F(t−2T) − D̄*Ẍ(t−2T)")
add("37d", X_dd, inv(D_star) * D_bar * V_prev + inv(D_star) * D_star_prev * X_dd_prev - inv(D_star) * D_bar * X_dd_prev2
    + inv(D_star) * (H_bar_prev - H_bar), "identity",
    uses=(Use("22d", solve_for=X_dd), Use("27d"), Use("27-"), Use("27d-", solve_for=F_prev2),
          Use("22d", solve_for=F_a_prev, delayed=True)),
    paper="(not in the paper) the delayed loop's acceleration, exactly",
    note="(37) with the delay: Ẍ(t) depends on Ẍ(t−T) and Ẍ(t−2T), a second-order recursion.")
add("41d", X_dd, inv(D_star) * D_bar * V_prev + X_dd_prev - inv(D_star) * D_bar * X_dd_prev2, "approximation",
    uses=(Use("37d"),),
    assumptions=(Assumption("D*(t) ≈ D*(t−T)", D_star_prev, D_star, "slowly varying inertia"),
                 Assumption("H̄*(t) ≈ H̄*(t−T)", H_bar_prev, H_bar, "slowly varying nonlinear force")),
    paper="(not in the paper) Ẍ(t) = D*⁻¹D̄*V(t−T) + Ẍ(t−T) − D*⁻¹D̄*Ẍ(t−2T)",
    note="Per eigen-direction of D* (D̄* = α*I): z² − z + α*/λ, Schur stable iff 0 < α* < λ (lemma 41d): "
         "the one-sample delay halves (41)'s range 0 < α* < 2λ_min(D*). Checked against simulated onsets in "
         "notebooks/10_disturbances_and_noise.ipynb.")
