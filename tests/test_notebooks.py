"""The notebooks: stored without outputs, and an index that maps every equation 1–42 to a cell."""

import json
import re
from pathlib import Path

NB = Path(__file__).parent.parent / "notebooks"


def test_notebooks_are_stored_without_outputs():
    for path in sorted(NB.glob("*.ipynb")):
        nb = json.loads(path.read_text())
        for cell in nb["cells"]:
            if cell["cell_type"] == "code":
                assert cell.get("outputs") == [] and cell.get("execution_count") is None, path.name


def test_index_maps_every_equation_to_an_existing_heading():
    index = (NB / "README.md").read_text()
    rows = re.findall(r"^\| \((\d+)\) \| `([^`]+)` \| (.+?) \|$", index, flags=re.M)
    assert {int(n) for n, _, _ in rows} >= set(range(1, 43))
    for _, notebook, heading in rows:
        cells = json.loads((NB / notebook).read_text())["cells"]
        sources = ["".join(c["source"]) for c in cells if c["cell_type"] == "markdown"]
        assert any(heading in s for s in sources), (notebook, heading)


def test_notebooks_assert_their_claims():
    for path in sorted(NB.glob("*.ipynb")):
        code = "".join("".join(c["source"]) for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code")
        assert "assert" in code, path.name


def test_markdown_cells_have_no_accidental_emphasis_or_links():
    """D*, α* are stars, not emphasis (D*Ẍ + C* once rendered "D<em>Ẍ + C</em>"), and [A](x − y) is not a link:
    outside math and code every lone star is escaped (or italicises plain words) and every ](…) is a real link."""
    protect = re.compile(r"\$\$.*?\$\$|\$[^$\n]*\$|```.*?```|`[^`\n]*`", re.S)
    italics = re.compile(r"(?<![\w\\])\*[a-z][a-z ,]*[a-z]\*(?!\w)")
    for path in sorted(NB.glob("*.ipynb")):
        for cell in json.loads(path.read_text())["cells"]:
            if cell["cell_type"] != "markdown":
                continue
            text = italics.sub("", protect.sub("", "".join(cell["source"])).replace("**", ""))
            assert not re.search(r"(?<!\\)\*", text), (path.name, text[:200])
            for target in re.findall(r"(?<!\\)\]\(([^)]*)\)", text):
                assert re.match(r"https?://|#|[\w./-]+\.(md|ipynb|png|py|toml)\b", target), (path.name, target)
