"""The documentation site: built by the command a user runs, served on 127.0.0.1 and read in headless Chromium.

The full build (every notebook executed) runs once per session as a subprocess; the strictness tests build small
mutated copies of the sources (no notebooks) and must fail. The browser test needs Debian's ``chromium``; it is
skipped where there is none, unless ``TDCSYM_REQUIRE_BROWSER=1`` (``.ci/run`` sets it and installs chromium).
Screenshots go to ``$TDCSYM_TEST_ARTIFACTS/docs`` (``.ci/run``: ``.ci-artifacts/docs``), else to a temp folder.
``TDCSYM_DOCS_SITE=DIR`` reads a site built before instead of building one (a developer's shortcut; CI builds).
"""

from __future__ import annotations

import argparse
import functools
import html.parser
import http.server
import importlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import urllib.parse
import urllib.request
from pathlib import Path

import pytest

from tdcsym.docs import BuildError, build
from tdcsym.docs.api import public_modules
from tdcsym.docs.cli_reference import COMMANDS, cli_reference
from tdcsym.docs.equations import anchor, equations_page, expand_equations

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
pytestmark = pytest.mark.slow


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


@pytest.mark.parametrize("mutation, message", [
    (lambda r: (r / "docs" / "index.md").write_text("# x\n\n[gone](no-such-page.md)\n"), "no-such-page.md"),
    (lambda r: (r / "docs" / "paper-chain.md").unlink(), "paper-chain.md"),
    (lambda r: (r / "docs" / "disturbances.md").write_text("# x\n\n[x][tdcsym.no_such_function]\n"),
     "no_such_function"),
    (lambda r: (r / "docs" / "index.md").write_text('# x\n\n--8<-- "README.md:no-such-section"\n'), "section"),
])
def test_the_strict_build_fails_on_a_broken_source(tmp_path, mutation, message):
    root = _sources(tmp_path)
    mutation(root)
    with pytest.raises(BuildError, match=message):
        build(tmp_path / "site", notebooks=False, progress=False, root=root)
    assert not (tmp_path / "site").exists()  # a failed build leaves nothing behind


def test_an_unknown_equation_mark_fails_the_build(tmp_path):
    root = _sources(tmp_path)
    (root / "docs" / "index.md").write_text("# x\n\n<!-- eq 27x -->\n")
    with pytest.raises(BuildError, match=r"index.md: .*\(27x\)"):
        build(tmp_path / "site", notebooks=False, progress=False, root=root)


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


# ---- the full site, as a user builds it, read in a browser ---------------------------------------------------

@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    if os.environ.get("TDCSYM_DOCS_SITE"):  # a developer's shortcut: read a site built before (CI never sets it)
        return Path(os.environ["TDCSYM_DOCS_SITE"])
    out = tmp_path_factory.mktemp("docs") / "site"
    p = subprocess.run([sys.executable, "-m", "tdcsym.docs", "--out", str(out), "--jobs", "2"],
                       capture_output=True, text=True, cwd=tmp_path_factory.mktemp("cwd"))
    assert p.returncode == 0, p.stderr[-3000:]
    return out


def test_the_site_has_every_page(site):
    for page in ("index.html", "cli/index.html", "equations/index.html", "api/index.html",
                 "api/tdcsym.simulator.config/index.html", "assets/mathjax/MathJax.js"):
        assert (site / page).is_file(), page
    for module in public_modules():
        assert (site / "api" / module / "index.html").is_file(), module
    for nb in sorted((ROOT / "notebooks").glob("*.ipynb")):
        text = (site / "notebooks" / nb.stem / "index.html").read_text()
        assert "Executed when this site was built" in text, nb.name
        if "plt." in nb.read_text():
            assert "<img" in text, nb.name  # its figures are on the page
    # nothing of the build lands in the source tree
    assert not (ROOT / "site").exists() and not (ROOT / ".cache").exists()


def test_the_site_loads_nothing_from_outside(site):
    for page in site.rglob("*.html"):
        text = page.read_text()
        for marker in ('src="http', "src='http", 'href="https://cdn', "cdnjs", "googleapis", "jsdelivr"):
            assert marker not in text, (page.relative_to(site), marker)


class _Ids(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k in ("id", "name") and v:
                self.ids.add(v)


@pytest.fixture(scope="module")
def server(site):
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(site))
    handler.log_message = lambda *a: None
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()


@pytest.fixture(scope="module")
def browser():
    if not os.path.exists(CHROMIUM):
        if os.environ.get("TDCSYM_REQUIRE_BROWSER") == "1":
            pytest.fail(f"TDCSYM_REQUIRE_BROWSER=1 but there is no Chromium at {CHROMIUM} (apt install chromium)")
        pytest.skip("no Chromium (Debian: apt install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=[
            "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync"])
        yield b
        b.close()


