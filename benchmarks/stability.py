"""The sampled-data stability test against what it replaces, in one process, interleaved rounds, min and median:

1. ``sampled_stability(config)`` (50 points of the desired path) against one ``simulate(config)`` of the same
   configuration — the paper's arm at T = 1 ms and 10 ms, a UR5 (position task). Both warm (compiled, cached);
   the test's first call on a path also does the inverse kinematics and the plant's flow, timed apart ("cold path").
2. A ``predict = true`` sweep of the 480-run example spec (``benchmarks/sweep_spec.toml``) against simulating the
   same sweep (``run_sweep``, 2 local processes, no resume).

Run: ``python benchmarks/stability.py``.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tdcsym import Robot, SimConfig, simulate
from tdcsym import stability as st
from tdcsym import sweep as sw
from tdcsym.trajectory import Circle

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
from numeric import ratio  # noqa: E402


def rounds(fns: dict, n: int = 7) -> dict:
    """Seconds per call of each function, in rounds alternating their order: {name: (min, median)}."""
    times = {k: [] for k in fns}
    for f in fns.values():
        f()
    for r in range(n):
        for k in (list(fns) if r % 2 == 0 else list(fns)[::-1]):
            t0 = time.perf_counter()
            fns[k]()
            times[k].append(time.perf_counter() - t0)
    return {k: (min(v), float(np.median(v))) for k, v in times.items()}


def main() -> None:
    from oracle import robots_dir

    ur5 = Robot.from_urdf(robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf")
    cases = {"arm, T = 1 ms, α* = 1.1": SimConfig(T=0.001, alpha=1.1),
             "arm, T = 10 ms, α* = 1.1": SimConfig(T=0.01, alpha=1.1),
             "UR5 position, T = 1 ms, α* = 2": SimConfig(robot=ur5, T=0.001, alpha=2.0,
                                                          trajectory=Circle(radius=0.1, period=4.0))}
    print("1. the test (50 points) against one simulation of the same configuration, ms (min / median)")
    for name, cfg in cases.items():
        st._FLOWS.clear()
        st._joint_path.cache_clear()
        t0 = time.perf_counter()
        st.sampled_stability(cfg)
        cold = time.perf_counter() - t0
        t = rounds({"test": lambda c=cfg: st.sampled_stability(c), "simulate": lambda c=cfg: simulate(c)})
        print(f"  {name:32s} test {t['test'][0] * 1e3:7.2f} / {t['test'][1] * 1e3:7.2f}   simulate "
              f"{t['simulate'][0] * 1e3:7.2f} / {t['simulate'][1] * 1e3:7.2f}   test/simulate (min) "
              f"{ratio(t['test'][0], t['simulate'][0])}; cold path {cold * 1e3:.1f} ms")
    text = (HERE / "sweep_spec.toml").read_text()
    simulated = sw.load_spec(text)
    predicted = sw.load_spec(text.replace("chunk = 40", "chunk = 40\npredict = true")
                             .replace('metrics = ["rms_paper", "chatter", "bound_max"]\n', "")
                             .replace('metric = "rms"', 'metric = "rho_max"'))

    def run(spec):
        with tempfile.TemporaryDirectory() as tmp:
            return sw.run_sweep(spec, tmp, workers=2, resume=False, progress=False)

    t = rounds({"predict": lambda: run(predicted), "simulate": lambda: run(simulated)}, n=5)
    print(f"2. the {simulated.runs}-run example sweep, s (min / median): predict {t['predict'][0]:.2f} / "
          f"{t['predict'][1]:.2f}, simulate {t['simulate'][0]:.2f} / {t['simulate'][1]:.2f}; predict/simulate "
          f"(min) {ratio(t['predict'][0], t['simulate'][0])}")


if __name__ == "__main__":
    main()
