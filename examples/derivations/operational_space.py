"""Operational-space decoupling (Khatib 1987) and the damped least-squares inverse (Nakamura & Hanafusa 1986;
Wampler 1986), written with tdcsym.derivation: identities with inverses of products and of sums, for a task
Jacobian J of any size m×n (redundant, square or not), proved for every m and n.

Plant M q̈ + h = τ (M symmetric), task Ẍ = J q̈ + J̇ q̇, torque τ = JᵀF. Khatib: Λ = (J M⁻¹ Jᵀ)⁻¹, the
dynamically consistent inverse J̄ = M⁻¹JᵀΛ, the null-space projector P = I − J̄J (idempotent, JP = 0, and a
null-space torque Pᵀτ₀ makes no task acceleration), and the task dynamics ΛẌ + Λ(JM⁻¹h − J̇q̇) = F. Damped
least squares: Jᵀ(JJᵀ + λI)⁻¹ = (JᵀJ + λI)⁻¹Jᵀ (the push-through identity: an inverse of a sum on each side).
The random exact cross-checks use n = 4 joints and an m = 2 task (a redundant arm).

Check it:  python -m tdcsym.prove --derivation examples/derivations/operational_space.py --mutants
"""

from __future__ import annotations

from tdcsym.derivation import Derivation, I, Section, Symbols, Use, inv, transpose

S = Symbols(latex={"Lam": r"\Lambda", "J_bar": r"\bar J", "J_dot": r"\dot J", "q_d": r"\dot q",
                   "q_dd": r"\ddot q", "X_dd": r"\ddot X", "tau_0": r"\tau_0", "lam": r"\lambda"})
M, = S.matrices("M", symmetric=True)  # joint-space inertia, n×n
J, J_dot = S.matrices("J J_dot", shape=("m", "n"))
Lam, = S.matrices("Lam", shape=("m", "m"))
J_bar, = S.matrices("J_bar", shape=("n", "m"))
P, = S.matrices("P")  # the null-space projector, n×n
q_d, q_dd, h, tau, tau_0 = S.vectors("q_d q_dd h tau tau_0")
X_dd, F = S.vectors("X_dd F", rows="m")
lam, = S.scalars("lam")

J_T = transpose(J)

plant = Section("plant and task", S)
plant.add("1", M * q_dd + h, tau, "definition", paper="M q̈ + h = τ")
plant.add("2", X_dd, J * q_dd + J_dot * q_d, "definition", paper="Ẍ = J q̈ + J̇ q̇")
plant.add("3", tau, J_T * F, "definition", paper="τ = JᵀF")

osc = Section("operational space (Khatib 1987)", S)
osc.add("4", Lam, inv(J * inv(M) * J_T), "definition", paper="Λ = (J M⁻¹ Jᵀ)⁻¹")
osc.add("5", J_bar, inv(M) * J_T * Lam, "definition", paper="J̄ = M⁻¹JᵀΛ (dynamically consistent inverse)")
osc.add("6", J * J_bar, I, "identity", uses=(Use("5"), Use("4")), paper="J J̄ = I")
osc.add("7", P, I - J_bar * J, "definition", paper="P = I − J̄J (null-space projector)")
osc.add("8", P * P, P, "identity", uses=(Use("7"), Use("5"), Use("4")), paper="P² = P")
osc.add("9", J * P, 0, "identity", uses=(Use("7"), Use("5"), Use("4")), paper="J P = 0")
osc.add("10", J * inv(M) * transpose(P) * tau_0, 0, "identity", uses=(Use("7"), Use("5"), Use("4")),
        paper="J M⁻¹Pᵀτ₀ = 0: a null-space torque Pᵀτ₀ makes no task acceleration (dynamic consistency)")
osc.add("11", Lam * X_dd + Lam * (J * inv(M) * h - J_dot * q_d), F, "identity",
        uses=(Use("2"), Use("1", solve_for=q_dd), Use("3"), Use("4")),
        paper="Λ Ẍ + Λ(J M⁻¹ h − J̇ q̇) = F (the task-space dynamics)")

dls = Section("damped least squares", S)
dls.add("12", J_T * inv(J * J_T + lam * I), inv(J_T * J + lam * I) * J_T, "identity",
        paper="Jᵀ(JJᵀ + λI)⁻¹ = (JᵀJ + λI)⁻¹Jᵀ (push-through; both inverses exist for λ > 0)")

DERIVATION = Derivation("operational space and damped least squares", [plant, osc, dls], S,
                        n={"n": 4, "m": 2},
                        source="O. Khatib, IEEE J. Robot. Autom. 3 (1987); Y. Nakamura and H. Hanafusa, J. Dyn. Sys. "
                               "Meas. Control 108 (1986); C. W. Wampler, IEEE Trans. SMC 16 (1986)")
