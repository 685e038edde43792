"""The proof engine against ground truth that does not come from it.

Every identity below is also evaluated with numpy (tests/numpy_oracle.py) at random 3×3 and 4×4
matrices (and unequal sizes for rectangular letters) where the hypotheses hold *by construction*;
the prover's verdict must agree: True only for true identities (and its certificate re-checks),
False only for false ones (and its counterexample, re-evaluated by numpy, satisfies every
hypothesis and violates the claim), None where the engine is honestly undecided.
"""

from __future__ import annotations

import itertools
import zlib
from dataclasses import replace

import numpy as np
import pytest
import sympy as sp
from numpy_oracle import ev, size

from tdcsym.algebra import (
    Budget,
    I,
    Letter,
    Rule,
    ShapeError,
    inv,
    matrices,
    normal,
    prove,
    scalars,
    transpose,
    vectors,
)
from tdcsym.algebra import certificate as cert_checker

A, B, C, D, Db, E = matrices("A B C D Db E")
(S,) = matrices("S", symmetric=True)
U, = matrices("U", shape=("n", "m"))
V, = matrices("V", shape=("m", "n"))
Cm, = matrices("Cm", shape=("m", "m"))
x, y, z, w = vectors("x y z w")
a, b = scalars("a b")
T = transpose


def s6():
    """The standard polynomial of degree 6: zero on 3×3 matrices (Amitsur–Levitzki), not on 4×4."""
    X = matrices("X1 X2 X3 X4 X5 X6")
    total = sp.S.Zero
    for p in itertools.permutations(range(6)):
        sign = sp.combinatorics.Permutation(list(p)).signature()
        total += sign * sp.Mul(*[X[i] for i in p])
    return total


def _free(*exprs):
    out = set()
    for e in exprs:
        for s in sp.sympify(e).free_symbols:
            out.add(getattr(s, "transpose_of", None) or s)
    return out


def sample_free(symbols, rng, dims):
    """Random well-conditioned values: square matrices = random + 3I, symmetric where declared."""
    vals = {}
    for s in symbols:
        if s.is_commutative:
            vals[s] = float(rng.uniform(0.5, 2.0))
            continue
        r = dims.get(s.rows, s.rows) if not isinstance(s.rows, int) else s.rows
        c = dims.get(s.cols, s.cols) if not isinstance(s.cols, int) else s.cols
        M = rng.normal(size=(r, c))
        if r == c and c > 1:
            M = M + 3 * np.eye(r)
        if s.symmetric:
            M = M + M.T
        vals[s] = M
    return vals


# (id, lhs, rhs, given, expected verdict, constructor of hypothesis-satisfying values or None)
def _x_is_y_is_z(rng, dims, vals):
    vals[x] = vals[y].copy()
    vals[z] = vals[y].copy()


def _cycle(rng, dims, vals):
    vals[x] = vals[y].copy()


def _solve_x(rng, dims, vals):
    vals[x] = np.linalg.solve(vals[A], vals[z])


def _commuting(rng, dims, vals):
    vals[B] = 0.5 * vals[A] @ vals[A] + 0.3 * vals[A] + np.eye(len(vals[A]))  # a polynomial in A


def _idempotent(rng, dims, vals):
    n = len(vals[A])
    P = rng.normal(size=(n, n))
    k = n // 2
    vals[A] = P @ np.diag([1.0] * k + [0.0] * (n - k)) @ np.linalg.inv(P)


def _nilpotent(rng, dims, vals):
    n = len(vals[A])
    P = rng.normal(size=(n, n))
    N = np.zeros((n, n))
    N[0, n - 1] = 1.0
    vals[A] = P @ N @ np.linalg.inv(P)


def _involution(rng, dims, vals):
    n = len(vals[A])
    P = np.eye(n) + 0.3 * rng.normal(size=(n, n))  # well conditioned: A⁻¹ − A is decided to 1e-8, not lost
    vals[A] = P @ np.diag([1.0, -1.0] * n)[:n, :n] @ np.linalg.inv(P)


def _right_inverse(rng, dims, vals):
    vals[B] = np.linalg.inv(vals[A])


def _chain(rng, dims, vals):
    vals[y] = vals[B] @ vals[z]
    vals[x] = vals[A] @ vals[y]


def _sym_x(rng, dims, vals):
    vals[x] = vals[S] @ vals[y]


def _a_is_one(rng, dims, vals):
    vals[a] = 1.0


def _x_is_y(rng, dims, vals):
    vals[x] = vals[y].copy()


