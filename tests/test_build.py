"""build.compile_shared's parallel translation units: the same object's numbers as one unit, code appended after
them still sees the functions, a failing unit is a CompileError, and the tuning option goes only to a compiler that
takes it."""

from __future__ import annotations

import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from tdcsym import build


def _functions() -> dict[str, ca.Function]:
    x, y = ca.SX.sym("x", 4), ca.SX.sym("y", 4)
    big = ca.mtimes(ca.reshape(ca.sin(ca.vertcat(x, y, x * y, x - y)), 4, 4), ca.exp(x / 3))
    return {"f": ca.Function("f", [x, y], [big, ca.dot(x, y)]), "g": ca.Function("g", [x], [ca.cos(x) * x]),
            "h": ca.Function("h", [x, y], [ca.norm_2(x - y)])}


EXTRA = """
CASADI_SYMBOL_EXPORT int both(const double* x, double* out) {
  casadi_int a, r, i, w;
  g_work(&a, &r, &i, &w);
  const double* arg[1] = {x};
  double* res[1] = {out};
  return g(arg, res, 0, 0, 0);
}
"""


@pytest.fixture
def split(monkeypatch):
    monkeypatch.setattr(build, "_jobs", lambda: 2)
    monkeypatch.setattr(build, "SPLIT_AT", 0)


def test_groups_are_balanced_and_cover_every_function():
    functions = _functions()
    groups = build._groups(functions, 2)
    assert len(groups) == 1  # below SPLIT_AT: one unit
    saved = build.SPLIT_AT
    build.SPLIT_AT = 0
    try:
        groups = build._groups(functions, 2)
    finally:
        build.SPLIT_AT = saved
    assert len(groups) == 2 and sorted(k for g in groups for k in g) == sorted(functions)
    assert "f" in groups[0] and len(groups[0]) == 1  # the largest alone; the rest beside it
    assert build._groups(functions, 1) == [functions]


def test_a_composition_goes_where_its_callee_is(tmp_path, monkeypatch, split):
    """An MX function calling ``f`` weighs what it adds to a unit: in ``f``'s unit only its own instructions, so
    it goes there rather than pulling a second copy of ``f`` into the other unit; the object gives the numbers of
    its functions called alone."""
    functions = _functions()
    X, Y = ca.MX.sym("x", 4), ca.MX.sym("y", 4)
    big, _ = functions["f"](X, Y)
    functions["uses_f"] = ca.Function("uses_f", [X, Y], [ca.sum1(big) + 1])
    assert build._weights(functions["uses_f"])["f"] == functions["f"].n_instructions()
    groups = build._groups(functions, 2)
    assert sorted(k for g in groups for k in g) == sorted(functions)
    assert next(g for g in groups if "f" in g).keys() >= {"f", "uses_f"}
    so = build.compile_shared(lambda: functions, "composed", "composed-test", build.compiler(), announce=False)
    x, y = np.linspace(0.1, 0.4, 4), np.linspace(-1, 1, 4)
    loaded = ca.external("uses_f", str(so))
    assert float(loaded(x, y)) == pytest.approx(float(ca.sum1(functions["f"](x, y)[0])) + 1, rel=1e-14)


def test_split_units_give_the_same_numbers(tmp_path, monkeypatch, split):
    import ctypes

    cc = build.compiler()
    if cc is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("TDCSYM_CACHE_DIR", str(tmp_path / "split"))
    so_split = build.compile_shared(_functions, "t", "k", cc, extra_c=EXTRA, announce=False)
    assert len(list((tmp_path / "split" / "codegen").glob("*.so"))) == 1
    monkeypatch.setattr(build, "_jobs", lambda: 1)
    monkeypatch.setenv("TDCSYM_CACHE_DIR", str(tmp_path / "one"))
    so_one = build.compile_shared(_functions, "t", "k", cc, extra_c=EXTRA, announce=False)
    rng = np.random.default_rng(1)
    for name, f in _functions().items():
        a, b = ca.external(name, str(so_split)), ca.external(name, str(so_one))
        for _ in range(5):
            args = [rng.uniform(-2, 2, f.size_in(i)) for i in range(f.n_in())]
            for x, y in zip(a.call(args), b.call(args)):
                np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    x = np.array([0.1, -0.4, 0.7, 1.3])
    out = np.zeros(4)
    dp = ctypes.POINTER(ctypes.c_double)
    lib = ctypes.CDLL(str(so_split))
    assert lib.both(x.ctypes.data_as(dp), out.ctypes.data_as(dp)) == 0
    np.testing.assert_array_equal(out, np.asarray(ca.external("g", str(so_one))(x)).ravel())  # the appended code ran g


def test_a_failing_unit_is_a_compile_error(tmp_path, monkeypatch, split):
    cc = build.compiler()
    if cc is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("TDCSYM_CACHE_DIR", str(tmp_path))
    with pytest.raises(build.CompileError, match="failed on the generated code"):
        build.compile_shared(_functions, "bad", "k", cc, extra_c="int broken( {", announce=False)
    assert not list((tmp_path / "codegen").glob("*.so"))  # nothing half-built is left as an object


def test_tuning_is_used_only_where_the_compiler_takes_it(tmp_path, monkeypatch):
    """``TUNING`` (a gcc register-allocation option) reaches gcc; a compiler that rejects it (clang's "unknown
    argument", made here by a wrapper around the real one) builds without it, to the same numbers."""
    cc = build.compiler()
    if cc is None:
        pytest.skip("no C compiler")

    def wrapper(name: str, reject: bool) -> tuple[Path, Path]:
        """A compiler that runs ``cc`` and keeps its arguments in a file (with ``reject``: refuses -fira-*)."""
        seen, exe = tmp_path / f"{name}.args", tmp_path / name
        refuse = ('for a in "$@"; do case "$a" in -fira-*) echo "error: unknown argument: $a" >&2; exit 1;; '
                  'esac; done\n') if reject else ""
        exe.write_text(f'#!/bin/sh\n{refuse}echo "$@" >> {seen}\nexec {cc} "$@"\n')
        exe.chmod(0o755)
        return exe, seen

    macros = subprocess.run([cc, "-dM", "-E", "-x", "c", "-"], input="", capture_output=True, text=True).stdout
    is_gcc = "__GNUC__" in macros and "__clang__" not in macros
    objects = {}
    for name, reject in (("plain-cc", False), ("strict-cc", True)):
        exe, seen = wrapper(name, reject)
        monkeypatch.setenv("TDCSYM_CACHE_DIR", str(tmp_path / name))
        objects[name] = build.compile_shared(_functions, "t", "k", str(exe), announce=False)
        args = [line.split() for line in seen.read_text().splitlines()]
        builds = [a for a in args if "-shared" in a]  # the compiles, not the probe
        assert builds, name
        given = all("-fira-algorithm=priority" in a for a in builds)
        assert given == (is_gcc and not reject), (name, builds[0])
    assert build.compile_flags(str(tmp_path / "strict-cc")) == build.CFLAGS
    x, y = np.linspace(-1, 1, 4), np.linspace(0.3, 2, 4)
    for name, f in _functions().items():
        args = [x, y][:f.n_in()]
        a_out = ca.external(name, str(objects["strict-cc"])).call(args)
        b_out = ca.external(name, str(objects["plain-cc"])).call(args)
        for a, b in zip(a_out, b_out):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
