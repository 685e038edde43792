"""The exact periodic test: the loop's one-period transition (monodromy) along its own periodic orbit.

For a periodic path (the circle after its ramp; N = period/T samples a turn) the sampled loop x_{k+1} = Φ_k(x_k)
is a periodic map, and small deviations from a periodic orbit x*_k grow or die by the Floquet multipliers, the
eigenvalues of the monodromy M = A_N ⋯ A_1 (A_k = ∂Φ_k/∂x at x*_k, ``stability.one_sample_map``): the orbit is
stable iff ρ(M) < 1 (the sampled loop has no neutral direction: its period is fixed by the path). The nominal
path of ``stability`` is not exactly the loop's orbit (the zero-order hold, Coulomb friction, a redundant robot's
self-motion), so the orbit is found by shooting — Newton on x ↦ Φ_N(x) − x with I − M as its Jacobian — from the
nominal state; where it does not converge, M along the best state it found is reported (the nominal one where
Newton diverges from the start), and ``method`` says which. ``stability`` calls the orbit stable where ρ(M) < 1 and
the amplification within the turn (``window_growth``) stays below its ``TRANSIENT_LIMIT``.

Products are taken by a pairwise tree, each partial product divided by its largest entry and the logarithm of the
scale summed: ρ(M) from e^−100 to e^+40000 occurs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .simulator.config import SimConfig
from .simulator.inputs import parameters, references
from .simulator.loop import _runner
from .simulator.structure import layouts, structure_of

__all__ = ["Floquet", "finite", "monodromy", "transition", "window_growth"]


@dataclass(frozen=True)
class Floquet:
    """The one-period test: ``log_rho`` = log ρ(M) (``rho`` = e^log_rho, inf past the float range), ``rate`` its
    N-th root per sample, ``offset`` the orbit's distance from the nominal path's state (relative, q and q̇),
    ``method`` ``"floquet"`` (along the loop's orbit) or ``"floquet (nominal path)"`` (shooting did not converge: at
    the best state found), ``iterations`` of Newton, ``residual`` ‖Φ_N(x) − x‖ / (1 + ‖x‖) at the end, ``samples``
    N, ``growth`` the largest amplification within the period."""

    log_rho: float
    rate: float
    offset: float
    method: str
    iterations: int
    residual: float
    samples: int
    growth: float = 0.0
    """The largest amplification within the period (log, ``window_growth``) along the orbit."""

    @property
    def rho(self) -> float:
        return float(np.exp(self.log_rho)) if self.log_rho < 700 else float("inf")


def _refs(config: SimConfig, first: int, N: int) -> np.ndarray:
    refs = references(config, np.arange(first, first + N) * config.T)[1].copy()
    refs[:, layouts(structure_of(config))["ref_base"]:] = 0  # the undisturbed loop
    return refs


def transition(config: SimConfig, x0: np.ndarray, refs: np.ndarray, par: np.ndarray, step,
               states: np.ndarray | None = None) -> tuple:
    """The loop from state ``x0`` over the samples of ``refs``: (the state after them, the scaled product M̂ with
    M = e^log_scale · M̂, log_scale). The states come from the compiled loop itself (``tdcsym_run_states``), the
    A_k from ``step`` (``stability.one_sample_map``) at all of them at once; a run that halts (lost) has no
    transition (NaN state, log_scale inf). Also the A_k themselves and the coordinates they read (``live``): M and
    the A_k are on those coordinates only.

    Args:
        config: the configuration.
        x0: the loop state at the first sample.
        refs: the references of the samples (``references``, disturbances zeroed).
        par: the loop's runtime parameters (``simulator.inputs.parameters``).
        step: the one-sample map and its Jacobian at many states, ``(config, states, refs, par) → (next, A)``.
        states: the loop's states of this run, if already run (``_forward``'s last turn).
    """
    if states is None:
        states = _runner(structure_of(config)).states(x0, refs, par, config.substeps, config.plant_dt)
    if np.any(states[:, -1] != 0):  # the loop halted (lost): a halted run keeps its state, which is no orbit
        return np.full_like(states[-1], np.nan), np.eye(len(x0) - 1), np.inf, None, np.ones(len(x0) - 1, bool)
    _, A = step(config, states[:-1], refs, par)
    # the coordinates some A_k reads: memory no law reads (zero columns throughout) only follows the rest, so the
    # product on the others is the whole spectrum's (less eigenvalues 0), at a fraction of the cost
    live = np.abs(A).max(axis=(0, 1)) > 0
    A = A[:, live][:, :, live]
    M, log_scale, _ = _pairwise(A)
    return states[-1], M, log_scale, A, live


def _pairwise(A: np.ndarray) -> tuple[np.ndarray, float, float]:
    """A[N−1] ⋯ A[0] by a pairwise tree, each partial product scaled to its largest entry (its log kept):
    (the scaled product, its log scale, the largest log max|·| of any block of the tree — a stretch of 2^l samples
    at a multiple of 2^l)."""
    P = np.array(A, dtype=float)
    logs = np.zeros(len(P))
    best = 0.0
    while True:
        s = np.abs(P).max(axis=(1, 2))
        s[s == 0] = 1.0
        P /= s[:, None, None]
        logs += np.log(s)
        best = max(best, float(logs.max()))
        if len(P) == 1:
            return P[0], float(logs[0]), best
        odd = len(P) % 2
        pairs = P[1:len(P) - odd:2] @ P[0:len(P) - odd:2]  # later @ earlier
        pair_logs = logs[1:len(P) - odd:2] + logs[0:len(P) - odd:2]
        P = np.concatenate([pairs, P[-1:]]) if odd else pairs
        logs = np.concatenate([pair_logs, logs[-1:]]) if odd else pair_logs


def window_growth(A: np.ndarray, shifts: int = 4, wrap: bool = True) -> float:
    """The largest growth (log max|Φ(j, i)|, entries) of the transition over the stretches of a pairwise tree of the
    samples, the tree also started at ``shifts`` evenly spaced samples (so that a stretch across a block's edge, or
    the period's end, lies inside a block of one of them): how much a deviation is amplified within a turn (or a
    run) before the contraction wins.

    Args:
        A: the one-sample Jacobians (N, d, d) of one period (or of a stretch of a run).
        shifts: the starts tried.
        wrap: the samples are a period (a start past 0 wraps its end around); else a stretch of a run (a start past
            0 drops the samples before it).
    """
    N = len(A)
    starts = [int(k * N / shifts) for k in range(shifts)]
    return max(_pairwise(np.roll(A, -k, axis=0) if wrap else A[k:])[2] for k in starts)

def _residual(x: np.ndarray, xN: np.ndarray) -> float:
    """‖Φ_N(x) − x‖ / (1 + ‖x‖), the halt flag left out."""
    return float(np.linalg.norm(xN[:-1] - x[:-1]) / (1 + np.linalg.norm(x[:-1])))


def _forward(config: SimConfig, x: np.ndarray, refs: np.ndarray, par: np.ndarray, tol: float,
             turns: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Shooting's start: ``x`` moved on by whole turns of the compiled loop while each turn draws it in at least
    10× (the residual after it a tenth of the residual before) — a contracting orbit does so in a turn or two
    (ρ(M) is often e^−50 or less), at a run's cost, where a Newton step costs the plant's flow too (≈ 10× more);
    a turn that does not (an unstable orbit, a slow one, a halt) is not taken. Returns (the start, the loop's
    states over the turn from it: ``transition`` needs them and need not run them again)."""
    run = _runner(structure_of(config))

    def turn(state):
        states = run.states(state, refs, par, config.substeps, config.plant_dt)
        after = states[-1]
        return states, (_residual(state, after) if after[-1] == 0 else np.inf)

    states, residual = turn(x)
    for _ in range(turns):
        if residual <= tol:
            break
        later, then = turn(states[-1])
        if not then < 0.1 * residual:
            break
        x, states, residual = states[-1], later, then
    return x, states

