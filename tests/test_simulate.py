"""The simulator: energy, equivalence TDC ≡ nonmodel DOB, the recursion (37), instability, validation."""

import dataclasses

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from tdcsym import ArmParameters, SimConfig, numeric, simulate
from tdcsym.simulator import plant_rk4, trajectory


def test_energy_conserved_without_friction_and_torque():
    p = ArmParameters(coulomb=0.0, viscous=0.0)
    arm = numeric(p, functions=("D", "potential"))
    h, steps = 1e-4, 20000  # 2 s
    run = plant_rk4(p, h).mapaccum(steps)
    x0 = np.array([0.3, 0.9, -1.2, 0.5, -0.4, 0.8])
    xs = np.asarray(run(x0, np.zeros((3, steps))))

    def energy(x):
        return 0.5 * x[3:] @ arm.D(x[:3]) @ x[3:] + arm.potential(x[:3])

    E0 = energy(x0)
    drift = max(abs(energy(xs[:, k]) - E0) for k in range(0, steps, 500))
    assert drift / abs(E0) < 1e-6


@pytest.mark.parametrize("T", [0.01, 0.001])
def test_tdc_and_nonmodel_dob_give_the_same_trajectory(T):
    a = simulate(SimConfig(controller="tdc", T=T, alpha=1.1, period=2.0))
    b = simulate(SimConfig(controller="dob_nonmodel", T=T, alpha=1.1, period=2.0))
    assert a.stable and b.stable
    assert np.abs(a.X - b.X).max() < 1e-12 and np.abs(a.tau - b.tau).max() < 1e-9


def _recursion_terms(cfg, res, arm):
    """Per sample, from the run's states with numpy: ζ, V (eq. 6), D*, H̄* = H* + J⁻ᵀ friction, exact Ẍ."""
    _, Xd_d, Xd_dd = trajectory(cfg, res.t)
    zeta, V, Dst, Hb, Xdd = [], [], [], [], []
    for k in range(len(res.t)):
        q, qd, tau = res.q[k], res.qd[k], res.tau[k]
        J = arm.J(q)
        e, e_d = res.X_d[k] - res.X[k], Xd_d[k] - J @ qd
        V.append(Xd_dd[k] + 20 * e_d + 100 * e)
        Xdd.append(J @ arm.forward_dynamics(q, qd, tau) + arm.Jdot(q, qd) @ qd)
        Dst.append(arm.D_star(q))
        Hb.append(arm.H_star(q, qd) + np.linalg.solve(J.T, arm.friction(qd)))
        zeta.append(Xdd[-1] - V[-1])
    return zeta, V, Dst, Hb, Xdd


def _recursion_residual(cfg, res, arm, Dbar, bias: float) -> float:
    """max_k ‖ζ_k − A_kζ_{k−1} − r_k − bias·D*⁻¹D̄*V_k‖ (relative), A_k = I − D*⁻¹D̄*, r_k from (38)."""
    zeta, V, Dst, Hb, Xdd = _recursion_terms(cfg, res, arm)
    worst = 0.0
    for k in range(1, len(res.t)):
        Di = np.linalg.inv(Dst[k])
        A = np.eye(3) - Di @ Dbar
        r = A @ (V[k - 1] - V[k]) - (np.eye(3) - Di @ Dst[k - 1]) @ Xdd[k - 1] + Di @ (Hb[k - 1] - Hb[k])
        extra = bias * Di @ Dbar @ V[k]
        worst = max(worst, np.abs(zeta[k] - A @ zeta[k - 1] - r - extra).max() / max(1, np.abs(zeta[k]).max()))
    return worst


def test_recursion_37_holds_at_every_sample_with_exact_acceleration():
    """ζ_k = (I − k_T D*⁻¹D̄*)ζ_{k−1} + r_k (37k) with r from (38), H̄* = H* + J⁻ᵀ friction, exact Ẍ."""
    kT, alpha = 1.5, 0.8
    cfg = SimConfig(controller="tdc", T=0.01, alpha=alpha, kT=kT, period=3.0, accel="exact")
    res = simulate(cfg)
    arm = numeric(cfg.params)
    assert res.stable and res.saturation == 0.0  # no saturation: the law's force is the applied one
    assert _recursion_residual(cfg, res, arm, kT * alpha * np.eye(3), bias=0.0) < 1e-9


def test_obviously_unstable_setting_is_reported_not_numbered():
    res = simulate(SimConfig(controller="tdc", T=0.01, alpha=0.01))
    assert res.stable is False
    assert res.reason in ("tracking error > 0.5 m", "joint speed > 50 rad/s", "non-finite state")
    assert res.t_unstable is not None and 0 <= res.t_unstable < 10
    assert res.rms_paper is None and res.rms is None and res.chatter is None


