"""``python -m tdcsym.docs --out DIR``: build the documentation site (see ``tdcsym.docs``)."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def build_parser():
    """The parser of ``python -m tdcsym.docs`` (``--help`` and the site's own CLI reference)."""
    from ..cli import command

    ap = command("tdcsym.docs",
                 "Build the documentation site (guide, CLI and API reference, the paper's equations, "
                 "every notebook executed) with mkdocs in strict mode: a broken reference, a missing page "
                 "or a failing notebook fails the build. Open DIR/index.html, or serve DIR "
                 "(python -m http.server -d DIR).",
                 "Exit codes: 0 built; 1 the build failed (the first reason on stderr); 2 a bad option or "
                 "value, before the work.")
    ap.add_argument("--out", type=Path, required=True, metavar="DIR",
                    help="the site's folder: new, empty, or a site built before (it is emptied)")
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), metavar="N",
                    help="notebooks executed at once")
    ap.add_argument("--no-notebooks", dest="notebooks", action="store_false",
                    help="leave the notebooks out (the guide, CLI and API pages only; seconds instead of minutes)")
    ap.add_argument("--notebook", dest="only", action="append", default=[], metavar="STEM",
                    help="execute only this notebook (its file name without .ipynb; repeatable), the others left out")
    ap.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run ``python -m tdcsym.docs`` with ``argv``; returns the exit code."""
    from ..cli import UsageError, guard
    from .build import BuildError, build, check_out, select_notebooks, source_root

    ap = build_parser()
    a = ap.parse_args(argv)

    def work() -> int:
        if a.jobs < 1:
            raise UsageError(f"--jobs must be at least 1, got {a.jobs}")
        if a.only and not a.notebooks:
            raise UsageError("give --notebook or --no-notebooks, not both")
        try:  # every check before the work: the sources, the output folder, the notebooks named
            select_notebooks(source_root(), a.only or a.notebooks)
            check_out(a.out.resolve())
        except BuildError as err:
            raise UsageError(str(err)) from None
        try:
            build(a.out, jobs=a.jobs, notebooks=a.only or a.notebooks, progress=not a.quiet)
        except BuildError as err:
            print(f"{ap.prog}: error: {err}", file=sys.stderr)
            return 1
        return 0

    return guard(ap.prog, work)


if __name__ == "__main__":
    sys.exit(main())
