"""The exact periodic test (issue 41): the one-period transition along the loop's own orbit, checked against the
compiled loop itself, and verdicts that agree with runs started on the orbit."""

import numpy as np
import pytest

from tdcsym import ArmParameters, SimConfig, simulate
from tdcsym import floquet as fq
from tdcsym.simulator.inputs import parameters
from tdcsym.simulator.loop import _runner
from tdcsym.simulator.structure import structure_of
from tdcsym.stability import TRANSIENT_LIMIT, explain, nominal, one_sample_map, sampled_stability

# a loop whose multiplier is neither tiny nor large (ρ(M) ≈ e^−0.60 over a turn of 1000 samples), without Coulomb
# friction: its sgn(q̇) makes the one-turn map jump where a joint's velocity crosses zero (no derivative to compare)
SLOW = dict(controller="tdc", T=0.01, alpha=1.0, Kp=4.0, Kd=1.0, params=ArmParameters(coulomb=0.0))


def _orbit(config):
    first, N = config.period_samples
    x = nominal(config, np.array([first]))[0][0]
    refs, par = fq._refs(config, first, N), parameters(config)
    d = len(x) - 1
    for _ in range(6):  # the test's own shooting, as a user would write it
        xN, M, ls, _, live = fq.transition(config, x, refs, par, one_sample_map)
        read = np.nonzero(live)[0]
        x[read] += np.linalg.solve(np.eye(len(read)) - np.exp(ls) * M, xN[read] - x[read])
        x[np.nonzero(~live)[0]] = xN[np.nonzero(~live)[0]]
    full = np.zeros((d, d))  # M on every coordinate: what nothing reads has zero columns
    xN, M, ls, A, live = fq.transition(config, x, refs, par, one_sample_map)
    full[np.ix_(live, live)] = np.exp(ls) * M
    return x, refs, par, full


# PD needs gains that hold the arm against gravity (it contracts e^−29 over 10 s: a 2 s turn keeps M resolvable by
# differences); one sample of delay needs a shorter sample (T = 10 ms delayed is lost)
@pytest.mark.parametrize("extra", [{}, {"controller": "pd", "Kp": 100.0, "Kd": 20.0, "period": 2.0},
                                   {"controller": "dob_nonmodel"}, {"controller": "dob_model", "mass_error": 0.2},
                                   {"controller": "tdc_model"}, {"delay": 1, "alpha": 0.3, "T": 0.002},
                                   {"accel": "filtered", "accel_cutoff": 20.0}],
                         ids=["tdc", "pd", "dob_nonmodel", "dob_model", "tdc_model", "delay", "filtered"])
def test_the_monodromy_is_the_derivative_of_the_compiled_one_turn_map(extra):
    """M (products of one_sample_map's A_k) against central differences of the compiled loop's own one-turn map,
    for every law, a computation delay (its queue in the state) and the filtered Ẍ estimate (its filter state)."""
    config = SimConfig(**{**SLOW, **extra})
    x, refs, par, M = _orbit(config)
    run = _runner(structure_of(config))
    d = len(x) - 1
    fd = np.empty((d, d))
    for j in range(d):
        h = 1e-6 * (1 + abs(x[j]))
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        fd[:, j] = (run.states(up, refs, par, config.substeps, config.plant_dt)[-1, :d]
                    - run.states(down, refs, par, config.substeps, config.plant_dt)[-1, :d]) / (2 * h)
    scale = np.abs(M).max()
    # memory no A_k reads (zero columns: e.g. the model's Ĥ*(t−T) where the law computes Ĥ* afresh) only follows
    # the rest: M leaves its rows out (they add eigenvalues 0); the loop itself must not depend on it either
    live = fq.transition(config, x, refs, par, one_sample_map)[4]
    assert np.abs(fd[:, ~live]).max(initial=0.0) <= 1e-9 * scale
    assert 1e-4 < scale < 10 and np.abs(M - fd)[np.ix_(live, live)].max() <= 1e-5 * scale


