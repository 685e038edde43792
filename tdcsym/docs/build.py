"""Build the site: a scratch copy of ``docs/`` completed with the generated pages, then mkdocs in strict mode.

Generated at every build, never committed: the CLI reference (from the parsers), the paper's equations (from
``derivations/``), the API reference (from the docstrings), the notebooks (executed). Math is typeset by the MathJax
that ``jupyter-server-mathjax`` ships (copied into the site): the site loads nothing from outside. Strict: a
warning of mkdocs or mkdocstrings (a broken link or cross-reference, a page missing from the navigation, a
docstring that does not parse), or a notebook that raises, fails the build.
"""

from __future__ import annotations

import logging
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import yaml

__all__ = ["BuildError", "build", "check_out", "package_view", "select_notebooks", "source_root"]


class BuildError(RuntimeError):
    """The site could not be built (the message says why: a warning of the strict build, a notebook, a source)."""


def source_root() -> Path:
    """The checkout that holds ``mkdocs.yml``, ``docs/`` and ``notebooks/`` beside the package.

    Raises:
        BuildError: the package is installed without its sources (not from a checkout).
    """
    import tdcsym

    root = Path(tdcsym.__file__).resolve().parent.parent
    missing = [p for p in ("mkdocs.yml", "docs", "notebooks", "README.md") if not (root / p).exists()]
    if missing:
        raise BuildError(f"no {', '.join(missing)} in {root}: the documentation builds from a source checkout "
                         "(pip install -e .)")
    return root


def select_notebooks(root: Path, notebooks: bool | Sequence[str]) -> tuple[list[Path], list[Path]]:
    """(every notebook of ``root``, those to execute): all, none, or those named by their stems.

    Args:
        root: the sources' folder.
        notebooks: ``True``, ``False`` or stems.

    Raises:
        BuildError: a named notebook does not exist.
    """
    every = sorted((root / "notebooks").glob("*.ipynb"))
    if notebooks is True or notebooks is False:
        return every, every if notebooks else []
    missing = sorted(set(notebooks) - {p.stem for p in every})
    if missing:
        raise BuildError(f"--notebook {missing[0]!r}: no such notebook (one of {', '.join(p.stem for p in every)})")
    return every, [p for p in every if p.stem in notebooks]


def check_out(out: Path) -> None:
    """Refuse an output folder that holds anything but a site built before (mkdocs empties the folder it builds
    into: a wrong ``--out`` must not delete a user's files).

    Raises:
        BuildError: ``out`` is a file, or a folder with other contents.
    """
    if out.exists() and not out.is_dir():
        raise BuildError(f"--out {out}: is a file, not a folder")
    if out.is_dir() and any(out.iterdir()) and not ((out / "index.html").is_file()
                                                     and (out / "search" / "search_index.json").is_file()):
        raise BuildError(f"--out {out}: holds files that are not a site built here (the build empties it); give a "
                         "new or empty folder")


def package_view(stage: Path) -> Path:
    """A copy of the package's sources laid out as installed (``derivations/`` and ``paper_checks/`` inside
    ``tdcsym/``), for mkdocstrings' static reading (griffe resolves symbolic links back to the checkout, where the
    two folders are not inside the package). Returns the folder to search (it holds ``tdcsym/``).

    Args:
        stage: the scratch folder the copy goes into.
    """
    import tdcsym
    import tdcsym.derivations
    import tdcsym.paper_checks

    view = stage / "src"
    for package in (tdcsym, tdcsym.derivations, tdcsym.paper_checks):
        source = Path(package.__file__).parent
        target = view.joinpath(*package.__name__.split("."))
        for path in source.rglob("*.py"):
            if "__pycache__" not in path.parts:
                link = target / path.relative_to(source)
                link.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(path, link)
    return view


