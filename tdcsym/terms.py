"""Dynamics, Cartesian and operational-space terms of any serial robot (``derive(robot, task=)``).

From ``tdcsym.kinematics`` (one core over any number type) this module builds

* as CasADi SX expressions in q, q̇ (what ``tdcsym.numeric(robot)`` compiles): D, C, C_mat, G, potential,
  friction, fk, orientation, J, Jdot, the operational-space terms for any n ≥ m

      Λ = (J D⁻¹ Jᵀ)⁻¹,   μ + p = Λ (J D⁻¹ (C + G) − J̇ q̇)  (``task_bias``),   J̄ = D⁻¹ Jᵀ Λ  (``J_bar``)

  and, where J is square (n = m), the paper's eq. (3)–(4): D* = J⁻ᵀ D J⁻¹, C* = J⁻ᵀ C − D* J̇ q̇, G* = J⁻ᵀ G,
  H* = C* + G*. Λ = D* and μ + p = H* there: proved for every n by ``derivations/operational_space.py`` and
  checked exactly on the instance by ``exact_checks``;
* exactly, as rationals, at rational points of the torus (c = (1−t²)/(1+t²), s = 2t/(1+t²)) with the robot's
  numbers read as the decimals written (``exact``), so identities are decided with no rounding.

Where D⁻¹ or (J D⁻¹ Jᵀ)⁻¹ appears, the SX expressions solve by LDLᵀ (both are symmetric positive definite), J⁻¹
by QR (``casadi.solve``): no symbolic inverse, so expression size grows as n³, not n!.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property, lru_cache

import casadi as ca
import numpy as np

from . import kinematics as kin
from .casadi_backend import casadi_terms
from .eigen3 import has_block
from .model import derive
from .robot import Robot

__all__ = ["RobotTerms", "derive_robot", "acceleration", "plant_acceleration", "articulated_body_sx", "ABA_FROM",
           "spd_solve", "exact", "exact_checks", "solve_exact", "OPERATIONAL", "CARTESIAN", "CLOSED_FORM"]

OPERATIONAL = ("Lambda", "task_bias", "J_bar")
CARTESIAN = ("D_star", "C_star", "G_star", "H_star")
BASE = ("D", "C", "C_mat", "G", "potential", "friction", "fk", "orientation", "J", "Jdot")


def task_size(task: str) -> int:
    """m, the task's dimension: 3 for ``"position"``, 6 for ``"pose"``.

    Raises:
        ValueError: ``task`` is neither."""
    if task not in kin.TASKS:
        raise ValueError(f"task must be one of {kin.TASKS}, got {task!r}")
    return 3 if task == "position" else 6


class _S:
    """An SX scalar as a plain Python number to numpy (SX implements numpy's array protocols, so object arrays
    of raw SX would be converted)."""

    __slots__ = ("x",)

    def __init__(self, x):
        self.x = x

    def __add__(self, o):
        if isinstance(o, np.ndarray):
            return NotImplemented
        return _S(self.x + (o.x if isinstance(o, _S) else o))

    def __radd__(self, o):
        return _S(o + self.x)

    def __sub__(self, o):
        if isinstance(o, np.ndarray):
            return NotImplemented
        return _S(self.x - (o.x if isinstance(o, _S) else o))

    def __rsub__(self, o):
        return _S(o - self.x)

    def __mul__(self, o):
        if isinstance(o, np.ndarray):
            return NotImplemented
        return _S(self.x * (o.x if isinstance(o, _S) else o))

    def __rmul__(self, o):
        return _S(o * self.x)

    def __truediv__(self, o):
        if isinstance(o, np.ndarray):
            return NotImplemented
        return _S(self.x / (o.x if isinstance(o, _S) else o))

    def __neg__(self):
        return _S(-self.x)


def _unwrap(x):
    return x.x if isinstance(x, _S) else x


def _sx(A) -> ca.SX:
    A = np.asarray(A, dtype=object)
    if A.ndim == 0:
        return ca.SX(_unwrap(A.item()))
    if A.ndim == 1:
        return ca.vertcat(*[ca.SX(_unwrap(x)) for x in A])
    return ca.vertcat(*[ca.horzcat(*[ca.SX(_unwrap(x)) for x in row]) for row in A])


def _wrap(X: ca.SX) -> np.ndarray:
    return np.array([[_S(X[i, j]) for j in range(X.shape[1])] for i in range(X.shape[0])], dtype=object)


def operational(D, C, G, J, Jdot, qd, solve, square: bool, solve_spd=None) -> dict:
    """The operational-space terms (and, if ``square``, eqs. (3)–(4)) from D, C, G, J, J̇ — written once for
    every backend: ``solve(A, B)`` = A⁻¹B in that backend; ``solve_spd`` the same for the symmetric positive
    definite D and J D⁻¹ Jᵀ (default ``solve``).

    Args:
        D: the inertia matrix.
        C: the Coriolis/centrifugal vector.
        G: gravity.
        J: the task Jacobian.
        Jdot: its time derivative.
        qd: q̇.
        solve: ``solve(A, B)`` = A⁻¹B in the backend.
        square: J is square: also D*, C*, G*, H*.
        solve_spd: ``solve`` for symmetric positive definite A, or None.
    """
    eye = np.eye(J.shape[0], dtype=int).astype(object)  # exact 1 and 0 in every backend
    spd = solve if solve_spd is None else solve_spd
    Dinv_JT = spd(D, J.T)
    Lambda = spd(J @ Dinv_JT, eye)
    out = {"Lambda": Lambda, "task_bias": Lambda @ (J @ spd(D, C + G) - Jdot @ qd), "J_bar": Dinv_JT @ Lambda}
    if square:
        J_inv = solve(J, eye)
        D_star = J_inv.T @ D @ J_inv
        out |= {"D_star": D_star, "C_star": J_inv.T @ C - D_star @ (Jdot @ qd), "G_star": J_inv.T @ G}
        out["H_star"] = out["C_star"] + out["G_star"]
    return out


class _Lazy(Mapping):
    """Terms by name, each group derived on first use of one of its names, the groups in order (a later group may
    read the earlier ones): the chain's terms, then the operational-space terms from them — a simulation without
    a model asks for the first group only."""

    def __init__(self, groups: list[tuple[tuple[str, ...], Callable[[], dict]]]):
        self._groups, self._built, self._values = groups, 0, {}
        self._names = tuple(name for names, _ in groups for name in names)
        self._lock = threading.Lock()

    def __getitem__(self, name: str):
        if name not in self._names:
            raise KeyError(name)
        with self._lock:
            while name not in self._values:
                self._values.update(self._groups[self._built][1]())
                self._built += 1
        return self._values[name]

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def __contains__(self, name) -> bool:
        return name in self._names


@dataclass(frozen=True, eq=False)
class RobotTerms:
    """The terms of ``robot`` for ``task`` ("position": the tool point, m = 3; "pose": point and orientation,
    m = 6) as CasADi SX in the symbols ``q``, ``qd`` (``sx[name]``; also as attributes), numerically
    (``evaluate``) and exactly (``exact``). ``names`` lists the terms; the Cartesian D*, C*, G*, H* exist only
    for a square J. For the paper's arm, ``arm`` is the exact trig-polynomial derivation (``tdcsym.model``)."""

    robot: Robot
    task: str
    q: ca.SX = field(repr=False)
    qd: ca.SX = field(repr=False)
    sx: Mapping = field(repr=False)
    """The terms by name (each group derived on first use)."""

    @property
    def n(self) -> int:
        return self.robot.n

    @property
    def m(self) -> int:
        return task_size(self.task)

    @property
    def square(self) -> bool:
        return self.n == self.m

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.sx)

    def __getattr__(self, name: str):
        sx = self.__dict__.get("sx", {})
        if name in sx:
            return sx[name]
        if name in CARTESIAN:
            raise AttributeError(f"{name} needs a square J: {self.robot.name} has n = {self.n}, the {self.task} "
                                 f"task m = {self.m}; use Lambda, task_bias, J_bar")
        raise AttributeError(f"{type(self).__name__} has no attribute {name!r}")

    @cached_property
    def arm(self):
        """The paper's arm derived exactly (``tdcsym.model.SymbolicArm``), or None for other robots."""
        return None if self.robot.params is None else derive(self.robot.params)

    @cached_property
    def _functions(self) -> dict[str, ca.Function]:
        return {k: ca.Function(k, [self.q, self.qd], [v]) for k, v in self.sx.items()}

    def evaluate(self, name: str, q, qd=None) -> np.ndarray:
        """Term ``name`` at (q, q̇) as floats (CasADi's virtual machine; ``tdcsym.numeric`` is the fast path).

        Args:
            name: the term.
            q: q.
            qd: q̇, for the velocity terms.
        """
        if name not in self.sx:
            raise ValueError(f"unknown term {name!r}; known: {', '.join(self.sx)}")
        args = [_state(v, self.n, label) for v, label in ((q, "q"), (qd, "qd"))]
        out = np.asarray(self._functions[name](*args), dtype=float)
        return out.reshape(-1) if out.shape[1] == 1 else out

    def exact(self, t, qd=None, q=None) -> dict[str, np.ndarray]:
        """Every term exactly (``fractions.Fraction`` arrays) at the rational torus point t (see ``exact``).

        Args:
            t: the torus point (rationals).
            qd: q̇ (rational).
            q: the prismatic joints' values (rational).
        """
        return exact(self.robot, self.task, t, qd, q)

    def sizes(self) -> dict[str, int]:
        """Operations per term after CasADi's common-subexpression elimination (instructions of the
        compiled function, inputs and outputs excluded)."""
        skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST}
        out = {}
        for name, f in self._functions.items():
            g = ca.Function(name, [self.q, self.qd], [ca.cse(f.call([self.q, self.qd])[0])])
            out[name] = sum(g.instruction_id(k) not in skip for k in range(g.n_instructions()))
        return out


