"""The plant's forward dynamics per call: the articulated-body algorithm (``kinematics.articulated_body``) and the
linear solve of eq. (1) (CRBA's D + LDLᵀ, ``terms.acceleration``), both generated and compiled as the loop compiles
them, against Pinocchio's ``aba`` from C++ — on DH chains of 3 to 30 joints and the UR5 / Panda (#24, aim 3).

In one run: each function called from a plain C loop (dlopen; q, q̇, τ changed every call), Pinocchio from a C++
loop built here from its headers (``benchmarks/c/pinocchio_aba.cpp``, -O3 -march=native; about three minutes of
g++); rounds interleaved (each round runs every implementation at every size once; min and median over rounds of
each round's best of 7). Also the cold cost of each of our two routes (SX graph and gcc), the growth exponents
(least squares of log time against log n over n ≥ 6) and the agreement of the three q̈ at one state. The
crossover of the two routes sets ``terms.ABA_FROM``.

Run: ``python benchmarks/forward_dynamics.py [--joints 3 6 9 12 18 24 30] [--rounds 5]`` (about ten minutes).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np

from tdcsym import Robot, build
from tdcsym.terms import ABA_FROM, acceleration, articulated_body_sx, derive_robot

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from growth import chain, slope  # noqa: E402  (the DH chains and the growth fit of benchmarks/growth.py)
from oracle import robots_dir  # noqa: E402

HERE = Path(__file__).resolve().parent

_C_LOOP = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
typedef long long casadi_int;
typedef int (*fn_t)(const double**, double**, casadi_int*, double*, int);
static void state(double* q, double* qd, double* tau, int n, long k) {
  for (int i = 0; i < n; ++i) { q[i] = 0.1 * i + 1e-6 * k; qd[i] = 0.2 - 0.05 * i; tau[i] = 0.3; }
}
int main(int argc, char** argv) {
  void* h = dlopen(argv[1], RTLD_NOW);
  if (!h) { fprintf(stderr, "%s\n", dlerror()); return 1; }
  fn_t f = (fn_t)dlsym(h, argv[2]);
  int n = atoi(argv[3]);
  long reps = atol(argv[4]);
  static double w[1 << 20]; static casadi_int iw[1 << 10];
  double q[64], qd[64], tau[64], out[64], sink = 0, best = 1e30;
  const double* arg[3] = {q, qd, tau}; double* res[1] = {out};
  for (int round = 0; round < 7; ++round) {
    struct timespec t0, t1; clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < reps; ++k) { state(q, qd, tau, n, k); f(arg, res, iw, w, 0); sink += out[0]; }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double ns = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / reps;
    if (ns < best) best = ns;
  }
  state(q, qd, tau, n, 0); f(arg, res, iw, w, 0);
  printf("%.1f %g\n", best, sink);
  for (int i = 0; i < n; ++i) printf("%.17g ", out[i]);
  printf("\n");
  return 0;
}
"""


def _functions(robot: Robot) -> dict[str, tuple[ca.Function, float]]:
    """Both routes' q̈(q, q̇, τ) as CasADi functions, with the seconds each graph took to build."""
    n = robot.n
    t0 = time.perf_counter()
    q, qd, tau = (ca.SX.sym(k, n) for k in ("q", "qd", "tau"))
    f_aba = ca.Function("fd_aba", [q, qd, tau], [articulated_body_sx(robot, q, qd, tau)])
    t1 = time.perf_counter()
    derive_robot.cache_clear()
    terms = derive_robot(robot)
    tau2 = ca.SX.sym("tau", n)
    f_crba = ca.Function("fd_crba", [terms.q, terms.qd, tau2], [acceleration(terms.sx, terms.qd, tau2)])
    t2 = time.perf_counter()
    return {"aba": (f_aba, t1 - t0), "crba": (f_crba, t2 - t1)}


def compile_timed(functions: list[ca.Function], folder: Path, tag: str) -> tuple[Path, float]:
    """``functions`` generated into one C file ``tag.c`` and compiled as the package compiles: (object, gcc s)."""
    source = folder / f"{tag}.c"
    source.write_text(build._source({f.name(): f for f in functions}, tag))  # the package's C (its sin and cos)
    so = folder / f"{tag}.so"
    t0 = time.perf_counter()
    subprocess.run([build.compiler(), *build.compile_flags(build.compiler()), str(source), "-o", str(so), "-lm"],
                   check=True)
    return so, time.perf_counter() - t0


def model_text(robot: Robot) -> str:
    """``robot`` in the format ``c/pinocchio_model.hpp`` reads."""
    lines = [repr(float(robot.gravity[2]))]
    for j in robot.joints:
        b = j.body
        nums = [*j.axis, *np.ravel(j.origin_rotation), *j.origin_translation, b.mass, *b.com, *np.ravel(b.inertia),
                j.armature]
        lines.append(" ".join([str(int(j.type == "revolute")), *(repr(float(x)) for x in nums)]))
    return "\n".join(lines) + "\n"


