"""tdcsym: symbolic derivation and verification of TDC and DOB for manipulators in Cartesian space.

Architecture, in the order data flows: ``params`` and ``model`` (symbolic dynamics, eqs. 1–4) →
``algebra`` and ``derivations/`` (proofs, eqs. 1–42) → ``prove`` (the report).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("tdcsym")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+source"

from .errors import SingularConfigurationError
from .model import SymbolicArm, derive, parameter_symbols
from .params import ArmParameters

__all__ = [
    "ArmParameters",
    "SingularConfigurationError",
    "SymbolicArm",
    "derive",
    "parameter_symbols",
    "__version__",
]

from .compiled import NumericArm, numeric  # noqa: E402
from .simulator import SimConfig, SimResult, simulate, simulate_many  # noqa: E402

__all__ += ["NumericArm", "numeric", "SimConfig", "SimResult", "simulate", "simulate_many"]
