"""Compiled CasADi functions against the SymPy expressions; batches; the compile cache."""

import subprocess
import sys
import textwrap

import casadi as ca
import numpy as np
import pytest
import sympy as sp

import tdcsym.compiled as num
from tdcsym import ArmParameters, derive
from tdcsym.casadi_backend import UnsupportedExpression, to_casadi


@pytest.fixture(scope="module", params=["rod", "point"])
def pair(request):
    p = ArmParameters(mass_model=request.param)
    return derive(p), num.numeric(p)


def states(n=60, seed=2):
    rng = np.random.default_rng(seed)
    a = derive()
    out = []
    while len(out) < n:
        q = rng.uniform(-np.pi, np.pi, 3)
        if abs(a.evaluate("det_J", q)) > 1e-2:
            out.append((q, rng.uniform(-3, 3, 3), rng.uniform(-40, 40, 3)))
    return out


def rel(a, b):
    return np.abs(a - b).max() / max(1.0, np.abs(b).max())


def test_compiled_functions_match_sympy(pair):
    sym, arm = pair
    assert arm.library is not None and arm.library.exists()
    worst = 0.0
    for q, qd, tau in states():
        for name, args in [("fk", (q,)), ("J", (q,)), ("Jdot", (q, qd)), ("D", (q,)), ("C", (q, qd)), ("G", (q,)),
                           ("friction", (qd,)), ("D_star", (q,)), ("H_star", (q, qd))]:
            ours = getattr(arm, name)(*args)
            ref = sym.evaluate(name, q, qd)
            worst = max(worst, rel(np.asarray(ours), ref))
        D, C, G = arm.dynamics(q, qd)
        assert np.array_equal(D, arm.D(q)) and np.array_equal(C, arm.C(q, qd)) and np.array_equal(G, arm.G(q))
        qdd = arm.forward_dynamics(q, qd, tau)
        lhs = sym.evaluate("D", q) @ qdd + sym.evaluate("C", q, qd) + sym.evaluate("G", q) + sym.evaluate(
            "friction", q, qd)
        worst = max(worst, rel(lhs, tau))
    assert worst < 1e-12


def test_stability_function(pair):
    sym, arm = pair
    for q, _, _ in states(20):
        Ds = sym.evaluate("D_star", q)
        for alpha, kT in [(0.5, 1.0), (1.1, 1.0), (0.1, 10.0), (3.0, 2.0)]:
            A = np.eye(3) - kT * alpha * np.linalg.inv(Ds)
            norm2, rho, lam = arm.stability(q, alpha, kT)
            assert norm2 == pytest.approx(np.linalg.norm(A, 2), rel=1e-9)
            assert rho == pytest.approx(max(abs(np.linalg.eigvals(A))), rel=1e-9)
            assert lam == pytest.approx(np.linalg.eigvalsh(Ds).min(), rel=1e-9)


def test_bound_at_X0_rods():
    arm = num.numeric()
    q0 = ArmParameters().q0
    assert arm.stability(q0, 1.0, 1.0)[2] == pytest.approx(1.0, rel=1e-12)  # λ_min(D*) = 1 kg
    assert arm.stability(q0, 1.99, 1.0)[0] < 1 < arm.stability(q0, 2.01, 1.0)[0]


def test_batch_equals_single_bit_for_bit(pair):
    _, arm = pair
    S = states(17, seed=4)
    Q = np.array([s[0] for s in S])
    QD = np.array([s[1] for s in S])
    T = np.array([s[2] for s in S])
    for name, args in [("D", (Q,)), ("H_star", (Q, QD)), ("fk", (Q,)), ("forward_dynamics", (Q, QD, T))]:
        batch = getattr(arm, name)(*args)
        for i in range(len(Q)):
            single = getattr(arm, name)(*(a[i] for a in args))
            assert np.array_equal(batch[i], single), name
    n2, rho, lam = arm.stability(Q, 1.0, 2.0)
    for i in range(len(Q)):
        assert (n2[i], rho[i], lam[i]) == arm.stability(Q[i], 1.0, 2.0)


