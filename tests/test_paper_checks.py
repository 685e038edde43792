"""A reduced paper_checks run (a few cells, coarse grid): it runs, and its report says what it must."""

import csv
import tomllib
from pathlib import Path

import pytest

from tdcsym.paper_checks.analysis import consistency
from tdcsym.paper_checks.assumptions import CANDIDATES, Assumptions
from tdcsym.paper_checks.checks import PAPER, TABLES, cell_miss, cells
from tdcsym.paper_checks.report import run


def test_paper_values_typed_in_once():
    raw = tomllib.loads((Path(__file__).parent.parent / "paper_checks" / "paper_values.toml").read_text())
    assert raw == PAPER
    assert len(PAPER["table5"]["values"]) == 12 and PAPER["table5"]["values"]["0.1"] == "Unstable"
    assert PAPER["table2"]["values"]["21"] == 0.6236
    assert len(cells(TABLES)) == sum(len(PAPER[t]["values"]) for t in TABLES)


def test_score_counts_verdict_mismatch_as_factor_10():
    c = cells(("table5",))[0]  # printed "Unstable"
    assert cell_miss(c, None) == 0 and cell_miss(c, 0.1) == pytest.approx(2.302585, rel=1e-6)


def test_every_assumption_has_candidates_and_a_default_among_them():
    a = Assumptions()
    for item, options in CANDIDATES.items():
        assert getattr(a, item) == options[0]


def test_consistency_flags_the_product_law_violations():
    rows = consistency({})
    verdicts = {c: v for c, _, v in rows}
    assert verdicts["Table 3 α* = 1.0 vs Table 8 k_T = 1 (same run)"] == "consistent"
    assert any("product law" in c and v.startswith("inconsistent") for c, v in verdicts.items())


@pytest.fixture(scope="module")
def reduced_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    return run(reduced=True, out=out)


@pytest.mark.slow
def test_reduced_run_writes_report_and_csv(reduced_report):
    text = reduced_report.read_text()
    for heading in ("## 1. The unspecified parts", "## 2. Every cell", "## 3. Table 7", "## 4. The stability bound",
                    "## 5. The paper's internal consistency", "## 6. The claims"):
        assert heading in text
    rows = list(csv.DictReader((reduced_report.parent / "results.csv").open()))
    assert len(rows) > 20 and {"paper", "ours", "bound_max", "stable"} <= set(rows[0])
    assert (reduced_report.parent / "assumptions.png").stat().st_size > 10_000
    assert "Run time" not in text  # the report is deterministic: nothing volatile in it


def test_cli_never_writes_into_the_source_tree_by_default(tmp_path, monkeypatch):
    from tdcsym.paper_checks import report

    monkeypatch.chdir(tmp_path)
    seen = {}
    monkeypatch.setattr(report, "run", lambda reduced, out: seen.setdefault("out", out) / "REPORT.md")
    assert report.main(["--reduced"]) == 0
    assert seen["out"].resolve() == (tmp_path / report.DEFAULT_OUT).resolve()
    seen.clear()
    assert report.main(["--update-report"]) == 0 and seen["out"] == report.OUT
    assert report.main(["--out", str(tmp_path / "x"), "--update-report"]) == 2
