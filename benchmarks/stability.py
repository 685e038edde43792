"""The sampled-data stability test against what it replaces, in one process, interleaved rounds, min and median:

1. ``sampled_stability(config)`` — the periodic test (shooting for the loop's orbit, the one-turn transition
   along it) and the frozen profile alone (``floquet=False``) — against one ``simulate(config)`` of the same
   configuration: the paper's arm at T = 1 ms and 10 ms, a UR5 (position task). All warm (compiled, cached); the
   periodic test is timed at a new α* each call (as inside an α*, k_T sweep: nothing of its orbit is reused);
   the test's first call on a path (the inverse kinematics too) is timed apart ("cold path").
2. A ``predict = true`` sweep of the 480-run example spec (``examples/sweep_spec.toml``), with the periodic test
   and with the frozen profile alone (``floquet = false``), against simulating the same sweep (``run_sweep``, 2
   local processes, no resume).
3. The plant's flow (``plant_flow``: the RK4 sub-steps and their Jacobians) of a UR5 and a Panda as generated
   (RK4 on the variational equations, the stage Jacobian in blocks ∂ẋ/∂q, ∂ẋ/∂q̇, ∂ẋ/∂τ) against the former
   generation (the whole step differentiated at once, rebuilt here): the cold compile (each in an empty cache
   folder, once) and 200 points × 10 sub-steps (rounds).

Run: ``python benchmarks/stability.py`` (``--flow``: section 3 alone; ``--no-flow``: sections 1 and 2).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from unittest import mock

import casadi as ca
import numpy as np

from tdcsym import Robot, SimConfig, simulate
from tdcsym import stability as st
from tdcsym import sweep as sw
from tdcsym.compiled import compile_shared, compiler
from tdcsym.simulator import plant_rk4
from tdcsym.simulator.nominal import _joint_path
from tdcsym.trajectory import Circle

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
from numeric import ratio, rounds  # noqa: E402


def main() -> None:
    from oracle import robots_dir

    ur5 = Robot.from_urdf(robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf")
    if "--flow" in sys.argv:  # section 3 alone
        return flows(ur5)
    cases = {"arm, T = 1 ms, α* = 1.1": SimConfig(T=0.001, alpha=1.1),
             "arm, T = 10 ms, α* = 1.1": SimConfig(T=0.01, alpha=1.1),
             "UR5 position, T = 1 ms, α* = 2": SimConfig(robot=ur5, T=0.001, alpha=2.0,
                                                          trajectory=Circle(radius=0.1, period=4.0))}
    print("1. the test (50 points) against one simulation of the same configuration, ms (min / median)")
    for name, cfg in cases.items():
        st._FLOWS.clear()
        _joint_path.cache_clear()
        t0 = time.perf_counter()
        st.sampled_stability(cfg)
        cold = time.perf_counter() - t0
        alphas = iter(np.linspace(0.9, 1.1, 1000) * cfg.alpha)  # a new α* each call: a sweep's point
        t = rounds({"periodic": lambda c=cfg, a=alphas: st.sampled_stability(replace(c, alpha=float(next(a)))),
                    "frozen": lambda c=cfg: st.sampled_stability(c, floquet=False),
                    "simulate": lambda c=cfg: simulate(c)})
        print(f"  {name:32s} periodic {t['periodic'][0] * 1e3:7.1f} / {t['periodic'][1] * 1e3:7.1f}   frozen "
              f"{t['frozen'][0] * 1e3:6.1f} / {t['frozen'][1] * 1e3:6.1f}   simulate {t['simulate'][0] * 1e3:6.1f} / "
              f"{t['simulate'][1] * 1e3:6.1f}   periodic/simulate (min) {ratio(t['periodic'][0], t['simulate'][0])}, "
              f"frozen/simulate {ratio(t['frozen'][0], t['simulate'][0])}; cold path {cold * 1e3:.0f} ms")
    text = (HERE.parent / "examples" / "sweep_spec.toml").read_text()
    simulated = sw.load_spec(text)
    predict = (text.replace('metrics = ["rms_paper", "chatter", "bound_max"]\n', "")
               .replace('metric = "rms"', 'metric = "rho_max"'))
    predicted = sw.load_spec(predict.replace("chunk = 40", "chunk = 40\npredict = true"))
    frozen = sw.load_spec(predict.replace("chunk = 40", "chunk = 40\npredict = true\nfloquet = false"))

    def run(spec):
        with tempfile.TemporaryDirectory() as tmp:
            return sw.run_sweep(spec, tmp, workers=2, resume=False, progress=False)

    t = rounds({"periodic": lambda: run(predicted), "frozen": lambda: run(frozen),
                "simulate": lambda: run(simulated)}, n=int(os.environ.get("SWEEP_ROUNDS", "3")))
    print(f"2. the {simulated.runs}-run example sweep, s (min / median): predict (periodic) {t['periodic'][0]:.2f} / "
          f"{t['periodic'][1]:.2f}, predict (frozen) {t['frozen'][0]:.2f} / {t['frozen'][1]:.2f}, simulate "
          f"{t['simulate'][0]:.2f} / {t['simulate'][1]:.2f}; periodic/simulate (min) "
          f"{ratio(t['periodic'][0], t['simulate'][0])}, frozen/simulate {ratio(t['frozen'][0], t['simulate'][0])}")

    if "--no-flow" not in sys.argv:
        flows(ur5)


def _whole_step(plant) -> ca.Function:
    """The former ``rk4_jac``: the loop's RK4 step as one SX expression, differentiated at once."""
    rk4 = plant_rk4(plant)
    x, u, h = rk4.sx_in()
    x_next = rk4(x, u, h)
    return ca.Function("rk4_jac", [x, u, h], [x_next, ca.densify(ca.jacobian(x_next, x)),
                                              ca.densify(ca.jacobian(x_next, u))])


