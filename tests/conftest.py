import os
import sys
from pathlib import Path

# tests share one derivation cache (the CI sets TDCSYM_CACHE_DIR; locally a temp dir per session)
if "TDCSYM_CACHE_DIR" not in os.environ:
    import tempfile

    os.environ["TDCSYM_CACHE_DIR"] = tempfile.mkdtemp(prefix="tdcsym-test-cache-")
sys.path.insert(0, str(Path(__file__).parent))

# The longest files first: pytest-xdist (--dist loadfile) hands whole files to the workers in collection order, so
# a long file collected last runs alone at the end (the site's build executes every notebook: minutes).
_FIRST = ("test_site.py", "test_paper_checks.py", "test_stability.py")


def pytest_collection_modifyitems(config, items):
    rank = {name: k for k, name in enumerate(_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(_FIRST)))  # stable: the rest keeps its order
