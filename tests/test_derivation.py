"""Your own derivation: the public API (tdcsym.derivation), prove --derivation and --mutants, as a user runs them."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tdcsym.derivation import Derivation, Section, Symbols, load
from tdcsym.prove import cannot_fail, mutation_report, run

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples" / "derivations").glob("*.py"))


def _prove(*args, cwd=None, env=None):
    return subprocess.run([sys.executable, "-m", "tdcsym.prove", *args], capture_output=True, text=True, cwd=cwd,
                          env=env)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_fully_decided_and_every_entry_can_fail(path):
    proc = _prove("--derivation", str(path), "--mutants", "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["cannot_fail"] == [] and data["findings"] == []
    statuses = set(data["equations"].values())
    assert statuses <= {"definition", "proved", "under assumptions"}, statuses
    assert "proved" in statuses
    assert all(m["outcome"] in ("caught", "equivalent") for m in data["mutants"])
    assert sum(m["outcome"] == "caught" for m in data["mutants"]) > 30


def test_examples_are_listed_in_their_readme():
    readme = (ROOT / "examples" / "derivations" / "README.md").read_text()
    assert all(f"`{p.name}`" in readme for p in EXAMPLES) and len(EXAMPLES) >= 2


def _write(tmp_path, body: str, header: bool = False) -> Path:
    path = tmp_path / "mine.py"
    path.write_text((HEADER if header else "") + textwrap.dedent(body))
    return path


HEADER = """\
from tdcsym.derivation import Derivation, Section, Symbols, Use, I, inv
S = Symbols()
D, Db = S.matrices("D Db")
x, x_prev = S.signal("x")
F, F_prev = S.signal("F")
H, = S.vectors("H")
sec = Section("mine", S)
"""


def test_user_numbers_do_not_pull_in_the_papers_findings_or_arm(tmp_path):
    """The numbers 1–5 clash with the paper's: nothing of the paper runs, and instance checks without a model
    are simply absent (they used to fail: 'the rules do not resolve …')."""
    path = _write(tmp_path, header=True, body="""
    sec.add("1", D * x + H, F, "definition")
    sec.add("2", x, inv(D) * (F - H), "identity", uses=(Use("1", solve_for=x),))
    sec.add("3", F, Db * x + F_prev - Db * x_prev, "definition")
    sec.add("4", D * x, Db * x + F_prev - Db * x_prev - H, "identity", uses=(Use("1", solve_for=F), Use("3")))
    sec.add("5", x - x_prev, 0, "approximation", assumptions=(), uses=(Use("4", solve_for=x),))
    DERIVATION = Derivation("mine", [sec], S)
    """)
    d = load(str(path))
    report = run(derivation=d)
    assert report.findings == [] and {r.level for r in report.results} == {"generic (any n)"}
    tally = report.tally()
    assert tally["2"] == "proved" and tally["4"] == "proved" and tally["5"] == "failed"
    five = next(r for r in report.results if r.number == "5")
    assert "from (4)" in five.detail and "residual" in five.detail  # which entry, which citation, the residual


def test_delayed_works_on_declared_signals_and_never_by_name():
    S = Symbols()
    F, F_prev = S.signal("F")
    X_dd, = S.vectors("X_dd")  # a user's constant that shares a name with the paper's signal Ẍ
    assert S.delayed(F + X_dd) == F_prev + X_dd
    from tdcsym.derivations.base import X_dd as paper_X_dd
    from tdcsym.derivations.base import X_dd_prev

    assert X_dd == paper_X_dd and S.delayed(X_dd) != X_dd_prev  # the same SymPy symbol, not the paper's signal
    with pytest.raises(ValueError, match="already at t − T"):
        S.delayed(F_prev)
    with pytest.raises(ValueError, match="declared twice"):
        S.signal("F")


def test_a_wrong_step_fails_on_the_cli_with_entry_citation_and_residual(tmp_path):
    good = (ROOT / "examples" / "derivations" / "joint_space_tdc.py").read_text()
    wrong = good.replace('tau_prev + M_bar * (q_dd_d + K_D * e_d + K_P * e - q_dd_prev), "identity"',
                         'tau_prev + M_bar * (q_dd_d + K_D * e_d + K_P * e + q_dd_prev), "identity"')
    assert wrong != good
    path = tmp_path / "wrong.py"
    path.write_text(wrong)
    proc = _prove("--derivation", str(path), "--no-instance")
    assert proc.returncode == 1
    row = next(line for line in proc.stdout.splitlines() if line.startswith("5 "))
    assert "failed" in row and "from (4), (3), (2)" in row and "residual" in row
    # --json carries the counterexample; re-check it: every citation holds there exactly, the two sides differ
    import sympy as sp

    from tdcsym.algebra import evaluate, relation
    from tdcsym.prove import rules_for

    data = json.loads(_prove("--derivation", str(path), "--no-instance", "--json").stdout)
    (bad,) = [r for r in data["results"] if r["number"] == "5"]
    d = load(str(path))
    eq = d.equations["5"]
    names = {str(x): x for x in d.symbols.declared}
    values = {names[k]: sp.Matrix([[sp.Rational(x) for x in row] for row in v])
              for k, v in bad["counterexample"].items()}
    n = next(iter(values.values())).shape[0]
    for rel in (relation(r)[0] for r in rules_for(eq, d.equations, d)):
        assert all(x == 0 for x in evaluate(rel, values, n))
    assert any(x != 0 for x in evaluate(eq.lhs - eq.rhs, values, n))


def test_mutants_report_an_entry_that_cannot_fail(tmp_path):
    """A definition cited by a step that does not need it: its mutants all pass, so it is listed, exit 1."""
    path = _write(tmp_path, header=True, body="""
    sec.add("d", H, D * x, "definition")
    sec.add("s", D * x + F, F + D * x, "identity", uses=(Use("d"),))
    DERIVATION = Derivation("weak", [sec], S)
    """)
    d = load(str(path))
    found = mutation_report(d)
    assert cannot_fail(found, d) == ["d"]
    assert any(m.outcome == "survives" for m in found if m.number == "d")
    proc = _prove("--derivation", str(path), "--mutants")
    assert proc.returncode == 1 and "cannot fail (no mutant of theirs is caught): (d)" in proc.stdout


@pytest.mark.parametrize("body, message", [
    (None, "no such file"),
    ("x = 1\n", "defines 0 Derivation objects"),
    ("raise RuntimeError('boom')\n", "failed to load: RuntimeError: boom"),
    (HEADER + 'sec.add("1", D, x, "identity")\nDERIVATION = Derivation("m", [sec], S)\n', "ShapeError"),
    (HEADER + 'sec.add("1", x, F, "identity", uses=(Use("9"),))\nDERIVATION = Derivation("m", [sec], S)\n',
     "cites (9), which is not an entry"),
])
def test_bad_derivation_is_one_line_on_stderr(tmp_path, body, message):
    path = tmp_path / "missing.py" if body is None else _write(tmp_path, body)
    proc = _prove("--derivation", str(path))
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_module_name_and_duplicate_numbers():
    assert load("tdcsym.derivations").name == "jung-lee"
    S = Symbols()
    x, = S.vectors("x")
    a, b = Section("a", S), Section("b", S)
    a.add("1", x, x, "definition")
    b.add("1", x, x, "definition")
    with pytest.raises(ValueError, match="numbered twice"):
        Derivation("dup", [a, b], S)


def test_loading_a_derivation_writes_nothing_beside_it(tmp_path):
    """Nothing a user runs writes into their folder (or the source tree's examples/): no __pycache__."""
    import os
    import shutil

    path = tmp_path / "joint_space_tdc.py"
    shutil.copy(EXAMPLES[0], path)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}  # as a user's shell has it
    assert _prove("--derivation", str(path), "--no-instance", env=env).returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["joint_space_tdc.py"]


def test_the_readme_derivation_runs_on_the_cli(tmp_path):
    readme = (ROOT / "README.md").read_text()
    snippet = next(s for s in readme.split("```python\n")[1:] if s.startswith("# mine.py"))
    path = tmp_path / "mine.py"
    path.write_text(snippet.split("```")[0])
    proc = _prove("--derivation", str(path), "--mutants", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    assert proc.stdout.strip().splitlines()[-1].endswith(", 0 failed") and "cannot fail" in proc.stdout
