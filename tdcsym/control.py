"""The paper's control laws as CasADi expressions, evaluated from the ``derivations/`` entries.

Nothing here retypes an equation: each law is the right-hand side of its entry, with the matrix
symbols bound to SX values and evaluated by ``tdcsym.algebra.evaluate`` with a CasADi backend.

- ``pd``: F = K_P e + K_D ė (Sec. V.B)
- ``tdc``: (27) F = D̄*(Ẍ_d + K_D ė + K_P e) + F(t−T) − D̄*Ẍ(t−T); with ``kT_on="command"`` (27k),
  k_T on the commanded acceleration: F = D̄*(k_T(Ẍ_d + K_D ė + K_P e)) + F(t−T) − D̄*Ẍ(t−T), τ = JᵀF
- ``dob_nonmodel``: (19) F_est(t−T) = D̄*Ẍ(t−T), (10) F̂_ud(t−T) = F_est(t−T) − F(t−T),
  (6) V, (18a) F = D̄*V − F̂_ud(t−T): the DOB as the paper builds it, not (27) reused
- ``dob_model``: (14) with the model D̂*, Ĥ* at t and t−T
- ``tdc_model``: (26) with the model D̂* at t and t−T
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np
import sympy as sp

from tdcsym.derivations import EQUATIONS
from tdcsym.derivations import base as b
from tdcsym.derivations.base import delayed

from .algebra import Backend, evaluate
from .terms import spd_solve

__all__ = ["CONTROLLERS", "KT_ON", "MODEL_BASED", "SX", "NUMPY", "law", "null_space_torque", "pose_errors",
           "recursion_matrix", "sample", "torque_gain"]

CONTROLLERS = ("pd", "tdc", "dob_nonmodel", "dob_model", "tdc_model")
MODEL_BASED = ("dob_model", "tdc_model")

SX = Backend(eye=ca.SX.eye, inv=ca.inv, number=lambda x: float(x), is_singular=lambda M: False)


class _Batched(Backend):
    """numpy arrays with any leading batch axes: (…, m, m) matrices."""

    def shape(self, M) -> tuple[int, int]:
        return tuple(np.shape(M)[-2:])


NUMPY = _Batched(eye=np.eye, inv=np.linalg.inv, number=lambda x: float(x), is_singular=lambda M: False)
"""Entries evaluated on numpy arrays, batched over leading axes (the bound along a run, on the nominal path)."""


@lru_cache(maxsize=1)
def _recursion() -> tuple[sp.Expr, sp.Symbol]:
    """(37K)'s recursion matrix, the coefficient of ζ(t−T): I − D*⁻¹ M D̄* (M = J⁻ᵀK_TJᵀ; K_T = I gives (41)'s
    I − D*⁻¹D̄*), with the product D*⁻¹M as one letter G = J D⁻¹ K_T Jᵀ (D*⁻¹ = J D⁻¹ Jᵀ): no J⁻¹ and no
    inverse of D* in the code, and the same for a redundant robot (Λ⁻¹ = J D⁻¹ Jᵀ, M = J̄ᵀK_TJᵀ)."""
    G = sp.Symbol("G", commutative=False)
    A = sp.expand(EQUATIONS["37K"].rhs).coeff(b.zeta_prev).subs(sp.Pow(b.D_star, -1) * b.M_KT, G)
    if A.free_symbols != {G, b.D_bar}:
        raise RuntimeError(f"entry 37K's recursion matrix is {A}, not a function of D*⁻¹M and D̄* alone: the bound "
                           "(41) cannot be generated from it")
    return A, G


def recursion_matrix(gain, D_bar, m: int, backend: Backend = SX):
    """The matrix of the bound (41) and of the recursion (37K), A = I − D*⁻¹ M D̄*, generated from entry 37K.

    Args:
        gain: D*⁻¹M = J D⁻¹ K_T Jᵀ (m × m; numpy arrays may have leading batch axes).
        D_bar: D̄* (the diagonal of α*).
        m: the task's dimension.
        backend: ``SX`` (the loop) or ``NUMPY``.
    """
    A, G = _recursion()
    return evaluate(A, {G: gain, b.D_bar: D_bar}, m, backend)


def isotropic_recursion(m: int = 3) -> bool:
    """Whether entry 37K's matrix with D̄* = α*I and D*⁻¹M = k_T G (K_T = k_T I, G = J D⁻¹ Jᵀ symmetric) is
    I − α*k_T G, checked at random values: then its eigenvalues are 1 − α*k_T μ over G's eigenvalues μ, and
    ‖A‖₂ = ρ(A) = max |1 − α*k_T μ| over the smallest and largest μ (one symmetric eigenproblem for the bound).
    A wrong entry fails the check, and the loop takes the general eigenvalues of the entry's A.

    Args:
        m: the task's dimension.
    """
    return _recursion_is(_recursion()[0], m, "isotropic")


def diagonal_recursion(m: int = 3) -> bool:
    """Whether entry 37K's matrix with a diagonal D̄* is I − G D̄* for any G = D*⁻¹M, checked at random values: then
    for a symmetric G (K_T = k_T I) and D̄* = diag(α*), α* > 0, A's eigenvalues are 1 − those of the symmetric
    D̄*^½ G D̄*^½ (similar to G D̄*), one symmetric eigenproblem for ρ(A). A wrong entry fails the check, and the
    bound takes the general eigenvalues of the entry's A.

    Args:
        m: the task's dimension.
    """
    return _recursion_is(_recursion()[0], m, "diagonal")


@lru_cache(maxsize=8)
def _recursion_is(A: sp.Expr, m: int, form: str) -> bool:
    """Entry 37K's matrix ``A`` against I − α*k_T G (``form`` "isotropic", G symmetric) or I − G D̄* ("diagonal")
    at three random points; once per matrix (every run's bound asks) and m."""
    a, k, G, d = ca.SX.sym("a"), ca.SX.sym("k"), ca.SX.sym("G", m, m), ca.SX.sym("d", m)
    if form == "isotropic":
        G_sym = (G + G.T) / 2
        diff = recursion_matrix(k * G_sym, a * ca.SX.eye(m), m) - (ca.SX.eye(m) - a * k * G_sym)
    else:
        diff = recursion_matrix(G, ca.diag(d), m) - (ca.SX.eye(m) - G @ ca.diag(d))
    rng = np.random.default_rng(37)
    check = ca.Function(f"{form}_recursion", [a, k, G, d], [diff])
    return all(np.abs(np.asarray(check(rng.uniform(0.1, 3), rng.uniform(0.1, 3), rng.standard_normal((m, m)),
                                       rng.uniform(0.1, 3, m)))).max() < 1e-12 for _ in range(3))


def _rhs(number: str, values: dict, m: int = 3) -> ca.SX:
    return evaluate(EQUATIONS[number].rhs, values, m, SX)


KT_ON = ("torque", "command")


def law(controller: str, signals: dict[sp.Symbol, ca.SX], kT_on: str = "torque", m: int = 3) -> ca.SX:
    """The task-space force F(t) of a law, evaluated from its entry in ``derivations/`` (written once).

    Args:
        controller: ``pd`` (PD), ``tdc`` (27, or 27k), ``tdc_model`` (26), ``dob_model`` (14), ``dob_nonmodel``
            (18)–(20).
        signals: the signals by ``derivations.base`` symbol (X_d, e, ė, V, F(t−T), Ẍ(t−T), D̄*, …) as SX.
        kT_on: ``"command"``: k_T on the commanded acceleration (27k).
        m: the task's dimension (3 for the paper's position task).
    """
    v = dict(signals)
    if controller == "pd":
        return _rhs("PD", v, m)
    if controller == "tdc":
        return _rhs("27k" if kT_on == "command" else "27", v, m)
    if controller == "tdc_model":
        return _rhs("26", v, m)
    if controller == "dob_model":
        v[b.V] = _rhs("6", v, m)
        return _rhs("14", v, m)
    if controller == "dob_nonmodel":
        v[b.F_est_prev] = evaluate(delayed(EQUATIONS["19"].rhs), v, m, SX)
        v[b.F_hat_ud_prev] = evaluate(delayed(EQUATIONS["10"].rhs), v, m, SX)
        v[b.V] = _rhs("6", v, m)
        return _rhs("18a", v, m)
    raise ValueError(f"unknown controller {controller!r}; known: {', '.join(CONTROLLERS)}")


def torque_gain(controller: str, kT_on: str) -> bool:
    """Whether K_T multiplies the torque (28k): always for PD (``controller`` ``"pd"``), and for the others unless
    ``kT_on`` is ``"command"`` (k_T on the commanded acceleration, 27k).
    """
    return kT_on == "torque" or controller == "pd"


def sample(controller: str, J: ca.SX, X: ca.SX, Xdot: ca.SX, ref: ca.SX, Xdd_prev: ca.SX, F_prev: ca.SX,
           alpha: ca.SX, kT: ca.SX, Kp: ca.SX, Kd: ca.SX, tau_max: ca.SX, model: dict | None = None,
           kT_on: str = "torque", errors: tuple | None = None, tau_null: ca.SX | None = None):
    """One controller sample at t_k: (τ_k, F_k, e_k).

    τ_k = sat(K_T Jᵀ F_k + τ_null, ±τ_max) with K_T = diag(kT) (28k), or, with ``kT_on="command"``,
    τ_k = sat(Jᵀ F_k + τ_null) and k_T = kT[0] inside the law (27k).

    Args:
        controller: the law (as ``law``).
        J: the task Jacobian at q_k (m×n).
        X: the tool's task coordinates X_k.
        Xdot: Ẋ_k = J q̇_k.
        ref: (X_d, Ẋ_d, Ẍ_d) stacked (m each), unless ``errors`` is given.
        Xdd_prev: the acceleration estimate Ẍ(t−T).
        F_prev: the remembered F(t−T).
        alpha: α* (or the diagonal of D̄*).
        kT: k_T per joint.
        Kp: K_P of (6).
        Kd: K_D of (6).
        tau_max: the torque limits.
        model: D̂*, Ĥ* at t and t − T for the model-based laws.
        kT_on: where k_T acts (``"torque"`` or ``"command"``).
        errors: (e, ė, Ẍ_d) given directly (the pose task's orientation error).
        tau_null: a redundant robot's null-space torque (I − JᵀJ̄ᵀ)τ₀, or None.
    """
    m, n = J.shape
    if errors is None:
        Xd, Xd_d, Xd_dd = ref[0:m], ref[m:2 * m], ref[2 * m:3 * m]
        e, e_d = Xd - X, Xd_d - Xdot
    else:
        e, e_d, Xd_dd = errors
    eye = ca.SX.eye(m)
    D_bar = ca.diag(alpha) if alpha.numel() > 1 else alpha * eye  # diag(α): α*I, or a diagonal D̄*
    signals = {b.e: e, b.e_d: e_d, b.X_dd_d: Xd_dd, b.X_dd_prev: Xdd_prev, b.F_prev: F_prev,
               b.D_bar: D_bar, b.K_P: Kp * eye, b.K_D: Kd * eye, b.k_T: kT[0], **(model or {})}
    F = law(controller, signals, kT_on, m)
    gain = ca.diag(kT) if torque_gain(controller, kT_on) else ca.SX.eye(n)
    command = gain @ J.T @ F
    if tau_null is not None:
        command = command + tau_null
    tau = ca.fmin(tau_max, ca.fmax(-tau_max, command))
    return tau, F, e


def vex(M: ca.SX) -> ca.SX:
    """The vector of the skew part of a 3×3 matrix: vex(M − Mᵀ)/2."""
    return 0.5 * ca.vertcat(M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1])