def monodromy(config: SimConfig, x_nominal: np.ndarray, first: int, N: int, step, iterations: int = 8,
              tol: float = 1e-10) -> Floquet:
    """The Floquet test of ``config`` over one period of N samples from sample ``first``, shooting from the nominal
    state ``x_nominal`` there (``simulator.nominal.nominal``).

    Args:
        config: the configuration (its path periodic: ``SimConfig.period_samples``).
        x_nominal: the nominal loop state at sample ``first`` (with its halt flag, 0).
        first: the period's first sample.
        N: samples per period.
        step: the one-sample map with its Jacobian (``stability.one_sample_map``).
        iterations: Newton steps at most.
        tol: the relative residual ‖Φ_N(x) − x‖ / (1 + ‖x‖) of a converged orbit.
    """
    par = parameters(config)
    refs = _refs(config, first, N)
    x, states = _forward(config, np.asarray(x_nominal, dtype=float), refs, par, tol)
    x = x.copy()  # Newton moves it in place: never the caller's nominal state (the offset is measured from it)
    best, last = None, np.inf
    for it in range(iterations + 1):
        xN, M, log_scale, A, live = transition(config, x, refs, par, step, states if it == 0 else None)
        residual = _residual(x, xN) if np.isfinite(log_scale) else np.inf
        gap = xN[:-1] - x[:-1]
        if best is None:
            first_residual = residual
        if best is None or residual < best[0]:
            best = (residual, x.copy(), M, log_scale, it, A)
        if residual <= tol or not np.isfinite(residual) or (it and residual <= 1e-6 and residual > 0.5 * last):
            break  # converged, lost, or stalled at a kink (Coulomb friction, saturation) below 1e-6
        if it >= 2 and residual > 10 * best[0]:
            break  # diverging (an unstable orbit, a kink far from it): the best state found decides
        if it >= 3 and residual > 1e-2 * first_residual:
            break  # Newton converges fast or not at all: a state that does not return (no orbit near)
        last = residual
        full = np.exp(log_scale) * M if log_scale < 700 else None
        if full is None:
            break  # an orbit this unstable: its multiplier is already beyond doubt
        read = np.nonzero(live)[0]
        x[read] += np.linalg.lstsq(np.eye(len(read)) - full, gap[read], rcond=None)[0]  # Newton: (I − M) δ = Φ − x
        unread = np.nonzero(~live)[0]
        x[unread] = xN[unread]  # what nothing reads follows the rest: its value after the turn is the orbit's
    residual, x, M, log_scale, it, A = best
    live = np.abs(M).max(axis=0) > 0  # memory nothing reads adds eigenvalues 0 only
    mu = np.abs(np.linalg.eigvals(M[np.ix_(live, live)])).max() if live.any() else 0.0
    log_rho = log_scale + float(np.log(mu)) if mu > 0 else -np.inf
    n2 = 2 * config.n
    offset = float(np.linalg.norm(x[:n2] - x_nominal[:n2]) / (1 + np.linalg.norm(x_nominal[:n2])))
    converged = residual <= 1e-6  # Coulomb friction's and saturation's kinks stall Newton near 1e-8
    rate = float(np.exp(log_rho / N)) if np.isfinite(log_rho) else (0.0 if log_rho < 0 else np.inf)
    return Floquet(log_rho, rate, offset,
                   "floquet" if converged else "floquet (nominal path)", it, residual, N,
                   window_growth(A) if A is not None else np.inf)


