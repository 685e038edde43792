"""The compiled loop's memory: its state, outputs, parameters and reference, by name (n joints, an m-dimensional
task), and how a flat vector splits into them."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class LoopExtras:
    """What disturbances, measurement and computation add to the loop's graph (``SimConfig.extras``): the
    torque queue of a ``delay`` of d samples, the low-pass state of ``accel="filtered"``, the per-sample inputs
    τ_dis, F_dis, the measurement noise of q and q̇, the encoder quantum and the payload mass."""

    delay: int = 0
    """Samples of computation delay (a torque queue of that length)."""
    filtered: bool = False
    """The low-pass state of ``accel="filtered"``."""
    joint_dis: bool = False
    """A per-sample input of joint torques τ_dis."""
    task_dis: bool = False
    """A per-sample input of task forces F_dis."""
    noise: bool = False
    """Per-sample measurement noise of q and q̇."""
    quantized: bool = False
    """The encoder quantum on the measured q."""
    payload: bool = False
    """A per-sample payload mass at the tool."""


NO_EXTRAS = LoopExtras()


def _layouts(n: int, m: int, with_bound: bool = True, extras: LoopExtras = NO_EXTRAS) -> dict:
    """The loop's state, outputs, parameters and reference width for n joints and an m-dimensional task. With
    m = 3 the bound (41) is computed in the loop in closed form; otherwise the loop outputs the m×m matrices
    J D⁻¹ Jᵀ and J D⁻¹ K_T Jᵀ and the bound is taken from them afterwards (``_bound``); without the bound
    (``SimConfig.bound=False``) neither. ``extras`` add state (the filter, the torque queue), parameters (the
    filter's β, the encoder quantum) and per-sample inputs after the reference (``ref_extra``); ``u`` is the
    plant's input: the torque, and the payload mass when there is one."""
    state = (("q", n), ("qd", n), ("F_prev", m), ("Xdot_prev", m), ("Xdd_exact", m), ("Dhat_prev", m * m),
             ("Hhat_prev", m), *((("Xdd_filt", m),) if extras.filtered else ()),
             *((("tau_queue", extras.delay * n),) if extras.delay else ()), ("halted", 1))
    bound = (("norm2", 1), ("rho", 1), ("lam_min", 1)) if m == 3 else (("mobility", m * m), ("gain", m * m))
    bound = bound if with_bound else ()
    output = (("X", 3), *((("e_o", 3),) if m == 6 else ()), ("q", n), ("qd", n), ("tau", n), ("F", m), *bound,
              ("det_J", 1), ("flag", 1))
    params = (("alpha", m), ("kT", n), ("Kp", 1), ("Kd", 1), ("tau_max", n), ("T", 1),
              *((("K_null", 1), ("k_q", 1), ("q0", n)) if n > m else ()),
              *((("beta", 1),) if extras.filtered else ()), *((("quantum", 1),) if extras.quantized else ()))
    ref_extra = (*((("tau_dis", n),) if extras.joint_dis else ()), *((("F_dis", m),) if extras.task_dis else ()),
                 *((("noise_q", n), ("noise_qd", n)) if extras.noise else ()),
                 *((("payload", 1),) if extras.payload else ()))
    base = 9 if m == 3 else 3 + 9 + 2 * m
    return {"state": state, "output": output, "params": params, "ref_base": base, "ref_extra": ref_extra,
            "ref": base + _size(ref_extra), "u": n + (1 if extras.payload else 0)}


def _split(x, layout) -> dict:
    """Consecutive row blocks of ``x`` (an SX column or a numpy array) named by ``layout``."""
    out, k = {}, 0
    for name, n in layout:
        out[name] = x[k:k + n]
        k += n
    return out


def _size(layout) -> int:
    return sum(n for _, n in layout)


_ARM = _layouts(3, 3)
STATE, OUTPUT, PARAMS = _ARM["state"], _ARM["output"], _ARM["params"]
