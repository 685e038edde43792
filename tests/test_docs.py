"""The documentation's sources: the generated pages, the strict build failing on broken inputs, and docstrings
complete enough for the API reference. The full site, as a user builds it, is read in a browser in
``test_site.py``.
"""

from __future__ import annotations

import argparse
import importlib
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from tdcsym.docs import BuildError, build
from tdcsym.docs.api import public_modules
from tdcsym.docs.cli_reference import COMMANDS, cli_reference
from tdcsym.docs.equations import anchor, equations_page, expand_equations

ROOT = Path(__file__).resolve().parent.parent


# ---- the generated pages, without a build --------------------------------------------------------------------

def test_cli_reference_lists_every_option_of_every_command():
    page = cli_reference()
    for module, implementation in COMMANDS:
        parser = importlib.import_module(implementation).build_parser()
        assert f"## `python -m {module}`" in page
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            for flag in action.option_strings or [action.dest]:
                assert f"`{flag}`" in page, (module, flag)


def test_every_command_is_a_console_script_and_documents_its_exit_codes():
    from tdcsym.docs.cli_reference import console_script

    for _, implementation in COMMANDS:
        assert console_script(implementation).startswith("tdcsym-")
        assert "Exit codes" in (importlib.import_module(implementation).build_parser().epilog or ""), implementation


def test_equations_page_has_every_entry_with_its_statement():
    from tdcsym.derivations import PAPER

    page = equations_page(PAPER)
    for number, eq in PAPER.equations.items():
        assert f"{{#{anchor(number)}}}" in page, number
        assert eq.latex() in page, number
    assert len({anchor(n) for n in PAPER.equations}) == len(PAPER.equations)  # every entry its own anchor


def test_expand_equations_renders_marks_from_the_entries_and_refuses_unknown_ones():
    from tdcsym.derivations import PAPER

    text = expand_equations("a <!-- eq 27 --> b", PAPER)
    assert PAPER.equations["27"].latex() in text and "\\tag{27}" in text and "<!--" not in text
    with pytest.raises(KeyError, match="no entry"):
        expand_equations("<!-- eq 99z -->", PAPER)


def test_public_modules_cover_the_package_and_skip_private_ones():
    mods = public_modules()
    files = {p.relative_to(ROOT / "tdcsym").with_suffix("").as_posix().replace("/", ".")
             for p in (ROOT / "tdcsym").rglob("*.py") if "__pycache__" not in p.parts}
    expected = {"tdcsym." + f.removesuffix(".__init__") for f in files if f != "__init__"} | {"tdcsym"}
    expected = {m for m in expected if not any(part.startswith("_") for part in m.split("."))} - {"tdcsym.simulate"}
    assert expected <= set(mods)
    assert {"tdcsym.derivations.base", "tdcsym.paper_checks.report"} <= set(mods)
    assert not [m for m in mods if "._" in m or m == "tdcsym.simulate"]


# ---- strictness: the build fails on its inputs ---------------------------------------------------------------

def _sources(tmp_path: Path, notebooks: bool = True) -> Path:
    """A copy of the documentation sources (``notebooks=False``: without the notebooks)."""
    root = tmp_path / "src"
    root.mkdir()
    shutil.copytree(ROOT / "docs", root / "docs")
    shutil.copy(ROOT / "mkdocs.yml", root)
    shutil.copy(ROOT / "README.md", root)
    (root / "notebooks").mkdir()
    for nb in sorted((ROOT / "notebooks").glob("*.ipynb")) if notebooks else ():
        shutil.copy(nb, root / "notebooks")
    return root


@pytest.mark.slow
def test_the_strict_build_fails_on_a_dead_link_a_missing_page_and_an_unknown_reference(tmp_path, capsys):
    """Three broken inputs in one build (each a build of its own costs a full API render): each is named."""
    root = _sources(tmp_path)
    (root / "docs" / "index.md").write_text("# x\n\n[gone](no-such-page.md)\n")
    (root / "docs" / "your-robot.md").unlink()
    (root / "docs" / "disturbances.md").write_text("# x\n\n[x][tdcsym.no_such_function]\n")
    with pytest.raises(BuildError, match="strict build failed"):
        build(tmp_path / "site", notebooks=False, progress=False, root=root)
    said = capsys.readouterr().err
    for name in ("no-such-page.md", "your-robot.md", "tdcsym.no_such_function"):
        assert name in said, name
    assert not (tmp_path / "site").exists()  # a failed build leaves nothing behind


@pytest.mark.slow
def test_the_strict_build_fails_on_an_unknown_readme_section(tmp_path):
    root = _sources(tmp_path)
    (root / "docs" / "index.md").write_text('# x\n\n--8<-- "README.md:no-such-section"\n')
    with pytest.raises(BuildError, match="no-such-section"):
        build(tmp_path / "site", notebooks=False, progress=False, root=root)


@pytest.mark.slow
def test_an_unknown_equation_mark_fails_the_build(tmp_path):
    root = _sources(tmp_path)
    (root / "docs" / "index.md").write_text("# x\n\n<!-- eq 27x -->\n")
    with pytest.raises(BuildError, match=r"index.md: .*\(27x\)"):
        build(tmp_path / "site", notebooks=False, progress=False, root=root)


@pytest.mark.slow
def test_a_failing_notebook_fails_the_build_naming_it(tmp_path):
    import nbformat

    root = _sources(tmp_path, notebooks=False)
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell("# broken"),
                                         nbformat.v4.new_code_cell("assert 1 + 1 == 3, 'arithmetic'")])
    nbformat.write(nb, root / "notebooks" / "99_broken.ipynb")
    with pytest.raises(BuildError, match="99_broken.ipynb.*arithmetic"):
        build(tmp_path / "site", notebooks=True, progress=False, root=root)


