"""``python -m tdcsym.simulate``: one closed-loop run from the command line (see ``tdcsym.simulator``).

Kept apart from the implementation so that the package attribute ``tdcsym.simulate`` stays the function
``simulate(config)``: imported (``import tdcsym.simulate``), this module leaves the function in its place in
``sys.modules``, and the import system binds the package attribute to what is there (a module may replace itself
in ``sys.modules``; ``importlib`` returns that object).
"""

import sys

from tdcsym.simulator import main, simulate

if __name__ == "__main__":
    sys.exit(main())
else:
    sys.modules[__name__] = simulate
