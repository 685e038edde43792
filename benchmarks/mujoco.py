"""The loop on MuJoCo's plant against MuJoCo alone and against tdcsym's own plant, in one process, interleaved
rounds, min and median:

- ``simulate(SimConfig(physics="mujoco"))`` — the compiled controller and ``mj_step`` in one C loop;
- MuJoCo alone: the same model stepped through the same steps (``mj_step`` × substeps per sample) with the run's
  recorded torques held as ``qfrc_applied`` (Python sets them once per sample: 10⁴ assignments against 10⁵ steps);
- ``simulate(config)`` on tdcsym's plant (its own RK4, the same controller).

10 s at T = 1 ms, plant_dt = 0.1 ms (10⁵ RK4 steps): the paper's arm (no Coulomb friction, so both plants are the
same) and the UR5 (position task).

Run: ``python benchmarks/mujoco.py``.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

HERE = Path(__file__).resolve().parent
# run as a script, this file's folder is sys.path[0], and this file is "mujoco": the engine must win
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE]

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from tdcsym import ArmParameters, Robot, SimConfig, simulate  # noqa: E402
from tdcsym.simulator.mujoco_loop import mujoco_model  # noqa: E402

sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.append(str(HERE))  # after the engine: numeric.ratio
from numeric import ratio, rounds  # noqa: E402


def alone(config: SimConfig, taus: np.ndarray) -> None:
    """MuJoCo stepping the run's model with the run's torques (its q0 and rest start)."""
    model, qadr, dadr = mujoco_model(config)
    data = mujoco.MjData(model)
    data.qpos[qadr] = config.plant.q0
    for tau in taus:
        data.qfrc_applied[dadr] = tau
        mujoco.mj_step(model, data, nstep=config.substeps)


def main() -> None:
    from oracle import robots_dir

    ur5 = Robot.from_urdf(robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf")
    cases = {"arm (no Coulomb), TDC": SimConfig(T=0.001, alpha=1.1, params=ArmParameters(coulomb=0.0)),
             "UR5 position, TDC": SimConfig(robot=ur5, T=0.001, alpha=1.0, radius=0.1)}
    print("10 s runs, ms (min / median)")
    for name, config in cases.items():
        on = replace(config, physics="mujoco")
        taus = simulate(on).tau
        t = rounds({"loop": lambda c=on: simulate(c), "alone": lambda c=on, u=taus: alone(c, u),
                    "tdcsym": lambda c=config: simulate(c)})
        print(f"  {name:24s} on MuJoCo {t['loop'][0] * 1e3:7.1f} / {t['loop'][1] * 1e3:7.1f}   MuJoCo alone "
              f"{t['alone'][0] * 1e3:7.1f} / {t['alone'][1] * 1e3:7.1f}   tdcsym's plant {t['tdcsym'][0] * 1e3:6.1f} / "
              f"{t['tdcsym'][1] * 1e3:6.1f}   loop/alone (min) {ratio(t['loop'][0], t['alone'][0])}, "
              f"loop/tdcsym {ratio(t['loop'][0], t['tdcsym'][0])}")


if __name__ == "__main__":
    main()
