"""``python -m tdcsym.prove``: the command line (the paper, ``--derivation FILE``, ``--mutants``, ``--urdf``)."""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import asdict

from ..derivation import load
from ..kinematics import DEFAULT_TASK, TASKS
from . import __doc__ as _DOC
from .checks import _parse_only, run
from .mutation import cannot_fail, format_mutants, mutation_report
from .report import format_findings, format_table, markdown
from .steps import _paper


def _fail(msg: str) -> int:
    from tdcsym.cli import prog

    print(f"{prog('tdcsym.prove')}: error: {msg}", file=sys.stderr)
    return 2


def build_parser():
    """The command line's parser (``--help``, and the documentation's CLI reference, are generated from it)."""
    from tdcsym.cli import Parser, prog

    parser = Parser(prog=prog("tdcsym.prove"), description=_DOC.splitlines()[0],
                    epilog="Exit codes: 0 every step holds (and, with --mutants, every mutant is caught); 1 a step "
                           "failed, an entry cannot fail or a mutant survives; 2 a bad option or value (one line on "
                           "stderr, before the work).")
    parser.add_argument("--derivation", metavar="PATH_OR_MODULE", help="the derivation to check: a .py file or a "
                        "module holding DERIVATION (tdcsym.derivation.Derivation); default: the paper "
                        "(tdcsym.derivations)")
    parser.add_argument("--mutants", action="store_true", help="also mutate every entry (sign, scalar, dropped term, "
                        "factor order, t ↔ t−T, a condition's bound), re-check what reads it, and list the entries "
                        "that cannot fail")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, metavar="N",
                        help="with --mutants: processes (default: the number of cores)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument("--markdown", metavar="FILE", help="also write a Markdown report with LaTeX")
    parser.add_argument("--only", metavar="A-B", help="only equations numbered A to B (29-41, 5-, -7, 13)")
    parser.add_argument("--list", action="store_true", help="list the equations and exit")
    parser.add_argument("--no-instance", action="store_true", help="skip the 3-link instance checks")
    parser.add_argument("--urdf", metavar="FILE", help="instead: the instance checks for this robot (eq. (3), "
                        "Λ = D* where J is square, D SPD, Ḋ − 2C_mat skew, …), exactly at rational states")
    parser.add_argument("--tip", metavar="LINK", help="with --urdf: the chain's last link (default: its unique leaf)")
    parser.add_argument("--base", metavar="LINK", help="with --urdf: the chain's first link (default: the root)")
    parser.add_argument("--task", choices=TASKS, help=f"with --urdf: the task of J (default {DEFAULT_TASK}, as "
                        "everywhere: simulate, stability, codegen)")
    parser.add_argument("--points", type=int, default=3, metavar="N", help="with --urdf: rational states")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``python -m tdcsym.prove`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    args = build_parser().parse_args(argv)
    if args.urdf:
        return _main_urdf(args)
    if args.tip or args.base or args.task:
        return _fail("--tip, --base and --task need --urdf FILE")
    if args.jobs < 1:
        return _fail(f"--jobs must be at least 1, got {args.jobs}")
    try:
        derivation = _paper() if args.derivation is None else load(args.derivation)
    except ValueError as exc:
        return _fail(f"--derivation {exc}")
    EQUATIONS = derivation.equations
    try:
        keep = _parse_only(args.only)
    except ValueError as exc:
        return _fail(str(exc))
    if args.only and args.mutants:
        return _fail("--mutants mutates the whole derivation: drop --only")
    if args.only and not any(keep(n) for n in EQUATIONS):
        return _fail(f"--only {args.only!r} selects no equation")
    if args.markdown:
        folder = os.path.dirname(os.path.abspath(args.markdown))
        if os.path.isdir(args.markdown) or not os.path.isdir(folder) or not os.access(folder, os.W_OK):
            return _fail(f"--markdown {args.markdown!r}: not a writable file path")
    try:
        if args.list:  # the derivation checked (the paper's or --derivation's), columns as wide as their longest
            entries = list(derivation.equations.values())
            wide = [max(len(f"({e.number})") for e in entries), max(len(e.kind) for e in entries),
                    max(len(e.section) for e in entries)]
            for eq in entries:
                cells = (f"({eq.number})", eq.kind, eq.section)
                print("  ".join(c.ljust(w) for c, w in zip(cells, wide)) + f"  {eq.paper or eq.note}")
            return 0
        t0 = time.perf_counter()
        report = run(args.only, instance=not args.no_instance, derivation=derivation)
        found = mutation_report(derivation, instance=not args.no_instance, jobs=args.jobs) if args.mutants else None
        weak = cannot_fail(found, derivation) if found is not None else []
        if args.json:
            data = {"derivation": derivation.name, "source": derivation.source,
                    "results": [asdict(r) for r in report.results], "findings": report.findings,
                    "summary": report.summary(), "equations": report.tally()}
            if found is not None:
                data["mutants"] = [asdict(m) for m in found]
                data["cannot_fail"] = weak
            print(json.dumps(data, indent=1, default=str))
        else:
            if derivation is not _paper():
                print(f"{derivation.name}" + (f" — {derivation.source}" if derivation.source else ""))
            print(format_table(report))
            if report.findings:
                print(format_findings(report))
            if found is not None:
                print(format_mutants(found, derivation))
            print(f"\nGeneric steps hold for every n×n matrix, every n, wherever the inverses exist. "
                  f"({time.perf_counter() - t0:.1f} s)")
            print(report.summary())
        sys.stdout.flush()
    except BrokenPipeError:
        # the reader went away (e.g. | head): no traceback; the verdict is still the exit code
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except Exception as exc:  # the user's code (an instance model, a sampler) failed: one line, not a traceback
        if derivation is _paper():
            raise
        return _fail(f"--derivation {args.derivation!r}: {type(exc).__name__}: {exc}")
    if args.markdown:
        with open(args.markdown, "w", encoding="utf-8") as fh:
            fh.write(markdown(report))
    survivors = found is not None and any(m.outcome == "survives" for m in found)
    return 0 if not report.failed and not weak and not survivors else 1


def _main_urdf(args) -> int:
    """``--urdf``: the exact instance checks of one robot (``tdcsym.terms.exact_checks``), one row each."""
    from ..robot import Robot
    from ..terms import exact_checks

    if not 1 <= args.points <= 100:
        return _fail(f"--points must be between 1 and 100, got {args.points}")
    if args.markdown or args.only or args.list or args.no_instance or args.derivation or args.mutants:
        return _fail("--urdf takes only --tip, --base, --task, --points and --json")
    try:
        robot = Robot.from_urdf(args.urdf, base=args.base, tip=args.tip)
    except (ValueError, OSError) as exc:
        return _fail(f"--urdf {args.urdf!r}: {exc}")
    task = args.task or DEFAULT_TASK
    t0 = time.perf_counter()
    rows = exact_checks(robot, task, points=args.points)
    failed = sum(not ok for _, ok, _ in rows)
    # every check evaluates an identity exactly at random rational states: evidence (Schwartz–Zippel), not a proof
    word = f"checked exactly at {args.points} random rational states"
    summary = (f"{len(rows)} checks: {len(rows) - failed} {word} (Schwartz–Zippel), {failed} failed "
               f"({time.perf_counter() - t0:.1f} s; exact rational arithmetic, the robot's numbers read as the "
               "rationals they print as)")
    if args.json:
        print(json.dumps({"robot": robot.name, "joints": [j.name for j in robot.joints], "base": robot.base_name,
                          "tip": robot.tip_name, "task": task, "points": args.points,
                          "checks": [{"name": name, "status": "checked exactly" if ok else "failed", "detail": detail}
                                     for name, ok, detail in rows], "summary": summary}, indent=1))
        return 0 if not failed else 1
    print(f"{robot.name}: {robot.n} joints ({', '.join(j.name for j in robot.joints)}), {robot.base_name} → "
          f"{robot.tip_name}, {task} task")
    width = max(len(name) for name, _, _ in rows)
    for name, ok, detail in rows:
        print(f"  {name.ljust(width)}  {'checked exactly' if ok else 'FAILED'}  {detail}")
    print(summary)
    return 0 if not failed else 1
