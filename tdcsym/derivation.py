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

__all__ = ["KINDS", "Assumption", "Claim", "Derivation", "Equation", "Finding", "I", "InstanceModel", "Section", "Side",
           "StepOf", "Symbols", "Use", "inv", "load", "transpose"]

KINDS = ("definition", "identity", "approximation", "condition")


class Symbols:
    """The typed symbols of one derivation, and which signal is which signal's value at t − T.

    ``delayed`` maps only the signals declared here with ``signal`` (never a symbol that merely shares a
    name); ``latex`` names are used in reports, with the delay written as ``delay`` (``"T"``, or e.g. ``"L"``).
    ``samplers`` maps a symbol to ``sampler(rng)``, the random exact value it takes in the cross-checks in place of
    the default (e.g. ``S.samplers[K_P] = lambda rng: rng.randint(1, 9) * sympy.eye(3)``, a positive diagonal gain)."""

    def __init__(self, latex: Mapping[str, str] | None = None, delay: str = "T") -> None:
        """Args:
            latex: LaTeX names of symbols by name (e.g. ``{"D_bar": r"\\bar D^{*}"}``); ``signal(latex=…)`` adds more.
            delay: the delay's name in the LaTeX names of delayed signals (``x(t-T)``, or ``x(t-L)`` with ``"L"``).
        """
        self.shift: dict[sp.Symbol, sp.Symbol] = {}
        self.declared: list[sp.Symbol] = []
        self.latex_names: dict[str, str] = dict(latex or {})
        self.delay = delay
        self.samplers: dict[sp.Symbol, Callable[[random.Random], object]] = {}
        """symbol → ``sampler(rng)``: its random exact value in the cross-checks (default: ``random_value``)."""

    def _keep(self, symbols: Sequence[sp.Symbol]) -> tuple:
        for x in symbols:
            if x not in self.declared:
                self.declared.append(x)
        return tuple(symbols)

    def matrices(self, names: str, symmetric: bool = False, shape: tuple = ("n", "n")) -> tuple:
        """Matrices, e.g. ``D, D_bar = S.matrices("D D_bar")``.

        Args:
            names: space-separated names, one matrix each.
            symmetric: declare them symmetric (Xᵀ = X in the engine).
            shape: (rows, cols) as dimension labels or sizes; default n×n.

        Returns:
            The matrices, in the order of ``names``.
        """
        return self._keep(matrices(names, symmetric, shape))

    def vectors(self, names: str, rows: str | int = "n") -> tuple:
        """Column vectors, e.g. ``e, e_d = S.vectors("e e_d")``.

        Args:
            names: space-separated names.
            rows: their dimension label or size (default ``"n"``).

        Returns:
            The vectors, in the order of ``names``.
        """
        return self._keep(vectors(names, rows))

    def scalars(self, names: str) -> tuple:
        """Real scalars, e.g. ``alpha, = S.scalars("alpha")``.

        Args:
            names: space-separated names.

        Returns:
            The scalars, in the order of ``names``.
        """
        return self._keep(scalars(names))

    def signal(self, name: str, kind: str = "vector", delayed_name: str | None = None, symmetric: bool = False,
               latex: str | None = None) -> tuple[sp.Symbol, sp.Symbol]:
        """A signal and its value at t − T, as a pair ``(x, x_prev)``; ``delayed`` maps the one to the other.

        Args:
            name: the signal's name at t.
            kind: ``"vector"``, ``"matrix"`` or ``"scalar"``.
            delayed_name: the name at t − T (default ``name + "_prev"``).
            symmetric: for a matrix signal, symmetric.
            latex: its LaTeX name; reports show ``latex(t)`` and ``latex(t-T)``.

        Returns:
            ``(now, before)``.

        Raises:
            ValueError: an unknown ``kind``, or a signal declared twice.
        """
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
            self.latex_names[prev] = rf"{latex}(t-{self.delay})"
        return now, before

    def signals(self, names: str, kind: str = "vector") -> tuple:
        """Several signals at once: ``(x, x_prev, y, y_prev, …)``.

        Args:
            names: space-separated names (``"x y …"``).
            kind: the kind of all of them, as in ``signal``.
        """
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
        """``expr`` in LaTeX with the declared names (``latex_names``) for the symbols.

        Args:
            expr: a SymPy expression over the declared symbols.
        """
        expr = sp.sympify(expr)
        names = {x: self.latex_names[x.name] for x in expr.free_symbols if x.name in self.latex_names}
        return sp.latex(expr, symbol_names=names)


