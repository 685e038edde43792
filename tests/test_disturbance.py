"""Disturbances, noise, quantization, delay, the filtered estimate and a payload: against an independent loop
(numpy + Pinocchio), against theory (lemma 41d), and every option validated."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from oracle import pinocchio_tdc_loop, robots_dir

from tdcsym import ArmParameters, Robot, SimConfig, simulate
from tdcsym.disturbance import Chirp, Samples, Sine, Step
from tdcsym.robot import Body
from tdcsym.simulator.result import rejection
from tdcsym.trajectory import Circle

UR5 = robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf"


@pytest.fixture(scope="module")
def ur5():
    return Robot.from_urdf(UR5)


def test_ur5_with_disturbance_noise_and_delay_against_pinocchio(ur5):
    """A joint-torque step, seeded sensor noise and a one-sample delay, all at once; the same run written again
    with Pinocchio's ABA, the disturbance and the noise computed here from their definitions."""
    std_q, std_qd, seed = 1e-5, 1e-4, 3
    cfg = SimConfig(robot=ur5, task="position", controller="tdc", T=0.001, alpha=0.5, t_end=0.5,
                    trajectory=Circle(radius=0.1, period=2.0), disturbance=Step(0.2, (0.0, 4.0, -3.0, 0.0, 0.0, 1.0)),
                    noise_q=std_q, noise_qd=std_qd, seed=seed, delay=1)
    res = simulate(cfg)
    assert res.stable
    N, n = cfg.samples, 6
    t = np.arange(N) * cfg.T
    tau_dis = (t[:, None] >= 0.2) * np.array([0.0, 4.0, -3.0, 0.0, 0.0, 1.0])
    rng = np.random.default_rng(seed)  # the documented sequence: q's noise, then q̇'s, one row per sample
    noise = (rng.standard_normal((N, n)) * std_q, rng.standard_normal((N, n)) * std_qd)
    q_ref, tau_ref = pinocchio_tdc_loop(cfg, UR5, tau_dis=tau_dis, noise=noise, delay=1)
    assert np.abs(res.q - q_ref).max() < 1e-9
    assert np.abs(res.tau - tau_ref).max() / np.abs(tau_ref).max() < 1e-9
    # and the options matter: without the delay the run differs
    assert np.abs(simulate(dataclasses.replace(cfg, delay=0)).q - res.q).max() > 1e-6


@pytest.mark.parametrize("extra", [dict(disturbance=Sine(5.0, 2.0)), dict(noise_q=1e-4, noise_qd=1e-3, seed=5),
                                   dict(disturbance=Step(1.0, (0.0, 0.0, 30.0), space="task"), quantization=4096),
                                   dict(payload=(1.5, 2.0), delay=2, alpha=0.4)])
def test_tdc_and_nonmodel_dob_stay_one_law(extra):
    """(21) ≡ (27) holds under every disturbance and noise (the same seed): the two laws give one trajectory."""
    base = dict(T=0.001, alpha=1.0, t_end=4.0, **{k: v for k, v in extra.items() if k != "alpha"})
    base["alpha"] = extra.get("alpha", 1.0)
    tdc, dob = (simulate(SimConfig(controller=c, **base)) for c in ("tdc", "dob_nonmodel"))
    assert tdc.stable and np.abs(tdc.q - dob.q).max() < 1e-12 and np.abs(tdc.tau - dob.tau).max() < 1e-9


