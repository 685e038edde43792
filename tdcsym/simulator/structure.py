"""The seam between the simulator, the lanes, the stability test and the sweeps: a configuration's ``Structure``
(what its compiled code depends on), its layouts and the key of everything generated from it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..build import CODE_HASH
from ..control import MODEL_BASED
from ..robot import Robot
from ..terms import task_size
from .config import SimConfig
from .layout import NO_EXTRAS, LoopExtras, _layouts


@dataclass(frozen=True)
class Structure:
    """What the compiled code depends on (hashable: the key of the compiled objects, and the seam between the
    loop, the lanes, the stability test and the sweeps). T, the sub-step count, the run length, gains, α*, k_T,
    the trajectory, the disturbances' and the noise's samples are runtime inputs."""

    controller: str
    """The law (``SimConfig.controller``)."""
    accel: str
    """How Ẍ(t−T) is estimated (``SimConfig.accel``)."""
    memory: str
    """The F(t−T) the law remembers (``SimConfig.memory``)."""
    plant: Robot
    """The plant (``SimConfig.plant``: the paper's arm is ``Robot.from_params``)."""
    model: Robot | None
    """The model-based laws' nominal model (the plant with every mass scaled by 1 + the mass error), or None."""
    kT_on: str
    """Where k_T acts (``SimConfig.kT_on``)."""
    task: str
    """``"position"`` or ``"pose"``."""
    bound: bool
    """Whether the loop computes the bound (41) along the run."""
    extras: LoopExtras = NO_EXTRAS
    """The disturbances, noise, payload, delay and filter the loop carries."""
    isotropic: bool = False
    """D̄* = α*I and K_T = k_T I (the paper's case): the bound's matrix is then symmetric, and one symmetric
    eigenproblem gives ‖A‖₂ = ρ(A)."""


def structure_of(config: SimConfig) -> Structure:
    """The ``Structure`` of ``config``: the laws, the options that change the graph, the plant, the controller's
    model, the task and the loop's extras."""
    plant = config.plant
    model = plant.scaled(1 + config.mass_error) if config.controller in MODEL_BASED else None
    alpha, kT = config.alpha_vector, config.kT_torque
    isotropic = bool(config.bound and np.all(alpha == alpha[0]) and np.all(kT == kT[0]))  # only the bound reads it
    return Structure(config.controller, config.accel, config.memory, plant, model, config.kT_on, config.task,
                     config.bound, config.extras, isotropic)


def layouts(structure: Structure) -> dict:
    """The state, outputs, parameters and references of the loop of ``structure`` (``layout._layouts``)."""
    return _layouts(structure.plant.n, task_size(structure.task), structure.bound, structure.extras)


def structure_key(structure: Structure, *tags) -> str:
    """The cache key of code generated from ``structure`` (``tags`` name what is generated: lanes, Jacobians)."""
    s = structure
    return "|".join(map(str, (*tags, CODE_HASH, s.plant.digest(), (s.controller, s.accel, s.memory),
                              (s.kT_on, s.task, s.bound, s.extras, s.isotropic), s.model.digest() if s.model else "")))
