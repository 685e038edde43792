"""Noncommutative Gröbner completion (Buchberger/Mora) with cofactor tracking.

Expressions become polynomials in *letters* — the declared symbols, their transposes, and one letter
u for every inverse S⁻¹ (of an atom, a product or a sum) with the two relations S·u − 1 and u·S − 1
(as in NCGB / operator_gb). Hypotheses are two-sided relations lhs − rhs, not one-way rules.
Coefficients lie in the rational functions of the scalar symbols (SymPy's ``construct_domain``).

The monomial order is a weighted degree-lexicographic order on words (admissible: weights are
positive); atoms a hypothesis is meant to eliminate get weights above the words they are defined
by, so the completion rewrites them away first. Every basis element carries its cofactors
Σ c·a·gᵢ·b in the input relations gᵢ, so a goal that reduces to 0 comes with a certificate.

Completion in the free algebra need not terminate: it is bounded by ``Budget`` (degree of overlap
words, number of rules, pairs, time). Only a basis completed within the budget (no overlap skipped)
makes a nonzero normal form mean "not in the ideal".
"""

from __future__ import annotations

import heapq
import time
from dataclasses import dataclass, field

import sympy as sp
from sympy.polys.constructor import construct_domain

from .symbols import Letter, as_expr, shape, transpose

__all__ = ["Budget", "Certificate", "Outcome", "complete_and_reduce"]

Word = tuple[int, ...]


@dataclass(frozen=True)
class Budget:
    """Bounds of one completion: longest overlap word, basis size, S-pairs examined, seconds."""

    max_degree: int = 16
    """The longest overlap word considered."""
    max_rules: int = 400
    """The largest basis."""
    max_pairs: int = 20000
    """S-pairs examined at most."""
    max_seconds: float = 5.0
    """Wall-clock seconds at most."""


@dataclass(frozen=True)
class Certificate:
    """lhs − rhs = Σ coeff · left · generators[i] · right, in letters named ``stand_ins``.

    ``stand_ins`` maps each inverse letter's symbol to the inverse it stands for (``Pow(S, -1)``);
    ``generators`` are (origin, relation): origin ``("hypothesis", k)``, ``("transpose", k)``,
    ``("inverse", u, "right" | "left")`` for S·u − 1 and u·S − 1. Checked by ``certificate.check``."""

    stand_ins: tuple[tuple[sp.Symbol, sp.Expr], ...]
    """Each inverse letter's symbol and the inverse it stands for."""
    generators: tuple[tuple[tuple, sp.Expr], ...]
    """(origin, relation) of every generator used."""
    terms: tuple[tuple[sp.Expr, sp.Expr, int, sp.Expr], ...]
    """(coefficient, left word, generator index, right word) of each term."""


@dataclass
class Outcome:
    """``status``: "zero" (in the ideal), "inconsistent" (1 in the ideal), "not in ideal" (complete
    basis, nonzero normal form) or "budget" (stopped with the reason in ``reason``)."""

    status: str
    """``"zero"``, ``"inconsistent"``, ``"not in ideal"`` or ``"budget"``."""
    normal_form: sp.Expr
    """The goal's normal form."""
    certificate: Certificate | None = None
    """The cofactors when the goal is in the ideal."""
    conditions: tuple[sp.Expr, ...] = ()
    """Expressions assumed nonzero (inverses of scalars)."""
    reason: str = ""
    """Why the completion stopped, for ``'budget'``."""
    stats: dict = field(default_factory=dict)
    """Counts and seconds."""