def test_payload_is_a_point_mass_at_the_tool():
    """payload = (m, 0) on the paper's arm equals the arm as a generic Robot whose last body carries a point mass m
    at the tool point (its inertia by the parallel-axis theorem, built with Robot's own bodies; the generic
    pipeline, not the arm's exact one): the same run to rounding."""
    mass = 2.0
    arm = Robot.from_params(ArmParameters())
    cfg = SimConfig(controller="tdc", T=0.001, alpha=1.0, t_end=2.0, payload=(mass, 0.0))
    last = arm.joints[-1]
    point = Body(mass, arm.tool_translation, np.zeros((3, 3)), "payload")
    heavier = dataclasses.replace(arm, joints=(*arm.joints[:-1], dataclasses.replace(last, body=last.body + point)),
                                  params=None, name="table1_rod_with_payload")
    a, b = simulate(cfg), simulate(dataclasses.replace(cfg, robot=heavier, payload=None))
    assert a.stable and np.abs(a.q - b.q).max() < 1e-9
    light = simulate(dataclasses.replace(cfg, payload=None))
    assert np.abs(light.q - a.q).max() > 1e-5  # the mass does act


def test_payload_switches_at_its_time():
    cfg = SimConfig(controller="tdc", T=0.001, alpha=1.0, t_end=3.0, payload=(3.0, 2.0))
    a, b = simulate(cfg), simulate(dataclasses.replace(cfg, payload=None))
    k = round(2.0 / cfg.T)
    assert np.array_equal(a.q[:k + 1], b.q[:k + 1]) and np.abs(a.q[k + 50] - b.q[k + 50]).max() > 0
    assert a.rejection.onset == 2.0 and a.rejection.peak >= a.rejection.rms > 0


def test_filter_with_an_infinite_cutoff_is_the_difference():
    """β = 1 − exp(−2π f_c T) = 1 in floating point for f_c T ≫ 1: the filtered estimate is the difference (to
    rounding: s + (d − s) is d up to an ulp); a finite cutoff is not."""
    a = simulate(SimConfig(T=0.001, alpha=1.1, t_end=2.0, accel="filtered", accel_cutoff=1e7, noise_qd=1e-3))
    b = simulate(SimConfig(T=0.001, alpha=1.1, t_end=2.0, noise_qd=1e-3))
    c = simulate(SimConfig(T=0.001, alpha=1.1, t_end=2.0, accel="filtered", accel_cutoff=50.0, noise_qd=1e-3))
    assert np.abs(a.q - b.q).max() < 1e-10 < np.abs(c.q - b.q).max()


def test_filter_recovers_tdc_under_velocity_noise():
    """The difference estimate amplifies q̇ noise by 1/T; a low-pass estimate brings the torque rms back down."""
    noisy = dict(T=0.001, alpha=1.1, t_end=3.0, noise_qd=2e-3, seed=1)
    raw = simulate(SimConfig(**noisy))
    filt = simulate(SimConfig(**noisy, accel="filtered", accel_cutoff=20.0))
    clean = simulate(SimConfig(T=0.001, alpha=1.1, t_end=3.0))
    assert filt.chatter < raw.chatter / 3 and filt.torque_rms < raw.torque_rms
    assert clean.chatter <= filt.chatter


def test_delay_halves_the_alpha_range_as_lemma_41d_says():
    """Lemma 41d: with τ one sample late TDC is stable iff α* < λ_min(D*) (not 2λ_min); d = 2: α* < 2 sin(π/10)λ.
    λ_min along the circle comes from the undelayed run's bound."""
    lam = simulate(SimConfig(T=0.001, alpha=1.0)).alpha_range[1] / 2
    for d, limit in ((1, lam), (2, 2 * math.sin(math.pi / 10) * lam)):
        below = simulate(SimConfig(T=0.001, alpha=0.9 * limit, delay=d))
        above = simulate(SimConfig(T=0.001, alpha=1.1 * limit, delay=d))
        assert below.verdict == "tracks" and above.verdict != "tracks", (d, limit)
    assert simulate(SimConfig(T=0.001, alpha=1.1 * lam)).verdict == "tracks"  # fine without the delay