def test_bad_inputs_named():
    arm = num.numeric()
    with pytest.raises(ValueError, match="input q"):
        arm.D([1.0, 2.0])
    with pytest.raises(TypeError, match="takes 2 arguments"):
        arm.C([0, 0, 0])
    with pytest.raises(ValueError, match="same length"):
        arm.C(np.zeros((4, 3)), np.zeros((5, 3)))


def test_translator_names_unsupported():
    x = sp.Symbol("x")
    with pytest.raises(UnsupportedExpression, match="besselj"):
        to_casadi([sp.besselj(0, x)], {x: ca.SX.sym("x")})
    with pytest.raises(UnsupportedExpression, match="free symbol y"):
        to_casadi([sp.Symbol("y") + x], {x: ca.SX.sym("x")})
    f = ca.Function("f", [xs := ca.SX.sym("x")], to_casadi([sp.sqrt(x) + x**3 + sp.sign(x) + sp.Abs(x) / 2], {x: xs}))
    assert float(f(4.0)) == pytest.approx(2 + 64 + 1 + 2)


# a one-function object: the cache's mechanics are the same for any object, and this one compiles in a fraction of
# a second, not the whole arm's seconds
LOAD_AND_EVAL = textwrap.dedent("""
    import numpy as np, tdcsym.compiled as n
    a = n.numeric(functions=("D",))
    print(a.library, repr(a.D(np.array([0.3, 0.5, -1.0])).tolist()))
""")


def _run(code: str, cache_dir) -> subprocess.Popen:
    import os

    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "TDCSYM_CACHE_DIR": str(cache_dir)}, text=True)


def test_cache_reuse_and_corruption(tmp_path):
    # separate processes: a process must never rewrite a shared object it has mapped
    first = _run(LOAD_AND_EVAL, tmp_path).communicate(timeout=300)[0]
    so = next((tmp_path / "codegen").glob("*.so"))
    mtime = so.stat().st_mtime_ns
    assert _run(LOAD_AND_EVAL, tmp_path).communicate(timeout=300)[0] == first
    assert so.stat().st_mtime_ns == mtime  # warm: reused, not rebuilt
    so.write_bytes(so.read_bytes()[:1000])  # truncated: the checksum no longer matches
    assert _run(LOAD_AND_EVAL, tmp_path).communicate(timeout=300)[0] == first  # rebuilt, same result
    assert so.stat().st_size > 1000


def test_vm_fallback_warns_once_and_agrees(monkeypatch):
    q = np.array([0.3, 0.5, -1.0])
    compiled = num.numeric()
    monkeypatch.setattr(num, "compiler", lambda: None)
    with pytest.warns(RuntimeWarning, match="no C compiler"):
        vm = num.numeric()
    assert vm.library is None and np.allclose(vm.D(q), compiled.D(q), rtol=1e-14)


def test_concurrent_builds_do_not_corrupt_and_compile_once(tmp_path):
    procs = [_run(LOAD_AND_EVAL, tmp_path) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-500:] for o in outs]
    assert outs[0][0] == outs[1][0]
    assert not [p for p in (tmp_path / "codegen").iterdir() if p.is_dir()]  # no half-written leftovers
    # one process compiles; the other waits for it (its build overlaps: a compile takes seconds) or finds it built
    said = [line for _, err in outs for line in err.splitlines()]
    assert sum(line.startswith("tdcsym: compiling") for line in said) == 1, said
    assert len(list((tmp_path / "codegen").glob("*.so"))) == 1