class _Alphabet:
    """Letters: index ↔ SymPy object (a Letter, or ``Pow(S, -1)`` for an inverse letter)."""

    def __init__(self) -> None:
        self.objects: list[sp.Expr] = []
        self.index: dict[sp.Expr, int] = {}
        self.inverse_of: dict[int, dict] = {}  # letter -> terms of S (SymPy coefficients)
        self.stand_in: dict[int, sp.Symbol] = {}

    def letter(self, obj: sp.Expr) -> int:
        if obj not in self.index:
            self.index[obj] = len(self.objects)
            self.objects.append(obj)
        return self.index[obj]

    def inverse(self, base: sp.Expr) -> int:
        key = sp.Pow(base, -1, evaluate=False)
        if key in self.index:
            return self.index[key]
        terms = self.terms(base)
        u = self.letter(key)
        s = shape(base)
        self.stand_in[u] = Letter(f"inv[{len(self.stand_in)}]", s[0], s[1])
        self.inverse_of[u] = terms
        return u

    def terms(self, e: sp.Expr) -> dict[Word, sp.Expr]:
        """The expansion of ``e`` as {word: SymPy scalar coefficient}."""
        e = as_expr(e)
        if e.is_commutative:
            return {(): e} if e != 0 else {}
        if isinstance(e, Letter):
            return {(self.letter(e),): sp.S.One}
        if isinstance(e, sp.Add):
            out: dict[Word, sp.Expr] = {}
            for a in e.args:
                for w, c in self.terms(a).items():
                    out[w] = out.get(w, 0) + c
            return out
        if isinstance(e, sp.Mul):
            out = {(): sp.S.One}
            for a in e.args:
                out = _mul_terms(out, self.terms(a))
            return out
        if isinstance(e, sp.Pow) and e.exp.is_Integer and e.exp != 0:
            factor = self.terms(e.base) if e.exp > 0 else {(self.inverse(e.base),): sp.S.One}
            out = {(): sp.S.One}
            for _ in range(abs(int(e.exp))):
                out = _mul_terms(out, factor)
            return out
        shape(e)  # raises ShapeError naming the term
        raise ValueError(f"cannot expand {e!r}")  # pragma: no cover

    def sympy_word(self, w: Word) -> sp.Expr:
        return sp.Mul(*[self.stand_in.get(x, self.objects[x]) for x in w])


def _mul_terms(a: dict, b: dict) -> dict:
    out: dict[Word, sp.Expr] = {}
    for wa, ca in a.items():
        for wb, cb in b.items():
            w = wa + wb
            out[w] = out.get(w, 0) + ca * cb
    return out


def _coefficient(c: sp.Expr) -> sp.Expr:
    # scalar coefficients are commutative: simplify is safe on them (never on matrix expressions)
    if c.atoms(sp.Function) or any(not p.exp.is_Integer for p in c.atoms(sp.Pow)):
        return sp.simplify(c)
    return sp.together(c)


class _Engine:
    def __init__(self, alphabet: _Alphabet, K, weight: dict[int, int], budget: Budget):
        self.a, self.K, self.budget = alphabet, K, budget
        self.weight = weight
        self.basis: dict[int, tuple[dict, dict]] = {}  # id -> (poly, rep)
        self.lead: dict[Word, int] = {}
        self.next_id = 0
        self.conditions: set = set()
        self.pairs: list = []
        self.truncated = False
        self.reductions = 0
        self.pairs_done = 0

    def key(self, w: Word):
        return (sum(self.weight[x] for x in w), len(w), w)

    def lm(self, f: dict) -> Word:
        return max(f, key=self.key)

    def monic(self, f: dict, rep: dict) -> tuple[dict, dict]:
        lc = f[self.lm(f)]
        if lc == self.K.one:
            return f, rep
        expr = self.K.to_sympy(lc)
        if expr.free_symbols:
            self.conditions.add(expr)  # dividing by a scalar polynomial: valid where it is nonzero
        inv_lc = self.K.one / lc
        return {w: c * inv_lc for w, c in f.items()}, {k: c * inv_lc for k, c in rep.items()}

    def reduce(self, f: dict) -> tuple[dict, dict]:
        """Normal form of f and the representation of f − nf in the generators."""
        f = dict(f)
        sub: dict = {}
        K = self.K
        while True:
            hit = None
            for w in sorted(f, key=self.key, reverse=True):
                n = len(w)
                for i in range(n):
                    for j in range(i + 1, n + 1):
                        gid = self.lead.get(w[i:j])
                        if gid is not None:
                            hit = (w, i, j, gid)
                            break
                    if hit:
                        break
                if hit:
                    break
            if hit is None:
                return f, sub
            w, i, j, gid = hit
            g, grep = self.basis[gid]
            q = f[w]
            left, right = w[:i], w[j:]
            for gw, gc in g.items():
                nw = left + gw + right
                v = f.get(nw, K.zero) - q * gc
                if v:
                    f[nw] = v
                else:
                    f.pop(nw, None)
            for (lw, k, rw), rc in grep.items():
                nk = (left + lw, k, rw + right)
                v = sub.get(nk, K.zero) + q * rc
                if v:
                    sub[nk] = v
                else:
                    sub.pop(nk, None)
            self.reductions += 1

    def add(self, f: dict, rep: dict) -> str | None:
        """Reduce f, add it to the basis (interreducing); "inconsistent" if it reduces to a constant."""
        todo = [(f, rep)]
        while todo:
            f, rep = todo.pop()
            nf, sub = self.reduce(f)
            if not nf:
                continue
            rep = _sub_rep(rep, sub, self.K)
            nf, rep = self.monic(nf, rep)
            m = self.lm(nf)
            gid = self.next_id
            self.next_id += 1
            # elements whose leading word contains m are no longer reduced: take them out, redo
            for oid in [o for o in self.basis if _contains(self.lm(self.basis[o][0]), m)]:
                old = self.basis.pop(oid)
                del self.lead[self.lm(old[0])]
                todo.append(old)
            self.basis[gid] = (nf, rep)
            self.lead[m] = gid
            if m == ():
                return "inconsistent"
            for oid in self.basis:
                self._pairs(gid, oid)
                if oid != gid:
                    self._pairs(oid, gid)
            if len(self.basis) > self.budget.max_rules:
                return "budget"
        return None

    def _pairs(self, i: int, j: int) -> None:
        a, b = self.lm(self.basis[i][0]), self.lm(self.basis[j][0])
        for k in range(1, min(len(a), len(b))):
            if a[-k:] == b[:k]:
                w = a + b[k:]
                if len(w) > self.budget.max_degree:
                    self.truncated = True
                    continue
                heapq.heappush(self.pairs, (self.key(w), i, j, k))

    def spoly(self, i: int, j: int, k: int) -> tuple[dict, dict] | None:
        if i not in self.basis or j not in self.basis:
            return None  # interreduced away: its replacement has its own pairs
        (f, frep), (g, grep) = self.basis[i], self.basis[j]
        a, b = self.lm(f), self.lm(g)
        if not (len(a) > k and len(b) > k and a[-k:] == b[:k]):
            return None  # pragma: no cover - leading words do not change while an id lives
        right, left = b[k:], a[:-k]
        out = {}
        rep: dict = {}
        K = self.K
        for w, c in f.items():
            out[w + right] = out.get(w + right, K.zero) + c
        for w, c in g.items():
            out[left + w] = out.get(left + w, K.zero) - c
        for (lw, n, rw), c in frep.items():
            rep[(lw, n, rw + right)] = rep.get((lw, n, rw + right), K.zero) + c
        for (lw, n, rw), c in grep.items():
            rep[(left + lw, n, rw)] = rep.get((left + lw, n, rw), K.zero) - c
        return {w: c for w, c in out.items() if c}, {x: c for x, c in rep.items() if c}


