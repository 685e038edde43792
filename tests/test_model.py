"""The symbolic model: properties, eq. (3), Pinocchio agreement, singular configurations, cache."""

import numpy as np
import pytest
import sympy as sp

import tdcsym
from tdcsym import ArmParameters, SingularConfigurationError, derive
from tdcsym import cache as cache_mod
from tdcsym.prove import arm as arm_checks

MODELS = ["rod", "point"]


@pytest.fixture(scope="module", params=MODELS)
def arm(request):
    return derive(ArmParameters(mass_model=request.param))


def random_states(n, seed=0, min_det=1e-3):
    rng = np.random.default_rng(seed)
    out = []
    a = derive()
    while len(out) < n:
        q = rng.uniform(-np.pi, np.pi, 3)
        if abs(a.evaluate("det_J", q)) > min_det:
            out.append((q, rng.uniform(-3, 3, 3), rng.uniform(-5, 5, 3)))
    return out


def test_attributes_shapes(arm):
    assert arm.q.shape == arm.qd.shape == arm.qdd.shape == (3, 1)
    for name, shape in [("D", (3, 3)), ("C", (3, 1)), ("C_mat", (3, 3)), ("G", (3, 1)), ("friction", (3, 1)),
                        ("fk", (3, 1)), ("J", (3, 3)), ("Jdot", (3, 3)), ("D_star", (3, 3)),
                        ("C_star", (3, 1)), ("G_star", (3, 1)), ("H_star", (3, 1))]:
        assert getattr(arm, name).shape == shape, name
    assert isinstance(arm.det_J, sp.Expr)


def test_fk_q0_exact(arm):
    X0 = arm.fk.subs(dict(zip(arm.q, (sp.pi / 4, sp.pi / 4, -sp.pi / 2))))
    assert sp.simplify(X0 - sp.Matrix([sp.Rational(3, 10), sp.Rational(3, 10), sp.Rational(1, 2)])) == sp.zeros(3, 1)


@pytest.mark.parametrize("mass_model", MODELS)
@pytest.mark.parametrize("name", list(arm_checks.CHECKS))
def test_arm_check_holds_and_its_mutant_is_refuted(name, mass_model):
    _, fn, _ = arm_checks.CHECKS[name]
    assert fn(mass_model) is True
    assert fn(mass_model, mutant=True) is False


def test_eq3_with_symbolic_parameters():
    """(3) for every mass, length and g, not only Table 1 (masses, lengths, g as symbols)."""
    assert arm_checks.cartesian_dynamics("rod", symbolic=True) is True


def test_symbolic_parameters_available():
    a = derive(symbolic=True)
    names = {s.name for s in a.D.free_symbols}
    assert {"m2", "m3", "l2", "l3"} <= names
    assert "g" in {s.name for s in a.G.free_symbols}
    numeric = a.subs_params(ArmParameters(masses=(1, 2, 3)))
    assert not (numeric.D.free_symbols - set(a.q))
    with pytest.raises(ValueError, match="symbolic parameters"):
        a.evaluate("D", [0.1, 0.2, 0.3])


def test_inertia_spd_and_cartesian_consistency(arm):
    """D ≻ 0, and numerically D* = J⁻ᵀDJ⁻¹, H* = J⁻ᵀ(C + G) − D*J̇q̇ at random states."""
    for q, qd, _ in random_states(50):
        D = arm.evaluate("D", q)
        assert np.allclose(D, D.T) and np.linalg.eigvalsh(D).min() > 0
        J = arm.evaluate("J", q)
        Jinv = np.linalg.inv(J)
        assert np.allclose(arm.evaluate("D_star", q), Jinv.T @ D @ Jinv, rtol=1e-10, atol=1e-10)
        H = Jinv.T @ (arm.evaluate("C", q, qd) + arm.evaluate("G", q)) - \
            Jinv.T @ D @ Jinv @ arm.evaluate("Jdot", q, qd) @ qd
        assert np.allclose(arm.evaluate("H_star", q, qd), H, rtol=1e-9, atol=1e-9)


def test_lambda_min_D_star_at_X0_rods_is_1kg():
    a = derive()
    lam = np.linalg.eigvalsh(a.evaluate("D_star", ArmParameters().q0))
    assert np.allclose(lam, [1.0, 2.0, 4.0])