def test_metrics_definitions():
    res = simulate(SimConfig(controller="tdc", T=0.01, alpha=1.0, period=2.0))
    err = res.X_d - res.X
    assert res.rms_paper == pytest.approx(np.sqrt(np.sum(err**2)))  # (42), no 1/N
    assert res.rms == pytest.approx(res.rms_paper / np.sqrt(len(res.t)))
    assert res.X_d[0] == pytest.approx(np.array([0.3, 0.3, 0.5]))
    assert res.bound["norm2"].shape == (len(res.t),) and res.bound_max == pytest.approx(res.bound["norm2"].max())
    assert res.alpha_range[1] == pytest.approx(2 * res.bound["lambda_min_D_star"].min())


def test_bound_matches_numeric_stability_function():
    cfg = SimConfig(controller="tdc", T=0.01, alpha=1.3, kT=2.0, period=1.0)
    res = simulate(cfg)
    arm = numeric()
    for k in (0, 50, 99):
        n2, rho, lam = arm.stability(res.q[k], 1.3, 2.0)
        assert res.bound["norm2"][k] == pytest.approx(n2, rel=1e-9)
        assert res.bound["spectral_radius"][k] == pytest.approx(rho, rel=1e-9)
        assert res.bound["lambda_min_D_star"][k] == pytest.approx(lam, rel=1e-9)


def test_isotropic_bound_equals_numpy_to_1e_12(monkeypatch):
    """D̄* = α*I, K_T = k_T I: the loop takes ‖A‖₂ = ρ(A) from the eigenvalues of J D⁻¹ Jᵀ, once the entry's A is
    checked to be I − α*k_T J D⁻¹ Jᵀ; numpy on the same states (an independent evaluation) agrees to 1e-12, and a
    wrong entry 37K (a flipped sign) fails the check, so the loop would take the general eigenvalues of its A."""
    from dataclasses import replace

    from tdcsym import control
    from tdcsym.derivations import EQUATIONS
    from tdcsym.derivations import base as b
    from tdcsym.simulator.structure import structure_of

    cfg = SimConfig(controller="tdc", T=0.01, alpha=1.3, kT=2.0, period=1.0)
    assert structure_of(cfg).isotropic and not structure_of(replace(cfg, kT=(1.0, 2.0, 3.0))).isotropic
    res = simulate(cfg)
    arm = numeric()
    for k in range(0, len(res.t), 7):
        J, D = arm.J(res.q[k]), arm.D(res.q[k])
        A = np.eye(3) - 1.3 * 2.0 * J @ np.linalg.solve(D, J.T)
        assert abs(res.bound["norm2"][k] - np.linalg.norm(A, 2)) < 1e-12
        assert abs(res.bound["spectral_radius"][k] - max(abs(np.linalg.eigvalsh(A)))) < 1e-12
        D_star = np.linalg.inv(J @ np.linalg.solve(D, J.T))
        assert abs(res.bound["lambda_min_D_star"][k] - np.linalg.eigvalsh(D_star)[0]) < 1e-12
    assert control.isotropic_recursion(3)
    entry = EQUATIONS["37K"]
    term = (1 - sp.Pow(b.D_star, -1) * b.M_KT * b.D_bar) * b.zeta_prev
    monkeypatch.setitem(EQUATIONS, "37K", replace(entry, rhs=entry.rhs - term + (1 + sp.Pow(b.D_star, -1) * b.M_KT
                                                                                 * b.D_bar) * b.zeta_prev))
    control._recursion.cache_clear()
    try:
        assert not control.isotropic_recursion(3)
    finally:
        monkeypatch.undo()
        control._recursion.cache_clear()


def test_per_joint_kT_bound_is_exact_2_norm():
    cfg = SimConfig(controller="tdc", T=0.01, alpha=0.7, kT=(1.0, 2.0, 3.0), period=0.5)
    res = simulate(cfg)
    arm = numeric()
    q = res.q[10]
    J = arm.J(q)
    A = np.eye(3) - 0.7 * np.linalg.inv(arm.D_star(q)) @ np.linalg.solve(J.T, np.diag([1, 2, 3]) @ J.T)
    assert res.bound["norm2"][10] == pytest.approx(np.linalg.norm(A, 2), rel=1e-8)
    assert res.bound["spectral_radius"][10] == pytest.approx(max(abs(np.linalg.eigvals(A))), rel=1e-8)