def _paper_like(rng, dims, vals):
    vals[y] = vals[Db] @ vals[z] - vals[Db] @ vals[w] + vals[x]


WOODBURY = inv(A) - inv(A) * U * inv(inv(Cm) + V * inv(A) * U) * V * inv(A)
SHERMAN = inv(A) - inv(A) * x * inv(1 + T(y) * inv(A) * x) * T(y) * inv(A)

CASES = [
    # --- true, no hypotheses ---------------------------------------------------------------------
    ("push-through", inv(I + A * B) * A, A * inv(I + B * A), [], True, None),
    ("push-through rectangular", inv(I + U * V) * U, U * inv(I + V * U), [], True, None),
    ("Woodbury rank-m", inv(A + U * Cm * V), WOODBURY, [], True, None),
    ("Woodbury square", inv(A + B * C * D), inv(A) - inv(A) * B * inv(inv(C) + D * inv(A) * B) * D * inv(A), [],
     True, None),
    ("Sherman-Morrison", inv(A + x * T(y)), SHERMAN, [], True, None),
    ("inv(I - inv(D)Db)", inv(I - inv(D) * Db), inv(D - Db) * D, [], True, None),
    ("inv(inv(A)+inv(B))", inv(inv(A) + inv(B)), A * inv(A + B) * B, [], True, None),
    ("parallel sum symmetric", A * inv(A + B) * B, B * inv(A + B) * A, [], True, None),
    ("(AB)^2", (A * B) ** 2, A * B * A * B, [], True, None),
    ("inv(AB)", inv(A * B), inv(B) * inv(A), [], True, None),
    ("inv(I-A) series", inv(I - A), I + A * inv(I - A), [], True, None),
    ("inv(I-A) commutes with A", inv(I - A) * A, A * inv(I - A), [], True, None),
    ("inv(A) - inv(B)", inv(A) - inv(B), inv(A) * (B - A) * inv(B), [], True, None),
    ("inv(A+B) expansion", inv(A + B), inv(A) - inv(A) * B * inv(A + B), [], True, None),
    ("inv(I+A)", inv(I + A), I - A * inv(I + A), [], True, None),
    ("A inv(BA)", A * inv(B * A), inv(B), [], True, None),
    ("inv(inv(A))", inv(inv(A)), A, [], True, None),
    ("(A+B)^2", (A + B) ** 2, A**2 + A * B + B * A + B**2, [], True, None),
    ("(A-B)(A+B)", (A - B) * (A + B), A**2 - B**2 + A * B - B * A, [], True, None),
    ("transpose of product", T(A * B), T(B) * T(A), [], True, None),
    ("transpose of inverse", T(inv(A)), inv(T(A)), [], True, None),
    ("symmetric", T(S), S, [], True, None),
    ("transpose of Sy", T(S * y), T(y) * S, [], True, None),
    ("inv(I - AB) via BA", inv(I - A * B), I + A * inv(I - B * A) * B, [], True, None),
    ("scalar inverse", (a * A) * inv(a * A), I, [], True, None),
    ("scalar factors", a * A * (b * x), a * b * A * x, [], True, None),
    ("paper (33)-style", inv(D) * (D - Db) * x, x - inv(D) * Db * x, [], True, None),
    ("inv(A)Ax", inv(A) * A * x, x, [], True, None),
    ("trig coefficient", (sp.sin(a) ** 2 + sp.cos(a) ** 2) * A, A, [], True, None),
    ("inv(aI + A) scaled", inv(a * I + A) * (a * I + A) * x, x, [], True, None),
    ("nested inverse", inv(I + inv(I + A)), (I + A) * inv(2 * I + A), [], True, None),
    # --- true, with hypotheses -------------------------------------------------------------------
    ("two rules for one atom", y, z, [sp.Eq(x, y), sp.Eq(x, z)], True, _x_is_y_is_z),
    ("consistent cycle", x, y, [sp.Eq(x, y), sp.Eq(y, x)], True, _cycle),
    ("solve A x = z", x, inv(A) * z, [sp.Eq(A * x, z)], True, _solve_x),
    ("commuting square", (A + B) ** 2, A**2 + 2 * A * B + B**2, [sp.Eq(A * B, B * A)], True, _commuting),
    ("commutes with inverse", A * inv(B), inv(B) * A, [sp.Eq(A * B, B * A)], True, _commuting),
    ("commutes with inv(I+A)", inv(I + A) * B, B * inv(I + A), [sp.Eq(A * B, B * A)], True, _commuting),
    ("idempotent complement", (I - A) ** 2, I - A, [sp.Eq(A**2, A)], True, _idempotent),
    ("nilpotent inverse", inv(I - A), I + A, [sp.Eq(A**2, 0)], True, _nilpotent),
    ("involution inverse", inv(A), A, [sp.Eq(A**2, I)], True, _involution),
    ("right inverse is inverse", B, inv(A), [sp.Eq(A * B, I)], True, _right_inverse),
    ("chain of rules", x, A * B * z, [Rule(x, A * y), Rule(y, B * z)], True, _chain),
    ("transpose of a hypothesis", T(x), T(y) * S, [sp.Eq(x, S * y)], True, _sym_x),
    ("scalar hypothesis", a * A, A, [sp.Eq(a, 1)], True, _a_is_one),
    ("paper-like law", y - x, Db * (z - w), [Rule(y, Db * z - Db * w + x)], True, _paper_like),
    ("Eq with no symbol side", A * x, A * y, [sp.Eq(x - y, 0)], True, _x_is_y),
    # --- inconsistent hypotheses: vacuous, never False -------------------------------------------
    ("inconsistent A=I, A=2I", x, y, [sp.Eq(A, I), sp.Eq(A, 2 * I)], "vacuous", None),
    ("inconsistent x=y, x=y+I*0+2y-y", x, 2 * y, [sp.Eq(A * x, y), sp.Eq(A * x, y + z), sp.Eq(z, A * y),
                                                 sp.Eq(A, I), sp.Eq(A, 3 * I)], "vacuous", None),
    # --- false ---------------------------------------------------------------------------------------
    ("AB = BA", A * B, B * A, [], False, None),
    ("ABx = BAx", A * B * x, B * A * x, [], False, None),
    ("push-through wrong side", inv(I + A * B) * A, B * inv(I + B * A), [], False, None),
    ("inverse of sum is not sum", inv(A + B), inv(A) + inv(B), [], False, None),
    ("binomial without commuting", (A + B) ** 2, A**2 + 2 * A * B + B**2, [], False, None),
    ("transpose order", T(A * B), T(A) * T(B), [], False, None),
    ("not symmetric", T(A), A, [], False, None),
    ("transpose of inverse is not inverse", T(inv(A)), inv(A), [], False, None),
    ("standard polynomial s6 (needs 4x4)", s6(), 0, [], False, None),
    ("one rule is not enough", y, z, [sp.Eq(x, y)], False, _x_is_y),
    ("two rules, unrelated claim", y, w, [sp.Eq(x, y), sp.Eq(x, z)], False, _x_is_y_is_z),
    ("A x = z is not x = z", x, z, [sp.Eq(A * x, z)], False, _solve_x),
    ("difference of squares", (A - B) * (A + B), A**2 - B**2, [], False, None),
    ("order of inverse and Db", inv(D) * Db * x, Db * inv(D) * x, [], False, None),
    ("Sherman-Morrison wrong sign", inv(A + x * T(y)), inv(A) + inv(A) * x * inv(1 + T(y) * inv(A) * x) * T(y)
     * inv(A), [], False, None),
    ("inv(I-A) truncated", inv(I - A), I + A, [], False, None),
    ("Woodbury term dropped", inv(A + U * Cm * V), inv(A) - inv(A) * U * V * inv(A), [], False, None),
    ("transcendental coefficient", sp.sin(a) * A, A, [], False, None),
    ("wrong scalar", a * A, 2 * A, [sp.Eq(a, 1)], False, _a_is_one),
    ("chain in the wrong order", x, B * A * z, [Rule(x, A * y), Rule(y, B * z)], False, _chain),
    # --- true for real matrices, out of the free algebra's reach: undecided, never False -----------
    ("scalar x^T y commutes", T(x) * y, T(y) * x, [], None, None),
    # --- false, but no counterexample constructible from the hypotheses: undecided -----------------
    ("idempotent is not identity", A, I, [sp.Eq(A**2, A)], None, _idempotent),
]