def test_spectral_radius3_against_numpy():
    A = ca.SX.sym("A", 3, 3)
    f = ca.Function("rho", [A], [num.spectral_radius3(A)])
    rng = np.random.default_rng(9)
    cases = [rng.normal(size=(3, 3)) for _ in range(300)] + [np.diag([0.5, -2.0, 1.0]),
                                                             np.array([[0, -1, 0], [1, 0, 0], [0, 0, 0.2]])]
    for M in cases:
        assert float(f(M)) == pytest.approx(max(abs(np.linalg.eigvals(M))), rel=1e-7, abs=1e-9)
    # a triple root is ill-conditioned for any cubic formula (error ~ ε^(1/3)): 1e-5 there
    assert float(f(0.3 * np.eye(3))) == pytest.approx(0.3, rel=1e-5)


def test_sym_eig3_against_numpy():
    S = ca.SX.sym("S", 3, 3)
    f = ca.Function("eig", [S], [ca.vertcat(*num.sym_eig3(S))])
    rng = np.random.default_rng(10)
    for _ in range(300):
        M = rng.normal(size=(3, 3))
        M = M + M.T
        assert np.allclose(np.asarray(f(M)).ravel(), np.linalg.eigvalsh(M), rtol=1e-8, atol=1e-9)
    assert np.allclose(np.asarray(f(2 * np.eye(3))).ravel(), [2, 2, 2])
    # far from unit scale: nothing in it over- or underflows (its work is on (M − qI)/p, of order one)
    for scale in (1e-150, 1e150):
        M = rng.normal(size=(3, 3)) * scale
        M = M + M.T
        ref = np.linalg.eigvalsh(M)
        assert np.abs(np.asarray(f(M)).ravel() - ref).max() < 1e-14 * np.abs(ref).max()


@pytest.mark.parametrize("eigenvalues", [(1 / 3, 1 / 3, 1.0), (0.25, 1 / 3, 1 / 3), (0.5, 0.5, 0.5 + 1e-9),
                                         (1 / 3, 1 / 3 + 1e-7, 1.2), (2.0, 2.0, 2.0), (0.0, 0.0, 1.0),
                                         (1e-3, 1.0, 1e3), (-1.0, 0.0, 1.0)])
def test_sym_eig3_is_accurate_at_repeated_eigenvalues(eigenvalues):
    """A repeated eigenvalue (the cubic's double root, where the trigonometric method alone loses √ε ≈ 6e-9) comes
    out to rounding: matrices made with known eigenvalues by random rotations, against numpy's eigvalsh."""
    S = ca.SX.sym("S", 3, 3)
    f = ca.Function("eig", [S], [ca.vertcat(*num.sym_eig3(S))])
    rng = np.random.default_rng(11)
    scale = max(1.0, max(abs(x) for x in eigenvalues))
    for _ in range(200):
        Q = np.linalg.qr(rng.standard_normal((3, 3)))[0]
        M = Q @ np.diag(eigenvalues) @ Q.T
        M = (M + M.T) / 2
        assert np.abs(np.asarray(f(M)).ravel() - np.linalg.eigvalsh(M)).max() < 1e-14 * scale


def test_cartesian_terms_refuse_the_singular_set():
    """As SymbolicArm.evaluate: single calls raise; batches name the rows, or NaN them on request."""
    import numpy as np

    from tdcsym import SingularConfigurationError, derive, numeric

    num = numeric()
    for q in ([0.7, 0.7, 0.0], [0.7, 0.7, 1e-12]):
        with pytest.raises(SingularConfigurationError, match="det J"):
            num.D_star(q)
        with pytest.raises(SingularConfigurationError):
            num.H_star(q, [0.1, 0.2, 0.3])
        with pytest.raises(SingularConfigurationError):
            derive().evaluate("D_star", q)  # the same threshold
    Q = np.array([[0.7, 0.7, -1.5], [0.7, 0.7, 0.0], [0.1, 0.2, 0.3], [0.3, 0.2, np.pi]])
    with pytest.raises(SingularConfigurationError, match=r"rows \[1, 3\]"):
        num.D_star(Q)
    out = num.D_star(Q, on_singular="nan")
    assert np.isnan(out[[1, 3]]).all() and np.isfinite(out[[0, 2]]).all()
    assert np.allclose(out[0], num.D_star(Q[0]))


