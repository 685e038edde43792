"""The free-algebra prover: sound (never a wrong True), refutes with exact counterexamples."""

import pytest
import sympy as sp

from tdcsym.algebra import I, Rule, evaluate, inv, matrices, normal, prove, scalars, vectors

A, B, Dm, Dbm = matrices("A_t B_t Dm_t Dbm_t")
x, y, zt, zpt, Xp, Vp = vectors("x_t y_t z_t zp_t Xp_t Vp_t")
(a,) = scalars("a_t")


def test_inverse_rules():
    assert inv(A * B) == inv(B) * inv(A)
    assert normal(inv(A * B) * A * B) == 1
    assert normal(A * B * inv(B) * inv(A)) == 1
    assert inv(a * A) == inv(A) / a
    assert inv(2) == sp.Rational(1, 2)
    with pytest.raises(ValueError, match="vector"):
        inv(x)
    with pytest.raises(ZeroDivisionError):
        inv(0)


def test_holds_with_statement_for_every_n():
    v = prove(inv(Dm) * (Dm * x - Dbm * x), x - inv(Dm) * Dbm * x)
    assert v.holds is True and v.residual == 0
    assert "every n" in v.notes[0]


def test_factor_order_matters_and_counterexample_is_exact():
    v = prove(A * B * x, B * A * x)
    assert v.holds is False
    assert v.margin > 0
    val = evaluate(A * B * x - B * A * x, v.counterexample, 3)
    assert any(e != 0 for e in val)  # the counterexample really is one


def test_scalars_commute_matrices_do_not():
    assert prove(a * A * x, A * (a * x)).holds is True
    assert prove(A * B, B * A).holds is False


def test_rewriting_modulo_hypothesis_not_blind_substitution():
    # eq. (36): z_prev is replaced in one term only; the statement still holds modulo z_prev = Xp - Vp
    M = I - inv(Dm) * Dbm
    N = I - inv(Dm) * A
    lhs = M * zpt - N * zpt
    rhs = M * zpt - N * Xp + N * Vp
    assert prove(lhs, rhs).holds is False  # without the hypothesis it is false
    assert prove(lhs, rhs, [sp.Eq(zpt, Xp - Vp)]).holds is True


def test_rule_solve_left_coefficient():
    r = Rule.solve(sp.Eq(Dm * x + y, zt), x)
    assert normal(r.expr - inv(Dm) * (zt - y)) == 0
    with pytest.raises(ValueError, match="not a right factor"):
        Rule.solve(sp.Eq(A * x, zt), A)  # A is a left factor of x, not a right factor
    with pytest.raises(ValueError, match="does not occur"):
        Rule.solve(sp.Eq(Dm * x, y), zt)


def test_hypothesis_without_symbol_side_is_refused():
    with pytest.raises(ValueError, match="Rule.solve"):
        prove(x, y, [sp.Eq(A * x, B * y)])


def test_undecided_is_none_never_true():
    # (I − A)⁻¹ = I + A(I − A)⁻¹ is true but outside the rewriting's reach: undecided, not True
    v = prove(inv(I - A), I + A * inv(I - A))
    assert v.holds is None
    # and a false statement with the same opaque atom is refuted
    assert prove(inv(I - A), I - A * inv(I - A)).holds is False


def test_cyclic_hypotheses_are_reported():
    with pytest.raises(ValueError, match="cycle"):
        prove(x, y, [Rule(x, y + zt), Rule(y, x - zt)])


def test_undeclared_noncommutative_symbol():
    W = sp.Symbol("W_undeclared", commutative=False)
    with pytest.raises(ValueError, match="not declared"):
        prove(W * x, x * 0 + A * x)