def pose_errors(X: ca.SX, R: ca.SX, Xdot: ca.SX, ref: ca.SX) -> tuple[tuple, ca.SX]:
    """The pose task's (e, ė, Ẍ_d) and its orientation error e_o.

    e = (X_d − X, e_o) with e_o = vex(R_d Rᵀ)/2 = sin θ·axis of the rotation from R to R_d (world frame; a
    first-order error, so |θ| < π/2 is assumed), ė = Ẋ_d − Ẋ with the angular rows ω.

    Args:
        X: the tool position.
        R: the tool rotation.
        Xdot: (v, ω) of the tool, J q̇.
        ref: (X_d (3), R_d (9, column-major), Ẋ_d (6: v_d, ω_d), Ẍ_d (6)).
    """
    R_d = ca.reshape(ref[3:12], 3, 3)
    e_o = vex(R_d @ R.T)
    return (ca.vertcat(ref[0:3] - X, e_o), ref[12:18] - Xdot, ref[18:24]), e_o


def null_space_torque(J: ca.SX, D: ca.SX, q: ca.SX, qd: ca.SX, q0: ca.SX, K_null: ca.SX, k_q: ca.SX,
                      solve_spd=spd_solve):
    """A redundant robot's posture torque through the dynamically consistent null space, and J̄ᵀ.

    τ_null = (I − JᵀJ̄ᵀ) τ₀, τ₀ = −K_null (q̇ + k_q (q − q0)), J̄ᵀ = Λ J D⁻¹ (Λ = (J D⁻¹ Jᵀ)⁻¹), so that
    J D⁻¹ τ_null = 0 (lemma 3J̄): the task acceleration does not see it.

    Args:
        J: the task Jacobian.
        D: the robot's inertia matrix (the projector's metric).
        q: the joint positions.
        qd: the joint velocities.
        q0: the posture the null space pulls toward.
        K_null: the damping gain.
        k_q: the stiffness (1/s).
        solve_spd: A⁻¹B for the symmetric positive definite D and J D⁻¹ Jᵀ (default ``spd_solve``, unrolled).
    """
    # D and J D⁻¹ Jᵀ are symmetric positive definite: LDLᵀ (no square roots, a third of QR's operations, and so a
    # smaller derivative for the stability test)
    DJ = solve_spd(D, J.T)
    Jbar_T = solve_spd(J @ DJ, DJ.T)
    tau0 = -K_null * (qd + k_q * (q - q0))
    return tau0 - J.T @ (Jbar_T @ tau0), Jbar_T