def test_model_based_controllers_and_options_run():
    for kwargs in [dict(controller="dob_model"), dict(controller="tdc_model", mass_error=0.2),
                   dict(controller="pd", kT=21.0), dict(memory="applied"), dict(start="gravity"),
                   dict(ramp=0.5), dict(accel="exact")]:
        res = simulate(SimConfig(T=0.01, period=1.0, **kwargs))
        assert res.stable, kwargs
    dm = simulate(SimConfig(controller="dob_model", T=0.01, period=1.0))
    tm = simulate(SimConfig(controller="tdc_model", T=0.01, period=1.0))
    assert np.abs(dm.X - tm.X).max() > 1e-9  # they differ by Ĥ*(t) − Ĥ*(t−T)


@pytest.mark.parametrize("kwargs, needle", [
    (dict(T=-0.01), "T"), (dict(alpha=0), "alpha"), (dict(kT=-1), "kT"), (dict(period=0), "period"),
    (dict(T=0.00015), "whole multiple"), (dict(controller="lqr"), "controller"), (dict(accel="fd"), "accel"),
    (dict(kT=(1, 2)), "kT"), (dict(normal=(0, 0, 0)), "normal"), (dict(memory="x"), "memory"),
    (dict(alpha=float("nan")), "alpha"),
])
def test_bad_configs_raise_naming_the_field(kwargs, needle):
    with pytest.raises(ValueError) as err:
        SimConfig(**kwargs)
    assert needle in str(err.value)


def test_config_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        SimConfig().T = 1.0  # type: ignore[misc]
    assert isinstance(ca.__version__, str)


def test_kT_on_command_recursion_37c_at_every_sample():
    """With k_T on the commanded acceleration (27k): ζ_k = (I − D*⁻¹D̄*)ζ_{k−1} + r_k + (k_T − 1)D*⁻¹D̄*V_k,
    evaluated independently with numpy from the run's states (exact Ẍ); the matrix has no k_T."""
    kT, alpha = 2.0, 0.8
    cfg = SimConfig(controller="tdc", T=0.01, alpha=alpha, kT=kT, period=3.0, accel="exact", kT_on="command")
    res = simulate(cfg)
    arm = numeric(cfg.params)
    assert res.stable and res.saturation == 0.0
    assert _recursion_residual(cfg, res, arm, alpha * np.eye(3), bias=kT - 1) < 1e-9
    # the bound (41) does not see k_T under this reading: at the run's own states it is the k_T = 1 bound
    for k in (0, 100, 299):
        assert res.bound["norm2"][k] == pytest.approx(arm.stability(res.q[k], alpha, 1.0)[0], rel=1e-9)


def test_kT_on_command_at_kT_1_is_the_torque_reading():
    a = simulate(SimConfig(T=0.01, alpha=1.0, kT=1.0, period=2.0, kT_on="command"))
    b = simulate(SimConfig(T=0.01, alpha=1.0, kT=1.0, period=2.0))
    assert np.array_equal(a.X, b.X)
    with pytest.raises(ValueError, match="kT_on"):
        SimConfig(kT=(1.0, 2.0, 3.0), kT_on="command")
    with pytest.raises(ValueError, match="kT_on"):
        SimConfig(controller="dob_model", kT_on="command")


def test_bound_off_is_the_same_run_without_the_bound():
    on = simulate(SimConfig(controller="tdc", T=0.001, alpha=1.1, period=1.0))
    off = simulate(SimConfig(controller="tdc", T=0.001, alpha=1.1, period=1.0, bound=False))
    assert np.array_equal(on.X, off.X) and np.array_equal(on.tau, off.tau) and on.rms_paper == off.rms_paper
    assert np.isnan(off.bound["norm2"]).all() and np.isnan(off.bound_max) and np.isnan(off.alpha_range[1])
    assert np.isfinite(on.bound["norm2"]).all()
    with pytest.raises(ValueError, match="bound"):
        SimConfig(bound=1)


