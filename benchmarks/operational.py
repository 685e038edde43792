"""Λ, μ + p and J̄ inlined (one SX expression each, D refactored symbolically in each) against composed (calls of
the object's D, J, J̇, ``dynamics`` and a numeric LDLᵀ: ``compiled._composed``), on DH chains (#24, aim 2): the gcc
time of the three (composed: their callees included) and each call's time from a plain C loop (dlopen; the work
arrays sized by each function's ``_work``; q, q̇ changed every call; best of 7 rounds), and their agreement.
``compiled.COMPOSE_FROM`` (D's instructions) is where a chain switches.

Run: ``python benchmarks/operational.py [--joints 12 24]`` (n = 24: about two minutes of gcc).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from tdcsym import compiled

sys.path.insert(0, str(Path(__file__).resolve().parent))
from forward_dynamics import compile_timed  # noqa: E402
from growth import chain  # noqa: E402
from robots import build_call_loop, call_ns  # noqa: E402

NAMES = ("Lambda", "task_bias", "J_bar")



def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--joints", type=int, nargs="+", default=[12, 24])
    a = ap.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="tdcsym_op_"))
    loop = build_call_loop(folder)
    threshold = compiled.COMPOSE_FROM
    for n in a.joints:
        robot = chain(n)
        compiled.COMPOSE_FROM = 10**12
        inline = {k: compiled.robot_functions(robot)[k] for k in NAMES}
        compiled.COMPOSE_FROM = 0
        composed = {k: compiled.robot_functions(robot)[k] for k in NAMES}
        compiled.COMPOSE_FROM = threshold
        so_i, t_i = compile_timed(list(inline.values()), folder, f"inline{n}")
        so_c, t_c = compile_timed(list(composed.values()), folder, f"composed{n}")
        print(f"n = {n}: gcc for the three inlined {t_i:.1f} s, composed {t_c:.1f} s (callees included)")
        q, qd = np.linspace(-1, 1, n), np.linspace(0.5, -0.3, n)
        for k in NAMES:
            ns = [call_ns(loop, so, k, n, 20000) for so in (so_i, so_c)]
            args = (q, qd)[:inline[k].n_in()]
            x, y = np.asarray(inline[k](*args)), np.asarray(composed[k](*args))
            print(f"   {k:9s} per call: inlined {ns[0]:8.0f} ns, composed {ns[1]:8.0f} ns ({ns[1] / ns[0]:.2f}×); "
                  f"largest difference {np.abs(x - y).max() / np.abs(x).max():.1e} (relative)", flush=True)


if __name__ == "__main__":
    main()
