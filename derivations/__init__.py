"""The paper as data, written with ``tdcsym.derivation``: one module per section, each equation once.

``SECTIONS`` lists them in the paper's order; ``EQUATIONS`` maps a number ("13", "32a", "21≡27")
to its entry; ``PAPER`` is the whole ``Derivation`` (with the 3-link arm as its instance model and the
arm's claims, the lemmas and the findings as its extras: data, each check named for ``tdcsym.prove``, which
decides them). Proofs (``tdcsym.prove``), notebooks and reports are generated from these.
"""

from __future__ import annotations

import functools
import random

from tdcsym.derivation import Derivation, InstanceModel

from . import delay, model_dob, nonmodel_dob, operational_space, performance, robot_dynamics, stability, tdc
from .base import SYMBOLS, Equation, Section

SECTIONS: list[Section] = [robot_dynamics.section, operational_space.section, model_dob.section, nonmodel_dob.section,
                           tdc.section, stability.section, delay.section, performance.section]
EQUATIONS: dict[str, Equation] = {e.number: e for s in SECTIONS for e in s.equations}


def _arm_values(rng: random.Random, free: dict) -> dict:
    from .arm import instance_values  # the arm's symbolic model loads only when an instance check runs

    return instance_values(rng, free)


@functools.cache
def _extras() -> dict:
    from .arm import ARM_EVIDENCE, CLAIMS
    from .findings import FINDINGS
    from .lemmas import CLAIMS as LEMMAS
    from .lemmas import LEMMA_EVIDENCE

    return {"checks": CLAIMS, "check_evidence": ARM_EVIDENCE, "lemmas": LEMMAS, "lemma_evidence": LEMMA_EVIDENCE,
            "findings": FINDINGS}


PAPER = Derivation("jung-lee", SECTIONS, SYMBOLS,
                   source="S. Jung and J. W. Lee, Similarity analysis between a nonmodel-based disturbance "
                          "observer and a time-delayed controller for robot manipulators in Cartesian space",
                   instance=InstanceModel("3-link arm", 3, _arm_values), extras=_extras)

__all__ = ["EQUATIONS", "PAPER", "SECTIONS", "Equation", "Section"]
