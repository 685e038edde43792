"""The plant: a robot's terms from its term source, its forward dynamics (eq. (1), a payload at the tool) and
one RK4 step of it under a held input."""

from __future__ import annotations

from functools import lru_cache

import casadi as ca

from ..params import ArmParameters
from ..robot import Robot, as_robot
from ..terms import derive_robot, plant_acceleration

PLANT_TERMS = ("fk", "J", "Jdot", "D", "C", "G", "friction")  # what the loop needs of the plant


def _plant_terms(plant: Robot, task: str) -> tuple[dict[str, ca.SX], dict[str, ca.SX]]:
    """(inputs q, qd, tau; the plant's terms as SX, with its tool orientation for the pose task), from its term
    source (``terms.derive_robot``: the exact derivation for the paper's arm)."""
    t = derive_robot(plant, task)
    names = (*PLANT_TERMS, "orientation")
    return {"q": t.q, "qd": t.qd, "tau": ca.SX.sym("tau", plant.n)}, {k: t.sx[k] for k in names}


def _model_terms(model: Robot, task: str) -> ca.Function:
    """The nominal model's D̂*, Ĥ* at (q, q̇): Λ and μ + p, eq. (3)'s D*, H* where J is square (entries 3Λ,
    3μ; the exact derivation's D*, H* for the paper's arm)."""
    t = derive_robot(model, task)
    return ca.Function("model", [t.q, t.qd], [t.sx["Lambda"], t.sx["task_bias"]])


@lru_cache(maxsize=32)
def forward_dynamics(params: Robot | ArmParameters, task: str = "position", payload: bool = False) -> ca.Function:
    """The plant's q̈ (``terms.plant_acceleration``) as a CasADi function of (q, q̇, u); built once per process (the
    loop's step, its call-based twin and the stability test's flow all read it).

    Args:
        params: the plant.
        task: the task whose tool point carries a payload.
        payload: u = (τ, m_p) instead of u = τ.
    """
    params = as_robot(params)
    inp, t = _plant_terms(params, task)
    q, qd, tau = inp["q"], inp["qd"], inp["tau"]
    mass = ca.SX.sym("m_p") if payload else None
    u = tau if mass is None else ca.vertcat(tau, mass)
    qdd = plant_acceleration(params, t, q, qd, tau, mass)
    return ca.Function("plant", [q, qd, u], [qdd], ["q", "qd", "u"], ["qdd"])


def rk4_step(deriv, x, h):
    """One classical RK4 step of ẋ = ``deriv(x)`` (SX or MX). Applied to the state with its sensitivities (the
    variational equations) it is the exact derivative of the step (``stability._rk4_jacobian``).

    Args:
        deriv: ẋ as a function of x.
        x: the state.
        h: the step.
    """
    k1 = deriv(x)
    k2 = deriv(x + h / 2 * k1)
    k3 = deriv(x + h / 2 * k2)
    k4 = deriv(x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def plant_rk4(params: Robot | ArmParameters, h: float | None = None, task: str = "position",
              payload: bool = False, calls: bool = False) -> ca.Function:
    """One RK4 step of the plant x = (q, q̇) under the input u held over the step (``forward_dynamics``).

    Args:
        params: the plant.
        h: the step (s); None: the step length is the function's third input.
        task: as ``forward_dynamics``.
        payload: as ``forward_dynamics``.
        calls: the four stages call the plant's function (an MX graph: its generated C holds the plant once, not
            four times; the same arithmetic, bit for bit) instead of inlining it (SX, what the SIMD lanes read).
    """
    f_dyn = forward_dynamics(params, task, payload)
    n = f_dyn.size1_in(0)
    sym = ca.MX.sym if calls else ca.SX.sym
    tau = sym("u", f_dyn.size1_in(2))
    x = sym("x", 2 * n)
    hs = sym("h") if h is None else h

    x_next = rk4_step(lambda xx: ca.vertcat(xx[n:], f_dyn(xx[:n], xx[n:], tau)), x, hs)
    if h is None:
        return ca.Function("rk4", [x, tau, hs], [x_next], ["x", "tau", "h"], ["x_next"])
    return ca.Function("rk4", [x, tau], [x_next], ["x", "tau"], ["x_next"])
