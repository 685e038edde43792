"""Write a derivation as data, and let ``python -m tdcsym.prove --derivation`` decide every step.

A derivation is a table of typed symbols (``Symbols``: matrices, vectors, scalars and *signals*, each
signal declared with its value at t − T), ordered sections of numbered entries (``Section.add``) and,
optionally, an instance model that gives exact values of its matrices (``InstanceModel``). Jung & Lee's
paper, in ``tdcsym.derivations``, is written with exactly this API; a user's file looks the same::

    from tdcsym.derivation import Derivation, Section, Symbols, Use

    S = Symbols()
    M, M_bar = S.matrices("M M_bar")
    q_dd, q_dd_prev = S.signal("q_dd")          # q̈(t) and q̈(t − L)
    tau, tau_prev = S.signal("tau")
    N, N_prev = S.signal("N")
    plant = Section("plant")
    plant.add("1", M * q_dd + N, tau, "definition")
    ...
    DERIVATION = Derivation("joint-space TDC", [plant, ...], S, source="Youcef-Toumi & Ito 1990")

Entries (``Equation``): ``kind`` is ``definition`` (introduces a name; something must cite it),
``identity`` (follows exactly from its citations ``uses``, design choices ``design`` and nothing else),
``approximation`` (follows under its named ``assumptions``; each assumption is checked to be needed) or
``condition`` (``‖lhs‖ < rhs`` on the transition matrix of a cited recursion). Numbers are local to a
derivation: a citation resolves only inside it, and nothing of another derivation (the paper's findings,
its arm, its lemmas) runs unless that derivation is the one checked.
"""

from __future__ import annotations

import importlib
import importlib.util
import random
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import sympy as sp

from .algebra import I, Rule, ShapeError, inv, matrices, scalars, shape, transpose, vectors
from .algebra.symbols import check_equal_shapes, is_square

__all__ = ["KINDS", "Assumption", "Derivation", "Equation", "I", "InstanceModel", "Section", "Symbols", "Use", "inv",
           "load", "transpose"]

KINDS = ("definition", "identity", "approximation", "condition")


class Symbols:
    """The typed symbols of one derivation, and which signal is which signal's value at t − T.

    ``delayed`` maps only the signals declared here with ``signal`` (never a symbol that merely shares a
    name); ``latex`` names are used in reports. ``sample`` overrides the random exact value a symbol
    takes in the numeric cross-checks (e.g. a diagonal positive gain)."""

    def __init__(self, latex: Mapping[str, str] | None = None) -> None:
        self.shift: dict[sp.Symbol, sp.Symbol] = {}
        self.declared: list[sp.Symbol] = []
        self.latex_names: dict[str, str] = dict(latex or {})
        self.samplers: dict[sp.Symbol, Callable[[random.Random], object]] = {}

    def _keep(self, symbols: Sequence[sp.Symbol]) -> tuple:
        for x in symbols:
            if x not in self.declared:
                self.declared.append(x)
        return tuple(symbols)

    def matrices(self, names: str, symmetric: bool = False, shape: tuple = ("n", "n")) -> tuple:
        """n×n matrices (``shape=(rows, cols)`` otherwise), e.g. ``D, D_bar = S.matrices("D D_bar")``."""
        return self._keep(matrices(names, symmetric, shape))

    def vectors(self, names: str, rows: str | int = "n") -> tuple:
        """Column vectors, e.g. ``e, e_d = S.vectors("e e_d")``."""
        return self._keep(vectors(names, rows))

    def scalars(self, names: str) -> tuple:
        """Real scalars, e.g. ``alpha, = S.scalars("alpha")``."""
        return self._keep(scalars(names))

    def signal(self, name: str, kind: str = "vector", delayed_name: str | None = None, symmetric: bool = False,
               latex: str | None = None) -> tuple[sp.Symbol, sp.Symbol]:
        """A signal and its value at t − T (named ``delayed_name``, default ``name + "_prev"``), as a pair.

        ``kind``: ``"vector"``, ``"matrix"`` or ``"scalar"``."""
        prev = delayed_name or f"{name}_prev"
        if kind == "vector":
            pair = vectors(f"{name} {prev}")
        elif kind == "matrix":
            pair = matrices(f"{name} {prev}", symmetric)
        elif kind == "scalar":
            pair = scalars(f"{name} {prev}")
        else:
            raise ValueError(f"signal {name!r}: kind {kind!r} is not 'vector', 'matrix' or 'scalar'")
        now, before = self._keep(pair)
        if now in self.shift or now in self.shift.values() or before in self.shift:
            raise ValueError(f"signal {name!r} is declared twice")
        self.shift[now] = before
        if latex:
            self.latex_names[name] = rf"{latex}(t)"
            self.latex_names[prev] = rf"{latex}(t-T)"
        return now, before

    def signals(self, names: str, kind: str = "vector") -> tuple:
        """Several signals: ``(x, x_prev, y, y_prev, …)`` for ``names = "x y …"``."""
        return tuple(s for name in names.split() for s in self.signal(name, kind))

    @property
    def swap_t(self) -> dict[sp.Symbol, sp.Symbol]:
        """t ↔ t − T, both ways (the mutation that swaps the two instants)."""
        return {**self.shift, **{v: k for k, v in self.shift.items()}}

    def delayed(self, expr: sp.Expr) -> sp.Expr:
        """``expr`` at t − T: every declared signal replaced by its delayed twin.

        Only one delay is modelled (there are no t − 2T symbols): delaying an expression that already
        holds a delayed signal is an error, not a silent identity on that signal."""
        expr = sp.sympify(expr)
        before = set(self.shift.values())
        already = sorted(str(x) for x in expr.free_symbols if x in before)
        if already:
            raise ValueError(f"delayed({expr}): {', '.join(already)} are already at t − T (t − 2T is not modelled)")
        return expr.xreplace(self.shift)

    def latex(self, expr: sp.Expr) -> str:
        """LaTeX with the declared names (``latex_names``) for the symbols."""
        expr = sp.sympify(expr)
        names = {x: self.latex_names[x.name] for x in expr.free_symbols if x.name in self.latex_names}
        return sp.latex(expr, symbol_names=names)