def _truth(lhs, rhs, given, make, seed):
    """numpy: does lhs = rhs hold at random values where the hypotheses hold by construction?"""
    rng = np.random.default_rng(seed)
    syms = _free(lhs, rhs, *[(h.lhs - h.rhs) if isinstance(h, sp.Equality) else (h.atom - h.expr) for h in given])
    worst = 0.0
    for dims in ({"n": 3, "m": 2}, {"n": 4, "m": 4}, {"n": 4, "m": 1}):
        vals = sample_free(syms, rng, dims)
        if make is not None:
            make(rng, dims, vals)
        for h in given:
            hl, hr = (h.lhs, h.rhs) if isinstance(h, sp.Equality) else (h.atom, h.expr)
            assert size(ev(hl - hr, vals)) < 1e-8, f"test constructor does not satisfy {h}"
        worst = max(worst, size(ev(lhs - rhs, vals)))
    return worst < 1e-8


def _recheck_counterexample(lhs, rhs, given, verdict):
    vals = {k: (np.array(v.tolist(), dtype=float) if hasattr(v, "tolist") else float(v))
            for k, v in verdict.counterexample.items()}
    for h in given:
        hl, hr = (h.lhs, h.rhs) if isinstance(h, sp.Equality) else (h.atom, h.expr)
        assert size(ev(hl - hr, vals)) < 1e-9, f"counterexample violates hypothesis {h}"
    assert size(ev(lhs - rhs, vals)) > 1e-9, "counterexample does not violate the claim"


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_identity_against_numpy(case):
    name, lhs, rhs, given, expected, make = case
    verdict = prove(lhs, rhs, given)
    if expected == "vacuous":
        assert verdict.holds is True and "inconsistent" in verdict.reason
        return
    truth = _truth(lhs, rhs, given, make, seed=zlib.crc32(name.encode()))
    if verdict.holds is True:
        assert truth, f"{name}: proved but numpy says false"
    if verdict.holds is False:
        assert not truth, f"{name}: refuted but numpy says true"
        _recheck_counterexample(lhs, rhs, given, verdict)
    assert verdict.holds is expected, (name, verdict.reason)
    if expected is True:
        assert "inconsistent" not in verdict.reason
        rels = [(h.lhs - h.rhs) if isinstance(h, sp.Equality) else (h.atom - h.expr) for h in given]
        if not any(h.lhs.is_commutative and h.rhs.is_commutative for h in given if isinstance(h, sp.Equality)):
            assert cert_checker.check(lhs, rhs, rels, verdict.certificate)