def test_extension_single_calls_equal_the_casadi_buffers():
    """The CPython wrappers return exactly what the CasADi buffers return, for every function; anything
    that is not one state per argument (batches, lists, wrong sizes) goes to the buffered path."""
    import tdcsym.compiled as cm

    arm = num.numeric()
    assert arm.extension is not None
    rng = np.random.default_rng(3)
    for name, f in arm.functions.items():
        buffered = cm._Fast(f)
        for _ in range(5):
            args = [rng.uniform(-1.5, 1.5, f.size1_in(i) * f.size2_in(i)) for i in range(f.n_in())]
            args = [float(a[0]) if a.size == 1 else a for a in args]
            if name in cm.GUARDED:
                args[0][2] = 1.0  # away from the singular set sin q3 = 0
            ours, ref = getattr(arm.extension, name)(*args), buffered(*args)
            for a, b in zip(ours if isinstance(ours, tuple) else (ours,), ref if isinstance(ref, tuple) else (ref,)):
                assert type(a) is type(b) and np.array_equal(a, b), name
    q = np.array([0.7, 0.7, -1.5])
    assert np.array_equal(arm.D([0.7, 0.7, -1.5]), arm.D(q))  # a list: the buffered path
    assert arm.D(np.stack([q, q])).shape == (2, 3, 3)  # a batch: the buffered path
    with pytest.raises(ValueError, match="must have"):
        arm.D(np.zeros(4))


def test_a_cold_numeric_generates_and_compiles_one_object(tmp_path):
    """The functions and their CPython wrappers come from one generated source, compiled once (they were
    generated and compiled twice: half of a cold ``numeric``)."""
    import os
    import subprocess
    import sys

    code = ("import numpy as np, tdcsym\n"
            "L = tdcsym.DHLink\n"
            "r = tdcsym.Robot.from_dh([L(d=0.3, alpha=1.5708, mass=3.0, com=(0, 0, -0.1), inertia=np.eye(3) / 50),"
            " L(a=0.4, mass=2.0, com=(-0.2, 0, 0), inertia=np.diag([0, .03, .03])),"
            " L(a=0.3, mass=1.0, com=(-0.15, 0, 0), inertia=np.diag([0, .01, .01]))], name='three')\n"
            "num = tdcsym.numeric(r)\n"
            "assert num.extension is not None\n"
            "print(num.extension.D(np.array(r.q0)).tolist() == num.functions['D'](r.q0).full().tolist())")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env={**os.environ, "TDCSYM_CACHE_DIR": str(tmp_path)})
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip() == "True"
    assert p.stderr.count("tdcsym: compiling") == 1, p.stderr
    objects = sorted(x.name for x in (tmp_path / "codegen").glob("*.so"))
    assert len(objects) == 1 and objects[0].startswith("tdcsym_robot_three-"), objects


FIRST_RUN = textwrap.dedent("""
    import sys
    from tdcsym import Robot, SimConfig, simulate
    from tdcsym.trajectory import Circle
    robot = Robot.from_urdf(sys.argv[1])
    print(simulate(SimConfig(robot=robot, T=0.01, alpha=0.5, trajectory=Circle(radius=0.02, period=1.0))).verdict)
""")