@dataclass(frozen=True)
class Use:
    """A citation: entry ``number`` (its statement or, if ``delayed``, its value at t − T), used as the
    rewrite rule that eliminates ``solve_for`` (default: its left-hand side, which must then be a symbol)."""

    number: str
    solve_for: sp.Symbol | None = None
    delayed: bool = False


@dataclass(frozen=True)
class Assumption:
    """A named hypothesis ``atom = expr`` (used as the rule atom → expr), e.g. D̂*(t−T) = D̂*(t)."""

    name: str
    atom: sp.Symbol
    expr: sp.Expr
    why: str = ""

    def rule(self) -> Rule:
        return Rule(self.atom, sp.sympify(self.expr), self.name)


@dataclass(frozen=True)
class Equation:
    """One numbered entry (or one line of one, e.g. ``"32a"``), as data.

    ``kind`` is one of KINDS. For identities and approximations, ``uses`` are the cited entries and
    ``assumptions`` the named hypotheses under which the statement follows; ``design`` are substitutions
    made by choice (e.g. D̂* := D̄*), not approximations. ``paper`` is the text as the source writes it;
    ``instance`` asks for the exact check with the derivation's instance model too."""

    number: str
    section: str
    lhs: sp.Expr
    rhs: sp.Expr
    kind: str
    uses: tuple[Use, ...] = ()
    assumptions: tuple[Assumption, ...] = ()
    design: tuple[Assumption, ...] = ()
    paper: str = ""
    note: str = ""
    instance: bool = True
    symbols: Symbols | None = field(default=None, compare=False, repr=False)  # for the LaTeX names

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"entry {self.number}: kind {self.kind!r} not in {KINDS}")
        if self.kind != "condition":  # an ill-typed entry is refused where it is written, naming it
            check_equal_shapes(self.lhs, self.rhs, f"entry ({self.number})")
        elif not (is_square(shape(self.lhs) or (1, 1)) and self.rhs.is_commutative):
            raise ShapeError(f"entry ({self.number}): a condition bounds a square matrix by a scalar, ‖{self.lhs}‖ < "
                             f"{self.rhs}")

    @property
    def statement(self) -> sp.Eq:
        return sp.Eq(self.lhs, self.rhs, evaluate=False)

    def latex(self) -> str:
        """The statement in LaTeX (``‖lhs‖ < rhs`` for a condition), with the symbols' declared names."""
        tex = (Symbols() if self.symbols is None else self.symbols).latex
        if self.kind == "condition":
            return rf"\left\|{tex(self.lhs)}\right\| < {tex(self.rhs)}"
        return f"{tex(self.lhs)} = {tex(self.rhs)}"


