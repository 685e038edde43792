import os
import sys
from pathlib import Path

# tests share one derivation cache (the CI sets TDCSYM_CACHE_DIR; locally a temp dir per session)
if "TDCSYM_CACHE_DIR" not in os.environ:
    import tempfile

    os.environ["TDCSYM_CACHE_DIR"] = tempfile.mkdtemp(prefix="tdcsym-test-cache-")
sys.path.insert(0, str(Path(__file__).parent))
