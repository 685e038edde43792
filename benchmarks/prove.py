"""The proof run, cold and warm, and the engine beside its baseline.

1. ``python -m tdcsym.prove``'s checks per section, cold (empty derivation cache) and warm, each in a
   fresh process.
2. Every generic step of the paper decided by the completion engine (``tdcsym.algebra``) and by the
   first engine, one-way rewriting (``benchmarks/baselines/rewriting.py``), in one process, in
   interleaved rounds: per section min and median seconds, the ratio, and the completion's size
   (rules, reductions, S-pairs) — plus push-through and Woodbury, which the baseline cannot decide.

Run: ``python benchmarks/prove.py [--rounds 5]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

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


def whole_run() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "TDCSYM_CACHE_DIR": tmp}
        for label in ("cold", "warm"):
            t0 = time.perf_counter()
            out = subprocess.run([sys.executable, "-c", CODE], env=env, capture_output=True, text=True, check=True)
            wall = time.perf_counter() - t0
            data = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"{label}: {wall:.2f} s wall (imports {data['import']:.2f} s, checks {data['run']:.2f} s) — "
                  f"{data['summary']}")
            for name, seconds in sorted(defaultdict(float, data["sections"]).items(), key=lambda kv: -kv[1]):
                print(f"    {name:32s} {seconds:6.2f} s")


def engines(rounds: int) -> None:
    sys.path.insert(0, str(Path(__file__).parent))
    import sympy as sp
    from baselines import rewriting as old

    from tdcsym.algebra import I, Letter, inv, matrices, prove
    from tdcsym.derivations import EQUATIONS
    from tdcsym.prove import rules_for

    steps = [e for e in EQUATIONS.values() if e.kind in ("identity", "approximation") and e.uses]
    for e in steps:  # the baseline keeps shapes in a registry: declare the typed letters there
        for r in rules_for(e, EQUATIONS):
            for x in (sp.sympify(r.expr).free_symbols | {r.atom} | sp.sympify(e.lhs - e.rhs).free_symbols):
                if isinstance(x, Letter):
                    old._SHAPES[x] = "vector" if x.cols == 1 else "matrix"
    cases = [(e.section, e.lhs, e.rhs, rules_for(e, EQUATIONS)) for e in steps]
    times: dict = defaultdict(lambda: {"new": [], "old": []})
    stats: dict = defaultdict(lambda: defaultdict(int))
    verdicts = {"new": defaultdict(int), "old": defaultdict(int)}
    for k in range(rounds):
        for who in (("new", "old") if k % 2 == 0 else ("old", "new")):
            per = defaultdict(float)
            for section, lhs, rhs, rules in cases:
                t0 = time.perf_counter()
                if who == "new":
                    v = prove(lhs, rhs, rules)
                    if k == 0:
                        for key in ("rules", "reductions", "pairs"):
                            stats[section][key] += v.stats[key]
                else:
                    v = old.prove(lhs, rhs, [old.Rule(r.atom, r.expr, r.label) for r in rules])
                per[section] += time.perf_counter() - t0
                if k == 0:
                    verdicts[who][v.holds] += 1
            for section, s in per.items():
                times[section][who].append(s)
    print(f"\ngeneric steps ({len(cases)}), {rounds} interleaved rounds, seconds per section:")
    print(f"    {'section':32s} {'completion min/med':>20s} {'rewriting min/med':>20s} {'ratio (med)':>12s}"
          "   rules reductions pairs")
    for section, t in times.items():
        n, o = t["new"], t["old"]
        print(f"    {section:32s} {min(n):9.4f}/{statistics.median(n):.4f} {min(o):9.4f}/{statistics.median(o):.4f} "
              f"{statistics.median(n) / statistics.median(o):11.2f}x   {stats[section]['rules']:5d} "
              f"{stats[section]['reductions']:10d} {stats[section]['pairs']:5d}")
    tot_n = sum(statistics.median(t["new"]) for t in times.values())
    tot_o = sum(statistics.median(t["old"]) for t in times.values())
    print(f"    {'all':32s} {tot_n:20.4f} {tot_o:20.4f} {tot_n / tot_o:11.2f}x  (completion / rewriting; "
          ">1 = the completion is slower)")
    print(f"    verdicts: completion {dict(verdicts['new'])}, rewriting {dict(verdicts['old'])}")
    A, B, C, D = matrices("A B C D")
    for name, lhs, rhs in (("push-through", inv(I + A * B) * A, A * inv(I + B * A)),
                           ("Woodbury", inv(A + B * C * D),
                            inv(A) - inv(A) * B * inv(inv(C) + D * inv(A) * B) * D * inv(A))):
        for x in (A, B, C, D):
            old._SHAPES[x] = "matrix"
        ts = []
        for _ in range(rounds):
            t0 = time.perf_counter()
            v = prove(lhs, rhs)
            ts.append(time.perf_counter() - t0)
        o = old.prove(lhs, rhs)
        print(f"    {name}: completion {v.holds} in {min(ts) * 1e3:.1f}/{statistics.median(ts) * 1e3:.1f} ms "
              f"(min/median; {v.stats['rules']} rules, {v.stats['reductions']} reductions); rewriting: {o.holds}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    whole_run()
    engines(args.rounds)


if __name__ == "__main__":
    main()