class _Warnings(logging.Handler):
    """mkdocs' own log lines on stderr; each warning also kept, to be named in the error."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.warnings: list[str] = []

    def emit(self, record):
        text = record.getMessage()
        if record.levelno >= logging.WARNING:
            self.warnings.append(text)
            print(f"  {record.levelname}: {text}", file=sys.stderr)


def build(out: Path, jobs: int = 2, notebooks: bool | Sequence[str] = True, progress: bool = True,
          root: Path | None = None) -> Path:
    """Build the documentation site into ``out``.

    Args:
        out: the site's folder: created, or replaced if it holds a site built before, once the build succeeded
            (a failed build leaves it as it was); open ``out/index.html``.
        jobs: notebooks executed at once.
        notebooks: execute and include the notebooks: all (``True``), none (``False``: the guide, CLI and API pages
            only, fast) or those named (their stems, e.g. ``["04_stability"]``); the others' pages say so.
        progress: say each stage on stderr.
        root: the folder with ``mkdocs.yml``, ``docs/``, ``notebooks/`` and ``README.md`` (default: the checkout
            beside the package, ``source_root()``).

    Returns:
        ``out``.

    Raises:
        BuildError: a warning of the strict build, a notebook that raised or does not exist, or no sources to build
            from.
    """
    from mkdocs.commands.build import build as mkdocs_build
    from mkdocs.config import load_config
    from mkdocs.exceptions import MkDocsException

    from ..derivations import PAPER
    from .api import api_pages
    from .cli_reference import cli_reference
    from .equations import equations_page, expand_equations
    from .notebooks import NotebookError, execute_notebooks

    def say(text: str) -> None:
        if progress:
            print(f"tdcsym.docs: {text}", file=sys.stderr, flush=True)

    import jupyter_server_mathjax

    root = Path(root) if root is not None else source_root()
    out = Path(out).resolve()
    check_out(out)
    every, chosen = select_notebooks(root, notebooks)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="tdcsym-docs-") as tmp:
        stage = Path(tmp)
        docs = stage / "docs"
        shutil.copytree(root / "docs", docs)
        for page in docs.rglob("*.md"):  # the guide's <!-- eq N --> marks, from the entries
            try:
                page.write_text(expand_equations(page.read_text(encoding="utf-8"), PAPER), encoding="utf-8")
            except KeyError as err:
                raise BuildError(f"{page.relative_to(docs)}: {err.args[0]}") from None
        shutil.copytree(Path(jupyter_server_mathjax.__file__).parent / "static", docs / "assets" / "mathjax")
        (docs / "cli.md").write_text(cli_reference(), encoding="utf-8")
        (docs / "equations.md").write_text(equations_page(PAPER, "The paper's equations"), encoding="utf-8")
        api_nav = api_pages(docs / "api")
        say(f"generated the CLI reference, the equations page and {len(api_nav)} API pages")
        nav = yaml.safe_load((root / "mkdocs.yml").read_text(encoding="utf-8"))["nav"]
        (docs / "notebooks").mkdir()
        if chosen:
            say(f"executing {len(chosen)} notebooks, {jobs} at a time")
            try:
                execute_notebooks(chosen, docs / "notebooks", jobs=jobs, progress=progress)
            except NotebookError as err:
                raise BuildError(str(err)) from None
        pages = [docs / "notebooks" / f"{p.stem}.md" for p in every]
        for page, source in zip(pages, every):  # the guide's links still resolve: a page says it was left out
            if source not in chosen:
                page.write_text(f"# {page.stem}\n\nThis build left this notebook out (`--no-notebooks` or "
                                "`--notebook`).\n")
        nav.append({"Notebooks": [f"notebooks/{p.name}" for p in pages]})
        nav.append({"API reference": ["api/index.md", *({name: f"api/{page}"} for name, page in api_nav)]})
        config = {"INHERIT": str(root / "mkdocs.yml"), "docs_dir": str(docs), "site_dir": str(stage / "site"),
                  "nav": nav,
                  # the guide includes the README's sections (pymdownx.snippets): each text is written once
                  "markdown_extensions": {"pymdownx.snippets": {"base_path": [str(root)], "check_paths": True}},
                  "plugins": {"mkdocstrings": {"handlers": {"python": {"paths": [str(package_view(stage))]}}}}}
        (stage / "mkdocs.yml").write_text(yaml.safe_dump(config, allow_unicode=True), encoding="utf-8")
        handler = _Warnings()
        logger = logging.getLogger("mkdocs")
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)
        say(f"mkdocs build --strict → {out}")
        try:
            mkdocs_build(load_config(str(stage / "mkdocs.yml"), strict=True))
        except Exception as err:  # mkdocs' Abort after the warnings, or a page that could not be read
            shown = "; ".join(handler.warnings[:5]) + ("; …" if len(handler.warnings) > 5 else "")
            if not isinstance(err, MkDocsException):
                shown = f"{type(err).__name__}: {err}"
            raise BuildError(f"the strict build failed: {shown or err}") from None
        finally:
            logger.removeHandler(handler)
        if out.exists():  # a site built before (check_out): replaced only by a build that succeeded
            shutil.rmtree(out)
        shutil.move(stage / "site", out)
    say(f"built in {time.perf_counter() - t0:.0f} s: {out / 'index.html'}")
    return out