def test_rejection_metrics_on_a_made_up_error():
    cfg = SimConfig(T=0.01, t_end=4.0, disturbance=Step(1.0, 1.0), track_tol=0.1)
    t = np.arange(cfg.samples) * cfg.T
    err = np.where((t >= 1.0) & (t < 1.3), 0.5, 0.01)
    r = rejection(cfg, t, err)
    assert r.onset == 1.0 and r.window == 1.0 and r.peak == 0.5 and r.settling == pytest.approx(0.3)
    assert r.rms == pytest.approx(math.sqrt((30 * 0.25 + 70 * 1e-4) / 100)) and r.rms_before == pytest.approx(0.01)
    r = rejection(cfg, t, np.where(t >= 1.0, 0.5, 0.01))
    assert r.settling is None  # never back within the tolerance
    assert rejection(dataclasses.replace(cfg, disturbance=None), t, err) is None


def test_disturbance_shapes():
    t = np.array([0.0, 0.25, 0.5, 1.0])
    assert np.allclose(Step(0.5, (1.0, 2.0, 3.0)).sample(t, 3)[:, 1], [0, 0, 2, 2])
    assert np.allclose(Sine(2.0, 1.0).sample(t, 3)[:, 0], 2 * np.sin(2 * np.pi * t))
    c = Chirp(1.0, 0.0, 2.0, 1.0).sample(t, 1)[:, 0]
    assert np.allclose(c, np.sin(2 * np.pi * t**2))  # f0 = 0, f1 = 2 over 1 s: phase 2π t²
    assert np.allclose(Samples([1.0, 2.0]).sample(t, 2), [[1, 1], [2, 2], [0, 0], [0, 0]])


@pytest.mark.parametrize("kwargs, needle", [
    (dict(disturbance="step"), "SimConfig.disturbance"),
    (dict(disturbance=Step(1.0, (1.0, 2.0))), "Step.value has 2 values"),
    (dict(payload=(-1.0, 0.0)), "SimConfig.payload"),
    (dict(payload=3.0), "SimConfig.payload"),
    (dict(noise_q=-1e-3), "SimConfig.noise_q"),
    (dict(noise_qd=(1e-3, 1e-3)), "SimConfig.noise_qd"),
    (dict(quantization=1), "SimConfig.quantization"),
    (dict(delay=-1), "SimConfig.delay"),
    (dict(delay=True), "SimConfig.delay"),
    (dict(delay=1000), "SimConfig.delay"),
    (dict(seed=1.5), "SimConfig.seed"),
    (dict(accel="filtered"), "accel_cutoff"),
    (dict(accel="filtered", accel_cutoff=-3.0), "SimConfig.accel_cutoff"),
    (dict(accel_cutoff=10.0), "needs accel = 'filtered'"),
])
def test_bad_options_name_the_field(kwargs, needle):
    with pytest.raises(ValueError, match=needle.replace("(", r"\(")):
        SimConfig(**kwargs)


@pytest.mark.parametrize("bad, needle", [
    (["--step", "1:x"], "--step '1:x'"),
    (["--sine", "1"], "--sine '1'"),
    (["--payload", "heavy"], "--payload 'heavy'"),
    (["--task-space"], "--task-space needs"),
    (["--delay", "-2"], "SimConfig.delay"),
])
def test_cli_refuses_bad_options_in_one_line(bad, needle):
    proc = subprocess.run([sys.executable, "-m", "tdcsym.simulate", *bad], capture_output=True, text=True)
    assert proc.returncode == 2 and needle in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_cli_runs_with_every_option_and_reports_the_rejection():
    proc = subprocess.run([sys.executable, "-m", "tdcsym.simulate", "--alpha", "1.0", "--duration", "3",
                           "--step", "1:0,10,0", "--sine", "2:3", "--noise-qd", "1e-4", "--seed", "2",
                           "--quantization", "100000", "--accel", "filtered", "--accel-cutoff", "100",
                           "--payload", "1:2", "--json"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    import json

    data = json.loads(proc.stdout)
    assert data["verdict"] == "tracks" and data["rejection"]["onset"] == 0.0  # the sine starts at 0
    assert data["config"]["delay"] == 0 and data["config"]["disturbance"][0]["kind"] == "Step"