def _state(v, n: int, label: str) -> np.ndarray:
    if v is None:
        return np.zeros(n)
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{label} must be {n} finite numbers, got {v!r}")
    return a


def _chain_state(q: ca.SX, qd: ca.SX) -> tuple[list, list, list, np.ndarray]:
    """(cos q_i, sin q_i, q_i, q̇_i) as the kinematics core's scalars (``_S``)."""
    qs = [_S(q[i]) for i in range(q.shape[0])]
    return ([_S(ca.cos(x.x)) for x in qs], [_S(ca.sin(x.x)) for x in qs], qs,
            np.array([_S(qd[i]) for i in range(qd.shape[0])], dtype=object))


def _sx_solve(A, B):
    """A⁻¹ B for object arrays of SX scalars, by CasADi's symbolic QR."""
    out = _wrap(ca.solve(_sx(A), _sx(B)))
    return out.reshape(-1) if np.asarray(B).ndim == 1 else out


def _sx_spd_solve(A, B):
    """A⁻¹ B for a symmetric positive definite A (object arrays of SX scalars), by ``spd_solve``'s LDLᵀ: a third of
    QR's operations, no square roots."""
    vector = np.asarray(B).ndim == 1
    out = _wrap(spd_solve(_sx(A), _sx(B)))
    return out.reshape(-1) if vector else out


