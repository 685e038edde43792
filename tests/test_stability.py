"""The sampled-data stability test (``tdcsym.stability``): its Jacobian against central differences of the loop's
own map evaluated independently (CasADi's VM on the generated ctrl and rk4), the map against ``simulate()`` sample
by sample, its verdicts on known cases, and the command line."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from oracle import robots_dir

import tdcsym
from tdcsym import Robot, SimConfig, simulate
from tdcsym.simulator.inputs import _inputs
from tdcsym.simulator.loop import _parts
from tdcsym.simulator.structure import structure_of
from tdcsym.stability import nominal_states, one_sample_map, sampled_stability
from tdcsym.trajectory import Circle


def _phi_vm(config: SimConfig, x: np.ndarray, ref: np.ndarray, par: np.ndarray) -> np.ndarray:
    """Φ by CasADi's VM on the loop's ctrl and rk4: not the C driver under test."""
    parts = _parts(structure_of(config))
    tau, mem, _, _ = (np.asarray(v).ravel() for v in parts["ctrl"](x, ref, par))
    q = x[:2 * config.n]
    for _ in range(config.substeps):
        q = np.asarray(parts["rk4"](q, tau, config.plant_dt)).ravel()
    return np.concatenate([q, mem, [0.0]])


def _configs():
    ur5 = Robot.from_urdf(robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf")
    panda = Robot.from_urdf(robots_dir() / "panda_description" / "urdf" / "panda.urdf")
    # without Coulomb friction: the min-norm q̇ = J⁺Ẋ_d leaves a joint at rest, on sgn's jump, where a difference
    # quotient is not a derivative
    panda = replace(panda, joints=tuple(replace(j, coulomb=0.0) for j in panda.joints))
    small = Circle(radius=0.05, period=1.0)
    return {
        "arm-tdc": SimConfig(T=0.002, alpha=1.1, period=1.0),
        "arm-dob_model": SimConfig(controller="dob_model", T=0.002, alpha=1.1, period=1.0, mass_error=0.2,
                                   accel="exact", memory="applied"),
        "arm-27k": SimConfig(T=0.002, alpha=0.8, kT=2.0, kT_on="command", period=1.0),
        "arm-pd": SimConfig(controller="pd", T=0.002, kT=20.0, period=1.0),
        "arm-dob_nonmodel": SimConfig(controller="dob_nonmodel", T=0.005, alpha=1.1, period=1.0, memory="torque"),
        "arm-tdc_model": SimConfig(controller="tdc_model", T=0.002, period=1.0, mass_error=-0.3, kT=1.5),
        "ur5-pose": SimConfig(robot=ur5, task="pose", T=0.001, alpha=(1.0, 1.0, 1.0, 0.01, 0.01, 0.01),
                              trajectory=small),
        "panda-position": SimConfig(robot=panda, T=0.001, alpha=0.5, trajectory=small, memory="torque"),
    }


@pytest.mark.parametrize("name", list(_configs()))
def test_jacobian_equals_central_differences(name):
    config = _configs()[name]
    _, _, refs, par, _ = _inputs(config)
    # away from q̇_j = 0, where Coulomb friction's sgn jumps (AD takes its derivative 0, a difference does not)
    candidates = np.linspace(5, config.samples - 2, 20).astype(int)
    cand, cref = nominal_states(config, candidates, refs)
    keep = np.argsort(np.abs(cand[:, config.n:2 * config.n]).min(axis=1))[-2:]
    states, ref = cand[keep], cref[keep]
    coulomb = [j.coulomb for j in config.robot.joints] if config.robot is not None else [0.5] * 3
    assert all(c == 0 or v > 1e-3 for c, v in zip(coulomb, np.abs(states[:, config.n:2 * config.n]).min(axis=0)))
    nxt, A = one_sample_map(config, states, ref, par)
    for p in range(len(states)):
        x0 = states[p]
        np.testing.assert_allclose(nxt[p], _phi_vm(config, x0, ref[p], par), rtol=1e-12, atol=1e-12)
        d = A.shape[1]
        fd = np.empty((d, d))
        for j in range(d):
            h = 1e-6 * max(1.0, abs(x0[j]))
            up, down = x0.copy(), x0.copy()
            up[j] += h
            down[j] -= h
            fd[:, j] = (_phi_vm(config, up, ref[p], par) - _phi_vm(config, down, ref[p], par))[:d] / (2 * h)
        scale = max(1.0, np.abs(fd).max())
        assert np.abs(A[p] - fd).max() <= 2e-6 * scale, (name, np.abs(A[p] - fd).max(), scale)


@pytest.mark.parametrize("name", ["arm-tdc", "ur5-pose", "panda-position"])
def test_map_is_the_simulated_loop_sample_by_sample(name):
    """Φ applied to the simulated state at sample k gives the simulated state at k + 1 (the run is the map)."""
    config = _configs()[name]
    res = simulate(config)
    assert res.stable
    _, _, refs, par, _ = _inputs(config)
    num = tdcsym.numeric(config.plant, config.task)
    n, m = config.n, config.m
    ks = [3, len(res.t) // 3, len(res.t) - 3]
    states = []
    for k in ks:
        F_prev = res.F[k - 1] if config.memory == "commanded" else None
        if F_prev is None:  # "torque": J⁻ᵀτ_applied, or J̄ᵀτ for a redundant robot
            J = num.J(res.q[k - 1])
            F_prev = (np.linalg.solve(J.T, res.tau[k - 1]) if n == m else num.J_bar(res.q[k - 1]).T @ res.tau[k - 1])
        Xdot_prev = num.J(res.q[k - 1]) @ res.qd[k - 1]
        states.append(np.concatenate([res.q[k], res.qd[k], F_prev, Xdot_prev, np.zeros(m), np.zeros(m * m),
                                      np.zeros(m), [0.0]]))
    nxt, _ = one_sample_map(config, np.array(states), refs[ks], par)
    for p, k in enumerate(ks):
        np.testing.assert_allclose(nxt[p, :n], res.q[k + 1], rtol=0, atol=1e-9)
        np.testing.assert_allclose(nxt[p, n:2 * n], res.qd[k + 1], rtol=0, atol=1e-8)


@pytest.mark.parametrize("T, alpha, kT, verdict, stable", [
    (0.001, 1.1, 1.0, "tracks", True),     # the paper's best case
    (0.01, 0.01, 1.0, "lost", False),      # Table 5: unstable, and (41) calls it stable
    (0.001, 2.0, 1.0, "chatters", False),  # above the upper limit
])
def test_known_cases(T, alpha, kT, verdict, stable):
    config = SimConfig(T=T, alpha=alpha, kT=kT)
    assert simulate(config).verdict == verdict
    s = sampled_stability(config)
    # a periodic circle: decided along the loop's orbit, its margin per sample; the frozen profile agrees here
    assert s.stable is stable and (s.rho_max < 1) is stable and s.method.startswith("floquet")
    assert s.margin == pytest.approx(1 - s.floquet_rate)
    frozen = sampled_stability(config, floquet=False)
    assert frozen.method == "frozen" and frozen.margin == pytest.approx(1 - frozen.rho_max)
    assert len(s.rho) == len(s.t) == 50 and 0 <= s.fraction_unstable <= 1
    assert s.rho_max == s.rho.max() and s.t_worst == s.t[np.argmax(s.rho)]
    assert s.window[0] <= s.window[1]
    if not stable:
        assert s.growth > 0 and s.fraction_unstable > 0


def test_41_misses_what_the_test_sees():
    """The paper's bound calls the lost run stable; the sampled-data test does not."""
    config = SimConfig(T=0.01, alpha=0.01)
    res = simulate(config)
    assert res.verdict == "lost" and res.bound_max < 1  # (41) says stable
    assert not sampled_stability(config).stable