def _compiled_flow(build, plant) -> tuple[st._FlowRunner, float]:
    """The flow driver over ``build()``'s rk4_jac, compiled into an empty cache folder: (runner, seconds)."""
    n = plant.n
    with tempfile.TemporaryDirectory() as tmp, mock.patch.dict(os.environ, {"TDCSYM_CACHE_DIR": tmp}):
        t0 = time.perf_counter()
        so = compile_shared(lambda: {"rk4_jac": build(plant)}, "bench_flow", "bench", compiler(),
                            extra_c=st._FLOW.format(n_q=n, work=st._WORK.format(f="rk4_jac")), flags=st._FLAGS,
                            announce=False)
        seconds = time.perf_counter() - t0
        kept = Path(tempfile.mkdtemp()) / so.name  # loaded from outside the folder removed here
        kept.write_bytes(so.read_bytes())
    return st._FlowRunner(str(kept), n), seconds


def flows(ur5: Robot) -> None:
    from oracle import robots_dir

    panda = Robot.from_urdf(robots_dir() / "panda_description" / "urdf" / "panda.urdf", tip="panda_hand_tcp")
    print("3. the plant's flow: generated (RK4 on the variational equations, blocked stage Jacobians) against the "
          "whole step differentiated at once")
    for name, robot in (("UR5", ur5), ("Panda", panda)):
        new, t_new = _compiled_flow(st._rk4_jacobian, robot)
        old, t_old = _compiled_flow(_whole_step, robot)
        rng = np.random.default_rng(0)
        x0 = np.r_[np.asarray(robot.q0), np.zeros(robot.n)] + 0.01 * rng.standard_normal((200, 2 * robot.n))
        taus = rng.standard_normal((200, robot.n))
        a, b = new(x0, taus, 10, 1e-4), old(x0, taus, 10, 1e-4)
        same = [float(np.abs(p - q).max() / max(1.0, np.abs(q).max())) for p, q in zip(a, b)]
        t = rounds({"new": lambda f=new, x=x0, u=taus: f(x, u, 10, 1e-4),
                    "old": lambda f=old, x=x0, u=taus: f(x, u, 10, 1e-4)})
        print(f"  {name:6s} compile {t_new:5.1f} s against {t_old:5.1f} s ({ratio(t_new, t_old)}); 200 points: "
              f"{t['new'][0] * 1e3:6.1f} / {t['new'][1] * 1e3:6.1f} ms against {t['old'][0] * 1e3:6.1f} / "
              f"{t['old'][1] * 1e3:6.1f} ms ({ratio(t['new'][0], t['old'][0])}); largest relative difference "
              f"(x(T), Φx, Φu) {max(same):.1e}")


if __name__ == "__main__":
    main()