def test_enough_identities_of_each_kind():
    kinds = [c[4] for c in CASES]
    assert len(CASES) >= 60
    assert kinds.count(True) >= 25 and kinds.count(False) >= 15


def test_push_through_and_woodbury_are_fast():
    for lhs, rhs in ((inv(I + A * B) * A, A * inv(I + B * A)), (inv(A + U * Cm * V), WOODBURY)):
        v = prove(lhs, rhs)
        assert v.holds is True and v.stats["seconds"] < 0.5


# --- the certificate checker is independent and can fail ----------------------------------------------

def test_certificate_checker_rejects_tampering():
    lhs, rhs = inv(I + A * B) * A, A * inv(I + B * A)
    cert = prove(lhs, rhs).certificate
    assert cert_checker.check(lhs, rhs, [], cert)
    c, left, i, right = cert.terms[0]
    assert not cert_checker.check(lhs, rhs, [], replace(cert, terms=((2 * c, left, i, right), *cert.terms[1:])))
    assert not cert_checker.check(lhs, rhs, [], replace(cert, terms=cert.terms[1:]))
    assert not cert_checker.check(lhs, B * inv(I + B * A), [], cert)  # another claim
    origin, g = cert.generators[0]
    forged = ((origin, g + A),) + cert.generators[1:]  # a generator that is not what it claims
    assert not cert_checker.check(lhs, rhs, [], replace(cert, generators=forged))


def test_certificate_for_hypotheses():
    given = [sp.Eq(x, y), sp.Eq(x, z)]
    v = prove(y, z, given)
    assert cert_checker.check(y, z, [x - y, x - z], v.certificate)
    assert not cert_checker.check(y, z, [x - y, x + z], v.certificate)  # a different hypothesis


# --- types ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("make", [
    lambda: prove(x * y, x * y),
    lambda: prove(x + A, A + x),
    lambda: Rule(x, A),
    lambda: inv(x + y),
    lambda: inv(x),
    lambda: prove(x, y, [sp.Eq(a, U)]),
    lambda: prove(A, x),
    lambda: prove(U * U, 0),
    lambda: inv(U),
    lambda: prove(1 + U, U),
], ids=["vector*vector", "vector+matrix", "Rule(vector, matrix)", "inv of vector sum", "inv of vector",
        "scalar = n×m matrix", "matrix = vector", "n×m times n×m", "inverse of n×m", "scalar + n×m"])
