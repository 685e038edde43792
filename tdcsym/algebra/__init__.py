"""Deciding identities between matrices with inverses, for every size (``prove``).

Layout: ``symbols`` (typed symbols, shapes, ``inv``, ``transpose``) → ``completion`` (the engine:
noncommutative Gröbner completion with cofactors) → ``prover`` (``prove``, ``Verdict``, ``Rule``);
``certificate`` re-checks the engine's certificates and ``models`` builds counterexamples, both
sharing no code with the engine.
"""

from .completion import Budget, Certificate
from .models import EXACT, Backend, evaluate, find_model, random_value
from .prover import Rule, Verdict, normal, prove, relation, rewrite
from .symbols import I, Letter, ShapeError, inv, matrices, scalars, shape, shape_of, transpose, vectors

__all__ = ["EXACT", "I", "Backend", "Budget", "Certificate", "Letter", "Rule", "ShapeError", "Verdict",
           "evaluate", "find_model", "inv", "matrices", "normal", "prove", "random_value", "relation", "rewrite",
           "scalars", "shape", "shape_of", "transpose", "vectors"]