def test_a_perturbed_orbit_moves_as_the_monodromy_says():
    """Started on the orbit plus 1e-6 along M's dominant (complex) mode, the compiled loop — nonlinear, not the
    linearisation — is after one and after two turns where M δ and M² δ say; ρ(M) is what the test reports."""
    config = SimConfig(**SLOW)
    x, refs, par, M = _orbit(config)
    mu, vecs = np.linalg.eig(M)
    k = int(np.argmax(np.abs(mu)))
    d = len(x) - 1
    delta = np.real(vecs[:, k])
    delta *= 1e-6 / np.abs(delta).max()
    start = x.copy()
    start[:d] += delta
    run = _runner(structure_of(config))
    states = run.states(start, np.vstack([refs, refs]), par, config.substeps, config.plant_dt)
    for turns in (1, 2):
        want = np.linalg.matrix_power(M, turns) @ delta
        got = states[turns * len(refs), :d] - x[:d]
        assert np.abs(got - want).max() <= 1e-3 * np.abs(want).max()
    s = sampled_stability(config)
    assert s.method == "floquet" and s.floquet_rho == pytest.approx(abs(mu[k]), rel=1e-6) and s.stable


def test_where_the_frozen_profile_expands_the_turn_decides():
    """α* = 1.6 at T = 10 ms: frozen ρ_max > 1 on part of the path ('unstable' before), yet the orbit contracts
    (ρ(M) ≈ e^−81, the within-turn growth small); a 3-turn run started on the orbit tracks, and the rest start too."""
    config = SimConfig(controller="tdc", T=0.01, alpha=1.6)
    s = sampled_stability(config)
    assert s.rho_max > 1 and s.fraction_unstable > 0
    assert s.stable and s.method == "floquet" and s.floquet_log < -50 and s.turn_growth < TRANSIENT_LIMIT
    assert "the turn decides" in s.line()
    orbit = simulate(SimConfig(controller="tdc", T=0.01, alpha=1.6, start="orbit", t_end=30.0))
    assert orbit.verdict == "tracks" and orbit.settle_time == 0.0
    assert explain(simulate(config), s) is None


def test_a_turn_that_contracts_after_amplifying_a_millionfold_is_not_stable():
    """One sample of delay at α* = 0.95 > λ_min(D*) (lemma 41d: unstable): over the turn the orbit contracts
    (e^−81) but within it a deviation grows by e^26 — the loop chatters even started on the orbit, and the test
    says unstable, naming the growth."""
    config = SimConfig(controller="tdc", T=0.001, alpha=0.95, delay=1)
    s = sampled_stability(config)
    assert s.floquet_log < 0 and s.turn_growth > TRANSIENT_LIMIT and not s.stable
    assert "within a turn a deviation grows" in s.line()
    assert simulate(SimConfig(controller="tdc", T=0.001, alpha=0.95, delay=1, start="orbit")).verdict == "chatters"


def test_a_path_that_is_not_periodic_gets_the_transition_over_the_run():
    """10 s / 7 ms is no whole number of samples: the run's own transition decides ("finite"), and agrees with the
    run at both ends (α* = 1 tracks, α* = 1.9 chatters); it is the product of the one-sample maps along the run's
    states, checked against the compiled loop (a perturbation along its top singular direction)."""
    config = SimConfig(controller="tdc", T=0.007, alpha=1.0, params=ArmParameters(coulomb=0.0))
    assert config.period_samples is None
    s = sampled_stability(config)
    assert s.method == "finite" and s.period_samples == config.samples - 1 and s.orbit_offset is None
    assert s.stable and s.floquet_log < -10 and "which is not periodic" in s.line()
    assert simulate(config).verdict == "tracks" and explain(simulate(config), s) is None
    wild = SimConfig(controller="tdc", T=0.007, alpha=1.9)
    w = sampled_stability(wild)
    assert not w.stable and w.turn_growth > TRANSIENT_LIMIT and simulate(wild).verdict == "chatters"
    frozen = sampled_stability(config, floquet=False)
    assert frozen.method == "frozen" and frozen.floquet_log is None and frozen.stable == (frozen.rho_max < 1)
    with pytest.raises(ValueError, match="periodic path"):
        sampled_stability(config, floquet=True)
    # the first 40 samples' transition against the compiled loop itself (the state the test starts from)
    x = nominal(config, np.array([1]))[0][0]
    refs, par = fq._refs(config, 1, 40), parameters(config)
    _, M, ls, _, live = fq.transition(config, x, refs, par, one_sample_map)
    full = np.zeros((len(x) - 1,) * 2)
    full[np.ix_(live, live)] = np.exp(ls) * M
    u, sv, vt = np.linalg.svd(full)
    run = _runner(structure_of(config))
    start = x.copy()
    h = 1e-6
    start[:-1] += h * vt[0]
    moved = run.states(start, refs, par, config.substeps, config.plant_dt)[-1, :-1] \
        - run.states(x, refs, par, config.substeps, config.plant_dt)[-1, :-1]
    assert sv[0] > 0.1 and np.abs(moved - h * sv[0] * u[:, 0]).max() <= 1e-4 * h * sv[0]