def test_ill_typed_input_is_a_shape_error(make):
    with pytest.raises(ShapeError):
        make()


def test_undeclared_noncommutative_symbol():
    W = sp.Symbol("W_undeclared", commutative=False)
    with pytest.raises(ValueError, match="not declared"):
        prove(W * x, A * x)


def test_no_global_registry():
    from tdcsym.derivations.base import C as C_vector

    (C_matrix,) = matrices("C")
    assert C_matrix != C_vector and C_vector.shape == ("n", 1) and C_matrix.shape == ("n", "n")
    assert prove(C_vector, C_vector).holds is True


def test_strings_are_refused(tmp_path):
    marker = tmp_path / "pwned"
    with pytest.raises(TypeError, match="strings are not parsed"):
        prove(f"__import__('os').system('touch {marker}')", "0")
    with pytest.raises(TypeError):
        inv("A")
    with pytest.raises(TypeError):
        prove(A, A, [sp.Eq(A, A), "x = y"])
    assert not marker.exists()


def test_transpose_algebra():
    assert T(T(A)) == A and T(S) == S and T(a * A) == a * T(A)
    assert T(A + B) == T(A) + T(B)
    assert T(x).shape == (1, "n") and isinstance(T(x), Letter)
    assert prove(T(inv(A * B)), inv(T(A)) * inv(T(B))).holds is True


def test_normal_cancels_inverses():
    assert normal(inv(A * B) * A * B) == 1
    assert normal(A * B * inv(B) * inv(A)) == 1
    assert normal(inv(I - A) * A - inv(I - A)) == -1
    assert inv(a * A) == inv(A) / a
    with pytest.raises(ZeroDivisionError):
        inv(0)


def test_rule_solve_left_coefficient():
    r = Rule.solve(sp.Eq(D * x + y, z), x)
    assert normal(r.expr - inv(D) * (z - y)) == 0
    with pytest.raises(ValueError, match="not a right factor"):
        Rule.solve(sp.Eq(A * x, z), A)
    with pytest.raises(ValueError, match="does not occur"):
        Rule.solve(sp.Eq(D * x, y), z)


def test_budget_exhausted_is_none_with_reason():
    # A² = A with B: completion of (I - A) relations with a tiny budget cannot finish
    v = prove(inv(I + A * B) * A, A * inv(I + B * A), budget=Budget(max_rules=1))
    assert v.holds is None and "rules" in v.reason


def test_singular_scalar_coefficient_is_a_condition():
    # solving (a − 1)·x = y divides by a − 1: the verdict says where it is valid
    v = prove(x, y / (a - 1), [sp.Eq((a - 1) * x, y)])
    assert v.holds is True and any("a - 1" in n for n in v.notes)


# --- the red team's three (issue: your own derivation, item 5) ---------------------------------------

def test_a_matrix_equal_to_a_multiple_of_the_identity():
    """Eq(Db, a*I) — the paper's D̄* = α*I — is accepted (a scalar next to a square matrix is a·I) and used."""
    v = prove(Db * x, a * x, [sp.Eq(Db, a * I)])
    assert v.holds is True
    assert prove(Db * x, 2 * a * x, [sp.Eq(Db, a * I)]).holds is False
    with pytest.raises(ShapeError, match="scalar"):
        prove(x, y, [sp.Eq(a, U)])  # a non-square matrix is never a scalar


def test_sympy_transpose_of_the_engines_letters():
    assert prove(sp.transpose(A * B), transpose(B) * transpose(A)).holds is True
    assert prove(sp.transpose(A) * C, transpose(A) * C).holds is True
    assert prove(sp.transpose(A * B), transpose(A) * transpose(B)).holds is False


def test_counterexample_satisfies_hypotheses_with_transposes():
    """Given Aᵀ = B, the false (AC)ᵀ = BCᵀ is refuted, and the model is re-checked with plain SymPy matrices."""
    v = prove(transpose(A * C), B * transpose(C), [sp.Eq(transpose(A), B)])
    assert v.holds is False
    vals = v.counterexample
    MA, MB, MC = (sp.Matrix(vals[s]) for s in (A, B, C))
    assert MA.T == MB  # the hypothesis holds exactly
    assert (MA * MC).T != MB * MC.T  # and the claim fails there
    assert prove(transpose(A * C), transpose(C) * B, [sp.Eq(sp.transpose(A), B)]).holds is True
