"""Section III.A, model-based disturbance observer: eqs. (5)–(17)."""

from .base import (
    K_D,
    K_P,
    SYMBOLS,
    Assumption,
    D_hat,
    D_hat_prev,
    D_star,
    F,
    F_bar,
    F_dis,
    F_est,
    F_est_prev,
    F_hat_ud,
    F_hat_ud_prev,
    F_prev,
    F_tilde,
    F_u,
    F_ud,
    H_hat,
    H_hat_prev,
    H_star,
    Section,
    Use,
    V,
    X_dd,
    X_dd_d,
    X_dd_prev,
    e,
    e_d,
    e_dd,
)

section = Section("model-based DOB (5)-(17)", SYMBOLS)
add = section.add

add("5", D_star * X_dd + H_star + F_ud, F, "identity",
    uses=(Use("4", solve_for=F),),
    design=(Assumption("F_ud := F_u - F_dis (eq. 5)", F_ud, F_u - F_dis),),
    paper="D*Ẍ + H* + F_ud = F, F_ud = F_u − F_dis")
add("6", V, X_dd_d + K_D * e_d + K_P * e, "definition", paper="V = Ẍ_d + K_D ė + K_P e")
add("7", F, F_bar - F_hat_ud_prev, "definition", paper="F = F̄ − F̂_ud(t−T)")
add("8", F_bar, D_hat * V + H_hat, "definition", paper="F̄ = D̂*V + Ĥ*")
add("9", F_ud, F_tilde - F, "definition", paper="F_ud = F̃ − F (from Fig. 1)",
    note="Sign: with (5) the force that drives D*Ẍ + H* is F − F_ud, while (9) makes F̃ = F + F_ud; "
         "see the finding on F̂_ud.")
add("10", F_hat_ud, F_est - F, "definition", paper="F̂_ud = F_est − F")
add("11", F_est, D_hat * X_dd + H_hat, "definition", paper="F_est = D̂*Ẍ + Ĥ*")
add("12", F_hat_ud, D_hat * X_dd + H_hat - F, "identity", uses=(Use("10"), Use("11")),
    paper="substituting (11) into (10)")
add("13a", F, D_hat * V + H_hat - F_hat_ud_prev, "identity", uses=(Use("7"), Use("8")),
    paper="substituting (8) ... into (7)")
add("13", F, D_hat * V + H_hat - (F_est_prev - F_prev), "identity",
    uses=(Use("7"), Use("8"), Use("10", delayed=True)), paper="substituting (8) and (10) into (7)")
add("14", F, D_hat * V - D_hat_prev * X_dd_prev + H_hat - H_hat_prev + F_prev, "identity",
    uses=(Use("13"), Use("11", delayed=True)), paper="substituting the delayed version of (11) into (13)")
SLOW = (
    Assumption("D̂*(t) ≈ D̂*(t−T) (15)", D_hat_prev, D_hat, "fast sampling"),
    Assumption("Ĥ*(t) ≈ Ĥ*(t−T) (15)", H_hat_prev, H_hat, "fast sampling"),
    Assumption("F(t) ≈ F(t−T) (15)", F_prev, F, "fast sampling"),
)
add("15", D_hat_prev, D_hat, "approximation", assumptions=SLOW, instance=False,
    paper="D̂*(t) ≈ D̂*(t−T), Ĥ*(t) ≈ Ĥ*(t−T), F(t) ≈ F(t−T)",
    note="The assumptions themselves (listed); used by (16).")
add("16", D_hat * (V - X_dd_prev), 0, "approximation", uses=(Use("14", solve_for=V),), assumptions=SLOW,
    paper="D̂*(V − Ẍ(t−T)) = 0, from (14) under (15)",
    note="Exactly, D̂*(V − Ẍ(t−T)) = F − F(t−T) − (Ĥ* − Ĥ*(t−T)) − (D̂* − D̂*(t−T))Ẍ(t−T).")
add("17", D_hat * (e_dd + K_D * e_d + K_P * e), 0, "approximation",
    uses=(Use("6", solve_for=X_dd_d), Use("16", solve_for=V)),
    design=(Assumption("ë := Ẍ_d − Ẍ (e = X_d − X)", e_dd, X_dd_d - X_dd),),
    assumptions=(Assumption("Ẍ(t) ≈ Ẍ(t−T) (stated after (17))", X_dd_prev, X_dd, "fast sampling"),),
    paper="substituting (6) into (16), Ẍ(t) ≈ Ẍ(t−T) assumed")