def test_the_multiplier_agrees_with_the_qr_method():
    """An independent route to ρ(M): the discrete QR method (Lyapunov exponents) over 12 turns of the orbit's A_k,
    no product formed: the dominant multipliers are a complex pair, and the first two exponents' increment over a
    turn is log |μ1| + log |μ2| = 2 log ρ(M)."""
    config = SimConfig(**SLOW)
    x, refs, par, M = _orbit(config)
    A = fq.transition(config, x, refs, par, one_sample_map)[3]  # the live block, as the test uses
    Q, logs = np.eye(A.shape[1]), []
    for _ in range(12):  # the third multiplier is e^−2.8 below the pair: 10 turns reach 1e-12
        total = np.zeros(A.shape[1])
        for Ak in A:
            Q, R = np.linalg.qr(Ak @ Q)
            total += np.log(np.abs(np.diag(R)))
        logs.append(total)
    s = sampled_stability(config)
    live = np.abs(M).max(axis=0) > 0
    mu = np.linalg.eigvals(M[np.ix_(live, live)])
    mu = mu[np.argsort(-np.abs(mu))]
    assert mu[0] == pytest.approx(np.conj(mu[1])) and abs(mu[0].imag) > 0  # the dominant multipliers: a pair
    # the first two columns' exponents over the last turn: log |μ1| + log |μ2| = 2 log ρ(M)
    assert (logs[-1][0] + logs[-1][1]) / 2 == pytest.approx(s.floquet_log, abs=1e-9)
    assert (logs[-2][0] + logs[-2][1]) / 2 == pytest.approx(s.floquet_log, abs=1e-9)


def test_the_lower_limit_is_printed_the_same_with_and_without_the_test():
    import subprocess
    import sys

    lines = []
    for extra in ([], ["--no-stability"]):
        out = subprocess.run([sys.executable, "-m", "tdcsym.simulate", "--alpha", "1.2", "--delay", "1", *extra],
                             capture_output=True, text=True).stdout
        lines.append(next(line for line in out.splitlines() if line.startswith("bound (41)")))
    assert lines[0] == lines[1] and "(lag model, 41L) < α* < 0.8750" in lines[0], lines


def test_runs_start_on_the_orbit_and_report_their_start_up():
    """start='orbit' starts on the loop's nominal state: the rest start's start-up (4.8 mm) is gone; the start-up is
    reported (settle_time, transient_peak) and a branch change is found (the hold-out T = 7 ms, k_T = 2 arm)."""
    rest = simulate(SimConfig(T=0.001, alpha=1.1))
    orbit = simulate(SimConfig(T=0.001, alpha=1.1, start="orbit"))
    assert orbit.max_error < 0.1 * rest.max_error and orbit.verdict == "tracks"
    assert orbit.settle_time == 0.0 and orbit.transient_peak is None and orbit.branch_change is None
    drift = simulate(SimConfig(T=0.003, kT=1.0, alpha=0.05))
    assert drift.verdict == "drifts" and 0.5 < drift.settle_time < 2.0
    peak, when = drift.transient_peak
    assert peak > drift.config.tolerance and when < drift.settle_time
    assert drift.startup_line().startswith("start-up: ") and "within 5 cm after" in drift.startup_line()
    flipped = simulate(SimConfig(T=0.007, kT=2.0, alpha=0.02))
    assert flipped.branch_change is not None and flipped.branch_change < 1.0
    with pytest.raises(ValueError, match="start = 'orbit' needs a path periodic"):
        SimConfig(start="orbit", ramp=1.0)
    summary = drift.summary()
    assert summary["settle_time"] == drift.settle_time and summary["transient_peak"] == list(drift.transient_peak) \
        or summary["transient_peak"] == drift.transient_peak


