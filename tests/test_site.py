"""The documentation site, built by the command a user runs, served on 127.0.0.1 and read in headless Chromium.

The build runs once per session as a subprocess, with the notebook whose page the browser reads executed: the suite
executes every notebook with nbmake, and a full build (every notebook; one that raises fails it, see test_docs.py)
takes minutes more of CI. The browser tests need Debian's ``chromium``; they are skipped where there is none,
unless ``TDCSYM_REQUIRE_BROWSER=1`` (``.ci/run`` sets it and installs chromium). Screenshots go to
``$TDCSYM_TEST_ARTIFACTS/docs`` (``.ci/run``: ``.ci-artifacts/docs``), else to a temp folder.
``TDCSYM_DOCS_SITE=DIR`` reads a site built before instead of building one (a developer's shortcut; CI builds).
"""

from __future__ import annotations

import functools
import html.parser
import http.server
import os
import shutil
import subprocess
import sys
import threading
import urllib.parse
import urllib.request
from pathlib import Path

import pytest

from tdcsym.docs.api import public_modules

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
pytestmark = pytest.mark.slow
NOTEBOOK = "03_time_delayed_control"  # the notebook page read: math and a figure, and seconds to execute


# ---- the full site, as a user builds it, read in a browser ---------------------------------------------------

@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    if os.environ.get("TDCSYM_DOCS_SITE"):  # a developer's shortcut: read a site built before (CI never sets it)
        return Path(os.environ["TDCSYM_DOCS_SITE"])
    out = tmp_path_factory.mktemp("docs") / "site"
    # one notebook executed (the page the browser reads): the suite executes every notebook already (nbmake), and
    # a full build takes minutes of CI; `python -m tdcsym.docs --out DIR` executes them all
    p = subprocess.run([sys.executable, "-m", "tdcsym.docs", "--out", str(out), "--notebook", NOTEBOOK],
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
        if nb.stem == NOTEBOOK:
            assert "Executed when this site was built" in text and "<img" in text  # its outputs and figures
        else:
            assert "left this notebook out" in text, nb.name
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
    (f"notebooks/{NOTEBOOK}/index.html", True, True),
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


def test_no_page_turns_a_starred_name_into_emphasis(site):
    """D*⁻¹D̄*, H*, α* in prose: Markdown made them D<em>⁻¹D̄</em> on four pages and the API index (issue 39); the
    built site holds no <em> right after a one-letter name or before a superscript."""
    import re

    garbled = re.compile(r"(?<![A-Za-z])[A-Za-zα-ωΛμ][\u0300-\u036f]*<em>|<em>[⁻¹²]")
    bad = {str(p.relative_to(site)): garbled.findall(p.read_text()) for p in site.rglob("*.html")}
    assert not {k: v for k, v in bad.items() if v}
    page = (site / "where-tdc-goes-unstable" / "index.html").read_text()
    assert "I − D*⁻¹D̄*" in page
