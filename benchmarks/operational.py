"""Λ, μ + p and J̄ inlined (one SX expression each, D refactored symbolically in each) against composed (calls of
the object's D, J, J̇, ``dynamics`` and a numeric LDLᵀ: ``compiled._composed``), on DH chains (#24, aim 2): the gcc
time of the three (composed: their callees included) and each call's time from a plain C loop (dlopen; the work
arrays sized by each function's ``_work``; q, q̇ changed every call; best of 7 rounds), and their agreement.
``compiled.COMPOSE_FROM`` (D's instructions) is where a chain switches.

Run: ``python benchmarks/operational.py [--joints 12 24]`` (n = 24: about two minutes of gcc).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from tdcsym import build, compiled

sys.path.insert(0, str(Path(__file__).resolve().parent))
from forward_dynamics import compile_timed  # noqa: E402
from growth import chain  # noqa: E402

NAMES = ("Lambda", "task_bias", "J_bar")

_C_LOOP = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
typedef long long casadi_int;
typedef int (*fn_t)(const double**, double**, casadi_int*, double*, int);
typedef int (*work_t)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);
int main(int argc, char** argv) {
  void* h = dlopen(argv[1], RTLD_NOW);
  if (!h) { fprintf(stderr, "%s\n", dlerror()); return 1; }
  char name[256]; snprintf(name, sizeof name, "%s_work", argv[2]);
  fn_t f = (fn_t)dlsym(h, argv[2]); work_t work = (work_t)dlsym(h, name);
  int n = atoi(argv[3]); long reps = atol(argv[4]);
  casadi_int sa, sr, si, sw; work(&sa, &sr, &si, &sw);
  const double** arg = calloc(sa + 2, sizeof(double*)); double** res = calloc(sr + 1, sizeof(double*));
  casadi_int* iw = calloc(si + 1, sizeof(casadi_int)); double* w = calloc(sw + 1, sizeof(double));
  static double q[256], qd[256], out[1 << 14]; double sink = 0, best = 1e30;
  arg[0] = q; arg[1] = qd; res[0] = out;
  for (int round = 0; round < 7; ++round) {
    struct timespec t0, t1; clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < reps; ++k) {
      for (int i = 0; i < n; ++i) { q[i] = 0.1 * i + 1e-6 * k; qd[i] = 0.2 - 0.05 * i; }
      f(arg, res, iw, w, 0); sink += out[0];
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double ns = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / reps;
    if (ns < best) best = ns;
  }
  printf("%.1f %g\n", best, sink);
  return 0;
}
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--joints", type=int, nargs="+", default=[12, 24])
    a = ap.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="tdcsym_op_"))
    (folder / "loop.c").write_text(_C_LOOP)
    subprocess.run([build.compiler(), "-O2", str(folder / "loop.c"), "-o", str(folder / "loop"), "-ldl"], check=True)
    threshold = compiled.COMPOSE_FROM
    for n in a.joints:
        robot = chain(n)
        compiled.COMPOSE_FROM = 10**12
        inline = {k: compiled.robot_functions(robot)[k] for k in NAMES}
        compiled.COMPOSE_FROM = 0
        composed = {k: compiled.robot_functions(robot)[k] for k in NAMES}
        compiled.COMPOSE_FROM = threshold
        so_i, t_i = compile_timed(list(inline.values()), folder, f"inline{n}")
        so_c, t_c = compile_timed(list(composed.values()), folder, f"composed{n}")
        print(f"n = {n}: gcc for the three inlined {t_i:.1f} s, composed {t_c:.1f} s (callees included)")
        q, qd = np.linspace(-1, 1, n), np.linspace(0.5, -0.3, n)
        for k in NAMES:
            ns = [float(subprocess.run([str(folder / "loop"), str(so), k, str(n), "20000"], capture_output=True,
                                       text=True, check=True).stdout.split()[0]) for so in (so_i, so_c)]
            args = (q, qd)[:inline[k].n_in()]
            x, y = np.asarray(inline[k](*args)), np.asarray(composed[k](*args))
            print(f"   {k:9s} per call: inlined {ns[0]:8.0f} ns, composed {ns[1]:8.0f} ns ({ns[1] / ns[0]:.2f}×); "
                  f"largest difference {np.abs(x - y).max() / np.abs(x).max():.1e} (relative)", flush=True)


if __name__ == "__main__":
    main()
