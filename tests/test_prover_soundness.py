"""The prover on a user's derivation (issue 40): a condition reads the whole recursion, true steps are decided as a
user first writes them, every assumption is shown needed, and failures show their evidence."""

import json
import subprocess
import sys
import textwrap
from dataclasses import replace
from pathlib import Path

from tdcsym.derivation import Derivation, Section, Symbols, Use, load
from tdcsym.derivations import PAPER
from tdcsym.prove import run

ROOT = Path(__file__).resolve().parents[1]
JOINT = ROOT / "examples" / "derivations" / "joint_space_tdc.py"

PROBE = """\
from tdcsym.derivation import Assumption, Derivation, Section, Symbols, Use
S = Symbols()
A, B = S.matrices("A B")
x, x_prev = S.signal("x")
w, r = S.vectors("w r")
s = Section("probe", S)
s.add("1", x, B * x_prev + w, "definition")
s.add("2", r, (B - A) * x_prev + w, "definition")
s.add("3", x, A * x_prev + r, "identity", uses=(Use("1"), Use("2")))
"""


def _prove(*args):
    return subprocess.run([sys.executable, "-m", "tdcsym.prove", *args], capture_output=True, text=True)


def _rows(report, number):
    return [r for r in report.results if r.number == number]


def test_a_condition_on_a_recursion_whose_forcing_holds_the_state_is_not_decided(tmp_path):
    """x = B x(t−T) + w, r = (B − A) x(t−T) + w, x = A x(t−T) + r: the loop's matrix is B, so ‖A‖ < 1 says nothing;
    it used to be 'proved', exit 0, also under --mutants."""
    path = tmp_path / "probe.py"
    path.write_text(PROBE + 's.add("4", A, 1, "condition", uses=(Use("3"),))\n'
                    'DERIVATION = Derivation("probe", [s], S)\n')
    for extra in ((), ("--mutants",)):
        proc = _prove("--derivation", str(path), "--json", *extra)
        assert proc.returncode == 1, proc.stdout[-1500:] + proc.stderr
        data = json.loads(proc.stdout)
        assert data["equations"]["4"] == "failed"
        row = next(r for r in data["results"] if r["number"] == "4")
        assert "still holds the delayed state x_prev" in row["detail"] and "B*x_prev" in row["detail"]


def test_a_condition_is_decided_under_the_assumptions_of_the_approximation_it_cites(tmp_path):
    """The same recursion with an approximation whose assumption B ≈ A drops the state's term: decided, under that
    assumption only (the unneeded one is not carried into the status)."""
    path = tmp_path / "probe.py"
    path.write_text(PROBE + textwrap.dedent("""\
        s.add("5", r, w, "approximation", uses=(Use("2"),),
              assumptions=(Assumption("B ≈ A", B, A), Assumption("w slow", w, w)))
        s.add("4", A, 1, "condition", uses=(Use("3"), Use("5")))
        DERIVATION = Derivation("probe", [s], S)
        """))
    report = run(derivation=load(str(path)), instance=False)
    (row,) = _rows(report, "4")
    assert row.status == "proved under assumptions", row
    assert "vanishes under: B ≈ A" in row.detail and "w slow" not in row.detail.split("vanishes under:")[1]


def test_a_condition_citing_neither_a_recursion_nor_an_approximation_fails(tmp_path):
    path = tmp_path / "probe.py"
    path.write_text(PROBE + 's.add("4", A, 1, "condition", uses=(Use("3"), Use("2")))\n'
                    'DERIVATION = Derivation("probe", [s], S)\n')
    (row,) = _rows(run(derivation=load(str(path)), instance=False), "4")
    assert row.status == "failed" and "neither a recursion" in row.detail


def _with_uses(derivation: Derivation, number: str, uses: tuple) -> Derivation:
    sections = [Section(s.name, s.symbols, [replace(e, uses=uses) if e.number == number else e for e in s.equations])
                for s in derivation.sections]
    return replace(derivation, sections=sections)


def test_joint_space_condition_needs_m_slow_and_fails_without_the_approximation():
    """The shipped example's r (8) holds −(I − M⁻¹M(t−L))ζ(t−L) through q̈(t−L): (11) holds only where
    M(t−L) ≈ M(t); citing the exact recursion (9) alone is refused."""
    joint = load(str(JOINT))
    (row,) = _rows(run(derivation=joint, instance=False), "11")
    assert row.status == "proved under assumptions"
    needed = row.detail.split("vanishes under:")[1].split("|")[0]
    assert "M(t−L) ≈ M(t)" in needed and "u(t−L)" not in needed and "N(t−L)" not in needed
    (row,) = _rows(run(derivation=_with_uses(joint, "11", (Use("9"),)), instance=False), "11")
    assert row.status == "failed" and "zeta_prev" in row.detail


def test_papers_41_is_a_condition_under_d_star_slow():
    """(38)'s r holds −(I − D*⁻¹D*(t−T))ζ(t−T) through Ẍ(t−T): (41) bounds the loop's matrix only where
    D*(t) ≈ D*(t−T), which (39a) assumes; without (39a) it is refused."""
    report = run(only="41", instance=False)
    (row,) = [r for r in _rows(report, "41") if r.kind == "condition"]
    assert row.status == "proved under assumptions"
    assert row.detail.split("vanishes under:")[1].split("|")[0].strip() == "D*(t) ≈ D*(t−T)"
    assert report.tally()["41"] == "under assumptions"
    bare = _with_uses(PAPER, "41", (Use("37"),))
    (row,) = [r for r in _rows(run(derivation=bare, only="41", instance=False), "41") if r.kind == "condition"]
    assert row.status == "failed" and "zeta_prev" in row.detail


def test_a_forcing_free_of_the_state_is_proved_without_assumptions(tmp_path):
    """A constant M: the forcing A(u(t−T) − u) + M⁻¹(N(t−T) − N) holds no ζ(t−T); plain 'proved'."""
    readme = (ROOT / "README.md").read_text()
    snippet = next(s for s in readme.split("```python\n")[1:] if s.startswith("# mine.py")).split("```")[0]
    path = tmp_path / "mine.py"
    path.write_text(snippet)
    (row,) = _rows(run(derivation=load(str(path)), instance=False), "5")
    assert row.status == "proved" and "free of zeta_prev" in row.detail
