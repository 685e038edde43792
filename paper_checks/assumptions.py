"""What the paper leaves unspecified, the candidates for each, and how a table cell becomes a SimConfig.

One ``Assumptions`` instance is used for every table; ``CANDIDATES`` lists the alternatives that
``decide`` weighs on evidence and that the sensitivity analysis re-runs.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from tdcsym import ArmParameters, SimConfig, SimResult
from tdcsym.simulator import CHATTER_LIMIT, p_error

CHATTER_THRESHOLD = CHATTER_LIMIT  # the simulator's verdict threshold (mean |Δτ| / τ_max per sample)


@dataclass(frozen=True)
class Assumptions:
    """One documented reading of the paper's simulation set-up (defaults: the pre-evidence baseline)."""

    mass_model: str = "rod"
    """``"rod"`` or ``"point"`` (Table 1 does not say)."""
    normal: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """The circle plane's normal."""
    period: float = 10.0
    """The circle's period (s)."""
    accel: str = "difference"
    """How Ẍ(t−T) is estimated (``SimConfig.accel``)."""
    memory: str = "commanded"
    """The F(t−T) remembered (``SimConfig.memory``)."""
    plant_dt: float = 1e-4
    """The plant's RK4 step (s)."""
    metric: str = "every"
    """(42) over ``"every"`` control sample, on a 10 ms ``"grid"``, or the ``"mean"`` with 1/N."""
    kT_placement: str = "torque"
    """Where k_T acts: ``"torque"`` (τ = k_T JᵀF), ``"feedback"`` (k_T scales K_P, K_D) or ``"command"`` (on V, 27k)."""
    pd_T: float = 0.001
    """The sampling time of the PD table (s)."""
    center: str = "start"
    """``"start"`` (X0 on the circle) or ``"X0"`` (the circle centred at X0)."""

    def config(self, controller: str, T: float, alpha: float, kT: float) -> SimConfig:
        """The simulation of one table cell under this reading.

        Args:
            controller: the law.
            T: the sampling time (s).
            alpha: α*.
            kT: k_T.
        """
        gains = dict(Kp=100.0, Kd=20.0)
        if self.kT_placement == "feedback":
            gains = dict(Kp=100.0 * kT, Kd=20.0 * kT)
            kT = 1.0
        elif self.kT_placement == "command" and controller == "tdc":
            gains["kT_on"] = "command"  # PD reads the same under both: τ = k_T Jᵀ(K_P e + K_D ė)
        plant_dt = min(self.plant_dt, T)
        params = ArmParameters(mass_model=self.mass_model)
        center = None if self.center == "start" else _X0
        return SimConfig(controller=controller, T=T, alpha=alpha, kT=kT, period=self.period,
                         normal=self.normal, accel=self.accel, memory=self.memory, plant_dt=plant_dt,
                         center=center, params=params, **gains)

    def value(self, res: SimResult) -> float | None:
        """The number to set beside the paper's: (42) as this reading computes it; None = 'Unstable'
        (the simulator's verdict: diverged, > 0.5 m off, too fast or singular).

        The metric needs no new simulation: "every" is ``rms_paper``, "grid" sums the same squared
        errors on the 10 ms grid only, "mean" is the true RMS.

        Args:
            res: the cell's run.
        """
        if not res.stable:
            return None
        if self.metric == "mean":
            return res.rms
        every = max(1, round(0.01 / res.config.T)) if self.metric == "grid" else 1
        return p_error(np.linalg.norm((res.X_d - res.X)[::every], axis=1))  # (42), from its entry


def follows(res: SimResult) -> bool:
    """The paper's 'the robot can follow the circular trajectory' (Table 7's lower limit): the simulator's own
    ``SimResult.follows`` (stable, every error within ``SimConfig.tolerance``, a quarter of the radius), the same
    rule its "tracks" / "drifts" verdicts use.

    Args:
        res: the run.
    """
    return res.follows


def chatters(res: SimResult) -> bool:
    """The simulator's verdict: a stable run that chatters or sits saturated does not 'track'.

    Args:
        res: the run.
    """
    return res.verdict in ("chatters", "saturated")


_X0 = (0.3, 0.3, 0.5)  # fk(q0), Sec. V.A

CANDIDATES: dict[str, list] = {
    "mass_model": ["rod", "point"],
    "normal": [(1.0, 1.0, 1.0), (1.0, -1.0, 0.0), (0.0, 0.0, 1.0)],
    "period": [10.0, 2.5, 5.0, 7.5, 20.0],
    "accel": ["difference", "exact"],
    "memory": ["commanded", "applied"],
    "plant_dt": [1e-4, 1e-3],
    "metric": ["every", "grid", "mean"],
    "kT_placement": ["torque", "feedback", "command"],
    "pd_T": [0.001, 0.01],
    "center": ["start", "X0"],
}

WHY = {
    "mass_model": "rods (m l²/12) or point masses at the link ends: the paper gives masses and lengths only",
    "normal": "'a circle … configured in the xyz-plane so that the robot is controlled in all the axes'",
    "period": "the time for one turn is not given",
    "accel": "Ẍ(t−T): 'measured by sensors or estimated by suitable filters'",
    "memory": "what F(t−T) is when the torque saturates at ±50 Nm",
    "plant_dt": "the plant integrator (RK4 at 0.1 ms, or one RK4 step per 1 ms sample)",
    "metric": "(42) has no 1/N; over which samples is it summed?",
    "kT_placement": "'torque constant K_T = k_T I': on the torque (τ = K_T JᵀF), as a feedback gain, or on the "
                    "commanded acceleration (27k)",
    "pd_T": "the PD runs' sampling time",
    "center": "'initially located at X0' … 'a circular trajectory with a radius of 0.2m': X0 on it, or its centre?",
}

# items that shape the k_T = 1 tables together: searched jointly (metric costs no simulation)
JOINT = ("mass_model", "normal", "period", "accel", "metric")

# the reading of k_T is decided jointly with the items it interacts with, on every table that varies
# k_T (and on Tables 3 and 5, which it leaves alone: k_T = 1)
KT_JOINT = ("kT_placement", "period", "mass_model", "metric")
KT_TABLES = ("table2", "table4", "table6", "table8", "table9")

# which tables are evidence for which item (Tables 3 and 5, the k_T = 1 cases, unless k_T itself matters)
EVIDENCE = {"kT_placement": KT_TABLES + ("table3", "table5"), "pd_T": ("table2",)}
DEFAULT_EVIDENCE = ("table3", "table5")


# the reduced run (the test suite) weighs fewer candidates: every structure it meets is compiled once
REDUCED = {"period": [10.0, 5.0], "normal": [(1.0, 1.0, 1.0), (0.0, 0.0, 1.0)]}


def options(item: str, reduced: bool = False) -> list:
    """The candidates of ``item`` weighed by a run (all of them, or fewer in a reduced run)."""
    return REDUCED.get(item, CANDIDATES[item]) if reduced else CANDIDATES[item]


def with_choice(a: Assumptions, item: str, value) -> Assumptions:
    """The reading ``a`` with ``item`` set to ``value`` (one candidate weighed)."""
    return replace(a, **{item: value})
