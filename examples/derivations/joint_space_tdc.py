"""Joint-space time-delayed control (Youcef-Toumi & Ito 1990; Hsia & Gao 1990), written with tdcsym.derivation.

The plant M(q)q̈ + N(q, q̇) = τ (N: Coriolis, gravity, friction, disturbances), a constant M̄ in place of M, the
time-delay estimate of everything else, N̂(t) = τ(t−L) − M̄q̈(t−L), and the law
τ = τ(t−L) + M̄(q̈_d + K_D ė + K_P e − q̈(t−L)). The acceleration error ζ = q̈ − u obeys
ζ(t) = (I − M⁻¹M̄)ζ(t−L) + r(t), hence the condition ‖I − M⁻¹M̄‖ < 1.

Check it:  python -m tdcsym.prove --derivation examples/derivations/joint_space_tdc.py --mutants
The instance model is the paper's 3-link arm as a tdcsym Robot (its exact joint-space M, C + G at rational
states, through tdcsym.terms.exact), so the steps are also checked with a real robot's matrices.
"""

from __future__ import annotations

import random
from fractions import Fraction

import sympy as sp

from tdcsym.derivation import Assumption, Derivation, I, InstanceModel, Section, Symbols, Use, inv

S = Symbols(latex={"M_bar": r"\bar M", "q_dd_d": r"\ddot q_d", "e_d": r"\dot e", "e_dd": r"\ddot e"}, delay="L")
M, M_prev = S.signal("M", kind="matrix", latex="M")  # M(q(t)) and M(q(t − L))
M_bar, K_P, K_D = S.matrices("M_bar K_P K_D")
q_dd, q_dd_prev = S.signal("q_dd", latex=r"\ddot q")
tau, tau_prev = S.signal("tau", latex=r"\tau")
N, N_prev = S.signal("N", latex="N")
u, u_prev = S.signal("u", latex="u")
N_hat, N_hat_prev = S.signal("N_hat", latex=r"\hat N")
zeta, zeta_prev = S.signal("zeta", latex=r"\zeta")
q_dd_d, e, e_d, e_dd, r = S.vectors("q_dd_d e e_d e_dd r")

plant = Section("plant", S)
plant.add("1", M * q_dd + N, tau, "definition", paper="M(q)q̈ + N(q, q̇) = τ")

law = Section("time-delay estimation and the law", S)
law.add("2", u, q_dd_d + K_D * e_d + K_P * e, "definition", paper="u = q̈_d + K_D ė + K_P e (e = q_d − q)")
law.add("3", N_hat, tau_prev - M_bar * q_dd_prev, "definition", paper="N̂(t) = τ(t−L) − M̄q̈(t−L)")
law.add("3a", N_hat, (M_prev - M_bar) * q_dd_prev + N_prev, "identity",
        uses=(Use("3"), Use("1", solve_for=tau_prev, delayed=True)),
        paper="the estimate is the delayed (M − M̄)q̈ + N: exact, no assumption")
law.add("4", tau, M_bar * u + N_hat, "definition", paper="τ = M̄u + N̂")
law.add("5", tau, tau_prev + M_bar * (q_dd_d + K_D * e_d + K_P * e - q_dd_prev), "identity",
        uses=(Use("4"), Use("3"), Use("2")), paper="τ = τ(t−L) + M̄(q̈_d + K_D ė + K_P e − q̈(t−L))")

error = Section("error dynamics", S)
error.add("6", zeta, q_dd - u, "definition", paper="ζ = q̈ − u")
error.add("7", e_dd + K_D * e_d + K_P * e, -zeta, "identity", uses=(Use("6"), Use("2", solve_for=q_dd_d)),
          design=(Assumption("ë := q̈_d − q̈ (e = q_d − q)", e_dd, q_dd_d - q_dd),),
          paper="ë + K_D ė + K_P e = −ζ: the PD error dynamics, forced by ζ")
A = I - inv(M) * M_bar
R = A * (u_prev - u) - (I - inv(M) * M_prev) * q_dd_prev + inv(M) * (N_prev - N)
error.add("8", r, R, "definition", paper="r(t) = (I − M⁻¹M̄)(u(t−L) − u) − (I − M⁻¹M(t−L))q̈(t−L) + M⁻¹(N(t−L) − N)")
error.add("9", zeta, A * zeta_prev + r, "identity",
          uses=(Use("6"), Use("1", solve_for=q_dd), Use("5"), Use("2", solve_for=q_dd_d),
                Use("1", solve_for=tau_prev, delayed=True), Use("6", solve_for=q_dd_prev, delayed=True),
                Use("8")),
          paper="ζ(t) = (I − M⁻¹M̄)ζ(t−L) + r(t)")
SLOW = (Assumption("u(t−L) ≈ u(t)", u_prev, u, "fast sampling"),
        Assumption("M(t−L) ≈ M(t)", M_prev, M, "fast sampling"),
        Assumption("N(t−L) ≈ N(t)", N_prev, N, "fast sampling"))
error.add("10", r, 0, "approximation", uses=(Use("8"),), assumptions=SLOW,
          paper="r ≈ 0 when u, M and N change little over one delay L")
error.add("11", A, 1, "condition", uses=(Use("9"), Use("10")), paper="‖I − M⁻¹M̄‖ < 1",
          note="r (8) holds −(I − M⁻¹M(t−L))ζ(t−L) through q̈(t−L): the loop's matrix is I − M⁻¹M̄ only where "
               "M(t−L) ≈ M(t) (from (10)). With r bounded, ζ stays bounded; with M̄ = m̄I and M symmetric positive "
               "definite it reads 0 < m̄ < 2λ_min(M).")


def _arm_values(rng: random.Random, free: dict) -> dict:
    """The paper's 3-link arm as a Robot: exact M = D(q), N = C(q, q̇) + G(q) at two rational states; M̄ = m̄I
    with m̄ > 0; positive diagonal gains."""
    from tdcsym import ArmParameters
    from tdcsym.robot import Robot
    from tdcsym.terms import exact

    robot = Robot.from_params(ArmParameters())

    def state() -> tuple[sp.Matrix, sp.Matrix]:
        t = [Fraction(rng.randint(-9, 9), rng.randint(1, 9)) for _ in range(3)]
        qd = [Fraction(rng.randint(-9, 9), 7) for _ in range(3)]
        x = exact(robot, "position", t, qd)
        rational = sp.Matrix(x["D"].tolist()).applyfunc(sp.Rational)
        return rational, sp.Matrix((x["C"] + x["G"]).tolist()).applyfunc(sp.Rational)

    (M_now, N_now), (M_then, N_then) = state(), state()
    m_bar = sp.Rational(rng.randint(1, 20), 100)
    return {M: M_now, N: N_now, M_prev: M_then, N_prev: N_then, M_bar: m_bar * sp.eye(3),
            K_P: 100 * sp.eye(3), K_D: 20 * sp.eye(3)}


DERIVATION = Derivation("joint-space TDC", [plant, law, error], S,
                        source="K. Youcef-Toumi and O. Ito, J. Dyn. Sys. Meas. Control 112 (1990); T. C. Hsia and "
                               "L. S. Gao, ICRA 1990",
                        instance=InstanceModel("the paper's 3-link arm as a Robot, joint space", 3, _arm_values))