def test_the_command_refuses_an_output_folder_with_other_files(tmp_path):
    (tmp_path / "mine.txt").write_text("a user's file")
    p = subprocess.run([sys.executable, "-m", "tdcsym.docs", "--out", str(tmp_path)], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "not a site" in p.stderr, p.stderr
    assert (tmp_path / "mine.txt").read_text() == "a user's file"
    p = subprocess.run([sys.executable, "-m", "tdcsym.docs", "--out", str(tmp_path / "s"), "--jobs", "0"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "--jobs" in p.stderr and p.stderr.count("\n") == 1


# ---- docstrings complete enough for the reference ------------------------------------------------------------

def _documented(doc: str, name: str) -> bool:
    return re.search(rf"(?<![\w.]){re.escape(name)}(?!\w)", doc) is not None


def docstring_gaps(search: Path | None = None, names: list[str] | None = None) -> list[str]:
    """Every public function, class and method of the reference without a docstring, and every parameter (or
    dataclass field) its docstring does not name: read statically by griffe, as mkdocstrings reads them (default:
    the package's public modules; else ``names`` under the folder ``search``)."""
    import griffe

    from tdcsym.docs.build import package_view

    with tempfile.TemporaryDirectory() as tmp:
        where = search if search is not None else package_view(Path(tmp))
        loader = griffe.GriffeLoader(search_paths=[str(where)], allow_inspection=False)
        names = names or public_modules()
        tops = {top: loader.load(top, try_relative_path=False) for top in {n.split(".")[0] for n in names}}
        modules = {n: tops[n.split(".")[0]].get_member(n.split(".", 1)[1]) if "." in n else tops[n] for n in names}
    gaps = []

    def params(fn) -> list[str]:
        return [p.name for p in fn.parameters if p.name not in ("self", "cls") and not p.name.startswith("_")
                and p.kind.value not in ("variadic positional", "variadic keyword")]

    def check_function(fn, where: str, extra_doc: str = "") -> None:
        doc = fn.docstring.value if fn.docstring else ""
        if not doc:
            gaps.append(f"{where}: no docstring")
            return
        gaps.extend(f"{where}: parameter {p!r} not described" for p in params(fn)
                    if not _documented(doc + extra_doc, p))

    for name, module in modules.items():
        if not module.docstring:
            gaps.append(f"{name}: no module docstring")
        for member in module.members.values():
            if member.is_alias or member.name.startswith("_"):
                continue
            if member.is_function:
                check_function(member, member.path)
            elif member.is_class:
                doc = member.docstring.value if member.docstring else ""
                if not doc:
                    gaps.append(f"{member.path}: no docstring")
                dataclass = "dataclass" in str(member.decorators)
                every = {**member.inherited_members, **member.members}  # a dataclass' fields include its bases'
                fields = {n for n, a in every.items() if a.is_attribute and a.docstring}
                init = member.members.get("__init__")
                if init is not None and init.is_function and not init.is_alias:
                    gaps.extend(f"{member.path}: parameter {p!r} not described" for p in params(init)
                                if p not in fields and not _documented(doc + (init.docstring.value if init.docstring
                                                                              else ""), p))
                elif dataclass:
                    gaps.extend(f"{member.path}: field {n!r} not described" for n, a in member.members.items()
                                if a.is_attribute and not n.startswith("_") and "instance-attribute" in a.labels
                                and n not in fields and not _documented(doc, n))
                for sub in member.members.values():
                    if sub.is_function and not sub.is_alias and not sub.name.startswith("_"):
                        check_function(sub, sub.path)
    return gaps


def test_every_public_function_and_class_is_documented_for_the_reference():
    gaps = docstring_gaps()
    assert gaps == [], f"{len(gaps)} gaps:\n" + "\n".join(gaps)


def test_the_docstring_check_finds_what_is_missing(tmp_path):
    pkg = tmp_path / "toy"
    pkg.mkdir()
    (pkg / "__init__.py").write_text('''"""A toy package."""
from dataclasses import dataclass


def documented(a, b):
    """Uses ``a`` and ``b``."""


def half(a, b):
    """Uses ``a`` only (and ``ab``, ``b_c``, ``x.b``)."""


def bare(x):
    return x


@dataclass
class Point:
    """A point with ``x``."""

    x: float
    y: float


@dataclass
class Field:
    """Fields documented one by one."""

    u: float
    """The u."""
''')
    gaps = docstring_gaps(tmp_path, ["toy"])
    assert sorted(gaps) == sorted(["toy.half: parameter 'b' not described", "toy.bare: no docstring",
                                   "toy.Point: parameter 'y' not described"]), gaps


def test_the_package_never_switches_the_users_matplotlib_backend(tmp_path):
    """Figures are saved through ``matplotlib.figure.Figure``: a notebook's inline backend stays (a sweep or a
    plot once switched it to Agg, and every later figure of the notebook vanished from its page)."""
    sources = [p for d in ("tdcsym", "paper_checks") for p in (ROOT / d).rglob("*.py")]
    switching = re.compile(r"matplotlib\.use\(|import matplotlib\.pyplot|from matplotlib import pyplot|switch_backend")
    assert not [p for p in sources if switching.search(p.read_text())]
    code = ("import matplotlib; matplotlib.use('svg'); import tdcsym\n"
            "from tdcsym.simulator.cli import plot\n"
            "res = tdcsym.simulate(tdcsym.SimConfig(t_end=0.05))\n"
            f"plot(res, {str(tmp_path / 'run.png')!r}); print(matplotlib.get_backend())")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip() == "svg"
    assert (tmp_path / "run.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
