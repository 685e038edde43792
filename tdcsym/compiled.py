"""Compiled numeric dynamics (``tdcsym.numeric``): the model's terms as CasADi functions, compiled, cached.

``casadi_functions(params)`` builds the ``casadi.Function`` objects (named inputs and outputs) from
the symbolic model — the single core that ``numeric()`` and the simulator share. ``numeric(params)``
compiles them with the system C compiler (``-O3``), with their CPython wrappers, into one shared object
(generated and compiled once), cached on disk under ``cache_dir()/codegen`` keyed by a hash of the expressions,
the CasADi version and the compiler flags, and returns a ``NumericArm`` whose methods take and return numpy
arrays: ``(3,)`` vectors and ``(3, 3)`` matrices for one state, ``(N, 3)`` → ``(N, 3)`` / ``(N, 3, 3)`` for
batches (CasADi ``map``). Single calls go through a ``casadi.FunctionBuffer`` (~0.1 µs for the compiled code plus
the copy in and out), not the ~15 µs generic call path.

Without a C compiler the functions run in CasADi's virtual machine, with one warning.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

from . import cache
from .casadi_backend import casadi_terms
from .control import recursion_matrix
from .errors import SingularConfigurationError
from .model import SINGULAR_TOL, derivation_digest
from .params import ArmParameters
from .robot import Robot
from .terms import BASE, OPERATIONAL, acceleration, derive_robot, task_size
from .terms import CARTESIAN as TERMS_CARTESIAN

__all__ = ["NumericArm", "NumericRobot", "robot_functions", "casadi_functions", "numeric", "spectral_radius3",
           "sym_eig3", "CFLAGS", "FUNCTION_NAMES"]

# -fno-semantic-interposition lets helpers inline; -march=native (with the CPU in the cache key) with
# -ffp-contract=off, so that no FMA changes a result: the same numbers as plain -O3, ~1.4x faster
CFLAGS = ("-O3", "-fPIC", "-shared", "-fno-semantic-interposition", "-march=native", "-ffp-contract=off")
FUNCTION_NAMES = ("fk", "J", "Jdot", "D", "C", "G", "dynamics", "potential", "friction", "D_star", "H_star",
                  "forward_dynamics", "stability", "det_J")
CARTESIAN = ("D_star", "H_star")  # need J⁻¹: guarded against the singular set


def sym_eig3(M: ca.SX) -> list[ca.SX]:
    """The eigenvalues of a symmetric 3×3 SX matrix ``M`` in closed form (trigonometric method), ascending."""
    p1 = M[0, 1] ** 2 + M[0, 2] ** 2 + M[1, 2] ** 2
    qm = (M[0, 0] + M[1, 1] + M[2, 2]) / 3
    p2 = (M[0, 0] - qm) ** 2 + (M[1, 1] - qm) ** 2 + (M[2, 2] - qm) ** 2 + 2 * p1
    p = ca.sqrt(p2 / 6)
    safe_p = ca.if_else(p > 0, p, 1)  # p = 0: M = qm·I, all eigenvalues qm
    B = (M - qm * ca.SX.eye(3)) / safe_p
    r = ca.fmin(1, ca.fmax(-1, ca.det(B) / 2))
    phi = ca.acos(r) / 3
    big = ca.if_else(p > 0, qm + 2 * p * ca.cos(phi), qm)
    small = ca.if_else(p > 0, qm + 2 * p * ca.cos(phi + 2 * np.pi / 3), qm)
    return [small, 3 * qm - big - small, big]


def spectral_radius3(A: ca.SX) -> ca.SX:
    """max |eigenvalue| of a real 3×3 SX matrix, from its characteristic cubic in closed form.

    λ³ + aλ² + bλ + c with a = −tr A, b = Σ principal 2×2 minors, c = −det A; with λ = t − a/3,
    t³ + pt + q = 0. Three real roots (4p³ + 27q² ≤ 0): the trigonometric form. Otherwise one real
    root r (Cardano) and a complex pair of modulus √(−c/r), since the product of the roots is −c.
    """
    a = -(A[0, 0] + A[1, 1] + A[2, 2])
    b = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0] + A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]
         + A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1])
    c = -ca.det(A)
    p = b - a**2 / 3
    q = 2 * a**3 / 27 - a * b / 3 + c
    disc = 4 * p**3 + 27 * q**2
    # three real roots (p < 0 there)
    m = 2 * ca.sqrt(ca.fmax(-p / 3, 0))
    safe_p = ca.if_else(p < 0, p, -1)
    arg = ca.fmin(1, ca.fmax(-1, 3 * q / (2 * safe_p) * ca.sqrt(-3 / safe_p)))
    th = ca.acos(arg) / 3
    real3 = [ca.fabs(m * ca.cos(th - 2 * np.pi * k / 3) - a / 3) for k in range(3)]
    rho_real = ca.fmax(ca.fmax(real3[0], real3[1]), real3[2])
    # one real root and a complex pair
    root = ca.sqrt(ca.fmax(q**2 / 4 + p**3 / 27, 0))

    def cbrt(x):
        return ca.sign(x) * ca.fabs(x) ** (1.0 / 3)

    r = cbrt(-q / 2 + root) + cbrt(-q / 2 - root) - a / 3
    pair = ca.sqrt(ca.fabs(ca.if_else(r != 0, -c / r, 0)))
    rho_complex = ca.fmax(ca.fabs(r), pair)
    return ca.if_else(disc <= 0, rho_real, rho_complex)


def casadi_functions(params: ArmParameters | None = None) -> dict[str, ca.Function]:
    """The arm's numeric functions as ``casadi.Function`` objects with named inputs and outputs, for ``params``
    (default Table 1).
    """
    inp, t = casadi_terms(params)
    q_sx, qd_sx, tau_sx = inp["q"], inp["qd"], inp["tau"]
    alpha, kT = ca.SX.sym("alpha"), ca.SX.sym("kT")
    # D*⁻¹ = J D⁻¹ Jᵀ is smooth where det J = 0; its eigenvalues μ give λ(D*) = 1/μ
    mobility = t["J"] @ ca.solve(t["D"], t["J"].T)
    mu = sym_eig3((mobility + mobility.T) / 2)
    # A of (41)/(37K) from its entry, with D*⁻¹M = k_T J D⁻¹ Jᵀ and D̄* = α*I: symmetric, so ‖A‖₂ = ρ(A)
    A = recursion_matrix(kT * mobility, alpha * ca.SX.eye(3), 3)
    eig = sym_eig3((A + A.T) / 2)
    rho = ca.fmax(ca.fabs(eig[0]), ca.fabs(eig[2]))
    qdd = acceleration(t, qd_sx, tau_sx)
    F = ca.Function
    return {
        "fk": F("fk", [q_sx], [t["fk"]], ["q"], ["X"]),
        "J": F("J", [q_sx], [t["J"]], ["q"], ["J"]),
        "Jdot": F("Jdot", [q_sx, qd_sx], [t["Jdot"]], ["q", "qd"], ["Jdot"]),
        "D": F("D", [q_sx], [t["D"]], ["q"], ["D"]),
        "C": F("C", [q_sx, qd_sx], [t["C"]], ["q", "qd"], ["C"]),
        "G": F("G", [q_sx], [t["G"]], ["q"], ["G"]),
        "dynamics": F("dynamics", [q_sx, qd_sx], [t["D"], t["C"], t["G"]], ["q", "qd"], ["D", "C", "G"]),
        "potential": F("potential", [q_sx], [t["potential"]], ["q"], ["V"]),
        "friction": F("friction", [qd_sx], [t["friction"]], ["qd"], ["friction"]),
        "D_star": F("D_star", [q_sx], [t["D_star"]], ["q"], ["D_star"]),
        "H_star": F("H_star", [q_sx, qd_sx], [t["H_star"]], ["q", "qd"], ["H_star"]),
        "forward_dynamics": F("forward_dynamics", [q_sx, qd_sx, tau_sx], [qdd], ["q", "qd", "tau"], ["qdd"]),
        "det_J": F("det_J", [q_sx], [t["det_J"]], ["q"], ["det_J"]),
        "stability": F("stability", [q_sx, alpha, kT], [rho, rho, 1 / mu[2]], ["q", "alpha", "kT"],
                       ["norm2", "spectral_radius", "lambda_min_D_star"]),
    }


# --- compilation and its cache ----------------------------------------------------------------------

def compiler() -> str | None:
    """The C compiler: $CC if set, else cc/gcc/clang on PATH, else None."""
    for cand in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    return None


def _source(functions: dict[str, ca.Function], name: str) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for f in functions.values():
            cg.add(f)
        cg.generate(tmp + os.sep)
        return Path(tmp, f"{name}.c").read_text()


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


_CODE_HASH = cache.source_hash(Path(__file__), Path(__file__).with_name("casadi_backend.py"))


def expressions_key(params: ArmParameters) -> str:
    """A hash of the symbolic expressions of ``params``' arm that the compiled code is generated from (and of the
    generator).
    """
    return cache.digest(derivation_digest(params), _CODE_HASH)


@lru_cache(maxsize=1)
def _cpu() -> str:
    """What -march=native compiles for: the CPU model and its flags (part of every object's key)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        import platform

        return platform.machine() + platform.processor()
    first = text.split("\n\n")[0]
    keep = [line for line in first.splitlines() if line.split(":")[0].strip() in ("model name", "flags", "Features")]
    return hashlib.sha256("\n".join(keep).encode()).hexdigest()[:16]


class CompileError(RuntimeError):
    """The C compiler failed on generated code (its last error lines in the message)."""


def compile_shared(build, name: str, key: str, cc: str, extra_c: str | Callable[[dict], str] = "", flags: tuple = (),
                   transform=None, libs: tuple = ("-lm",), announce: bool = True) -> Path:
    """The shared object ``name-key.so`` from the cache, or generated and compiled into it.

    The build goes to a private temporary folder and is renamed into place (atomic); a manifest with its SHA-256
    marks it complete and uncorrupted.

    Args:
        build: a zero-argument callable returning a dict of ``casadi.Function`` to generate.
        name: the object's name.
        key: what identifies its source (with the compiler, flags and CPU added).
        cc: the C compiler.
        extra_c: C code appended to the generated source (code that calls the functions), or a function of the
            built functions that writes it (its code is part of the caller's ``key``).
        flags: extra compiler flags.
        transform: source → source before compiling (e.g. the SIMD lanes), or None.
        libs: libraries to link.
        announce: say a cold build in one line on stderr (it can take a while).
    """
    extra = f"{extra_c.__module__}.{extra_c.__qualname__}" if callable(extra_c) else extra_c
    key = cache.digest(key, ca.__version__, CFLAGS, flags, cc, extra, _cpu(), libs,
                       None if transform is None else f"{transform.__module__}.{transform.__qualname__}")
    folder = cache.cache_dir() / "codegen"
    folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    cache.check_private(folder)
    so, manifest = folder / f"{name}-{key}.so", folder / f"{name}-{key}.sha256"
    if _complete(so, manifest):
        return so
    with cache.build_lock(folder / f"{name}-{key}.lock", name):
        if _complete(so, manifest):  # another process built it while this one waited
            return so
        cache.clean_stale(folder)
        if announce:
            print(f"tdcsym: compiling {name} with {Path(cc).name} (once: cached in {folder} for next time)",
                  file=sys.stderr, flush=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            c_file = Path(tmp, f"{name}.c")
            functions = build()
            code = _source(functions, name)
            c_file.write_text((code if transform is None else transform(code))
                              + (extra_c(functions) if callable(extra_c) else extra_c))
            out = Path(tmp, f"{name}.so")
            proc = subprocess.run([cc, *CFLAGS, *flags, str(c_file), "-o", str(out), *libs], capture_output=True,
                                  text=True)
            if proc.returncode != 0:
                raise CompileError(f"C compiler {cc} failed on the generated code:\n{proc.stderr[-2000:]}")
            digest = _sha256(out)
            os.replace(out, so)  # atomic: a builder without the lock still renames a complete file
            cache.atomic_write_bytes(manifest, digest.encode())
    return so


def _complete(so: Path, manifest: Path) -> bool:
    """The object is in the cache, whole: its manifest holds its SHA-256."""
    if not (so.exists() and manifest.exists()):
        return False
    # a shared object runs code when loaded: only ever one that no one else could have written
    cache.check_private(so)
    cache.check_private(manifest)
    return manifest.read_text().strip() == _sha256(so)


# --- single calls through a CPython extension ------------------------------------------------------------

_EXT_HEAD = r"""
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

static PyObject* fallbacks[64];

/* n doubles from obj: a C-contiguous float64 array or a Python float; anything else is the fallback's */
static int read_in(PyObject* obj, double* dst, Py_ssize_t n) {
  if (PyArray_CheckExact(obj)) {
    PyArrayObject* a = (PyArrayObject*)obj;
    if (PyArray_TYPE(a) == NPY_DOUBLE && PyArray_SIZE(a) == n && PyArray_NDIM(a) <= 1 &&
        PyArray_IS_C_CONTIGUOUS(a)) { memcpy(dst, PyArray_DATA(a), sizeof(double) * (size_t)n); return 1; }
    return 0;
  }
  if (n == 1 && PyFloat_CheckExact(obj)) { dst[0] = PyFloat_AS_DOUBLE(obj); return 1; }
  return 0;
}

/* a (r, c) CasADi column-major result as the wrapper returns it: float, (r,) or row-major (r, c) */
static PyObject* make_out(const double* src, int r, int c) {
  if (r == 1 && c == 1) return PyFloat_FromDouble(src[0]);
  npy_intp dims[2] = {r, c};
  PyObject* out = PyArray_SimpleNew(c > 1 ? 2 : 1, dims, NPY_DOUBLE);
  if (!out) return NULL;
  double* d = (double*)PyArray_DATA((PyArrayObject*)out);
  for (int i = 0; i < r; ++i) for (int j = 0; j < c; ++j) d[i * c + j] = src[j * r + i];
  return out;
}

static PyObject* set_fallback(PyObject* self, PyObject* args) {
  int k; PyObject* f;
  if (!PyArg_ParseTuple(args, "iO", &k, &f) || k < 0 || k >= 64) return NULL;
  Py_XDECREF(fallbacks[k]); Py_INCREF(f); fallbacks[k] = f;
  Py_RETURN_NONE;
}
"""


def _ext_function(k: int, f: ca.Function) -> str:
    """The METH_FASTCALL wrapper of the generated function ``f`` (index k in the fallback table); its work
    sizes are read from the generated ``name_work`` once, at import."""
    name = f.name()
    ins = [(f.size1_in(i), f.size2_in(i)) for i in range(f.n_in())]
    outs = [(f.size1_out(i), f.size2_out(i)) for i in range(f.n_out())]
    lines = [f"static casadi_int iw_{name} = 1, w_{name} = 1;",
             f"static PyObject* py_{name}(PyObject* self, PyObject* const* args, Py_ssize_t nargs) {{"]
    for i, (rows, cols) in enumerate(ins):
        lines.append(f"  double in{i}[{rows * cols}];")
    for i, (rows, cols) in enumerate(outs):
        lines.append(f"  double out{i}[{rows * cols}];")
    lines.append(f"  casadi_int iw[iw_{name}]; double w[w_{name}];")
    reads = " && ".join(f"read_in(args[{i}], in{i}, {rows * cols})" for i, (rows, cols) in enumerate(ins))
    lines.append(f"  if (nargs != {len(ins)} || !({reads}))")
    lines.append(f"    return PyObject_Vectorcall(fallbacks[{k}], args, (size_t)nargs, NULL);")
    lines.append(f"  const double* arg[{len(ins)}] = {{{', '.join(f'in{i}' for i in range(len(ins)))}}};")
    lines.append(f"  double* res[{len(outs)}] = {{{', '.join(f'out{i}' for i in range(len(outs)))}}};")
    lines.append(f"  if ({name}(arg, res, iw, w, 0)) {{ PyErr_SetString(PyExc_RuntimeError, \"{name} failed\"); "
                 "return NULL; }")
    if len(outs) == 1:
        lines.append(f"  return make_out(out0, {outs[0][0]}, {outs[0][1]});")
    else:
        lines.append(f"  PyObject* t = PyTuple_New({len(outs)}); if (!t) return NULL;")
        for i, (rows, cols) in enumerate(outs):
            lines.append(f"  {{ PyObject* o = make_out(out{i}, {rows}, {cols}); "
                         f"if (!o) {{ Py_DECREF(t); return NULL; }} PyTuple_SET_ITEM(t, {i}, o); }}")
        lines.append("  return t;")
    lines.append("}")
    return "\n".join(lines)


def _ext_source(functions: dict[str, ca.Function], module: str) -> str:
    names = list(functions)
    body = [_EXT_HEAD] + [_ext_function(k, functions[n]) for k, n in enumerate(names)]
    sizes = "\n".join(f"  {{ casadi_int a, r, i, w; {n}_work(&a, &r, &i, &w); iw_{n} = i > 0 ? i : 1; "
                      f"w_{n} = w > 0 ? w : 1; }}" for n in names)
    table = ",\n".join(f'  {{"{n}", (PyCFunction)(void(*)(void))py_{n}, METH_FASTCALL, NULL}}' for n in names)
    body.append(f"""
static PyMethodDef methods[] = {{
{table},
  {{"set_fallback", set_fallback, METH_VARARGS, NULL}},
  {{NULL, NULL, 0, NULL}}
}};
static struct PyModuleDef moddef = {{PyModuleDef_HEAD_INIT, "{module}", NULL, -1, methods}};
PyMODINIT_FUNC PyInit_{module}(void) {{
  import_array();
{sizes}
  return PyModule_Create(&moddef);
}}
""")
    return "\n".join(body)


def _extension_build(key: str) -> tuple[str, tuple] | None:
    """(module name, compiler flags) of the CPython wrappers for the functions of ``key``, or None where Python's
    headers are missing (then _Fast serves alone)."""
    import sysconfig

    include = sysconfig.get_paths().get("include")
    if not include or not Path(include, "Python.h").exists():
        return None
    return "tdcsym_ext_" + cache.digest(key, sys.version, np.__version__)[:16], ("-I", include, "-I", np.get_include())


def _import_extension(module: str, so: Path):
    """The CPython module ``module`` that the shared object ``so`` holds beside the functions."""
    import importlib.machinery
    import importlib.util

    loader = importlib.machinery.ExtensionFileLoader(module, str(so))
    spec = importlib.util.spec_from_file_location(module, str(so), loader=loader)
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    return mod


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


@dataclass(frozen=True, eq=False)
class NumericArm:
    """Compiled numeric functions of the arm: ``fk, J, Jdot, D, C, G, dynamics`` (D, C, G in one
    call, sharing their subexpressions), ``potential, friction, D_star, H_star, forward_dynamics,
    stability`` (numpy in, numpy out; (N, 3) batches). ``functions`` holds the
    underlying ``casadi.Function`` objects (compiled, or the VM fallback); ``library`` the .so."""

    params: ArmParameters
    """The arm's parameters."""
    functions: dict
    """The underlying ``casadi.Function`` objects by name (compiled, or the VM fallback)."""
    library: Path | None
    """The shared object they were compiled into, or None."""
    extension: object | None = None
    """The CPython wrappers of single calls (batches go through the library)."""

    def __post_init__(self) -> None:
        _bind(self, CARTESIAN, "det_J", "det J", "sin q3 = 0 or l2 cos q2 + l3 cos(q2+q3) = 0")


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


def numeric(params: ArmParameters | Robot | None = None, task: str = "position") -> NumericArm | NumericRobot:
    """Compile (or load from the cache) the numeric dynamics; loaded once per process.

    Args:
        params: the paper's arm (``ArmParameters``, default Table 1: a ``NumericArm``) or any ``Robot`` (a
            ``NumericRobot``).
        task: a robot's task, ``"position"`` or ``"pose"`` (the arm has the position task only).

    Returns:
        Compiled functions, numpy in and out, with (N, n) batches and singularity guards.

    Raises:
        ValueError: an unknown task, or ``"pose"`` for ``ArmParameters``.
    """
    if isinstance(params, Robot):
        task_size(task)
        return _numeric_robot(params, task, compiler())
    if task != "position":
        raise ValueError(f"the paper's arm (ArmParameters) has the position task only; for task={task!r} pass "
                         "Robot.from_params(params)")
    return _numeric(params if params is not None else ArmParameters(), compiler())


@lru_cache(maxsize=16)
def _numeric(params: ArmParameters, cc: str | None) -> NumericArm:
    if cc is None:
        warnings.warn("no C compiler found: tdcsym.numeric() runs in the CasADi virtual machine (slower)",
                      RuntimeWarning, stacklevel=2)
        return NumericArm(params, casadi_functions(params), None)
    key = expressions_key(params)
    build = lambda: casadi_functions(params)  # noqa: E731
    so, funcs, ext = _load(build, "tdcsym_arm_" + params.mass_model, key, cc, FUNCTION_NAMES)
    return NumericArm(params, funcs, so, ext)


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


def robot_functions(robot: Robot, task: str = "position") -> dict[str, ca.Function]:
    """The numeric functions of ``robot`` for ``task`` as ``casadi.Function`` objects (see ``NumericRobot``)."""
    t = derive_robot(robot, task)
    q, qd, tau = t.q, t.qd, ca.SX.sym("tau", robot.n)
    sx = t.sx
    # √det(J Jᵀ) = |Π R_ii| for Jᵀ = Q R: QR of Jᵀ itself, not of J Jᵀ (which would square its condition)
    _, Rq = ca.qr(sx["J"].T)
    manip = ca.fabs(ca.mtimes([Rq[i, i] for i in range(sx["J"].shape[0])]))
    qdd = acceleration(sx, qd, tau)
    F = ca.Function
    out = {
        "dynamics": F("dynamics", [q, qd], [sx["D"], sx["C"], sx["G"]], ["q", "qd"], ["D", "C", "G"]),
        "forward_dynamics": F("forward_dynamics", [q, qd, tau], [qdd], ["q", "qd", "tau"], ["qdd"]),
        "manipulability": F("manipulability", [q], [manip], ["q"], ["w"]),
        "friction": F("friction", [qd], [sx["friction"]], ["qd"], ["friction"]),
    }
    for name, expr in sx.items():
        if name in out:
            continue
        if ca.depends_on(expr, qd):
            out[name] = F(name, [q, qd], [expr], ["q", "qd"], [name])
        else:
            out[name] = F(name, [q], [expr], ["q"], [name])
    return out


@dataclass(frozen=True, eq=False)
class NumericRobot:
    """Compiled numeric functions of any robot (numpy in and out, (N, n) batches, as ``NumericArm``):
    ``fk, orientation, J, Jdot, D, C, C_mat, G, dynamics, potential, friction, forward_dynamics,
    manipulability`` (√det(J Jᵀ)), the operational-space ``Lambda, task_bias, J_bar`` and, for a square J,
    ``D_star, C_star, G_star, H_star``. Those with an inverse inside raise ``SingularConfigurationError`` where
    the manipulability is below SINGULAR_TOL (``on_singular="nan"`` for NaN rows in a batch)."""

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

    def __post_init__(self) -> None:
        guarded = tuple(name for name in GUARDED if name in self.functions)
        _bind(self, guarded, "manipulability", "manipulability sqrt(det(J J^T))",
              f"J of {self.robot.name} loses rank")


@lru_cache(maxsize=16)
def _numeric_robot(robot: Robot, task: str, cc: str | None) -> NumericRobot:
    def build() -> dict[str, ca.Function]:
        return robot_functions(robot, task)

    if cc is None:
        warnings.warn("no C compiler found: tdcsym.numeric() runs in the CasADi virtual machine (slower)",
                      RuntimeWarning, stacklevel=3)
        return NumericRobot(robot, task, build(), None)
    key = cache.digest(robot.digest(), task, _ROBOT_CODE_HASH)
    name = "tdcsym_robot_" + "".join(ch if ch.isalnum() else "_" for ch in robot.name)[:40]
    so, funcs, ext = _load(build, name, key, cc, _robot_names(robot, task))
    return NumericRobot(robot, task, funcs, so, ext)


def _robot_names(robot: Robot, task: str) -> list[str]:
    """The functions ``robot_functions`` builds (known without building them, so a warm load derives nothing)."""
    square = robot.n == task_size(task)
    return ["dynamics", "forward_dynamics", "manipulability", "friction",
            *(k for k in (*BASE, *OPERATIONAL, *(TERMS_CARTESIAN if square else ())) if k != "friction")]


_ROBOT_CODE_HASH = cache.source_hash(Path(__file__), *(Path(__file__).with_name(f) for f in
                                                        ("kinematics.py", "terms.py", "robot.py", "_urdf.py",
                                                         "casadi_backend.py", "model.py", "ring.py")))