def test_lanes_agree_with_simulate_run_by_run():
    """simulate_lanes (LANES runs per SIMD register, libmvec's sin/cos): the same verdict as simulate() for every
    run of an (α*, k_T) grid, and X, τ, P_error to 1e-9 relative on the runs that track (non-chaotic); a
    partial last group (padded) and a run alone (scalar) included."""
    from tdcsym.simulator import LANES, simulate_lanes

    configs = [SimConfig(controller="tdc", T=0.01, alpha=float(a), kT=float(k), period=3.0)
               for a in (0.01, *np.geomspace(0.05, 4.0, 6)) for k in (0.5, 1.0, 5.0)]
    configs.append(SimConfig(controller="dob_model", T=0.01, period=3.0))  # a structure of its own: one run
    assert len(configs) % LANES != 0
    lanes = simulate_lanes(configs)
    tracked = 0
    for c, a in zip(configs, lanes):
        b = simulate(c)
        assert a.verdict == b.verdict, (c.alpha, c.kT)
        if b.verdict == "tracks":
            tracked += 1
            assert np.abs(a.X - b.X).max() <= 1e-9 * np.abs(b.X).max()
            assert np.abs(a.tau - b.tau).max() <= 1e-9 * np.abs(b.tau).max()
            assert a.rms_paper == pytest.approx(b.rms_paper, rel=1e-9)
            assert np.allclose(a.bound["norm2"], b.bound["norm2"], rtol=1e-9)
        if not b.stable:
            assert a.t_unstable == b.t_unstable and a.reason == b.reason
    assert tracked >= 5 and any(not r.stable for r in lanes)
    # the metrics-only path (what sweeps keep) gives the same numbers as the full results
    from tdcsym.simulator.result import RunMetrics

    light = simulate_lanes(configs, metrics_only=True)
    for a, m in zip(lanes, light):
        assert isinstance(m, RunMetrics) and m.verdict == a.verdict
        for name in ("rms_paper", "rms", "max_error", "chatter", "saturation", "bound_max", "alpha_range",
                     "t_unstable", "reason"):
            assert getattr(m, name) == getattr(a, name) or (getattr(a, name) != getattr(a, name)), name


def test_lanes_fall_back_to_single_runs_when_they_cannot_build(monkeypatch):
    """Without libmvec (or with an operation the lane generator does not know) the lanes give way, with one
    warning, to simulate() run by run: the same results."""
    from tdcsym.simulator import lanes

    def broken(*args, **kwargs):
        raise RuntimeError("C compiler failed: cannot find -lmvec")

    configs = [SimConfig(controller="pd", T=0.01, kT=float(k), period=1.0) for k in (1.0, 2.0, 3.0)]
    monkeypatch.setattr(lanes, "compile_shared", broken)
    monkeypatch.setattr(lanes, "_RUNNERS", {})
    with pytest.warns(RuntimeWarning, match="lanes unavailable"):
        out = lanes.simulate_lanes(configs)
    for c, r in zip(configs, out):
        assert np.array_equal(r.X, simulate(c).X)


def test_tdcsym_simulate_stays_the_function_after_importing_the_cli_module():
    import subprocess
    import sys

    code = ("import tdcsym.simulate, tdcsym, tdcsym.simulator as s; from tdcsym import simulate; "
            "print(tdcsym.simulate is s.simulate, simulate is s.simulate, callable(tdcsym.simulate))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.split() == ["True", "True", "True"], out.stderr  # was: the module
    cli = subprocess.run([sys.executable, "-m", "tdcsym.simulate", "--help"], capture_output=True, text=True,
                         timeout=120)
    assert cli.returncode == 0 and cli.stdout.startswith("usage: python -m tdcsym.simulate")


def test_one_entry_for_one_configuration_or_many_keeps_the_shape_and_the_results():
    """``simulate(config)`` is one ``SimResult``; a sequence is a list of the same length and order under every
    engine, equal to single calls (bit for bit on threads and processes, to rounding on the SIMD lanes)."""
    from tdcsym.simulator import LANES, SimResult

    base = SimConfig(controller="tdc", t_end=0.3)
    configs = [dataclasses.replace(base, alpha=a) for a in np.linspace(0.6, 1.4, 2 * LANES + 1)]
    single = [simulate(c) for c in configs]
    assert isinstance(single[0], SimResult)
    one = simulate(configs[:1])
    assert isinstance(one, list) and len(one) == 1 and np.array_equal(one[0].q, single[0].q)
    assert simulate([]) == []
    for engine, exact in (("single", True), ("threads", True), ("processes", True), ("lanes", False), ("auto", False)):
        many = simulate(configs, engine=engine, workers=2)
        assert len(many) == len(configs), engine
        for got, ref in zip(many, single):
            assert got.config == ref.config and got.verdict == ref.verdict, engine
            if exact:
                assert np.array_equal(got.q, ref.q) and np.array_equal(got.tau, ref.tau), engine
            else:
                np.testing.assert_allclose(got.q, ref.q, rtol=1e-9, atol=1e-12, err_msg=engine)


@pytest.mark.parametrize("args, kwargs, error, text", [
    ((SimConfig(),), {"engine": "gpu"}, ValueError, "engine"),
    (([SimConfig()],), {"workers": 0}, ValueError, "workers"),
    (("tdc",), {}, TypeError, "SimConfig"),
    (([SimConfig(), 3],), {}, TypeError, "int"),
])
def test_simulate_refuses_a_bad_call_before_running(args, kwargs, error, text):
    with pytest.raises(error, match=text):
        simulate(*args, **kwargs)