@dataclass(frozen=True)
class Use:
    """A citation: entry ``number`` (its statement or, if ``delayed``, its value at t − T), used as the
    rewrite rule that eliminates ``solve_for`` (default: its left-hand side, which must then be a symbol).

    In the free algebra the choice of ``solve_for`` changes nothing but the engine's elimination order (the cited
    equation is one relation either way). At the instance the citation computes ``solve_for`` from the others, and
    a condition reads the state's delayed definition solved for the letter a citation names here (the plant's
    q̈(t−T) in ζ(t−T) = q̈(t−T) − u(t−T))."""

    number: str
    """The cited entry's number (of the same derivation)."""
    solve_for: sp.Symbol | None = None
    """The symbol the citation eliminates (default: the entry's left-hand side)."""
    delayed: bool = False
    """Cite the entry's value at t − T (every declared signal replaced by its twin)."""


@dataclass(frozen=True)
class Assumption:
    """A named hypothesis ``atom = expr`` (used as the rule atom → expr), e.g. D̂*(t−T) = D̂*(t)."""

    name: str
    """The hypothesis' name, as reports show it (e.g. ``'D* slow'``)."""
    atom: sp.Symbol
    """The symbol it replaces."""
    expr: sp.Expr
    """What it replaces it with."""
    why: str = ""
    """One line on why the source may assume it."""

    def rule(self) -> Rule:
        """The assumption as the engine's rewrite rule ``atom → expr``, labelled with its name."""
        return Rule(self.atom, sp.sympify(self.expr), self.name)


@dataclass(frozen=True)
class Side:
    """A side of entry ``number`` as a term of a claim (so that a finding reads the entry, and a wrong entry makes it
    fail): its ``lhs`` or ``rhs``, with the substitutions ``subs`` made and ``plus`` added."""

    number: str
    """The entry's number."""
    side: str = "rhs"
    """``"lhs"`` or ``"rhs"``."""
    subs: tuple[tuple[sp.Expr, sp.Expr], ...] = ()
    """(old, new) pairs substituted in it (e.g. ``((k_T, 1),)``: k_T dropped)."""
    plus: sp.Expr = sp.S.Zero
    """A term added to it."""


@dataclass(frozen=True)
class StepOf:
    """The hypotheses the prover gives entry ``number``'s step (its citations, design choices and assumptions),
    without those that eliminate a symbol in ``drop`` or whose label contains one of ``drop_labels``."""

    number: str
    """The entry's number."""
    drop: tuple[sp.Symbol, ...] = ()
    """Leave out the hypotheses that eliminate these symbols."""
    drop_labels: tuple[str, ...] = ()
    """Leave out the hypotheses whose label contains one of these (e.g. an assumption's name)."""


@dataclass(frozen=True)
class Claim:
    r"""``lhs = rhs`` given ``given``, which the prover must prove (``holds=True``) or refute (``holds=False``).

    Sides are expressions or ``Side``\ s of entries; hypotheses are ``Use`` (an entry, as a citation is used),
    ``Assumption`` (a named ``atom = expr``; ``expr`` may be a ``Side``) and ``StepOf`` (an entry's whole step)."""

    lhs: object
    """The left side: an expression or a ``Side``."""
    rhs: object
    """The right side: an expression or a ``Side``."""
    given: tuple = ()
    """The hypotheses (``Use``, ``Assumption``, ``StepOf``)."""
    holds: bool = True
    """True: the claim must be proved; False: it must be refuted."""


@dataclass(frozen=True)
class Finding:
    """What the mechanical reading found in the source (a typo, a sign convention, a missing 1/N), as data: its text
    and the claims that decide it (``tdcsym.prove`` evaluates them; none: a reading only)."""

    id: str
    """A short name."""
    equation: str
    """The source's equation it is about."""
    text: str
    """The finding in one sentence."""
    claims: tuple[Claim, ...] = ()
    """What the prover must prove and refute for the finding to be confirmed (empty: a reading only)."""
    method: str = "reading"
    """How it is checked."""
    cites: tuple[str, ...] = ()
    """The entries its claims read (so that a wrong entry makes the finding fail)."""


