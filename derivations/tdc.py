"""Section IV.A, time-delayed control: eqs. (22)–(28), and the equivalence (21) ≡ (27)."""

from .base import (
    J_T,
    K_D,
    K_P,
    SYMBOLS,
    Assumption,
    D_bar,
    D_hat,
    D_hat_prev,
    D_star,
    D_star_prev,
    F,
    F_dis,
    F_prev,
    F_u,
    H_bar,
    H_bar_hat,
    H_bar_prev,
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
    k_T,
    tau,
)
from .model_dob import section as _model_dob
from .nonmodel_dob import section as _nonmodel_dob

section = Section("TDC (22)-(28)", SYMBOLS)
add = section.add

add("22", D_star * X_dd + H_bar, F, "identity", uses=(Use("4", solve_for=F),),
    design=(Assumption("H̄* := H* + F_u − F_dis (eq. 22, F_d read as F_dis)", H_bar, H_star + F_u - F_dis),),
    paper="D*Ẍ + H̄* = F, H̄* = H* + F_u − F_d",
    note="The paper writes F_d; with F_d = F_dis the step follows from (4); with +F_dis it is refuted.")
add("23", H_bar, F - D_hat * X_dd, "approximation", uses=(Use("22", solve_for=H_bar),),
    assumptions=(Assumption("D̂*(t) = D*(t)", D_hat, D_star, "model of the inertia exact"),),
    paper="H̄* = F − D̂*Ẍ",
    note="Exactly, H̄* = F − D*Ẍ: the 'estimate' is exact only with D̂* = D*; residual (D̂* − D*)Ẍ.")
add("24", H_bar_hat, F_prev - D_hat_prev * X_dd_prev, "definition",
    paper="Ĥ̄*(t) = F(t−T) − D̂*(t−T)Ẍ(t−T): the TDC estimate, as the law (25) computes it",
    note="The paper writes Ĥ̄*(t) = H̄*(t−T) = …; the second equality is (24a), an approximation the "
         "law never uses: (25)–(37) follow from this definition exactly (see 37*).")
add("24a", H_bar_hat, H_bar_prev, "approximation",
    uses=(Use("24"), Use("22", solve_for=H_bar_prev, delayed=True)),
    assumptions=(Assumption("D̂*(t−T) = D*(t−T)", D_hat_prev, D_star_prev, "model of the inertia exact"),),
    paper="Ĥ̄*(t) = H̄*(t−T): the estimate equals the delayed true H̄*",
    note="Exact only with D̂*(t−T) = D*(t−T), which the model-free design D̂* := D̄* of (27) abandons: the "
         "difference (D*(t−T) − D̄*)Ẍ(t−T) is what r(t) of (38) carries.")
add("25", F, D_hat * V + F_prev - D_hat_prev * X_dd_prev, "identity", uses=(Use("24"),),
    design=(Assumption("F := D̂*V + Ĥ̄* (the TDC law, (25) first line)", F, D_hat * V + H_bar_hat),),
    paper="F = D̂*V + Ĥ̄* = D̂*V + F(t−T) − D̂*(t−T)Ẍ(t−T)")
add("26", F, D_hat * (X_dd_d + K_D * e_d + K_P * e) + F_prev - D_hat_prev * X_dd_prev, "identity",
    uses=(Use("25"), Use("6")), paper="substituting (6) into (25)")
TDC_DESIGN = (
    Assumption("D̂*(t) := D̄* (design)", D_hat, D_bar, "model free"),
    Assumption("D̂*(t−T) := D̄* (design)", D_hat_prev, D_bar, "model free"),
)
add("27", F, D_bar * (X_dd_d + K_D * e_d + K_P * e) + F_prev - D_bar * X_dd_prev, "identity",
    uses=(Use("26"),), design=TDC_DESIGN, paper="(26) with D̄* in place of D̂*(t), D̂*(t−T)")
add("27k", F, D_bar * (k_T * (X_dd_d + K_D * e_d + K_P * e)) + F_prev - D_bar * X_dd_prev, "definition",
    paper="(27) with K_T = k_T I on the commanded acceleration (a reading of Sec. V), τ = JᵀF",
    note="The third reading of the torque constant: k_T scales V, not the time-delay estimate; with it "
         "the recursion keeps D̄* alone (37c), so (41) does not move with k_T.")
add("28", tau, J_T * F, "definition", paper="τ = JᵀF",
    note="The simulations use τ = K_T JᵀF with K_T = k_T I (Sec. V): see 28k.")
add("28k", tau, k_T * J_T * F, "definition", paper="K_T = k_T I (Sec. V.B)", instance=False)

_eq = {e.number: e for e in _nonmodel_dob.equations + _model_dob.equations + section.equations}
add("21≡27", _eq["21"].rhs, _eq["27"].rhs, "identity",
    paper="'the two schemes eventually become the same'",
    note="Proved with no hypothesis at all: the two right-hand sides are the same expression.")
add("14 vs 26", _eq["14"].rhs - _eq["26"].rhs, H_hat - H_hat_prev, "identity", uses=(Use("6", solve_for=V),),
    paper="(model-based DOB (14) vs model-based TDC (26))",
    note="Finding: they differ by exactly Ĥ*(t) − Ĥ*(t−T); they coincide only if Ĥ* is constant "
         "between samples (Ĥ* ≡ 0, i.e. the nonmodel case, or a constant gravity-only model at rest).")
add("PD", F, K_P * e + K_D * e_d, "definition", paper="Cartesian PD (Sec. V.B), K_D = 20I, K_P = 100I",
    note="The baseline of Table 2; with τ = K_T JᵀF (28k).")
add("PD*", D_star * e_dd + K_D * e_d + K_P * e, D_star * X_dd_d + H_bar, "identity",
    uses=(Use("PD"), Use("22", solve_for=X_dd)),
    design=(Assumption("ë := Ẍ_d − Ẍ (e = X_d − X)", e_dd, X_dd_d - X_dd),),
    paper="(the PD closed loop on the plant (22))",
    note="Why PD cannot track without a model: its error obeys D*ë + K_D ė + K_P e = D*Ẍ_d + H̄*, "
         "forced by everything the law does not cancel.")