CHUNK = 8192
"""Samples of a run's transition held at once (``finite``): its A_k take d²·8 bytes each."""


def finite(config: SimConfig, x_start: np.ndarray, first: int, N: int, step) -> Floquet:
    """The test of a run that is not periodic: the transition Φ(N, 0) of the compiled loop from ``x_start``
    (the nominal state at sample ``first``) over its N samples, the A_k along the run's own states. ``log_rho`` is
    log ρ(Φ(N, 0)) (``rate`` its N-th root) and ``growth`` the largest amplification over the stretches of a
    pairwise tree (``window_growth``, 4 starts) within chunks of ``CHUNK`` samples; ``method`` ``"finite"``. A
    finite run has no orbit and no asymptotics: "stable" is then a statement about this run (its deviations die
    by its end and none grows past the limit on the way).

    Args:
        config: the configuration.
        x_start: the nominal loop state at sample ``first`` (with its halt flag, 0).
        first: the run's first sample tested.
        N: its samples.
        step: the one-sample map with its Jacobian (``stability.one_sample_map``).
    """
    par = parameters(config)
    x = np.asarray(x_start, dtype=float).copy()
    total, log_total, growth, d = None, 0.0, 0.0, len(x) - 1
    for lo in range(0, N, CHUNK):
        refs = _refs(config, first + lo, min(CHUNK, N - lo))
        x, M, log_scale, A, live = transition(config, x, refs, par, step)
        if A is None:  # lost
            return Floquet(np.inf, np.inf, 0.0, "finite", 0, np.inf, N, np.inf)
        full = np.zeros((d, d))  # on every coordinate: the live ones differ between chunks
        full[np.ix_(live, live)] = M
        growth = max(growth, window_growth(A, wrap=False))
        if total is not None:
            full = full @ total
        scale = np.abs(full).max()
        total, log_total = full / (scale if scale > 0 else 1.0), log_total + log_scale + (
            np.log(scale) if scale > 0 else -np.inf)
        growth = max(growth, log_total)
    mu = np.abs(np.linalg.eigvals(total)).max()
    log_rho = log_total + float(np.log(mu)) if mu > 0 and np.isfinite(log_total) else -np.inf
    rate = float(np.exp(log_rho / N)) if np.isfinite(log_rho) else (0.0 if log_rho < 0 else np.inf)
    return Floquet(log_rho, rate, 0.0, "finite", 0, 0.0, N, growth)