def test_lower_limit_formula():
    config = SimConfig(T=0.01, alpha=0.3, kT=1.0)
    s = sampled_stability(config)
    lam = s.alpha_lower / (config.Kp / config.Kd * config.T)
    assert lam > 1.0  # λ_max(D*) along the path, kg
    assert sampled_stability(SimConfig(T=0.01, alpha=0.3, kT=2.0)).alpha_lower == pytest.approx(s.alpha_lower / 2)
    assert sampled_stability(SimConfig(controller="pd", kT=20.0, T=0.01)).alpha_lower is None


def test_bad_points_refused():
    with pytest.raises(ValueError, match="points"):
        sampled_stability(SimConfig(), points=1)
    with pytest.raises(TypeError):
        sampled_stability("tdc")


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "tdcsym.stability", *args], capture_output=True, text=True,
                          timeout=300)


def test_cli():
    proc = _cli("--T", "0.01", "--alpha", "0.01", "--json")
    assert proc.returncode == 1, proc.stderr
    data = json.loads(proc.stdout)
    assert data["stable"] is False and data["rho_max"] > 1 and data["points"] == 50
    proc = _cli("--T", "0.001", "--alpha", "1.1")
    assert proc.returncode == 0 and proc.stdout.startswith("stable (periodic test along the loop's periodic orbit")
    assert "lower α* limit" in proc.stdout
    bad = _cli("--T", "-1")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "SimConfig.T" in bad.stderr


def test_the_test_sees_a_computation_delay_and_the_filter():
    """The delay queue and the filter state are part of the loop's state, so the sampled-data test sees them: with
    one sample of delay the arm at T = 1 ms is stable below λ_min(D*) = 0.875 kg and unstable above (lemma 41d, and
    the simulations of tests/test_disturbance.py); without the delay the same α* is stable. Noise and disturbances
    are inputs: the test of a noisy, disturbed loop is the test of the loop they act on."""
    from tdcsym.disturbance import Sine

    base = dict(controller="tdc", T=0.001)
    assert sampled_stability(SimConfig(alpha=0.8, delay=1, **base)).stable
    assert not sampled_stability(SimConfig(alpha=0.95, delay=1, **base)).stable
    assert sampled_stability(SimConfig(alpha=0.95, **base)).stable
    for a in (0.8, 0.95):
        assert simulate(SimConfig(alpha=a, delay=1, **base)).verdict == ("tracks" if a < 0.875 else "chatters")
    filtered = sampled_stability(SimConfig(alpha=1.0, accel="filtered", accel_cutoff=20.0, **base))
    assert filtered.stable == (simulate(SimConfig(alpha=1.0, accel="filtered", accel_cutoff=20.0, **base)).verdict
                               == "tracks")
    plain = sampled_stability(SimConfig(alpha=1.0, **base))
    noisy = sampled_stability(SimConfig(alpha=1.0, noise_qd=1e-3, disturbance=Sine(5.0, 2.0), **base))
    assert noisy.rho_max == pytest.approx(plain.rho_max, rel=1e-9)
    with pytest.raises(ValueError, match="payload or encoder quantization"):
        sampled_stability(SimConfig(alpha=1.0, payload=(1.0, 0.0), **base))
