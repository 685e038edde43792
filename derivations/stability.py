"""Section IV.B, stability analysis: eqs. (29)–(41), with the torque constant k_T."""

from .base import (
    J_T,
    M_KT,
    SYMBOLS,
    Assumption,
    D_bar,
    D_star,
    D_star_prev,
    F,
    F_eff,
    F_eff_prev,
    F_prev,
    H_bar,
    H_bar_prev,
    I,
    M_KT_prev,
    Section,
    Use,
    V,
    V_prev,
    X_dd,
    X_dd_d,
    X_dd_prev,
    inv,
    k_T,
    r,
    tau,
    zeta,
    zeta_prev,
)

section = Section("stability (29)-(41)", SYMBOLS)
add = section.add

A = I - inv(D_star) * D_bar
R38 = (A * (V_prev - V) - (I - inv(D_star) * D_star_prev) * X_dd_prev
       + inv(D_star) * (H_bar_prev - H_bar))

add("29", zeta, X_dd - V, "definition", paper="ζ = Ẍ − V")
add("30a", D_star * zeta, D_star * (inv(D_star) * (F - H_bar) - V), "identity",
    uses=(Use("29"), Use("22", solve_for=X_dd)), paper="Ẍ from (22) into D*·(29)")
add("30", D_star * zeta, F - H_bar - D_star * V, "identity",
    uses=(Use("29"), Use("22", solve_for=X_dd)), paper="D*ζ = F − H̄* − D*V")
add("31", D_star * zeta, D_bar * V + F_prev - D_bar * X_dd_prev - H_bar - D_star * V, "identity",
    uses=(Use("30", solve_for=zeta), Use("27"), Use("6", solve_for=X_dd_d)),
    paper="substituting the TDC law (27) into (30)")
add("32a", D_star * zeta, D_bar * V + D_star_prev * X_dd_prev + H_bar_prev - D_bar * X_dd_prev - H_bar
    - D_star * V, "identity", uses=(Use("31", solve_for=zeta), Use("22", solve_for=F_prev, delayed=True)),
    paper="substituting the delayed (22) for F(t−T) into (31)")
add("32", D_star * zeta, (D_bar - D_star) * V + (D_star_prev - D_bar) * X_dd_prev + H_bar_prev - H_bar,
    "identity", uses=(Use("32a", solve_for=zeta),), paper="(32), rearranged")
add("33", zeta, (inv(D_star) * D_bar - I) * V + inv(D_star) * (D_star_prev - D_bar) * X_dd_prev
    + inv(D_star) * (H_bar_prev - H_bar), "identity", uses=(Use("32", solve_for=zeta),),
    paper="dividing (32) by D*")
add("34", zeta, -A * V + inv(D_star) * (D_star_prev - D_bar) * V_prev
    + inv(D_star) * (D_star_prev - D_bar) * zeta_prev + inv(D_star) * (H_bar_prev - H_bar), "identity",
    uses=(Use("33"), Use("29", solve_for=X_dd_prev, delayed=True)),
    paper="substituting Ẍ(t−T) = V(t−T) + ζ(t−T) into (33)")
add("35", zeta, -A * V + inv(D_star) * (D_star_prev - D_bar) * V_prev + A * zeta_prev
    - (I - inv(D_star) * D_star_prev) * zeta_prev + inv(D_star) * (H_bar_prev - H_bar), "identity",
    uses=(Use("34"),), paper="adding and subtracting ζ(t−T)")
add("36", zeta, A * zeta_prev + A * (V_prev - V) - (I - inv(D_star) * D_star_prev) * X_dd_prev
    + inv(D_star) * (H_bar_prev - H_bar), "identity",
    uses=(Use("35"), Use("29", delayed=True)),
    paper="substituting ζ(t−T) = Ẍ(t−T) − V(t−T) into (35) (one term only: rewriting modulo (29))")
add("38", r, R38, "definition", paper="r(t) = [I − D*⁻¹D̄*](V(t−T) − V(t)) − … (38)",
    note="The paper's last term writes D*⁻¹ without its argument; it is D*⁻¹(t).")
add("37", zeta, A * zeta_prev + r, "identity", uses=(Use("36"), Use("38")),
    paper="ζ(t) = [I − D*⁻¹D̄*]ζ(t−T) + r(t)")
add("37*", zeta, A * zeta_prev + R38, "identity",
    uses=(Use("29"), Use("22", solve_for=X_dd), Use("27"), Use("6", solve_for=X_dd_d),
          Use("22", solve_for=F_prev, delayed=True), Use("29", solve_for=X_dd_prev, delayed=True)),
    paper="(37) end to end from the plant (22), the law (27) and ζ (29) alone")
SLOW = (
    Assumption("V(t) ≈ V(t−T)", V_prev, V, "fast sampling"),
    Assumption("D*(t) ≈ D*(t−T)", D_star_prev, D_star, "fast sampling"),
    Assumption("H̄*(t) ≈ H̄*(t−T)", H_bar_prev, H_bar, "fast sampling"),
)
add("39a", r, 0, "approximation", uses=(Use("38"),), assumptions=SLOW,
    paper="'r(t) can be zero if … V(t) ≈ V(t−T), D*(t) ≈ D*(t−T), H̄*(t) ≈ H̄*(t−T)'")
add("39", zeta - A * zeta_prev, 0, "approximation", uses=(Use("37"), Use("38")), assumptions=SLOW,
    paper="ζ(t) − [I − D*⁻¹D̄*]ζ(t−T) = 0")
