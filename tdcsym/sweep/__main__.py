"""``python -m tdcsym.sweep``: the command line lives in ``tdcsym.sweep.cli``, so that what is sent to worker
processes (``tdcsym.sweep.execute.run_chunk``) is importable there, never a function of ``__main__``."""

import sys

from tdcsym.sweep.cli import main

sys.exit(main())