@dataclass(frozen=True)
class Equation:
    """One numbered entry (or one line of one, e.g. ``"32a"``), as data.

    ``kind`` is one of KINDS. For identities and approximations, ``uses`` are the cited entries and
    ``assumptions`` the named hypotheses under which the statement follows; ``design`` are substitutions
    made by choice (e.g. D̂* := D̄*), not approximations. ``paper`` is the text as the source writes it;
    ``instance`` asks for the exact check with the derivation's instance model too."""

    number: str
    """The entry's number, unique in its derivation (``'27'``, ``'32a'``)."""
    section: str
    """The name of its section."""
    lhs: sp.Expr
    """The left-hand side (for a condition: the matrix A of ‖A‖ < rhs)."""
    rhs: sp.Expr
    """The right-hand side (for a condition: the bound, 1)."""
    kind: str
    """One of ``KINDS``: definition, identity, approximation, condition."""
    uses: tuple[Use, ...] = ()
    """The citations it follows from."""
    assumptions: tuple[Assumption, ...] = ()
    """Named hypotheses of an approximation."""
    design: tuple[Assumption, ...] = ()
    """Substitutions made by choice (e.g. D̂* := D̄*), not approximations."""
    paper: str = ""
    """The statement as the source prints it."""
    note: str = ""
    """What a reader should know (typos, conventions)."""
    instance: bool = True
    """Also check it exactly with the derivation's instance model."""
    symbols: Symbols | None = field(default=None, compare=False, repr=False)  # for the LaTeX names
    """The symbol table whose LaTeX names ``latex()`` uses."""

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
    """The heading."""
    symbols: Symbols | None = None
    """The symbol table of its entries (their LaTeX names)."""
    equations: list[Equation] = field(default_factory=list)
    """Its entries, in order (``add`` appends)."""

    def add(self, number: str, lhs: sp.Expr | float, rhs: sp.Expr | float, kind: str, **kwargs: object) -> Equation:
        """Append the entry ``lhs = rhs`` and return it.

        Args:
            number: its number (unique in the derivation).
            lhs: the left-hand side.
            rhs: the right-hand side.
            kind: one of ``KINDS``.
            **kwargs: the other fields of ``Equation`` (``uses``, ``assumptions``, ``design``, ``paper``, ``note``, …).

        Raises:
            tdcsym.algebra.ShapeError: the sides' shapes differ (the error names the entry).
        """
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
    """Labels the instance rows (e.g. ``'the 3-link arm'``)."""
    n: int
    """The size of the concrete system's matrices."""
    values: Callable[[random.Random, dict], dict]
    """``values(rng, free)`` → {symbol: exact value} of one state."""


@dataclass(frozen=True, eq=False)
class Derivation:
    r"""A whole derivation: ``sections`` of entries over the ``symbols`` table.

    ``instance``: an optional ``InstanceModel`` (none: generic checks only). ``checks``, ``lemmas`` and
    ``findings`` are extra rows a derivation may carry (the paper's arm claims, the lemmas behind (41), its
    ``Finding``\ s); ``extras`` is a zero-argument callable returning them, so that they load only when run. A
    check is a callable or the name of one of the prover's (``tdcsym.prove.arm``, ``tdcsym.prove.lemmas``)."""

    name: str
    """Its name, as reports show it."""
    sections: list[Section]
    """Its sections, in order."""
    symbols: Symbols
    """The symbol table the entries are written over."""
    source: str = ""
    """Where it comes from (a citation)."""
    instance: InstanceModel | None = None
    """Exact values of a concrete system for the instance rows, or None (generic checks only)."""
    n: int | dict = 3  # the size of the random exact matrices of the cross-checks, or {dimension label: size}
    """The size of the random exact matrices of the cross-checks, or {dimension label: size}."""
    extras: Callable[[], dict] | None = None
    """A zero-argument callable returning extra rows (``checks``, ``lemmas``, ``findings``)."""

    def __post_init__(self) -> None:
        sizes = set(self.n.values()) if isinstance(self.n, dict) else {self.n}
        if self.instance is not None and self.instance.n not in sizes:
            raise ValueError(f"{self.name}: the instance model {self.instance.name!r} has n = {self.instance.n} but "
                             f"the derivation's matrices are {self.n}: give Derivation(..., n={self.instance.n})")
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
        """``expr`` at t − T (``Symbols.delayed`` of this derivation's symbols)."""
        return self.symbols.delayed(expr)

    def extra(self, name: str):
        """One of the extras by ``name`` (``checks``, ``lemmas``, ``findings`` and their evidence words), or empty.

        Args:
            name: the extra's key.
        """
        return ({} if self.extras is None else self.extras()).get(name, {} if name != "findings" else ())


def load(spec: str) -> Derivation:
    """The derivation named by ``spec``, without writing ``__pycache__`` beside a user's file.

    Args:
        spec: a path to a ``.py`` file or an importable module name, holding a module-level ``DERIVATION`` (or exactly
            one ``Derivation``).

    Returns:
        The derivation.

    Raises:
        ValueError: the file or module does not load, or holds no single derivation (the message names ``spec``).
    """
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