@pytest.mark.parametrize("mass_model", MODELS)
def test_agrees_with_pinocchio(mass_model):
    import pinocchio as pin
    from oracle import pinocchio_arm

    p = ArmParameters(mass_model=mass_model)
    a = derive(p)
    model, data, tip = pinocchio_arm(p)
    worst = 0.0
    for q, qd, _ in random_states(120, seed=5):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        nle = pin.rnea(model, data, q, qd, np.zeros(3))
        pin.framesForwardKinematics(model, data, q)
        J = pin.computeFrameJacobian(model, data, q, tip, pin.LOCAL_WORLD_ALIGNED)[:3]
        errs = [np.abs(M - a.evaluate("D", q)).max(),
                np.abs(nle - a.evaluate("C", q, qd) - a.evaluate("G", q)).max(),
                np.abs(data.oMf[tip].translation - a.evaluate("fk", q)).max(),
                np.abs(J - a.evaluate("J", q)).max()]
        worst = max(worst, *errs)
    assert worst < 1e-10


@pytest.mark.parametrize("q", [(0.3, 0.4, 0.0), (0.3, 0.4, np.pi), (0.1, np.pi / 4, np.pi / 2)])
def test_singular_configuration_raises(q):
    # (0.1, π/4, π/2): l2 cos q2 + l3 cos(q2 + q3) = 0.3(cos 45° + cos 135°) = 0, the wrist on the base axis
    a = derive()
    for name in ("D_star", "C_star", "G_star", "H_star"):
        with pytest.raises(SingularConfigurationError) as err:
            a.evaluate(name, q, (0.1, 0.1, 0.1))
        assert "singular configuration" in str(err.value) and err.value.q.shape == (3,)
    assert np.isfinite(a.evaluate("D", q)).all()  # the joint-space terms are fine there


def test_bad_inputs_are_named():
    a = derive()
    with pytest.raises(ValueError, match="unknown term 'Dstar'"):
        a.evaluate("Dstar", [0, 0, 0])
    with pytest.raises(ValueError, match="q must be 3 finite numbers"):
        a.evaluate("D", [0, np.nan, 0])
    with pytest.raises(TypeError, match="ArmParameters"):
        derive({"masses": (1, 2, 3)})


def test_cache_roundtrip_and_corruption(tmp_path, monkeypatch):
    from tdcsym.serial import decode_matrices, encode_matrices

    monkeypatch.setenv("TDCSYM_CACHE_DIR", str(tmp_path))
    calls = []
    value = {"x": sp.Matrix([[sp.Symbol("x", real=True) + sp.Rational(1, 3)]])}

    def build():
        calls.append(1)
        return value

    codec = (encode_matrices, decode_matrices)
    assert cache_mod.cached("t", "k", build, *codec) == value
    assert cache_mod.cached("t", "k", build, *codec) == value
    assert len(calls) == 1  # the second call was served from disk
    path = tmp_path / "t-k.json"
    blob = bytearray(path.read_bytes())
    blob[-5] ^= 0xFF  # flip bits in the payload: the checksum catches it
    path.write_bytes(bytes(blob))
    assert cache_mod.load(path, decode_matrices) is None
    assert cache_mod.cached("t", "k", build, *codec) == value
    assert len(calls) == 2  # rebuilt, never trusted
    path.write_bytes(b"garbage")
    assert cache_mod.load(path, decode_matrices) is None
    assert not list(tmp_path.glob("*.tmp"))  # atomic writes leave no temporaries


def test_derive_uses_cache(tmp_path, monkeypatch):
    from tdcsym import model

    monkeypatch.setenv("TDCSYM_CACHE_DIR", str(tmp_path))
    model._derive.cache_clear()  # derive() is also memoised in-process
    a = derive()
    files = sorted(p.name for p in tmp_path.iterdir())
    assert len(files) == 2  # the symbolic and the Table 1 numeric derivation
    model._derive.cache_clear()
    b = derive()  # from disk this time
    assert a.D == b.D and a.H_star == b.H_star


def test_version_exposed():
    assert isinstance(tdcsym.__version__, str)


def test_trig_reduce_is_canonical():
    from tdcsym.model import trig_reduce
    from tdcsym.ring import c, s

    assert trig_reduce(s[0] ** 2 + c[0] ** 2) == 1
    assert trig_reduce(s[1] ** 4 - (1 - c[1] ** 2) ** 2) == 0
    assert trig_reduce(s[2] ** 3) == s[2] - s[2] * c[2] ** 2
    with pytest.raises(ValueError, match="unknown symbols"):
        trig_reduce(sp.Symbol("w") * s[0])
    with pytest.raises(ValueError, match="not a polynomial"):
        trig_reduce(1 / s[0])