def test_a_subset_of_functions_is_its_own_object_and_a_first_run_compiles_only_it(tmp_path):
    """numeric(functions=...) compiles those alone (values bit-equal to the whole object's; an unknown name refused
    in one line), and a robot's first simulate() builds the kinematic subset, not the whole object with C_mat, Λ,
    J̄ (checked in a fresh process with an empty cache: which objects it wrote)."""
    import os
    from pathlib import Path

    from tdcsym.simulator.inputs import KINEMATICS

    arm = ArmParameters()
    part, whole = num.numeric(arm, functions=("J", "fk")), num.numeric(arm)
    assert set(part.functions) == {"fk", "J"} and not hasattr(part, "C_mat") and part.library != whole.library
    q = np.random.default_rng(4).uniform(-1, 1, (20, 3))
    assert np.array_equal(part.J(q), whole.J(q)) and np.array_equal(part.fk(q), whole.fk(q))
    with pytest.raises(ValueError, match="has no function 'Jacobian'"):
        num.numeric(arm, functions=("Jacobian",))
    urdf = Path(__file__).parent / "data" / "rpr_arm.urdf"
    proc = subprocess.run([sys.executable, "-c", FIRST_RUN, str(urdf)], capture_output=True, text=True,
                          env={**os.environ, "TDCSYM_CACHE_DIR": str(tmp_path)})
    assert proc.returncode == 0, proc.stderr
    objects = sorted(p.name.split("-")[0] for p in (tmp_path / "codegen").glob("*.so"))
    assert any(name.endswith("_part") for name in objects), objects
    assert not [name for name in objects if name.startswith("tdcsym_robot_") and not name.endswith("_part")], objects
    assert set(KINEMATICS) <= set(num._robot_names(num.as_robot(arm), "position"))


@pytest.mark.parametrize("isolated", [0, 1, 2])
def test_sym_eig3_block_path_against_numpy(isolated):
    """A symmetric matrix whose row ``isolated`` is zero off the diagonal by structure (SX zeros, as the arm's
    mobility in its first joint's frame): ``sym_eig3`` takes the 1 + 2×2 closed form (a third of the dense path's
    instructions), and its eigenvalues are numpy's to rounding — random entries, a double eigenvalue shared by the
    isolated entry and the block, a diagonal matrix, and entries of 1e±150."""
    from tdcsym.eigen3 import has_block, sym_eig3

    x = ca.SX.sym("x", 4)  # the isolated diagonal entry, then the block's (a, b, d)
    j, k = (i for i in range(3) if i != isolated)
    M = ca.SX.zeros(3, 3)
    M[isolated, isolated], M[j, j], M[j, k], M[k, j], M[k, k] = x[0], x[1], x[2], x[2], x[3]
    assert has_block(M) and not has_block(ca.SX.sym("S", 3, 3))
    f = ca.Function("eig", [x], [ca.vertcat(*sym_eig3(M))])
    dense = ca.Function("eig", [S := ca.SX.sym("S", 3, 3)], [ca.vertcat(*sym_eig3(S))])
    assert f.n_instructions() < dense.n_instructions() / 3
    rng = np.random.default_rng(12 + isolated)
    cases = [rng.normal(size=4) for _ in range(300)] + [np.array([0.5, 0.5, 0.0, 0.5]), np.array([1.0, 2.0, 0.0, 3.0]),
                                                        np.array([1.0, 1.0, 1e-9, 1.0])]
    cases += [rng.normal(size=4) * scale for scale in (1e-150, 1e150) for _ in range(20)]
    for v in cases:
        A = np.zeros((3, 3))
        A[isolated, isolated], A[j, j], A[j, k], A[k, j], A[k, k] = v[0], v[1], v[2], v[2], v[3]
        ref = np.linalg.eigvalsh(A)
        assert np.abs(np.asarray(f(v)).ravel() - ref).max() <= 1e-15 * np.abs(ref).max()


def test_a_subset_with_a_guarded_term_brings_its_guard():
    """``numeric(functions=...)`` with a term that has (J D⁻¹ Jᵀ)⁻¹ inside compiles its guard beside it (det J for
    the arm), so the subset refuses the singular set as the whole object does (it failed to build before)."""
    from tdcsym import SingularConfigurationError, numeric

    sub = numeric(None, "position", ("Lambda",))
    assert set(sub.functions) == {"Lambda", "det_J"}
    assert np.allclose(sub.Lambda([0.7, 0.7, -1.5]), numeric().Lambda([0.7, 0.7, -1.5]), rtol=1e-14, atol=0)
    with pytest.raises(SingularConfigurationError, match="det J"):
        sub.Lambda([0.7, 0.7, 0.0])
