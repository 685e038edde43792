"""Single calls through a CPython extension: METH_FASTCALL wrappers of generated functions, compiled into the same
shared object as the functions (numpy in and out, ~0.1 µs of overhead; anything else goes to a fallback)."""

from __future__ import annotations

import sys
from pathlib import Path

import casadi as ca
import numpy as np

from . import cache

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
    sizes are read from the generated ``name_work`` once, at import: the integer and real work, and the lengths
    of ``arg`` and ``res`` — an MX function that calls others uses the entries past its own inputs and outputs
    for theirs, so arrays of n_in and n_out would be overrun."""
    name = f.name()
    ins = [(f.size1_in(i), f.size2_in(i)) for i in range(f.n_in())]
    outs = [(f.size1_out(i), f.size2_out(i)) for i in range(f.n_out())]
    lines = [f"static casadi_int iw_{name} = 1, w_{name} = 1, arg_{name} = {len(ins)}, res_{name} = {len(outs)};",
             f"static PyObject* py_{name}(PyObject* self, PyObject* const* args, Py_ssize_t nargs) {{"]
    for i, (rows, cols) in enumerate(ins):
        lines.append(f"  double in{i}[{rows * cols}];")
    for i, (rows, cols) in enumerate(outs):
        lines.append(f"  double out{i}[{rows * cols}];")
    lines.append(f"  casadi_int iw[iw_{name}]; double w[w_{name}];")
    reads = " && ".join(f"read_in(args[{i}], in{i}, {rows * cols})" for i, (rows, cols) in enumerate(ins))
    lines.append(f"  if (nargs != {len(ins)} || !({reads}))")
    lines.append(f"    return PyObject_Vectorcall(fallbacks[{k}], args, (size_t)nargs, NULL);")
    lines.append(f"  const double* arg[arg_{name}]; double* res[res_{name}];")
    lines.append("  " + " ".join(f"arg[{i}] = in{i};" for i in range(len(ins))) + " "
                 + " ".join(f"res[{i}] = out{i};" for i in range(len(outs))))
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
                      f"w_{n} = w > 0 ? w : 1; if (a > arg_{n}) arg_{n} = a; if (r > res_{n}) res_{n} = r; }}"
                      for n in names)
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
