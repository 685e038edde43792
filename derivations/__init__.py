"""The paper as data: one module per section, each equation written once (see ``base.Equation``).

``SECTIONS`` lists them in the paper's order; ``EQUATIONS`` maps a number ("13", "32a", "21≡27")
to its entry. Proofs (``tdcsym.prove``), notebooks and reports are generated from these.
"""

from . import model_dob, nonmodel_dob, operational_space, performance, robot_dynamics, stability, tdc
from .base import Equation, Section

SECTIONS: list[Section] = [robot_dynamics.section, operational_space.section, model_dob.section, nonmodel_dob.section,
                           tdc.section, stability.section, performance.section]
EQUATIONS: dict[str, Equation] = {e.number: e for s in SECTIONS for e in s.equations}

__all__ = ["EQUATIONS", "SECTIONS", "Equation", "Section"]
