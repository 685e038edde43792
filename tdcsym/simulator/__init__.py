"""The closed-loop simulator: PD, TDC and both DOBs in Cartesian space, with the bound (41) along the run.

Semantics (every choice a named option of ``SimConfig``, default first):

- **Plant**, continuous: D(q)q̈ + C(q, q̇) + G(q) + friction(q̇) = τ_applied, friction
  0.5 sgn(q̇) + 0.3 q̇ per joint (Table 1); fixed-step RK4 with ``plant_dt`` = 1e-4 s (T must be a
  whole multiple of it); τ held constant between samples (zero-order hold). Starts at rest at q0.
- **Controller**, at t_k = kT, from exact measurements q_k, q̇_k: X_k = fk(q_k), Ẋ_k = J q̇_k,
  e_k = X_d(t_k) − X_k, ė_k = Ẋ_d(t_k) − Ẋ_k, V_k = Ẍ_d(t_k) + K_D ė_k + K_P e_k (eq. 6), K_P = 100 I,
  K_D = 20 I. Laws (``controller``): ``pd``, ``tdc`` (27), ``dob_nonmodel`` (18)–(20), ``dob_model``
  (14) and ``tdc_model`` (26) with the nominal model (optionally with a relative mass error), all
  evaluated from the ``derivations/`` entries (``tdcsym.control``).
- **Acceleration** Ẍ_{k−1} (``accel``): ``"difference"``: (Ẋ_k − Ẋ_{k−1})/T; ``"exact"``: the plant's
  true Cartesian acceleration J q̈ + J̇ q̇ just after t_{k−1}. Start (``start``): ``"zero"``:
  F_{−1} = 0, Ẍ_{−1} = 0; ``"gravity"``: F_{−1} = J⁻ᵀ K_T⁻¹ G(q0).
- **Torque**: τ_k = sat(K_T J(q_k)ᵀ F_k, ±τ_max), K_T = k_T I (scalar or per-joint vector). The F_{k−1}
  the law remembers (``memory``): ``"commanded"`` (the law's own F), ``"applied"``
  (J⁻ᵀ K_T⁻¹ τ_applied, anti-windup) or ``"torque"`` (J⁻ᵀ τ_applied: the applied force by (28),
  k_T included, so that k_T compounds through the memory).
- **Where k_T acts** (``kT_on``): ``"torque"``: as above (28k); ``"command"``: on the commanded
  acceleration, F = D̄*(k_T V) + F(t−T) − D̄*Ẍ(t−T) (27k), τ = sat(JᵀF) — a scalar k_T, for ``tdc``
  (PD is the same under both readings). Then "applied" memory is J⁻ᵀτ_applied and the bound below
  has no k_T (37c).
- **Trajectory**: circle of radius ρ through X0 at t = 0 in the plane with unit normal ``normal``
  (default (1, 1, 1)/√3), ``period`` P, one full turn. With the shoulder p_s = (0, 0, l1),
  u = normalize((X0 − p_s) − ((X0 − p_s)·n) n), w = n × u, centre c = X0 − ρu (or ``center``),
  θ(t) = 2πt/P, X_d = c + ρ(cos θ u + sin θ w); ``ramp`` seconds of constant angular acceleration
  at the start (then the turn lasts P + ramp/2).
- **Samples**: k = 0, …, N−1, N = round(duration/T); e_k is taken at t_k before the new torque acts.
- **Metrics**: ``rms_paper`` = √Σ‖e_k‖² exactly as (42) is printed (no 1/N; generated from entry 42 by
  ``p_error``), over every sample or,
  with ``metric_dt``, over the samples on that coarser grid (a logging rate); ``rms`` the true root
  mean square; ``max_error``; per-axis errors; ``chatter`` = mean |τ_k − τ_{k−1}| / τ_max;
  ``saturation`` = fraction of joint samples at ±τ_max.
- **Instability**: ``stable=False`` (metrics None) when a state is non-finite, ‖q̇‖ > 50 rad/s, the
  tracking error exceeds 0.5 m, or |det J| < 1e-6; ``reason`` says which and ``t_unstable`` when.
  The state is frozen from then on, so the compiled loop never runs on garbage.
- **Verdict** (``SimResult.verdict``): ``"lost"`` if unstable (above); else ``"saturated"`` if more than
  half (``SATURATION_LIMIT``) of the joint samples sit at ±τ_max; else ``"chatters"`` if ``chatter``
  > ``CHATTER_LIMIT`` = 0.01 (smooth runs measure ~1e-4, chattering ones ≥ 0.1); else ``"drifts"`` if the
  largest Cartesian error exceeds ``SimConfig.tolerance`` (``track_tol``; default a quarter of the path's radius,
  0.05 m on the paper's circle: the run stays bounded and smooth but does not follow the path); else ``"tracks"``.
  ``stable`` stays "not lost": a drifting, saturated or chattering run is stable but does not track;
  ``SimResult.follows`` is stable and within the tolerance.
- **Limits**: at least 2 samples; at most ``max_samples`` samples, ``max_substeps`` RK4 sub-steps per
  sample and an estimated ``max_memory_mb`` (outputs, inputs and work per sample): beyond them the
  configuration is refused before anything is built (raise the limits to allow it).
- **Bound (41)** at every sample: A_k = I − D*⁻¹ J⁻ᵀ K_T Jᵀ D̄* (= I − k_T α D*⁻¹ for scalar k_T; generated
  from entry 37K's recursion matrix, ``control.recursion_matrix``),
  ‖A_k‖₂, ρ(A_k), λ_min(D*), and the admissible interval 0 < α < 2 λ_min(D*)/k_T. ``bound=False`` leaves it
  out of the compiled loop (the run is the same to the bit; the bound's arrays are NaN).

The run is one call into compiled C: two CasADi-generated functions (``ctrl``, one controller sample;
``rk4``, one plant step of runtime length) driven by a small C loop over preallocated numpy buffers
(``loop._DRIVER``). T, the sub-step count, the run length, gains and the trajectory are runtime inputs, so a
new T or duration never recompiles; one object per structure (controller, options, plant) is cached.

Any robot (``SimConfig(robot=…, task=…)``): the same semantics for n joints and an m-dimensional task, with the
robot's torque limits and friction, the pose task's orientation error and a redundant robot's null-space
posture torque (``tdcsym.control``); the desired path is a ``tdcsym.trajectory.Circle`` or ``Waypoints``, checked
against the workspace before the run.

Modules, in the order data flows: ``layout`` (the loop's memory by name) → ``config`` (``SimConfig``; its ``plant``
is always a ``Robot``) → ``structure`` (``Structure``: what the compiled code depends on, its key) → ``plant`` (the
robot's terms, forward dynamics, RK4) → ``inputs`` (the path, references, parameters, the initial state, the path
check) → ``loop`` (one controller sample with the bound (41), the compiled driver) → ``result`` (``SimResult``,
verdicts, metrics from entry 42, the bound) → ``run`` (``simulate_one``, batches on threads or processes) →
``lanes`` (``simulate_lanes``: LANES runs in lockstep, one per SIMD lane) → ``dispatch`` (``simulate``: the one
entry for one configuration or many, ``engine="auto"`` choosing among them) → ``cli`` (``python -m
tdcsym.simulate``).
"""


from ..terms import spd_solve
from .cli import main, plot
from .config import CHATTER_LIMIT, MAX_ERROR, MAX_QD, MIN_DET, REASONS, SATURATION_LIMIT, VERDICTS, SimConfig
from .dispatch import ENGINES, simulate
from .inputs import trajectory
from .lanes import LANES, simulate_lanes
from .layout import OUTPUT, PARAMS, STATE
from .plant import PLANT_TERMS, plant_rk4
from .result import SimResult, p_error, verdict
from .run import precompile, simulate_batch, simulate_many, simulate_one
from .structure import Structure, structure_of

__all__ = ["ENGINES", "SimConfig", "SimResult", "p_error", "simulate", "simulate_one", "simulate_batch",
           "simulate_many", "trajectory", "verdict", "simulate_lanes", "LANES", "plant_rk4", "spd_solve", "plot",
           "main", "precompile", "MAX_QD", "MAX_ERROR", "MIN_DET", "CHATTER_LIMIT", "SATURATION_LIMIT", "VERDICTS",
           "REASONS", "PLANT_TERMS", "STATE", "OUTPUT", "PARAMS", "Structure", "structure_of"]