CLOSED_FORM = ("fk", "J", "Jdot", "D", "C", "G", "potential", "friction")
"""The terms the paper's arm takes from its exact derivation (``tdcsym.model``; with D*, H* where J is square)."""


@lru_cache(maxsize=32)
def derive_robot(robot: Robot, task: str = "position") -> RobotTerms:
    """The terms of ``robot`` (see the module docstring) as CasADi SX; kept per process.

    The term source: the chain's kinematics (``tdcsym.kinematics``) for any robot; for the paper's arm
    (``Robot.from_params``: ``robot.params`` set) its exact trig-polynomial derivation (``tdcsym.model``, the
    expressions the paper's runs were made with) for ``CLOSED_FORM`` and, J being square, D* and H* = Λ and
    μ + p (entries 3Λ, 3μ), the rest from those. The two sources agree (tests compare them); a copy with
    ``params=None`` takes the chain's route.

    Args:
        robot: the robot.
        task: ``"position"`` or ``"pose"``.
    """
    m = task_size(task)
    q = ca.SX.sym("q", robot.n)
    qd = ca.SX.sym("qd", robot.n)
    square = robot.n == m
    t: dict = {}

    def chain_terms() -> dict:
        c, s, qs, qds = _chain_state(q, qd)
        t.update(kin.terms(kin.constants(robot, False), c, s, qs, qds, task), qd=qds)
        t["friction"] = np.array([_S(j.coulomb * ca.sign(v.x) + j.viscous * v.x) for j, v in zip(robot.joints, qds)],
                                 dtype=object)
        t["exact"] = _closed_form(robot, q, qd, square) if robot.params is not None else {}
        t.update({k: np.reshape(_wrap(v), np.shape(t[k])) for k, v in t["exact"].items() if k in CLOSED_FORM})
        return {name: _sx(t[name]) for name in BASE}

    def operational_terms() -> dict:
        op = operational(t["D"], t["C"], t["G"], t["J"], t["Jdot"], t["qd"], _sx_solve, square, _sx_spd_solve)
        sx = {name: _sx(op[name]) for name in (*OPERATIONAL, *(CARTESIAN if square else ()))}
        exact_form = t["exact"]
        if square and exact_form:
            sx |= {"D_star": exact_form["D_star"], "H_star": exact_form["H_star"], "Lambda": exact_form["D_star"],
                   "task_bias": exact_form["H_star"]}
        return sx

    return RobotTerms(robot, task, q, qd, _Lazy([(BASE, chain_terms),
                                                 ((*OPERATIONAL, *(CARTESIAN if square else ())), operational_terms)]))


