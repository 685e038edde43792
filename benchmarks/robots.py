"""Any robot (UR5, Panda): derive + compile cold and warm, and the compiled D, C, G against Pinocchio, as ratios.

In one run, on the same machine:
1. ``Robot.from_urdf`` + ``numeric(robot)`` in a fresh process with an empty cache (cold: SX derivation, C
   generation, gcc) and again with that cache (warm), each split into its parts;
2. per call from Python, interleaved rounds (min, median): ``dynamics`` (D, C, G in one call) against
   Pinocchio's ``crba`` + ``rnea`` (two calls), ``D`` against ``crba``;
3. per state over a batch of 10⁵ states: ours through CasADi's serial ``map`` behind a buffer (and the
   2-thread map ``numeric`` uses), against a Python loop of crba + rnea;
4. the compiled code alone, called from a C loop (dlopen), against Pinocchio's own C++ time, estimated as its
   Python per-call time minus the call overhead of the bindings (measured by ``pin.normalize(model, q)``,
   which converts the same q and returns a vector while doing almost no work; the estimate is an upper
   bound on the overhead of crba/rnea's conversions, so Pinocchio's C++ time may be somewhat lower).

Run: ``python benchmarks/robots.py`` (about two minutes).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import textwrap
import timeit
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin

import tdcsym
from tdcsym.compiled import robot_functions

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from numeric import interleaved, ratio  # noqa: E402  (the per-call timing and ratio of benchmarks/numeric.py)
from oracle import pinocchio_chain, robots_dir  # noqa: E402

ROBOTS = {"ur5": ("ur_description/urdf/ur5_robot.urdf", None, "pose"),
          "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp", "pose")}

_TIMED = r"""
import json, sys, time
t0 = time.perf_counter()
import tdcsym
from tdcsym.terms import derive_robot
t1 = time.perf_counter()
robot = tdcsym.Robot.from_urdf(sys.argv[1], tip=sys.argv[2] or None)
t2 = time.perf_counter()
num = tdcsym.numeric(robot, sys.argv[3])
num.D(robot.q0)
t3 = time.perf_counter()
terms = derive_robot(robot, sys.argv[3])
t4 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "urdf": t2 - t1, "numeric": t3 - t2, "derive (SX)": t4 - t3,
                  "sizes": terms.sizes() if sys.argv[4] == "1" else None}))
"""


def first_calls(path: Path, tip: str | None, task: str) -> dict:
    """Cold and warm: fresh processes, an empty cache, then the same cache."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "TDCSYM_CACHE_DIR": cache}
        for label, sizes in (("cold", "0"), ("warm", "1")):
            proc = subprocess.run([sys.executable, "-c", _TIMED, str(path), tip or "", task, sizes], env=env,
                                  capture_output=True, text=True, check=True)
            out[label] = json.loads(proc.stdout.strip().splitlines()[-1])
    return out


class SerialBatch:
    """D, C, G at N states through CasADi's serial map behind a FunctionBuffer (no threads)."""

    def __init__(self, f: ca.Function, n: int, dof: int):
        self.fm = f.map(n, "serial")
        self.q, self.qd = np.zeros(n * dof), np.zeros(n * dof)
        self.out = [np.zeros(n * dof * dof), np.zeros(n * dof), np.zeros(n * dof)]
        self.buf, self.run = self.fm.buffer()
        self.buf.set_arg(0, memoryview(self.q))
        self.buf.set_arg(1, memoryview(self.qd))
        for i, o in enumerate(self.out):
            self.buf.set_res(i, memoryview(o))

    def __call__(self, Q: np.ndarray, QD: np.ndarray) -> None:
        self.q[:] = Q.reshape(-1)
        self.qd[:] = QD.reshape(-1)
        self.run()


def build_call_loop(folder: Path) -> Path:
    """``benchmarks/c/call_loop.c`` built into ``folder``."""
    exe = folder / "call_loop"
    subprocess.run(["cc", "-O2", str(Path(__file__).resolve().parent / "c" / "call_loop.c"), "-o", str(exe), "-ldl"],
                   check=True)
    return exe


def call_ns(loop: Path, so: Path, name: str, n: int, reps: int) -> float:
    """ns per call of ``name`` in ``so`` from the C loop, best of 7 rounds."""
    out = subprocess.run([str(loop), str(so), name, str(n), str(reps)], capture_output=True, text=True, check=True)
    return float(out.stdout.split()[0])


