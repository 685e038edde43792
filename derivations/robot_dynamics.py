"""Section II, robot dynamics: eqs. (1)–(4)."""

from .base import (
    J_T,
    SYMBOLS,
    Assumption,
    C,
    C_star,
    D,
    D_star,
    F,
    F_dis,
    F_u,
    G,
    G_star,
    H_star,
    J,
    J_dot,
    Section,
    Use,
    X_d,
    X_dd,
    inv,
    q_d,
    q_dd,
    tau,
    tau_dis,
    tau_u,
)

section = Section("robot dynamics (1)-(4)", SYMBOLS)
add = section.add

# The paper never says how F_u, F_dis relate to τ_u, τ_dis; (3) needs F_u = J⁻ᵀτ_u etc. (as (28)
# gives F = J⁻ᵀτ for the input), and Ẍ = J q̈ + J̇ q̇, the time derivative of (2).
CARTESIAN_DEFS = (
    Assumption("D* := J^-T D J^-1 (eq. 3)", D_star, inv(J_T) * D * inv(J)),
    Assumption("C* := -J^-T D J^-1 Jdot J^-1 Xdot + J^-T C (eq. 3)", C_star,
               -inv(J_T) * D * inv(J) * J_dot * inv(J) * X_d + inv(J_T) * C),
    Assumption("G* := J^-T G (eq. 3)", G_star, inv(J_T) * G),
    Assumption("F_u := J^-T tau_u (not stated)", F_u, inv(J_T) * tau_u),
    Assumption("F_dis := J^-T tau_dis (not stated)", F_dis, inv(J_T) * tau_dis),
    Assumption("Xddot = J qddot + Jdot qdot (d/dt of (2))", X_dd, J * q_dd + J_dot * q_d),
)

add("1", D * q_dd + C + G + tau_u, tau + tau_dis, "definition",
    paper="D(q)q̈ + C(q, q̇) + G(q) + τ_u = τ + τ_dis",
    note="Joint-space model; for the 3-link arm D, C, G are derived by Euler–Lagrange (tdcsym.model) "
         "and checked against Pinocchio.", instance=False)
add("2", X_d, J * q_d, "definition", paper="Ẋ(t) = J(q)q̇(t)", instance=False,
    note="X_d here is Ẋ (the symbol name is the velocity); J = ∂fk/∂q for the arm.")
add("3", D_star * X_dd + C_star + G_star + F_u, F + F_dis, "identity",
    uses=(Use("1", solve_for=tau), Use("2"), Use("28", solve_for=F)), design=CARTESIAN_DEFS,
    paper="D*Ẍ + C* + G* + F_u = F + F_dis, D* = J⁻ᵀDJ⁻¹, C* = −J⁻ᵀDJ⁻¹J̇J⁻¹Ẋ + J⁻ᵀC, G* = J⁻ᵀG",
    note="Uses τ = JᵀF of (28) (stated later) and needs F_u = J⁻ᵀτ_u, F_dis = J⁻ᵀτ_dis, which the paper "
         "leaves implicit. "
         "Instance: proved for the 3-link arm by trig-polynomial reduction (see 'arm' checks).",
    instance=False)
add("4", D_star * X_dd + H_star + F_u, F + F_dis, "identity",
    uses=(Use("3", solve_for=F),),
    design=(Assumption("H* := C* + G* (eq. 4)", H_star, C_star + G_star),),
    paper="D*Ẍ + H* + F_u = F + F_dis, H* = C* + G*", instance=False)