def _contains(w: Word, m: Word) -> bool:
    n = len(m)
    return any(w[i:i + n] == m for i in range(len(w) - n + 1))


def _sub_rep(rep: dict, sub: dict, K) -> dict:
    out = dict(rep)
    for x, c in sub.items():
        v = out.get(x, K.zero) - c
        if v:
            out[x] = v
        else:
            out.pop(x, None)
    return out


def complete_and_reduce(goal: sp.Expr, relations: list[sp.Expr], eliminate: list[set] | None = None,
                        budget: Budget | None = None) -> Outcome:
    """Decide whether ``goal`` lies in the two-sided ideal of ``relations`` and the inverses' relations.

    Args:
        goal: the expression to reduce.
        relations: hypotheses, each an expression = 0.
        eliminate: ``eliminate[k]`` the atoms relation k is meant to define (an ordering hint only: the answer does
            not depend on it, the effort does).
        budget: the completion's bounds (default ``Budget()``).

    Returns:
        The ``Outcome`` (status, normal form, certificate).
    """
    t0 = time.perf_counter()
    budget = budget or Budget()
    alphabet = _Alphabet()
    goal_terms = alphabet.terms(goal)
    gens: list[tuple[tuple, dict]] = [(("hypothesis", k), alphabet.terms(r)) for k, r in enumerate(relations)]
    if any(isinstance(x, Letter) and x.transpose_of is not None for x in alphabet.objects):
        # transposition is an anti-automorphism: the transpose of a hypothesis holds too
        gens += [(("transpose", k), alphabet.terms(transpose(r))) for k, r in enumerate(relations)]
    done_inverses: set[int] = set()
    while len(done_inverses) < len(alphabet.inverse_of):
        for u in [u for u in alphabet.inverse_of if u not in done_inverses]:
            s_terms = alphabet.inverse_of[u]
            one = {(): sp.S.One}
            right = _mul_terms(s_terms, {(u,): sp.S.One})
            left = _mul_terms({(u,): sp.S.One}, s_terms)
            for w, c in one.items():
                right[w] = right.get(w, 0) - c
                left[w] = left.get(w, 0) - c
            gens += [(("inverse", u, "right"), right), (("inverse", u, "left"), left)]
            done_inverses.add(u)
    coeffs = [_coefficient(c) for _, t in gens for c in t.values()] + [_coefficient(c) for c in goal_terms.values()]
    K, _ = construct_domain(coeffs or [sp.S.One], field=True)

    def convert(t: dict) -> dict:
        out = {}
        for w, c in t.items():
            v = K.from_sympy(_coefficient(c))
            if v:
                out[w] = v
        return out

    weight = _weights(alphabet, gens, eliminate or [])
    engine = _Engine(alphabet, K, weight, budget)
    # denominators of the input's coefficients: the statement itself is only meant where they are nonzero
    engine.conditions |= {d for c in coeffs if (d := sp.fraction(c)[1]).free_symbols}
    status = None
    for n, (_, t) in enumerate(gens):
        status = engine.add(convert(t), {((), n, ()): K.one}) or status
        if status:
            break
    goal_poly = convert(goal_terms)
    nf, sub = engine.reduce(goal_poly)
    reason = f"more than {budget.max_rules} rules" if status == "budget" else ""
    while status is None and nf:
        if time.perf_counter() - t0 > budget.max_seconds:
            status, reason = "budget", f"time budget of {budget.max_seconds} s exhausted"
            break
        if engine.pairs_done >= budget.max_pairs:
            status, reason = "budget", f"{budget.max_pairs} S-pairs examined"
            break
        if not engine.pairs:
            break
        _, i, j, k = heapq.heappop(engine.pairs)
        s = engine.spoly(i, j, k)
        if s is None:
            continue
        engine.pairs_done += 1
        status = engine.add(*s)
        if status == "budget":
            reason = f"more than {budget.max_rules} rules"
        nf, sub = engine.reduce(goal_poly)
    if status is None:
        if not nf:
            status = "zero"
        elif engine.truncated:
            status, reason = "budget", f"overlaps longer than {budget.max_degree} letters were skipped"
        else:
            status = "not in ideal"
    stats = {"rules": len(engine.basis), "reductions": engine.reductions, "pairs": engine.pairs_done,
             "seconds": time.perf_counter() - t0}
    normal_form = sp.Add(*[K.to_sympy(c) * alphabet.sympy_word(w) for w, c in nf.items()])
    normal_form = _restore(normal_form, alphabet)
    cert = None
    if status in ("zero", "inconsistent"):
        rep = sub if status == "zero" else engine.basis[engine.lead[()]][1]
        cert = Certificate(
            stand_ins=tuple((alphabet.stand_in[u], alphabet.objects[u]) for u in alphabet.inverse_of),
            generators=tuple((origin, sp.Add(*[c * alphabet.sympy_word(w) for w, c in t.items()]))
                             for origin, t in ((_origin(o, alphabet), t) for o, t in gens)),
            terms=tuple((K.to_sympy(c), alphabet.sympy_word(lw), n, alphabet.sympy_word(rw))
                        for (lw, n, rw), c in rep.items()))
    return Outcome(status, normal_form, cert, tuple(sorted(engine.conditions, key=str)), reason, stats)


