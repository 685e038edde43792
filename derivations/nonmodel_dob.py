"""Section III.B, nonmodel-based disturbance observer: eqs. (18)–(21)."""

from .base import (
    K_D,
    K_P,
    SYMBOLS,
    Assumption,
    D_bar,
    D_hat,
    F,
    F_est,
    F_est_prev,
    F_hat_ud_prev,
    F_prev,
    H_hat,
    Section,
    Use,
    V,
    X_dd,
    X_dd_d,
    X_dd_prev,
    e,
    e_d,
)

section = Section("nonmodel-based DOB (18)-(21)", SYMBOLS)
add = section.add

NONMODEL = (
    Assumption("D̂*(t) := D̄* (design)", D_hat, D_bar, "nonmodel: constant inertia"),
    Assumption("Ĥ*(t) := 0 (design)", H_hat, 0, "nonmodel: H* eliminated from Fig. 1"),
)
add("18a", F, D_bar * V - F_hat_ud_prev, "identity", uses=(Use("13a"),), design=NONMODEL,
    paper="F = D̄*V − F̂_ud(t−T), (13) with D̂* := D̄*, Ĥ* := 0")
add("18", F, D_bar * V - (F_est_prev - F_prev), "identity", uses=(Use("13"),), design=NONMODEL,
    paper="F = D̄*V − (F_est(t−T) − F(t−T))")
add("19", F_est, D_bar * X_dd, "identity", uses=(Use("11"),), design=NONMODEL,
    paper="F_est = D̄*Ẍ, D̄* = α*I: the model estimate (11) with the nonmodel design",
    note="Generic level keeps D̄* a matrix; the instance level uses D̄* = α*I.")
add("20", F, D_bar * V - D_bar * X_dd_prev + F_prev, "identity",
    uses=(Use("18"), Use("19", delayed=True)), paper="substituting the delayed (19) into (18)")
add("21", F, D_bar * (X_dd_d + K_D * e_d + K_P * e) - D_bar * X_dd_prev + F_prev, "identity",
    uses=(Use("20"), Use("6")), paper="the complete control law")
