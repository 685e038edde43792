"""Compiled numeric dynamics (``tdcsym.numeric``): a robot's terms as CasADi functions, compiled, cached.

``robot_functions(robot, task)`` builds the ``casadi.Function`` objects (named inputs and outputs) from the
robot's terms (``terms.derive_robot``: the exact derivation for the paper's arm) — the single core that
``numeric()``, the C export and the simulator share. ``numeric(robot)`` compiles them with the system C compiler
(``-O3``), with their CPython wrappers, into one shared object (generated and compiled once), cached on disk under
``cache_dir()/codegen`` keyed by the robot, the generator's code, the CasADi version and the compiler flags, and
returns a ``NumericRobot`` whose methods take and return numpy arrays: ``(n,)`` vectors and ``(n, n)`` matrices for
one state, ``(N, n)`` → ``(N, n)`` / ``(N, n, n)`` for batches (CasADi ``map``). Single calls go through
CPython wrappers (or a ``casadi.FunctionBuffer``: ~0.1 µs for the compiled code plus the copy in and out), not
the ~15 µs generic call path.

Without a C compiler the functions run in CasADi's virtual machine, with one warning.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

from . import cache
from .build import CFLAGS, CODE_HASH, CompileError, compile_shared, compiler
from .control import recursion_matrix
from .eigen3 import spectral_radius3, sym_eig3
from .errors import SingularConfigurationError
from .extension import _ext_source, _extension_build, _import_extension
from .model import SINGULAR_TOL
from .params import ArmParameters
from .robot import Robot, as_robot
from .terms import (
    BASE,
    OPERATIONAL,
    derive_robot,
    operational,
    plant_acceleration,
    spd_solve,
    task_size,
    turned_mobility,
)
from .terms import CARTESIAN as TERMS_CARTESIAN

COMPOSED = (*OPERATIONAL, *TERMS_CARTESIAN)  # what ``_composed`` makes of a long chain's called terms
_CALLED = ("D", "J", "Jdot", "dynamics")  # what ``_composed`` calls

# compiler, compile_shared, CFLAGS, CompileError (build) and the 3 × 3 closed forms (eigen3) are re-exported
__all__ = ["NumericArm", "NumericRobot", "robot_functions", "casadi_functions", "numeric", "spectral_radius3",
           "sym_eig3", "CFLAGS", "FUNCTION_NAMES", "GUARDED", "CompileError", "compile_shared", "compiler"]

FUNCTION_NAMES = ("fk", "J", "Jdot", "D", "C", "G", "dynamics", "potential", "friction", "D_star", "H_star",
                  "forward_dynamics", "stability", "det_J")


def casadi_functions(params: ArmParameters | None = None) -> dict[str, ca.Function]:
    """The arm's numeric functions as ``casadi.Function`` objects: ``robot_functions(Robot.from_params(params))``
    (default Table 1; its terms from the exact derivation)."""
    return robot_functions(Robot.from_params(params))


def _bound_of(mobility: ca.SX, alpha: ca.SX, kT: ca.SX) -> list[ca.SX]:
    """(‖A‖₂, ρ(A), λ_min(D*)) of (41) from the mobility J D⁻¹ Jᵀ = D*⁻¹ (m = 3), smooth where det J = 0: its
    eigenvalues μ give λ(D*) = 1/μ; A from its entry (``recursion_matrix``) with D*⁻¹M = k_T J D⁻¹ Jᵀ and D̄* = α*I
    is symmetric, so ‖A‖₂ = ρ(A)."""
    mu = sym_eig3((mobility + mobility.T) / 2)
    A = recursion_matrix(kT * mobility, alpha * ca.SX.eye(3), 3)
    eig = sym_eig3((A + A.T) / 2)
    rho = ca.fmax(ca.fabs(eig[0]), ca.fabs(eig[2]))
    return [rho, rho, 1 / mu[2]]


_STABILITY_NAMES = (["q", "alpha", "kT"], ["norm2", "spectral_radius", "lambda_min_D_star"])


def _stability(q: ca.SX, J: ca.SX, D: ca.SX) -> ca.Function:
    """(‖A‖₂, ρ(A), λ_min(D*)) of (41) at q for a scalar α* and k_T (m = 3): ``_bound_of`` J D⁻¹ Jᵀ (in the first
    joint's frame where that exposes a block: ``terms.turned_mobility``)."""
    alpha, kT = ca.SX.sym("alpha"), ca.SX.sym("kT")
    turned = turned_mobility(lambda q_at: ca.substitute(J, q, q_at), q, D)
    mobility = J @ spd_solve(D, J.T) if turned is None else turned[0]  # D is symmetric positive definite: LDLᵀ
    return ca.Function("stability", [q, alpha, kT], _bound_of(mobility, alpha, kT), *_STABILITY_NAMES)


COMPOSE_FROM = 3000
"""D's instructions from which the operational-space functions (Λ, μ + p, J̄, and D*, C*, G*, H* for a square J)
and ``stability`` call the object's own D, J, J̇, ``dynamics`` and a numeric LDLᵀ (``_composed``) instead of holding
them inlined, and the simulator's controller calls that LDLᵀ (``composes``): each inlined copy refactors a symbolic
D, and gcc's time grows faster than a function's size (a DH chain of 24 joints: Λ, μ + p and J̄ took 115 s of gcc
inlined, 36 s composed, callees included; each call 1.2–2.2× slower — ``benchmarks/operational.py``). The simulator
calls none of the composed functions."""


def composes(robot: Robot, task: str = "position") -> bool:
    """Whether ``robot``'s compiled code calls its terms and a numeric LDLᵀ (``COMPOSE_FROM``): its D has that many
    instructions or more (DH chains of 12 joints and more; the UR5 and the Panda do not).

    Args:
        robot: the robot.
        task: ``"position"`` or ``"pose"``.
    """
    t = derive_robot(robot, task)
    return ca.Function("D", [t.q], [t.sx["D"]]).n_instructions() >= COMPOSE_FROM


@lru_cache(maxsize=None)  # noqa: UP033 (`cache` is the cache module here)
def solve_kernel(kind: str, n: int, k: int) -> ca.Function:
    """A⁻¹B as a function of its own (A n × n, B n × k; called, never inlined, also from SX): ``spd`` by CasADi's
    LDLᵀ (its ``ldl`` linear solver: loops over the numbers, not an unrolled factorisation — a 24 × 24 solve with 3
    right sides is 0.3 s of gcc; ``spd_solve`` unrolls it into 11 004 instructions), ``qr`` by CasADi's symbolic QR.

    Args:
        kind: ``"spd"`` (A symmetric positive definite) or ``"qr"`` (any invertible A).
        n: A's size.
        k: B's columns.
    """
    if kind == "spd":
        A, B = ca.MX.sym("A", n, n), ca.MX.sym("B", n, k)
        x = ca.solve(A, B, "ldl")
    else:
        A, B = ca.SX.sym("A", n, n), ca.SX.sym("B", n, k)
        x = ca.solve(A, B)
    return ca.Function(f"solve_{kind}_{n}x{k}", [A, B], [x], {"never_inline": True})


def called_solver(kind: str):
    """``solve(A, B)`` through ``solve_kernel`` (a numeric B — operational's exact identity — as a constant).

    Args:
        kind: the kernel's ``kind``.
    """
    def solve(A, B):
        if not isinstance(B, (ca.MX, ca.SX)):
            B = ca.DM(np.asarray(B, dtype=float))
        return solve_kernel(kind, A.shape[0], B.shape[1])(A, B)
    return solve


def _composed(out: dict[str, ca.Function], n: int, m: int) -> dict[str, ca.Function]:
    """``out``'s operational-space functions and ``stability`` as calls of its D, J, J̇ and ``dynamics`` (MX):
    ``terms.operational`` (each equation once) on the called matrices, the solves by numeric kernels. The terms
    of q alone take D(q); those of q̇ too the D, C, G of one ``dynamics`` call (which share their kinematics)."""
    q, qd = ca.MX.sym("q", n), ca.MX.sym("qd", n)
    J, Jdot = out["J"](q), out["Jdot"](q, qd)
    solve, solve_spd = called_solver("qr"), called_solver("spd")
    D = out["D"](q)
    D_, C, G = out["dynamics"](q, qd)
    of_q = operational(D, C, G, J, Jdot, qd, solve, n == m, solve_spd)
    of_qd = operational(D_, C, G, J, Jdot, qd, solve, n == m, solve_spd)
    new = {}
    for name, expr in of_q.items():
        if ca.depends_on(expr, qd):  # C, G or J̇ in it: from the one dynamics call
            new[name] = ca.Function(name, [q, qd], [of_qd[name]], ["q", "qd"], [name])
        else:  # a term of q alone: from D(q)
            new[name] = ca.Function(name, [q], [expr], ["q"], [name])
    if m == 3:
        M, alpha, kT = ca.SX.sym("mobility", 3, 3), ca.SX.sym("alpha"), ca.SX.sym("kT")
        bound = ca.Function("bound_of_mobility", [M, alpha, kT], _bound_of(M, alpha, kT))
        a, k = ca.MX.sym("alpha"), ca.MX.sym("kT")
        new["stability"] = ca.Function("stability", [q, a, k], bound(J @ solve_spd(D, J.T), a, k),
                                       *_STABILITY_NAMES)
    return out | new


# --- the numpy-facing wrapper -------------------------------------------------------------------------

class _Fast:
    """One compiled function with preallocated buffers: about a microsecond per call from Python."""

    def __init__(self, f: ca.Function):
        self.f = f
        self.name = f.name()
        self.n_in, self.n_out = f.n_in(), f.n_out()
        self.in_shapes = [(f.size1_in(i), f.size2_in(i)) for i in range(self.n_in)]
        self.out_shapes = [(f.size1_out(i), f.size2_out(i)) for i in range(self.n_out)]
        self.args = [np.zeros(r * c_) for r, c_ in self.in_shapes]
        flat = [np.zeros(r * c_) for r, c_ in self.out_shapes]
        self.buffer, self.eval = f.buffer()
        for i, a in enumerate(self.args):
            self.buffer.set_arg(i, memoryview(a))
        for i, r in enumerate(flat):
            self.buffer.set_res(i, memoryview(r))
        # numpy views of the result buffers in the caller's layout (CasADi is column-major)
        self.views = [f_.reshape(c_, r).T if c_ > 1 else (f_ if r > 1 else f_[:1])
                      for f_, (r, c_) in zip(flat, self.out_shapes)]
        self.scalar_out = [r == c_ == 1 for r, c_ in self.out_shapes]
        self._maps: dict[int, ca.Function] = {}

    def __call__(self, *args):
        if len(args) != self.n_in:
            raise TypeError(f"{self.name} takes {self.n_in} arguments ({', '.join(self.f.name_in())}), "
                            f"got {len(args)}")
        # a (k, n) input is a batch for every k ≥ 1: (1, n) would otherwise broadcast into one state
        if any(c_ == 1 and np.ndim(a) == 2 for a, (_, c_) in zip(args, self.in_shapes)):
            return self._batch([np.asarray(a, dtype=float) for a in args])
        try:
            for buf, a in zip(self.args, args):
                buf[:] = a
        except ValueError:
            arrays = [np.asarray(a, dtype=float) for a in args]
            bad = next(i for i, (a, (r, c_)) in enumerate(zip(arrays, self.in_shapes)) if a.size != r * c_)
            raise ValueError(f"{self.name}: input {self.f.name_in(bad)} must have {self.in_shapes[bad]} entries, "
                             f"got shape {arrays[bad].shape}") from None
        self.eval()
        if self.n_out == 1:
            return float(self.views[0][0]) if self.scalar_out[0] else self.views[0].copy()
        return tuple(float(v[0]) if sc else v.copy() for v, sc in zip(self.views, self.scalar_out))

    def _batch(self, arrays: list[np.ndarray]):
        lengths = {a.shape[0] for a in arrays if a.ndim == 2}
        if len(lengths) != 1:
            raise ValueError(f"{self.name}: batched inputs must all have the same length, got {sorted(lengths)}")
        n = lengths.pop()
        if n not in self._maps:
            self._maps[n] = _Batch(self.f.map(n, "thread", 2), self.in_shapes, self.out_shapes, n)
        return self._maps[n](self, arrays)


class _Batch:
    """A mapped function over N states behind a FunctionBuffer: (N, 3) C-ordered numpy arrays are
    exactly CasADi's column-major (3, N) matrices, so inputs and outputs need no transposition."""

    def __init__(self, fmap: ca.Function, in_shapes, out_shapes, n: int):
        self.n, self.in_shapes, self.out_shapes = n, in_shapes, out_shapes
        self.args = [np.zeros(r * c_ * n) for r, c_ in in_shapes]
        self.res = [np.zeros(r * c_ * n) for r, c_ in out_shapes]
        self.buffer, self.eval = fmap.buffer()
        for i, a in enumerate(self.args):
            self.buffer.set_arg(i, memoryview(a))
        for i, r in enumerate(self.res):
            self.buffer.set_res(i, memoryview(r))

    def __call__(self, fast: _Fast, arrays: list[np.ndarray]):
        n = self.n
        for i, (a, (r, c_)) in enumerate(zip(arrays, self.in_shapes)):
            if a.ndim == 2:
                if a.shape[1] != r:
                    raise ValueError(f"{fast.name}: input {fast.f.name_in(i)} must be (N, {r}), got {a.shape}")
                self.args[i].reshape(n, r)[:] = a
            else:
                self.args[i].reshape(n, r * c_)[:] = np.reshape(a, -1)  # shared by all N
        self.eval()
        res = []
        for flat, (r, c_) in zip(self.res, self.out_shapes):
            if c_ > 1:
                res.append(flat.reshape(n, c_, r).transpose(0, 2, 1).copy())  # each block column-major
            else:
                res.append(flat.reshape(n, r).copy() if r > 1 else flat.copy())
        return res[0] if len(res) == 1 else tuple(res)


def _bind(obj, guarded: tuple[str, ...], guard: str, measure: str, singular_set: str) -> None:
    """Each of ``obj.functions`` as an attribute (the extension's wrapper where there is one, else _Fast);
    the ``guarded`` ones refuse states where |``guard``| < SINGULAR_TOL."""
    for k, name in enumerate(obj.functions):
        fast = _Fast(obj.functions[name])
        if obj.extension is not None:
            obj.extension.set_fallback(k, fast)  # anything but one state per argument: _Fast
            fast = getattr(obj.extension, name)
        object.__setattr__(obj, name, fast)
    for name in guarded:
        object.__setattr__(obj, name, _Guarded(getattr(obj, name), getattr(obj, guard), measure, singular_set))


class _Guarded:
    """A term with J⁻¹ or (J D⁻¹ Jᵀ)⁻¹ inside that refuses the singular set as ``SymbolicArm.evaluate`` does
    (|det J|, or the manipulability, < SINGULAR_TOL): a single call raises ``SingularConfigurationError``; a
    batch raises naming the singular rows, or with ``on_singular="nan"`` returns NaN in those rows."""

    def __init__(self, fast: _Fast, det: _Fast, measure: str, singular_set: str):
        self.fast, self.det, self.name = fast, det, getattr(fast, "name", None) or fast.__name__
        self.measure, self.singular_set = measure, singular_set

    def __call__(self, q, *args, on_singular: str = "raise"):
        if on_singular not in ("raise", "nan"):
            raise ValueError(f"on_singular must be 'raise' or 'nan', got {on_singular!r}")
        qa = np.asarray(q, dtype=float)
        det = np.atleast_1d(np.asarray(self.det(qa), dtype=float))
        bad = np.nonzero(~(np.abs(det) >= SINGULAR_TOL))[0]  # NaN counts as singular
        if bad.size and (qa.ndim == 1 or on_singular == "raise"):
            rows = None if qa.ndim == 1 else bad.tolist()
            raise SingularConfigurationError(qa if qa.ndim == 1 else qa[bad[0]], float(det[bad[0]]), rows,
                                             self.measure, self.singular_set)
        out = self.fast(qa, *args)
        if bad.size:  # every entry of a singular row, of every output
            outs = tuple(np.array(o, dtype=float) for o in (out if isinstance(out, tuple) else (out,)))
            for o in outs:
                o[bad] = np.nan
            out = outs if isinstance(out, tuple) else outs[0]
        return out


def numeric(params: ArmParameters | Robot | None = None, task: str = "position",
            functions: tuple[str, ...] | None = None) -> NumericRobot:
    """Compile (or load from the cache) the numeric dynamics; loaded once per process.

    Args:
        params: any ``Robot``, or the paper's arm's ``ArmParameters`` (default Table 1), taken as
            ``Robot.from_params`` (its terms from the exact derivation).
        task: ``"position"`` or ``"pose"`` (the arm has the position task only).
        functions: only these functions (a smaller object of their own, compiled in a fraction of the time: e.g.
            the kinematics a path check needs, without C_mat, Λ, J̄); None: all of them.

    Returns:
        A ``NumericRobot``: compiled functions, numpy in and out, with (N, n) batches and singularity guards.

    Raises:
        ValueError: an unknown task, ``"pose"`` for a robot with fewer than 6 joints, or a function it does not
            have.
    """
    m = task_size(task)
    robot = as_robot(params)
    if robot.n < m:
        raise ValueError(f"task={task!r} has {m} dimensions but {robot.name} has {robot.n} joints"
                         + ("; the paper's arm has the position task only" if robot.params is not None else ""))
    if functions is not None:
        names = _robot_names(robot, task)
        unknown = [f for f in functions if f not in names]
        if unknown:
            raise ValueError(f"numeric(functions=...): {robot.name} has no function {unknown[0]!r} for the {task} "
                             f"task (it has {', '.join(names)})")
        if any(f in GUARDED for f in functions):  # a guarded term refuses the singular set by its guard's value
            functions = (*functions, "det_J" if robot.params is not None else "manipulability")
        functions = tuple(f for f in names if f in functions)  # one order, one cache entry
    return _numeric_robot(robot, task, compiler(), functions)


def _load(build, name: str, key: str, cc: str, names) -> tuple[Path, dict[str, ca.Function], object | None]:
    """The compiled object, its functions ``names`` loaded from it, and its CPython wrappers (one fast wrapper
    per function, numpy in and out; None without Python's headers).

    One object holds both, generated and compiled once: the wrappers are C appended to the functions' source.
    If they do not build, the functions are compiled alone (with a warning: single calls then go through
    CasADi's buffers)."""
    ext = _extension_build(key)

    def compiled() -> tuple[Path, str | None]:
        if ext is not None:
            module, flags = ext
            try:
                # the wrappers in the order of ``names``: _bind sets wrapper k's fallback to function k
                return compile_shared(build, name, key, cc, flags=flags,
                                      extra_c=lambda f: _ext_source({k: f[k] for k in names}, module)), module
            except CompileError as err:
                warnings.warn(f"tdcsym: the fast single-call wrappers did not build ({str(err)[:200]}); "
                              "single calls go through CasADi's buffers", RuntimeWarning, stacklevel=4)
        return compile_shared(build, name, key, cc), None

    so, module = compiled()
    try:
        funcs = {k: ca.external(k, str(so)) for k in names}
    except RuntimeError:  # unloadable although its checksum matched: rebuild, never trust it
        so.unlink(missing_ok=True)
        so, module = compiled()
        funcs = {k: ca.external(k, str(so)) for k in names}
    return so, funcs, None if module is None else _import_extension(module, so)


# --- any robot ----------------------------------------------------------------------------------------------

GUARDED = ("Lambda", "task_bias", "J_bar", "D_star", "H_star")  # need (J D⁻¹ Jᵀ)⁻¹ or J⁻¹


def robot_functions(robot: Robot, task: str = "position", only: tuple[str, ...] | None = None
                    ) -> dict[str, ca.Function]:
    """The numeric functions of ``robot`` for ``task`` as ``casadi.Function`` objects (see ``NumericRobot``).

    Args:
        robot: the robot.
        task: ``"position"`` or ``"pose"``.
        only: build these (and what they call) and no others; None: all (``derive_robot`` then derives a term
            group only if one of its terms is asked for).
    """
    def wanted(name: str) -> bool:
        return only is None or name in only or name in _CALLED

    t = derive_robot(robot, task)
    q, qd, tau = t.q, t.qd, ca.SX.sym("tau", robot.n)
    sx = t.sx
    F = ca.Function
    out = {}
    if wanted("dynamics"):
        out["dynamics"] = F("dynamics", [q, qd], [sx["D"], sx["C"], sx["G"]], ["q", "qd"], ["D", "C", "G"])
    if wanted("friction"):
        out["friction"] = F("friction", [qd], [sx["friction"]], ["qd"], ["friction"])
    if wanted("forward_dynamics"):
        out["forward_dynamics"] = F("forward_dynamics", [q, qd, tau], [plant_acceleration(robot, sx, q, qd, tau)],
                                    ["q", "qd", "tau"], ["qdd"])
    m = sx["J"].shape[0]
    if wanted("manipulability"):
        # √det(J Jᵀ) = |Π R_ii| for Jᵀ = Q R: QR of Jᵀ itself, not of J Jᵀ (which would square its condition)
        _, Rq = ca.qr(sx["J"].T)
        out["manipulability"] = F("manipulability", [q], [ca.fabs(ca.mtimes([Rq[i, i] for i in range(m)]))], ["q"],
                                  ["w"])
    compose = composes(robot, task)
    if robot.n == m and wanted("det_J"):
        out["det_J"] = F("det_J", [q], [ca.det(sx["J"])], ["q"], ["det_J"])
    if m == 3 and not compose and wanted("stability"):
        out["stability"] = _stability(q, sx["J"], sx["D"])
    for name in sx:
        if name in out or (compose and name in COMPOSED) or not wanted(name):  # composed below, or not asked for
            continue
        expr = sx[name]
        if ca.depends_on(expr, qd):
            out[name] = F(name, [q, qd], [expr], ["q", "qd"], [name])
        else:
            out[name] = F(name, [q], [expr], ["q"], [name])
    return _composed(out, robot.n, m) if compose else out


@dataclass(frozen=True, eq=False)
class NumericRobot:
    """Compiled numeric functions of any robot, the paper's arm included (numpy in and out: (n,) vectors and
    (m, n) matrices for one state, (N, n) → (N, …) batches): ``fk, orientation, J, Jdot, D, C, C_mat, G,
    dynamics`` (D, C, G in one call, sharing their subexpressions), ``potential, friction, forward_dynamics,
    manipulability`` (√det(J Jᵀ)), the operational-space ``Lambda, task_bias, J_bar``; for a square J ``det_J``
    and ``D_star, C_star, G_star, H_star``; for the position task ``stability`` (‖A‖₂, ρ(A), λ_min(D*) of (41) at
    q for a scalar α*, k_T). Those with an inverse inside raise ``SingularConfigurationError`` where the
    manipulability (|det J| for the arm, with its singular set named) is below SINGULAR_TOL
    (``on_singular="nan"`` for NaN rows in a batch)."""

    robot: Robot
    """The robot."""
    task: str
    """``"position"`` or ``"pose"``."""
    functions: dict
    """The underlying ``casadi.Function`` objects by name."""
    library: Path | None
    """The shared object, or None."""
    extension: object | None = None
    """The CPython wrappers of single calls."""

    @property
    def params(self) -> ArmParameters | None:
        """The paper's arm's parameters (``Robot.from_params``), or None."""
        return self.robot.params

    def __post_init__(self) -> None:
        guarded = tuple(name for name in GUARDED if name in self.functions)
        if self.robot.params is not None:  # the arm's singular set, from its exact derivation (entry 2)
            _bind(self, guarded, "det_J", "det J", "sin q3 = 0 or l2 cos q2 + l3 cos(q2+q3) = 0")
        else:
            _bind(self, guarded, "manipulability", "manipulability sqrt(det(J J^T))",
                  f"J of {self.robot.name} loses rank")


NumericArm = NumericRobot  # the name numeric(ArmParameters) had when it returned a type of its own


@lru_cache(maxsize=32)
def _numeric_robot(robot: Robot, task: str, cc: str | None, only: tuple[str, ...] | None = None) -> NumericRobot:
    names = _robot_names(robot, task) if only is None else list(only)

    def build() -> dict[str, ca.Function]:
        funcs = robot_functions(robot, task, only)
        return {k: funcs[k] for k in names}

    if cc is None:
        warnings.warn("no C compiler found: tdcsym.numeric() runs in the CasADi virtual machine (slower)",
                      RuntimeWarning, stacklevel=3)
        return NumericRobot(robot, task, build(), None)
    key = cache.digest(robot.digest(), task, CODE_HASH, only)
    label = f"arm_{robot.params.mass_model}" if robot.params is not None else "robot_" + robot.name
    name = "tdcsym_" + "".join(ch if ch.isalnum() else "_" for ch in label)[:46] + ("" if only is None else "_part")
    so, funcs, ext = _load(build, name, key, cc, names)
    return NumericRobot(robot, task, funcs, so, ext)


def _robot_names(robot: Robot, task: str) -> list[str]:
    """The functions ``robot_functions`` builds (known without building them, so a warm load derives nothing)."""
    m = task_size(task)
    return ["dynamics", "forward_dynamics", "manipulability", "friction", *(["det_J"] if robot.n == m else []),
            *(["stability"] if m == 3 else []),
            *(k for k in (*BASE, *OPERATIONAL, *(TERMS_CARTESIAN if robot.n == m else ())) if k != "friction")]