def _origin(origin: tuple, alphabet: _Alphabet) -> tuple:
    if origin[0] == "inverse":
        return ("inverse", alphabet.stand_in[origin[1]], origin[2])
    return origin


def _restore(e: sp.Expr, alphabet: _Alphabet) -> sp.Expr:
    """Stand-in letters back to the inverses they name (for display and evaluation)."""
    back = {alphabet.stand_in[u]: alphabet.objects[u] for u in alphabet.inverse_of}
    for _ in range(len(back) + 1):
        new = e.xreplace(back)
        if new == e:
            return e
        e = new
    return e


def _weights(alphabet: _Alphabet, gens: list, eliminate: list[set]) -> dict[int, int]:
    """Weight 1 for every letter, raised for atoms a hypothesis eliminates above the other words of
    that hypothesis (iterated along chains of definitions; a cycle just stops rising)."""
    weight = dict.fromkeys(range(len(alphabet.objects)), 1)
    targets = []
    for k, atoms in enumerate(eliminate):
        ids = {alphabet.index[x] for x in atoms if x in alphabet.index}
        if ids and k < len(gens):
            targets.append((ids, gens[k][1]))
    for _ in range(len(targets)):
        changed = False
        for ids, terms in targets:
            others = [w for w in terms if not set(w) & ids]
            need = 1 + max((sum(weight[x] for x in w) for w in others), default=0)
            for x in ids:
                if weight[x] < need and need < 10_000:
                    weight[x], changed = need, True
        if not changed:
            break
    return weight