def _closed_form(robot: Robot, q: ca.SX, qd: ca.SX, square: bool) -> dict[str, ca.SX]:
    """The arm's exact terms (``casadi_terms``) in the symbols ``q``, ``qd``."""
    names = (*CLOSED_FORM, *(("D_star", "H_star") if square else ()))
    inp, terms = casadi_terms(robot.params, names)
    f = ca.Function("closed_form", [inp["q"], inp["qd"]], [terms[k] for k in names])
    return dict(zip(names, f(q, qd)))


def spd_solve(A: ca.SX, b: ca.SX) -> ca.SX:
    """A⁻¹b for a symmetric positive definite SX matrix ``A`` and a right-hand side ``b`` (a vector or a matrix:
    one factorisation for all its columns), by A = L diag(d) Lᵀ (unrolled; no pivoting needed).
    """
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    d = [None] * n
    for j in range(n):
        d[j] = A[j, j] - sum((L[j][k] * L[j][k] * d[k] for k in range(j)), ca.SX(0))
        for i in range(j + 1, n):
            L[i][j] = (A[i, j] - sum((L[i][k] * L[j][k] * d[k] for k in range(j)), ca.SX(0))) / d[j]
    zero = ca.SX.zeros(1, b.shape[1])
    y = [None] * n
    for i in range(n):
        y[i] = b[i, :] - sum((L[i][k] * y[k] for k in range(i)), zero)
    x = [None] * n
    for i in range(n - 1, -1, -1):
        x[i] = y[i] / d[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), zero)
    return ca.vertcat(*x)