add("40", zeta - A * zeta_prev, 0, "approximation", uses=(Use("37"), Use("38")), assumptions=SLOW,
    paper="ζ(k) − [I − D*⁻¹(k)D̄*]ζ(k−1) = 0 (t = kT: a renaming of (39))", instance=False)
KT_PLANT = (
    Assumption("the plant receives F_eff := J⁻ᵀτ", F_eff, inv(J_T) * tau),
    Assumption("the law's memory F(t−T) = F_eff(t−T)/k_T (it stores its own F)", F_prev, F_eff_prev / k_T),
)
add("37k", zeta, (I - k_T * inv(D_star) * D_bar) * zeta_prev + R38.xreplace({D_bar: k_T * D_bar}), "identity",
    uses=(Use("29"), Use("22k", solve_for=X_dd), Use("27"), Use("6", solve_for=X_dd_d), Use("28k"),
          Use("22k", solve_for=F_eff_prev, delayed=True), Use("29", solve_for=X_dd_prev, delayed=True)),
    design=KT_PLANT, paper="(Sec. V: τ = K_T JᵀF, K_T = k_T I)",
    note="Finding: k_T and D̄* enter the recursion only as the product k_T·D̄* (= k_T α* I), when the law "
         "remembers its own F(t−T) = J⁻ᵀτ(t−T)/k_T.")
add("37c", zeta, A * zeta_prev + R38 + (k_T - 1) * inv(D_star) * D_bar * V, "identity",
    uses=(Use("29"), Use("22", solve_for=X_dd), Use("27k"), Use("6", solve_for=X_dd_d),
          Use("22", solve_for=F_prev, delayed=True), Use("29", solve_for=X_dd_prev, delayed=True)),
    paper="(k_T on the commanded acceleration, (27k))",
    note="Exact: the recursion matrix stays I − D*⁻¹D̄* for every k_T; k_T ≠ 1 adds the forcing "
         "(k_T − 1)D*⁻¹D̄*V(t), an α*-independent bias once D̄* ≈ D*.")
add("22k", D_star * X_dd + H_bar, F_eff, "definition", paper="(22) with the force the plant receives",
    instance=False)
R_M = (R38.xreplace({D_bar: M_KT * D_bar})
       + inv(D_star) * (M_KT * inv(M_KT_prev) - I) * (D_star_prev * X_dd_prev + H_bar_prev))
add("37K", zeta, (I - inv(D_star) * M_KT * D_bar) * zeta_prev + R_M, "identity",
    uses=(Use("29"), Use("22", solve_for=X_dd), Use("22", solve_for=F_prev, delayed=True),
          Use("29", solve_for=X_dd_prev, delayed=True)),
    design=(Assumption("plant force J⁻ᵀK_TJᵀF_c, F_c the law (27)", F,
                       M_KT * (D_bar * V + inv(M_KT_prev) * F_prev - D_bar * X_dd_prev)),),
    paper="(diagonal joint-space K_T, M = J⁻ᵀK_TJᵀ)",
    note="Exact: D̄* becomes M(t)D̄* and r gains D*⁻¹(M(t)M(t−T)⁻¹ − I)(D*(t−T)Ẍ(t−T) + H̄*(t−T)), "
         "which vanishes only if M is constant (e.g. K_T = k_T I).")
# Where TDC really loses the path at small α* (not in the paper): with D* and H̄* slow but V(t) ≠ V(t−T), the
# recursion (37) is a first-order lag of the acceleration behind its command, whose time constant grows as α*
# shrinks; inside the PD loop it gives the lower α* limit (the Routh lemma of tdcsym.prove.lemmas, 41L).
LAG = (
    Assumption("D*(t) ≈ D*(t−T)", D_star_prev, D_star, "slowly varying inertia (not V: the lag is V's change)"),
    Assumption("H̄*(t) ≈ H̄*(t−T)", H_bar_prev, H_bar, "slowly varying nonlinear force"),
)
add("41L", X_dd, inv(D_star) * D_bar * V + A * X_dd_prev, "approximation",
    uses=(Use("29", solve_for=X_dd), Use("37"), Use("38"), Use("29", delayed=True)), assumptions=LAG,
    paper="(not in the paper) Ẍ(t) = D*⁻¹D̄* V(t) + [I − D*⁻¹D̄*] Ẍ(t−T): a first-order lag",
    note="With D̄* = α*I and D* ≈ λI the acceleration lags its command with pole 1 − α*/λ: in continuous time "
         "τ_e Ẍ' = V − Ẍ, τ_e ≈ Tλ/α*. Inside the PD loop (6) the error obeys τ_e s³ + s² + K_D s + K_P = 0, Hurwitz "
         "iff α* > (K_P/K_D)·T·λ (Routh; lemma 41L); with k_T on the torque α*k_T, and λ_max(D*) the worst "
         "direction. An approximation: it neglects the change of D*, H̄* over a sample, saturation and friction's "
         "discontinuity, and replaces the discrete lag by its continuous equivalent.", instance=False)
add("41", A, 1, "condition", uses=(Use("37"), Use("39a")), paper="‖I − D*⁻¹(k)D̄*‖ < 1",
    note="r (38) holds −(I − D*⁻¹D*(t−T))ζ(t−T) through Ẍ(t−T): the matrix is I − D*⁻¹D̄* only where "
         "D*(t) ≈ D*(t−T) (from (39a)). The lemmas in tdcsym.prove.lemmas: sufficient (with r bounded), not necessary.",
    instance=False)
