"""tdcsym: symbolic derivation and verification of TDC and DOB for manipulators in Cartesian space.

Architecture, in the order data flows: ``params`` and ``robot`` (any serial chain: URDF, DH, Table 1) →
``ring`` and ``model`` (the arm's exact dynamics, eqs. 1–4), ``kinematics`` and ``terms`` (any robot) →
``algebra`` and ``derivations/`` (proofs, eqs. 1–42) → ``prove`` (the report) → ``casadi_backend``
and ``compiled`` (code generation, ``numeric``) → ``control`` and ``simulator`` (``simulate``) → ``stability``
(the sampled-data test) → ``sweep`` (maps) → ``paper_checks/`` (the paper's tables).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("tdcsym")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+source"

from .errors import SingularConfigurationError
from .model import SymbolicArm, derive, parameter_symbols
from .params import ArmParameters
from .robot import DHLink, Robot

__all__ = [
    "ArmParameters",
    "DHLink",
    "Robot",
    "SingularConfigurationError",
    "SymbolicArm",
    "derive",
    "parameter_symbols",
    "__version__",
]

# The compiled and simulation layers load on first use: they build on derivations/, which itself
# builds on tdcsym.algebra, so importing them here would make the package import circular.
_LAZY = {"NumericArm": "compiled", "NumericRobot": "compiled", "numeric": "compiled", "SimConfig": "simulator",
         "SimResult": "simulator",
         "simulate": "simulator", "simulate_many": "simulator"}
__all__ += list(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        from importlib import import_module

        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'tdcsym' has no attribute {name!r}")