def test_the_ur5_case_the_frozen_test_called_unstable_beside_a_run_that_tracks():
    """The issue's UR5 (α* = 2, radius 0.1 m): frozen ρ_max = 1.0025 ('unstable', exit 1) beside a run that tracks.
    Along the loop's own orbit (shooting: the nominal path's self-motion is not the posture loop's) ρ(M) ≈ e^−10:
    stable, as the run; the CLI prints no contradiction."""
    import subprocess
    import sys

    from oracle import robots_dir

    urdf = robots_dir() / "ur_description/urdf/ur5_robot.urdf"
    from tdcsym import Robot

    config = SimConfig(robot=Robot.from_urdf(urdf), alpha=2.0, radius=0.1)
    s = sampled_stability(config)
    assert s.rho_max > 1 and s.method == "floquet" and s.stable and -15 < s.floquet_log < -5
    assert s.orbit_offset > 0.1  # the orbit is far from the inverse kinematics' continuation
    proc = subprocess.run([sys.executable, "-m", "tdcsym.stability", "--urdf", str(urdf), "--alpha", "2",
                           "--radius", "0.1"], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.startswith("stable (periodic test"), proc.stdout + proc.stderr


def test_a_stable_orbit_beside_a_run_whose_start_up_drifts_is_explained():
    """α* = 0.0286, T = 1 ms (notebook 08's grid): the orbit is stable, the run from rest drifts (6 cm in its first
    0.3 s, back within 5 cm after 0.28 s); the CLI says why in one line, and started on the orbit the run tracks."""
    config = SimConfig(controller="tdc", T=0.001, alpha=0.0286, kT=1.0)
    s, rest = sampled_stability(config), simulate(config)
    assert s.stable and rest.verdict == "drifts" and rest.settle_time is not None
    why = explain(rest, s)
    assert why.startswith("why they differ: the orbit is stable; this run's start-up leaves the tolerance")
    assert simulate(SimConfig(controller="tdc", T=0.001, alpha=0.0286, kT=1.0, start="orbit")).verdict == "tracks"


@pytest.mark.parametrize("name, task, alpha, stable", [
    ("panda", "position", 1.0, True), ("panda", "position", 2.0, False),
    ("ur5", "pose", (1, 1, 1, 0.01, 0.01, 0.01), True), ("panda", "pose", (1, 1, 1, 0.01, 0.01, 0.01), True)])
def test_redundant_and_pose_cases_agree_with_runs_started_on_the_orbit(name, task, alpha, stable):
    """The issue's other robots (radius 0.1 m): the periodic test's verdict is the verdict of a 3-turn run started
    on the orbit and of the rest start (both 'tracks' where stable, 'chatters' where not); where the shooting finds no
    orbit (the UR5's pose loop: its wrist's state does not return after a turn while the task does) the line says
    how far a turn leaves the state, and the verdict is still the runs'."""
    from dataclasses import replace

    from oracle import robots_dir

    from tdcsym import Robot

    robot = (Robot.from_urdf(robots_dir() / "ur_description/urdf/ur5_robot.urdf") if name == "ur5" else
             Robot.from_urdf(robots_dir() / "panda_description/urdf/panda.urdf", tip="panda_hand_tcp"))
    config = SimConfig(robot=robot, task=task, alpha=alpha, radius=0.1)
    s = sampled_stability(config)
    assert s.method.startswith("floquet") and s.stable == stable
    if s.method != "floquet":
        assert s.orbit_residual > 1e-6 and "a turn leaves the loop's state" in s.line()
    rest = simulate(config)
    orbit = simulate(replace(config, start="orbit", t_end=3 * config.path.period))
    want = "tracks" if stable else "chatters"
    assert rest.verdict == want and orbit.verdict == want and explain(rest, s) is None


def test_the_shooting_leaves_the_nominal_state_alone():
    """Newton moves its own copy: the caller's nominal state is unchanged, and the orbit's offset is measured from
    it (the shooting once moved that very array, and measured the offset from its own last iterate)."""
    config = SimConfig(**SLOW)
    x = nominal(config, np.array([config.period_samples[0]]))[0][0]
    kept = x.copy()
    f = fq.monodromy(config, x, *config.period_samples, one_sample_map)
    assert np.array_equal(x, kept) and f.offset > 0