def turned_mobility(J_at: Callable[[ca.SX], ca.SX], q: ca.SX, D: ca.SX,
                    solve: Callable[[ca.SX, ca.SX], ca.SX] = spd_solve,
                    require_block: bool = True) -> tuple[ca.SX, ca.SX] | None:
    """The mobility J D⁻¹ Jᵀ (eq. (41)'s D*⁻¹ for a square J) in the first joint's frame, symmetrised, and that
    frame's Jacobian J₀, where the frame makes the mobility 1 + 2×2 block diagonal by structural zeros
    (``eigen3.has_block``; with ``require_block=False`` always); else None.

    For a fixed-base chain J(q) = R J(0, q₂, …, q_n) — R the rotation by q₁ about the first joint's axis, the
    identity for a prismatic joint — and D does not depend on q₁ (nothing before the first joint moves), so
    J D⁻¹ Jᵀ = R M₀ Rᵀ with M₀ = J₀ D⁻¹ J₀ᵀ, J₀ = J(0, q₂, …, q_n): the same eigenvalues, and det J = det J₀ (the
    manipulability too). For the paper's arm (a yaw joint, then two pitch joints) M₀ splits into the azimuthal
    1 × 1 and the vertical plane's 2 × 2, which ``sym_eig3`` solves with one square root.

    Args:
        J_at: the task Jacobian as a function of q.
        q: the joint positions (SX).
        D: the joint-space inertia at q.
        solve: A⁻¹B for a symmetric positive definite A.
        require_block: None unless the mobility there is block diagonal (what the bound gains from the frame).
    """
    J0 = J_at(ca.vertcat(ca.SX(0), q[1:]))
    M0 = J0 @ solve(D, J0.T)
    M0 = (M0 + M0.T) / 2
    block = M0.shape == (3, 3) and has_block(M0)
    return (M0, J0) if block or not require_block else None


def acceleration(t: dict, qd: ca.SX, tau: ca.SX, mass: ca.SX | None = None,
                 gravity: tuple[float, float, float] | None = None) -> ca.SX:
    """The plant's q̈ at one state, by a linear solve of eq. (1) (τ_dis folded into τ), not an inverse: the
    forward dynamics of every compiled function (``numeric``'s, the loop's plant, the stability test's flow).

    D q̈ + C + G + friction = τ; a payload ``mass`` m_p at the tool point adds m_p J_vᵀ(J_v q̈ + J̇_v q̇ − g) to the
    left side (J_v the tool point's velocity rows, g the gravity vector).

    Args:
        t: the plant's terms at the state, by name (D, C, G, friction; J, Jdot with a payload).
        qd: q̇.
        tau: the torque acting (τ + τ_dis + JᵀF_dis).
        mass: the payload's mass (SX), or None.
        gravity: the gravity vector (``Robot.gravity``), with a payload.
    """
    D, rhs = t["D"], tau - t["C"] - t["G"] - t["friction"]
    if mass is not None:
        g = ca.DM(list(gravity))
        Jv, Jv_dot = t["J"][0:3, :], t["Jdot"][0:3, :]
        D = D + mass * (Jv.T @ Jv)
        rhs = rhs - mass * (Jv.T @ (Jv_dot @ qd - g))
    # by LDLᵀ: D is symmetric positive definite (no pivoting, no square roots, n³/3 operations)
    return spd_solve(D, rhs)


ABA_FROM = 1
"""Joints from which the plant's forward dynamics is the articulated-body algorithm (``kinematics.articulated_body``,
O(n)) rather than the linear solve of eq. (1) (CRBA's D and an LDLᵀ, O(n³)): every chain. In the bodies' own
frames the ABA has fewer operations from one joint on (4 against 23, 385 against 652 at three, 1026 against 1938 for
the UR5) and is faster per call at every size ``benchmarks/forward_dynamics.py`` measures (3 to 30 joints, the UR5,
the Panda); only the paper's arm keeps the solve, on its exact derivation."""


def plant_acceleration(robot: Robot, t: dict, q: ca.SX, qd: ca.SX, tau: ca.SX, mass: ca.SX | None = None) -> ca.SX:
    """The plant's q̈ of eq. (1) at (q, q̇): for a chain of ``ABA_FROM`` joints or more (the kinematics' term
    source) by the articulated-body algorithm, otherwise ``acceleration`` of the terms ``t`` at that state (the
    paper's arm: its exact derivation's D, C, G). The two are the same q̈ (exactly, over the rationals: tested).

    Args:
        robot: the plant.
        t: its terms at (q, q̇) by name (``acceleration``'s; only friction is read by the ABA route).
        q: q.
        qd: q̇.
        tau: the torque acting (τ + τ_dis + JᵀF_dis).
        mass: the payload's mass at the tool point, or None.
    """
    if robot.params is not None or robot.n < ABA_FROM:
        return acceleration(t, qd, tau, mass, robot.gravity)
    return articulated_body_sx(robot, q, qd, tau - t["friction"], mass)


