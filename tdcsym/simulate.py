"""``python -m tdcsym.simulate``: one closed-loop run from the command line (see ``tdcsym.simulator``).

Kept apart from the implementation so that the package attribute ``tdcsym.simulate`` stays the
function ``simulate(config)``.
"""

import sys

from tdcsym.simulator import main

if __name__ == "__main__":
    sys.exit(main())