def c_loop_ns(robot: tdcsym.Robot, task: str) -> float:
    """ns per call of ``dynamics`` (D, C, G) from a plain C loop, best of 7 rounds: generated and compiled alone as
    ``numeric`` compiles it (numeric's object also holds CPython wrappers, which a plain C program cannot load)."""
    from forward_dynamics import compile_timed

    with tempfile.TemporaryDirectory() as tmp:
        so, _ = compile_timed([robot_functions(robot, task)["dynamics"]], Path(tmp), "dynamics")
        return call_ns(build_call_loop(Path(tmp)), so, "dynamics", robot.n, 200000)


def main() -> None:
    for name, (rel, tip, task) in ROBOTS.items():
        bench(name, robots_dir() / rel, tip, task)
    print(textwrap.dedent("""
        Aims (issue 'Any serial robot'): cold derive + compile ≤ 60 s for the Panda, warm ≤ 0.5 s; batched
        D + C + G at least as fast per state as Pinocchio in a Python loop; the C code within 2× of Pinocchio's
        C++."""))


def bench(name: str, path: Path, tip: str | None, task: str) -> None:
    robot = tdcsym.Robot.from_urdf(path, tip=tip)
    n = robot.n
    print(f"\n## {name}: {n} joints, {task} task")
    fc = first_calls(path, tip, task)
    for label in ("cold", "warm"):
        t = fc[label]
        total = t["urdf"] + t["numeric"]
        print(f"{label:5s} from_urdf + numeric: {total:6.2f} s  (urdf {t['urdf']:.2f} s, numeric "
              f"{t['numeric']:.2f} s; import tdcsym {t['import']:.2f} s)")
    sizes = fc["warm"]["sizes"]
    print("expression sizes (operations after CasADi CSE): " +
          ", ".join(f"{k} {v}" for k, v in sizes.items() if k in ("D", "C", "G", "Lambda", "task_bias", "J_bar",
                                                                  "D_star", "H_star")))

    num = tdcsym.numeric(robot, task)
    model, data, _ = pinocchio_chain(path, robot)
    rng = np.random.default_rng(0)
    q, qd, zero = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), np.zeros(n)
    per = interleaved({
        "ours dynamics": lambda: num.dynamics(q, qd),
        "pin crba+rnea": lambda: (pin.crba(model, data, q), pin.rnea(model, data, q, qd, zero)),
        "ours D": lambda: num.D(q),
        "pin crba": lambda: pin.crba(model, data, q),
        "pin overhead": lambda: pin.normalize(model, q),
    })
    print("per call from Python (µs, min / median of 7 interleaved rounds)")
    for k, (lo, med) in per.items():
        print(f"  {k:15s} {lo:7.3f} / {med:7.3f}")
    print(f"  dynamics vs crba+rnea: {ratio(per['ours dynamics'][1], per['pin crba+rnea'][1])}; "
          f"D vs crba: {ratio(per['ours D'][1], per['pin crba'][1])} (medians)")

    N = 100_000
    Q, QD = rng.uniform(-1, 1, (N, n)), rng.uniform(-1, 1, (N, n))
    serial = SerialBatch(num.functions["dynamics"], N, n)
    t_serial = min(timeit.repeat(lambda: serial(Q, QD), number=1, repeat=3)) / N * 1e6
    t_thread = min(timeit.repeat(lambda: num.dynamics(Q, QD), number=1, repeat=3)) / N * 1e6

    def pin_loop():
        for k in range(N):
            pin.crba(model, data, Q[k])
            pin.rnea(model, data, Q[k], QD[k], zero)

    t_pin = min(timeit.repeat(pin_loop, number=1, repeat=3)) / N * 1e6
    print(f"batch of 10⁵ (µs per state): ours serial map {t_serial:.3f}, ours 2-thread map {t_thread:.3f}, "
          f"Pinocchio Python loop {t_pin:.3f} → serial {ratio(t_serial, t_pin)}, threads {ratio(t_thread, t_pin)}")

    c_ns = c_loop_ns(robot, task)
    pin_cpp = (per["pin crba+rnea"][0] - 2 * per["pin overhead"][0]) * 1e3
    print(f"compiled D + C + G from C: {c_ns:.0f} ns; Pinocchio C++ estimate (crba + rnea per-call min minus "
          f"2 × binding overhead): {pin_cpp:.0f} ns → {ratio(c_ns, pin_cpp)}")


if __name__ == "__main__":
    main()
