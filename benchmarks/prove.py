"""Time of ``python -m tdcsym.prove`` per section, cold (empty derivation cache) and warm, in one process run each.

Run: ``python benchmarks/prove.py``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict

CODE = """
import time, json
t0 = time.perf_counter()
from tdcsym.prove import run
t1 = time.perf_counter()
report = run()
t2 = time.perf_counter()
per = {}
for r in report.results:
    per[r.section] = per.get(r.section, 0.0) + r.seconds
print(json.dumps({"import": t1 - t0, "run": t2 - t1, "sections": per, "summary": report.summary()}))
"""


def main() -> None:
    import json

    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "TDCSYM_CACHE_DIR": tmp}
        for label in ("cold", "warm"):
            t0 = time.perf_counter()
            out = subprocess.run([sys.executable, "-c", CODE], env=env, capture_output=True, text=True, check=True)
            wall = time.perf_counter() - t0
            data = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"{label}: {wall:.2f} s wall (imports {data['import']:.2f} s, checks {data['run']:.2f} s) — "
                  f"{data['summary']}")
            sections = defaultdict(float, data["sections"])
            for name, seconds in sorted(sections.items(), key=lambda kv: -kv[1]):
                print(f"    {name:32s} {seconds:6.2f} s")


if __name__ == "__main__":
    main()
