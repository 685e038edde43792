"""Every Python snippet in the README runs as written (each on its own, in a fresh namespace)."""

import re
from pathlib import Path

import pytest

README = (Path(__file__).parent.parent / "README.md").read_text()
SNIPPETS = re.findall(r"```python\n(.*?)```", README, flags=re.S)


def test_readme_has_snippets():
    assert len(SNIPPETS) >= 2


@pytest.mark.parametrize("code", SNIPPETS, ids=[f"snippet{i + 1}" for i in range(len(SNIPPETS))])
def test_snippet_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a snippet that writes files writes them here, not into the checkout
    exec(compile(code, "README.md", "exec"), {"__name__": "__readme__"})


def test_installed_layout_has_no_generic_top_level_modules(tmp_path):
    """derivations/ and paper_checks/ are installed as tdcsym.derivations and tdcsym.paper_checks."""
    import subprocess
    import sys

    code = ("import importlib.util as u, tdcsym.derivations, tdcsym.paper_checks; "
            "print(u.find_spec('derivations') is None, u.find_spec('paper_checks') is None)")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "True"]