@dataclass
class Section:
    """An ordered list of entries under one heading (``symbols``: the table whose LaTeX names they use)."""

    name: str
    symbols: Symbols | None = None
    equations: list[Equation] = field(default_factory=list)

    def add(self, number: str, lhs, rhs, kind: str, **kwargs) -> Equation:
        """Append the entry ``lhs = rhs`` of ``kind`` (keywords as ``Equation``) and return it."""
        kwargs.setdefault("symbols", self.symbols)
        eq = Equation(number, self.name, sp.sympify(lhs), sp.sympify(rhs), kind, **kwargs)
        self.equations.append(eq)
        return eq


@dataclass(frozen=True)
class InstanceModel:
    """Exact values for the instance check: ``values(rng, free)`` gives one state (symbol → exact SymPy matrix
    or rational) of a concrete system of size ``n``, e.g. a robot's D*(q), H*(q, q̇) at a rational state
    through ``tdcsym.kinematics``. ``free`` holds a random exact value of every declared symbol (the model may
    read them, e.g. a gain); what the model returns replaces them. ``name`` labels the rows."""

    name: str
    n: int
    values: Callable[[random.Random, dict], dict]


@dataclass(frozen=True, eq=False)
class Derivation:
    """A whole derivation: ``sections`` of entries over the ``symbols`` table.

    ``instance``: an optional ``InstanceModel`` (none: generic checks only). ``checks``, ``lemmas`` and
    ``findings`` are extra rows a derivation may carry (the paper's arm checks, the lemmas behind (41), its
    findings); each is a zero-argument callable returning them, so that heavy models load only when run."""

    name: str
    sections: list[Section]
    symbols: Symbols
    source: str = ""
    instance: InstanceModel | None = None
    n: int | dict = 3  # the size of the random exact matrices of the cross-checks, or {dimension label: size}
    extras: Callable[[], dict] | None = None

    def __post_init__(self) -> None:
        seen: dict[str, str] = {}
        for s in self.sections:
            for eq in s.equations:
                if eq.number in seen:
                    raise ValueError(f"{self.name}: entry {eq.number!r} is numbered twice (sections {seen[eq.number]!r}"
                                     f" and {s.name!r})")
                seen[eq.number] = s.name
        for eq in self.equations.values():
            for use in eq.uses:
                if use.number not in seen:
                    raise ValueError(f"{self.name}: entry {eq.number!r} cites ({use.number}), which is not an entry "
                                     f"of this derivation")

    @property
    def equations(self) -> dict[str, Equation]:
        """Entries by number, in order."""
        return {e.number: e for s in self.sections for e in s.equations}

    def delayed(self, expr: sp.Expr) -> sp.Expr:
        return self.symbols.delayed(expr)

    def extra(self, name: str):
        """One of the extras (``checks``, ``lemmas``, ``findings`` and their evidence words), or empty."""
        return ({} if self.extras is None else self.extras()).get(name, {} if name != "findings" else ())


def load(spec: str) -> Derivation:
    """The derivation named by ``spec``: a path to a ``.py`` file or an importable module name, holding a
    module-level ``DERIVATION`` (or exactly one ``Derivation``). Raises ``ValueError`` naming ``spec``."""
    if spec.endswith(".py") or Path(spec).is_file():
        path = Path(spec)
        if not path.is_file():
            raise ValueError(f"{spec!r}: no such file")
        name = f"tdcsym_user_derivation_{abs(hash(str(path.resolve())))}"
        loader = importlib.util.spec_from_file_location(name, path)
        if loader is None or loader.loader is None:
            raise ValueError(f"{spec!r}: not a Python file")
        module = importlib.util.module_from_spec(loader)
        sys.modules[name] = module  # dataclasses defined in the file need their module
        write, sys.dont_write_bytecode = sys.dont_write_bytecode, True  # no __pycache__ beside the user's file
        try:
            loader.loader.exec_module(module)
        except Exception as exc:  # the user's file failed: say where, in one line
            raise ValueError(f"{spec!r} failed to load: {type(exc).__name__}: {exc}") from exc
        finally:
            sys.dont_write_bytecode = write
    else:
        try:
            module = importlib.import_module(spec)
        except ImportError as exc:
            raise ValueError(f"{spec!r}: neither a file nor an importable module ({exc})") from exc
    found = getattr(module, "DERIVATION", None)
    if found is None:
        candidates = [v for v in vars(module).values() if isinstance(v, Derivation)]
        if len(candidates) != 1:
            raise ValueError(f"{spec!r} defines {len(candidates)} Derivation objects and no DERIVATION: name one "
                             "DERIVATION")
        found = candidates[0]
    if callable(found) and not isinstance(found, Derivation):
        found = found()
    if not isinstance(found, Derivation):
        raise ValueError(f"{spec!r}: DERIVATION is a {type(found).__name__}, not a tdcsym.derivation.Derivation")
    return found