def _artifacts() -> Path:
    folder = Path(os.environ.get("TDCSYM_TEST_ARTIFACTS", "") or Path(os.environ.get("TMPDIR", "/tmp"))
                  / "tdcsym-test-artifacts") / "docs"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


_MATH_DONE = """() => new Promise(done => {
    if (!window.MathJax || !MathJax.Hub) { done("no MathJax"); return; }
    MathJax.Hub.Queue(() => done("typeset"));
})"""

_PAGE_FACTS = r"""() => ({
    title: document.title,
    math: document.querySelectorAll(".MathJax, .MathJax_Display").length,
    mathErrors: document.querySelectorAll(".MathJax_Error, merror, .mjx-merror").length,
    untypeset: [...document.querySelectorAll(".arithmatex")].filter(e => /\\\(|\\\[/.test(e.textContent)).length,
    images: [...document.images].map(i => ({src: i.currentSrc || i.src, ok: i.complete && i.naturalWidth > 0})),
    links: [...document.querySelectorAll("a[href]")].map(a => a.href),
})"""


@pytest.mark.parametrize("path, needs_math, needs_image", [
    ("index.html", False, False),
    ("equations/index.html", True, False),
    ("api/tdcsym.simulator.config/index.html", False, False),
    ("cli/index.html", False, False),
    ("notebooks/04_stability/index.html", True, True),
])
def test_page_renders_in_chromium(browser, server, site, path, needs_math, needs_image):
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors, outside = [], []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("requestfailed", lambda r: errors.append(f"request failed: {r.url}"))
    page.on("request", lambda r: outside.append(r.url) if not r.url.startswith(server) else None)
    response = page.goto(f"{server}/{path}", wait_until="load")
    assert response is not None and response.status == 200
    assert page.evaluate(_MATH_DONE) == "typeset"
    facts = page.evaluate(_PAGE_FACTS)
    shot = _artifacts() / (path.replace("/", "_").removesuffix(".html") + ".png")
    page.screenshot(path=str(shot), full_page=False)
    page.close()
    assert "tdcsym" in facts["title"], facts["title"]
    assert errors == [], errors
    assert outside == [], outside  # offline: every asset is served by the site itself
    assert facts["mathErrors"] == 0
    if needs_math:
        assert facts["math"] > 0 and facts["untypeset"] == 0, facts
    assert all(i["ok"] for i in facts["images"]), [i for i in facts["images"] if not i["ok"]]
    if needs_image:
        assert any(i["src"].endswith(".png") for i in facts["images"])
    # every internal link resolves: the page exists and so does its anchor
    ids: dict[str, set[str]] = {}
    for link in sorted(set(facts["links"])):
        if not link.startswith(server):
            continue
        url, _, fragment = link.partition("#")
        if url not in ids:
            with urllib.request.urlopen(url) as r:  # noqa: S310 - our own server on 127.0.0.1
                assert r.status == 200, link
                parser = _Ids()
                if "html" in r.headers.get("Content-Type", ""):
                    parser.feed(r.read().decode("utf-8", "replace"))
                ids[url] = parser.ids
        if fragment:
            assert urllib.parse.unquote(fragment) in ids[url], link


def test_api_pages_show_the_docstrings(site):
    text = (site / "api" / "tdcsym.simulator.config" / "index.html").read_text()
    assert "SimConfig" in text and "validated on construction" in text
    index = (site / "api" / "index.html").read_text()
    assert all(f"api/{m}/" in index or f"{m}/" in index for m in public_modules())


# ---- docstrings complete enough for the reference ------------------------------------------------------------

def _documented(doc: str, name: str) -> bool:
    return re.search(rf"(?<![\w.]){re.escape(name)}(?!\w)", doc) is not None


def docstring_gaps() -> list[str]:
    """Every public function, class and method of the reference without a docstring, and every parameter (or
    dataclass field) its docstring does not name: read statically by griffe, as mkdocstrings reads them."""
    import griffe

    from tdcsym.docs.build import package_view

    with tempfile.TemporaryDirectory() as tmp:
        loader = griffe.GriffeLoader(search_paths=[str(package_view(Path(tmp)))], allow_inspection=False)
        modules = {name: loader.load(name, try_relative_path=False) for name in public_modules()}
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
                every = {**member.inherited_members, **member.members}  # a dataclass' fields include its bases'
                fields = {n for n, a in every.items() if a.is_attribute and a.docstring}
                init = member.members.get("__init__")
                if init is not None and init.is_function and not init.is_alias:
                    gaps.extend(f"{member.path}: parameter {p!r} not described" for p in params(init)
                                if p not in fields and not _documented(doc + (init.docstring.value if init.docstring
                                                                              else ""), p))
                elif "dataclass" in str(member.decorators):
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
