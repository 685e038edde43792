"""``python -m tdcsym.prove``: every equation (1)–(42) of the paper — or of your derivation — checked, step by step.

Layout (one idea per module, data flowing down): ``report`` (rows, tally, text) → ``steps`` (the generic level) →
``instance`` (the instance level, equivalence checks) → ``checks`` (``run``: all of a derivation) → ``mutation``
(every entry can fail) → ``cli``.

Levels: ``generic`` — the step in the free algebra of n×n matrices (holds for every n, wherever
the inverses exist; ``tdcsym.algebra``); ``instance`` — the same step with the actual 3-link arm's
D*(q), H*(q, q̇) (Table 1, rods) at exact-rational states; ``arm`` — properties of the arm's
symbolic model (eqs. 1–4); ``lemma`` — the mathematics behind (41), (42).

Instance checks evaluate both sides exactly at 3 random rational points where every cited
hypothesis holds (the eliminated signals are computed from their rules). That is conclusive here
because the generic proof already covers every matrix: the instance check confirms the arm's
terms are well-typed and invertible where the step needs it, and, as a check on its own, a false
rational identity of degree d passes at a random point of a set of size S with probability
≤ d/S (Schwartz–Zippel), so at 3 points with S ~ 10³ a false pass is negligible.
"""

from .checks import citations, dependents, run
from .cli import main
from .instance import (
    ArmPoint,
    InstancePoint,
    arm_points,
    check_instance,
    equivalent_numerically,
    instance_points,
    same_equation_numerically,
)
from .mutation import Mutant, cannot_fail, format_mutants, mutants, mutation_report, refute_mutants
from .report import EVIDENCE, STATUS_OK, Report, StepResult, format_findings, format_table, markdown
from .steps import check_condition, check_generic, rules_for

__all__ = ["EVIDENCE", "STATUS_OK", "ArmPoint", "InstancePoint", "Mutant", "Report", "StepResult", "arm_points",
           "cannot_fail", "check_condition", "check_generic", "check_instance", "citations", "dependents",
           "equivalent_numerically", "format_findings", "format_mutants", "format_table", "instance_points", "main",
           "markdown", "mutants", "mutation_report", "refute_mutants", "rules_for", "run", "same_equation_numerically"]
