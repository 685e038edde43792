import os
import sys
from pathlib import Path

# tests share one derivation cache (the CI sets TDCSYM_CACHE_DIR; locally a temp dir per session)
if "TDCSYM_CACHE_DIR" not in os.environ:
    import tempfile

    os.environ["TDCSYM_CACHE_DIR"] = tempfile.mkdtemp(prefix="tdcsym-test-cache-")
sys.path.insert(0, str(Path(__file__).parent))

# The longest files first: pytest-xdist (--dist loadfile --no-loadscope-reorder) hands whole files to the workers
# in collection order, so a long file collected last would run alone at the end (notebook 08, the site's build:
# minutes); its own reordering sorts by the number of tests, which put the long ones last.
_FIRST = ("08_where_tdc_goes_unstable.ipynb", "test_paper_checks.py", "test_site.py", "test_stability.py",
          "test_codegen.py", "test_prove.py", "test_hardening.py", "test_disturbance.py", "test_robots.py",
          "10_disturbances_and_noise.ipynb", "11_an_independent_plant_mujoco.ipynb")


def pytest_collection_modifyitems(config, items):
    rank = {name: k for k, name in enumerate(_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(_FIRST)))  # stable: the rest keeps its order
