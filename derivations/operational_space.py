"""Operational space (Khatib), for any robot: where J is square, Λ, μ + p and J̄ are the paper's D*, H* and J⁻¹.

Not equations of the paper: they say what eq. (3) becomes for a robot with n ≥ m joints (``tdcsym.terms``),
and that for n = m nothing changes. Λ = (J D⁻¹ Jᵀ)⁻¹ is the operational-space inertia, μ + p = Λ(J D⁻¹(C + G)
− J̇q̇) the task-space bias, J̄ = D⁻¹JᵀΛ the dynamically consistent inverse. Each is proved here for every
n×n J (generic); on each robot the same identities are checked exactly at rational states
(``tdcsym.terms.exact_checks``; for the arm in ``tdcsym.prove.arm``); the null-space identity for a wide J
(m < n) is a lemma (``lemmas.null_space``).
"""

from tdcsym.algebra import matrices, vectors

from .base import J_T, SYMBOLS, Assumption, C, D, G, H_star, J, J_dot, Section, Use, inv, q_d
from .robot_dynamics import CARTESIAN_DEFS

Lambda, J_bar = matrices("Lambda J_bar")
(mu_p,) = vectors("mu_p")

section = Section("operational space (any robot)", SYMBOLS)
add = section.add

LAMBDA_DEF = Assumption("Lambda := (J D^-1 J^T)^-1 (operational-space inertia)", Lambda, inv(J * inv(D) * J_T))
H_DEF = Assumption("H* := C* + G* (eq. 4)", H_star, CARTESIAN_DEFS[1].atom + CARTESIAN_DEFS[2].atom)

add("3Λ", Lambda, CARTESIAN_DEFS[0].atom, "identity", design=(LAMBDA_DEF, CARTESIAN_DEFS[0]),
    paper="(not in the paper) Λ = (J D⁻¹ Jᵀ)⁻¹ equals D* = J⁻ᵀ D J⁻¹ where J is square", instance=False,
    note="Instance: exact at rational states for every robot (tdcsym.terms.exact_checks, python -m tdcsym.prove "
         "--urdf).")
add("3μ", mu_p, H_star, "identity", uses=(Use("2"),),
    design=(Assumption("mu+p := Lambda (J D^-1 (C + G) - Jdot qdot) (task-space bias)", mu_p,
                       Lambda * (J * inv(D) * (C + G) - J_dot * q_d)),
            LAMBDA_DEF, H_DEF, *CARTESIAN_DEFS[:3]),
    paper="(not in the paper) μ + p = Λ(J D⁻¹(C + G) − J̇ q̇) equals H* = C* + G* where J is square",
    instance=False)
add("3J̄", J_bar, inv(J), "identity",
    design=(Assumption("J_bar := D^-1 J^T Lambda (dynamically consistent inverse)", J_bar, inv(D) * J_T * Lambda),
            LAMBDA_DEF),
    paper="(not in the paper) J̄ = D⁻¹JᵀΛ equals J⁻¹ where J is square", instance=False)