def build_pinocchio(source: Path, exe: Path) -> Path:
    """A C++ baseline on Pinocchio's headers (the installed wheel's, Eigen from CasADi's), -O3 -march=native."""
    prefix = Path(sys.prefix) / "lib" / f"python{sys.version_info[0]}.{sys.version_info[1]}" / "site-packages"
    cmeel, eigen = prefix / "cmeel.prefix", prefix / "casadi" / "include" / "eigen3"
    print(f"compiling {source.name} (about three minutes of g++) ...", flush=True)
    # Pinocchio's joint variant needs Boost.MPL lists longer than the preprocessed default (as its CMake sets)
    subprocess.run(["g++", "-O3", "-march=native", "-DNDEBUG", "-std=c++17", "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
                    "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30", str(source),
                    "-o", str(exe), f"-I{source.parent}", f"-I{cmeel / 'include'}", f"-I{eigen}", f"-L{cmeel / 'lib'}",
                    "-lpinocchio_default", f"-Wl,-rpath,{cmeel / 'lib'}"], check=True)
    return exe


def _run(cmd: list[str]) -> tuple[float, np.ndarray]:
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.splitlines()
    return float(out[0].split()[0]), np.array([float(x) for x in out[1].split()])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--joints", type=int, nargs="+", default=[3, 6, 9, 12, 18, 24, 30])
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="tdcsym_fd_"))
    loop = folder / "loop"
    subprocess.run([build.compiler(), "-O2", "-x", "c", "-", "-o", str(loop), "-ldl"], input=_C_LOOP, text=True,
                   check=True)
    pin_exe = build_pinocchio(HERE / "c" / "pinocchio_aba.cpp", folder / "pinocchio_aba")

    robots = {f"chain {n}": chain(n) for n in a.joints}
    robots["UR5"] = Robot.from_urdf(robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf")
    robots["Panda"] = Robot.from_urdf(robots_dir() / "panda_description" / "urdf" / "panda.urdf",
                                      tip="panda_hand_tcp")
    # without friction (the C++ side has none; it costs a few operations): q̈ agree to rounding
    robots = {k: replace(r, joints=tuple(replace(j, coulomb=0.0, viscous=0.0) for j in r.joints))
              for k, r in robots.items()}
    cmds, cold, agree = {}, {}, {}
    for label, robot in robots.items():
        n = robot.n
        reps = str(max(2000, 400000 // n))
        model = folder / f"{label.replace(' ', '_')}.txt"
        model.write_text(model_text(robot))
        cmds[label, "pinocchio"] = [str(pin_exe), str(model), reps]
        for route, (f, t_graph) in _functions(robot).items():
            so, t_gcc = compile_timed([f], folder, f.name())
            so = so.rename(folder / f"{label.replace(' ', '_')}_{route}.so")
            cmds[label, route] = [str(loop), str(so), f.name(), str(n), reps]
            cold[label, route] = (t_graph, t_gcc)
        print(f"{label}: built", flush=True)
    times: dict = {k: [] for k in cmds}
    for r in range(a.rounds):
        for k, cmd in cmds.items():
            ns, qdd = _run(cmd)
            times[k].append(ns)
            agree.setdefault(k[0], {})[k[1]] = qdd
        print(f"round {r + 1} of {a.rounds}", flush=True)

    print(f"\nper call (µs; min / median of {a.rounds} interleaved rounds), and ratios of medians to Pinocchio")
    print(f"{'robot':10s} {'n':>3s} {'ABA (ours)':>15s} {'CRBA+LDLᵀ (ours)':>18s} {'Pinocchio aba':>15s} "
          f"{'ABA/pin':>8s} {'CRBA/pin':>9s} {'route used':>11s} {'max |Δq̈|':>9s}")
    for label, robot in robots.items():
        m = {r: (min(times[label, r]) / 1e3, statistics.median(times[label, r]) / 1e3)
             for r in ("aba", "crba", "pinocchio")}
        qdd = agree[label]
        diff = max(np.abs(qdd["aba"] - qdd["pinocchio"]).max(), np.abs(qdd["crba"] - qdd["pinocchio"]).max())
        used = "ABA" if robot.n >= ABA_FROM else "CRBA"
        print(f"{label:10s} {robot.n:3d} {m['aba'][0]:7.3f} / {m['aba'][1]:5.3f} {m['crba'][0]:9.3f} / "
              f"{m['crba'][1]:6.3f} {m['pinocchio'][0]:7.3f} / {m['pinocchio'][1]:5.3f} "
              f"{m['aba'][1] / m['pinocchio'][1]:7.2f}x "
              f"{m['crba'][1] / m['pinocchio'][1]:8.2f}x {used:>11s} {diff:9.1e}")
    print("\ncold cost per route (s: SX graph + gcc -O3)")
    for label in robots:
        (ga, ca_), (gc, cc_) = cold[label, "aba"], cold[label, "crba"]
        print(f"{label:10s} ABA {ga + ca_:6.2f} ({ga:.2f} + {ca_:.2f})   "
              f"CRBA+LDLᵀ {gc + cc_:6.2f} ({gc:.2f} + {cc_:.2f})")
    ns = [robots[f"chain {n}"].n for n in a.joints]
    if sum(n >= 6 for n in ns) >= 2:
        print("\ngrowth exponents over the chains with n ≥ 6 (log-log slope):")
        for route in ("aba", "crba", "pinocchio"):
            per = [statistics.median(times[f"chain {n}", route]) for n in a.joints]
            line = f"  {route:9s} per call n^{slope(ns, per):.2f}"
            if route != "pinocchio":
                line += f", cold n^{slope(ns, [sum(cold[f'chain {n}', route]) for n in a.joints]):.2f}"
            print(line)
    print(f"\nterms.ABA_FROM = {ABA_FROM}: the loop and numeric() use the ABA from that many joints.")


if __name__ == "__main__":
    main()