def articulated_body_sx(robot: Robot, q: ca.SX, qd: ca.SX, tau: ca.SX, mass: ca.SX | None = None) -> ca.SX:
    """``kinematics.articulated_body`` of ``robot`` in SX: q̈ at (q, q̇) under ``tau`` (friction already subtracted),
    a payload ``mass`` at the tool point or None.

    Args:
        robot: the robot.
        q: q.
        qd: q̇.
        tau: the joint torque, friction subtracted.
        mass: the payload's mass, or None.
    """
    c, s, qs, qds = _chain_state(q, qd)
    qdd = kin.articulated_body(kin.constants(robot, False), c, s, qs, qds, [_S(tau[i]) for i in range(tau.shape[0])],
                               None if mass is None else _S(mass))
    return _sx(qdd)


# --- exact --------------------------------------------------------------------------------------------

def solve_exact(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A⁻¹ B over the rationals by Gauss–Jordan elimination; ``ZeroDivisionError`` if A is singular."""
    A = np.array(A, dtype=object)
    vector = np.ndim(B) == 1
    B = np.array(B, dtype=object).reshape(A.shape[0], -1)
    n = A.shape[0]
    M = np.hstack([A, B])
    for col in range(n):
        pivot = next((r for r in range(col, n) if M[r, col] != 0), None)
        if pivot is None:
            raise ZeroDivisionError(f"singular matrix (column {col})")
        M[[col, pivot]] = M[[pivot, col]]
        M[col] = M[col] / M[col, col]
        for r in range(n):
            if r != col and M[r, col] != 0:
                M[r] = M[r] - M[r, col] * M[col]
    return M[:, n] if vector else M[:, n:]


def exact(robot: Robot, task: str, t, qd=None, q=None) -> dict[str, np.ndarray]:
    """Every term of ``robot`` exactly at c_i = (1−t_i²)/(1+t_i²), s_i = 2t_i/(1+t_i²) (revolute joints) and
    q_i (prismatic joints, rational), with rational q̇; the robot's numbers as exact rationals with exactly
    orthogonal rotations (``kinematics.constants(exact=True)``). Also, by dual numbers (a route independent of
    the closed forms of C_mat, J̇ and G): ``Ddot`` (Ḋ), ``Jdot_dual`` (dJ/dt) and ``Vdot`` (dV/dt). Raises
    ``ZeroDivisionError`` on the singular set.

    Args:
        robot: the robot.
        task: ``"position"`` or ``"pose"``.
        t: the torus point: one rational per revolute joint.
        qd: q̇ (rational).
        q: the prismatic joints' values (rational).
    """
    m = task_size(task)
    n = robot.n
    c, s = kin.torus_point(t)
    q = [Fraction(0)] * n if q is None else [Fraction(x) for x in q]
    qd = [Fraction(0)] * n if qd is None else [Fraction(x) for x in qd]
    if len(c) != n or len(q) != n or len(qd) != n:
        raise ValueError(f"t, q and qd must have {n} entries")
    K = kin.constants(robot, True)
    qd_arr = np.array(qd, dtype=object)
    out = kin.terms(K, c, s, q, qd_arr, task)
    out |= operational(out["D"], out["C"], out["G"], out["J"], out["Jdot"], qd_arr, solve_exact, n == m)
    dual = kin.terms(K, *kin.dual_state(c, s, q, qd), task)
    rate = np.vectorize(lambda d: d.b, otypes=[object])
    out["Ddot"], out["Jdot_dual"], out["Vdot"] = rate(dual["D"]), rate(dual["J"]), dual["potential"].b
    return out


def exact_checks(robot: Robot, task: str = "position", points: int = 3, seed: int = 0) -> list[tuple[str, bool, str]]:
    """The instance-level identities, decided exactly at ``points`` random rational states:
    (3) F = D*Ẍ + H* equals J⁻ᵀτ for τ = D q̈ + C + G, Ẍ = J q̈ + J̇ q̇ (square J);
    Λ = D* and μ + p = H* (square J); J D⁻¹ (I − Jᵀ J̄ᵀ) = 0 (any n: the null space leaves the task alone);
    D symmetric positive definite; Ḋ − 2 C_mat skew; C = C_mat q̇; J̇ = dJ/dt and G·q̇ = dV/dt (dual numbers).
    Points exactly on the singular set are
    skipped (drawn again). Each row: (name, holds, detail).

    Args:
        robot: the robot.
        task: ``"position"`` or ``"pose"``.
        points: random rational states.
        seed: the random seed.
    """
    rng = np.random.default_rng(seed)
    n, m = robot.n, task_size(task)
    rows: dict[str, list[str]] = {}

    def record(name: str, ok: bool, where: str) -> None:
        rows.setdefault(name, [])
        if not ok:
            rows[name].append(where)

    done, tried = 0, 0
    while done < points:
        tried += 1
        if tried > 10 * points:
            record("regular points found", False, f"{done} of {points} in {tried - 1} tries")
            break
        t = [Fraction(int(rng.integers(-9, 10)), int(rng.integers(1, 10))) for _ in range(n)]
        qv = [Fraction(int(rng.integers(-5, 6)), 20) for _ in range(n)]
        qdv = [Fraction(int(rng.integers(-9, 10)), 7) for _ in range(n)]
        qdd = np.array([Fraction(int(rng.integers(-9, 10)), 5) for _ in range(n)], dtype=object)
        where = f"t = {[str(x) for x in t]}"
        try:
            e = exact(robot, task, t, qdv, qv)
        except ZeroDivisionError:  # on the singular set (exactly): another point
            continue
        done += 1
        D, J = e["D"], e["J"]
        record("D symmetric", bool(np.all(D == D.T)), where)
        record("D positive definite", _positive_definite(D), where)
        S = e["Ddot"] - 2 * e["C_mat"]
        record("Ddot - 2 C_mat skew", bool(np.all(S == -S.T)), where)
        record("C = C_mat qd", bool(np.all(e["C"] == e["C_mat"] @ np.array(qdv, dtype=object))), where)
        record("Jdot = dJ/dt", bool(np.all(e["Jdot"] == e["Jdot_dual"])), where)
        record("G = dV/dq", e["Vdot"] == e["G"] @ np.array(qdv, dtype=object), where)
        null = J @ solve_exact(D, np.eye(n, dtype=int).astype(object) - J.T @ e["J_bar"].T)
        record("J D^-1 (I - J^T J_bar^T) = 0", bool(np.all(null == 0)), where)
        if n == m:
            tau = D @ qdd + e["C"] + e["G"]
            Xdd = J @ qdd + e["Jdot"] @ np.array(qdv, dtype=object)
            F = solve_exact(J.T, tau).reshape(-1)
            record("eq. (3): D* Xdd + H* = J^-T tau", bool(np.all(e["D_star"] @ Xdd + e["H_star"] == F)), where)
            record("Lambda = D*", bool(np.all(e["Lambda"] == e["D_star"])), where)
            record("task_bias = H*", bool(np.all(e["task_bias"] == e["H_star"])), where)
    return [(name, not bad, "; ".join(bad) or f"exact at {points} rational states") for name, bad in rows.items()]


def _positive_definite(A: np.ndarray) -> bool:
    """Exactly, by the signs of the pivots of Gaussian elimination (Sylvester's criterion)."""
    M = np.array(A, dtype=object)
    for k in range(M.shape[0]):
        if M[k, k] <= 0:
            return False
        M[k + 1:] = M[k + 1:] - np.outer(M[k + 1:, k] / M[k, k], M[k])
    return True
