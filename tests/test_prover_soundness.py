"""The prover on a user's derivation (issue 40): a condition reads the whole recursion, true steps are decided as a
user first writes them, every assumption is shown needed, and failures show their evidence."""

import json
import subprocess
import sys
import textwrap
from dataclasses import replace
from pathlib import Path

from tdcsym.derivation import Derivation, Section, Use, load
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


CYCLE = """\
import sympy as sp
from tdcsym.derivation import Derivation, InstanceModel, Section, Symbols, Use, inv
S = Symbols()
M, = S.matrices("M")
q_dd, q_dd_prev = S.signal("q_dd")
tau, u, eps, H = S.vectors("tau u eps H")
s = Section("cycle", S)
s.add("1", M * q_dd + H, tau, "definition")
s.add("2", eps, q_dd - u, "definition")
# its citations form a cycle: eps -> q_dd (2), H -> q_dd (1), q_dd -> eps (2 solved for q_dd)
s.add("3", eps, inv(M) * (tau SIGN H) - u, "identity",
      uses=(Use("2"), Use("1", solve_for=H), Use("2", solve_for=q_dd)))
def values(rng, free):
    return {M: sp.Matrix(3, 3, lambda i, j: sp.Rational(rng.randint(1, 9), 7) + (3 if i == j else 0))}
DERIVATION = Derivation("cycle", [s], S, instance=InstanceModel("a random M", N_MODEL, values))
"""

TWO = """\
import sympy as sp
from tdcsym.derivation import Assumption, Derivation, InstanceModel, Section, Symbols, Use
S = Symbols()
K_P, K_D = S.matrices("K_P K_D")
e, e_d, e_dd, zeta = S.vectors("e e_d e_dd zeta")
s_, = S.scalars("s")
sec = Section("two", S)
sec.add("1", e_dd + K_D * e_d + K_P * e, -zeta, "definition")
# (1) solved for ë and the design ë := s²e: two hypotheses on one symbol
sec.add("2", (s_**2 + K_D * s_ + K_P) * e, SIGNzeta, "identity", uses=(Use("1", solve_for=e_dd),),
        design=(Assumption("ë := s²e", e_dd, s_**2 * e), Assumption("ė := s e", e_d, s_ * e)))
DERIVATION = Derivation("two", [sec], S, instance=InstanceModel("gains", 3,
                        lambda rng, free: {K_P: 100 * sp.eye(3), K_D: 20 * sp.eye(3)}))
"""


def _file(tmp_path, text: str, name: str = "mine.py") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_citation_cycle_is_checked_at_the_instance(tmp_path):
    """ε → H → q̈ → ε: the true step is 'checked exactly' (it failed as 'generic … the rules do not resolve'); the
    false one is refuted at both levels, the instance row labelled as the instance's."""
    true = run(derivation=load(str(_file(tmp_path, CYCLE.replace("SIGN", "-").replace("N_MODEL", "3")))))
    assert [r.status for r in _rows(true, "3")] == ["proved", "checked exactly"]
    false = run(derivation=load(str(_file(tmp_path, CYCLE.replace("SIGN", "+").replace("N_MODEL", "3"), "f.py"))))
    generic, inst = _rows(false, "3")
    assert generic.status == inst.status == "failed" and generic.counterexample
    assert inst.level == "instance (a random M)" and "max |lhs − rhs|" in inst.detail


def test_two_hypotheses_on_one_symbol_are_both_used(tmp_path):
    """A citation solved for ë and the design ë := s²e: the true step is decided at both levels (the instance used to
    keep one rule and report 'failed … 744643/185196'), the false one refuted with a counterexample (it was
    'undecided') that the independent evaluator re-checks."""
    import sympy as sp

    from tdcsym.algebra import evaluate
    from tdcsym.prove.steps import check_generic

    true = run(derivation=load(str(_file(tmp_path, TWO.replace("SIGN", "-")))))
    assert [r.status for r in _rows(true, "2")] == ["proved", "checked exactly"]
    d = load(str(_file(tmp_path, TWO.replace("SIGN", ""), "f.py")))
    assert [r.status for r in _rows(run(derivation=d), "2")] == ["failed", "failed"]
    eq = d.equations["2"]
    _, verdict = check_generic(eq, d.equations, d)
    v = {str(k): x for k, x in verdict.counterexample.items()}  # every hypothesis holds there, the sides differ
    assert v["e_dd"] == v["s"] ** 2 * v["e"] and v["e_d"] == v["s"] * v["e"]
    assert v["e_dd"] + v["K_D"] * v["e_d"] + v["K_P"] * v["e"] == -v["zeta"]
    assert evaluate(eq.lhs - eq.rhs, verdict.counterexample, 3) != sp.zeros(3, 1)


def test_an_instance_model_of_another_size_is_refused_in_one_line(tmp_path):
    path = _file(tmp_path, CYCLE.replace("SIGN", "-").replace("N_MODEL", "2"))
    proc = _prove("--derivation", str(path))
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.strip().splitlines()) == 1 and "has n = 2" in proc.stderr and "Traceback" not in proc.stderr


def test_an_unneeded_assumption_is_reported_and_fails_the_mutants(tmp_path):
    """N(t−L) ≈ N(t) where the step does not need it: a WARNING in the row and the tally, and under --mutants the
    dropped assumption survives (exit 1). It used to pass both."""
    text = JOINT.read_text().replace(
        'error.add("10", r, 0, "approximation", uses=(Use("8"),), assumptions=SLOW,',
        'error.add("10", r, 0, "approximation", uses=(Use("8"),), assumptions=SLOW + (Assumption("tau slow", '
        'tau_prev, tau),),')
    path = _file(tmp_path, text)
    proc = _prove("--derivation", str(path))
    assert proc.returncode == 0
    assert "WARNING: not needed (the step follows without it): tau slow" in proc.stdout
    assert proc.stdout.strip().endswith("; 1 warnings")
    proc = _prove("--derivation", str(path), "--mutants")
    assert proc.returncode == 1 and "survives: (10) assumption dropped: tau slow" in proc.stdout
    assert "survives: (10) assumption dropped: M(t−L)" not in proc.stdout  # the needed ones are caught


def test_mutants_slip_on_the_left_side_too():
    """A sign slip and t ↔ t−T on a step's left side are made (only the right side was), and refuted."""
    from tdcsym.prove import mutants, refute_mutants

    joint = load(str(JOINT))
    labels = [label for label, *_ in mutants(joint.equations["9"], joint)]
    assert "lhs: sign of term 1 flipped" in labels and "lhs: t and t−T swapped" in labels
    verdicts = dict(refute_mutants(joint.equations["9"], joint.equations, joint))
    assert verdicts["lhs: sign of term 1 flipped"].holds is False
    assert verdicts["lhs: t and t−T swapped"].holds is False


def test_a_failed_row_shows_its_residual_citations_and_counterexample(tmp_path):
    """The text table and --markdown give a failed row whole: the residual, 'from (…)' and the counterexample (they
    were cut at 110 characters, the counterexample only in --json), the same under any PYTHONHASHSEED."""
    import os

    path = _file(tmp_path, TWO.replace("SIGN", ""))
    outs = []
    for seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        proc = subprocess.run([sys.executable, "-m", "tdcsym.prove", "--derivation", str(path), "--markdown",
                               str(tmp_path / f"r{seed}.md")], capture_output=True, text=True, env=env)
        assert proc.returncode == 1
        outs.append([line for line in proc.stdout.splitlines() if line.startswith("    ↳ ")])
    assert outs[0] == outs[1]  # the rows' seconds differ, their evidence does not
    evidence = outs[0]
    assert any("residual lhs − rhs = -2*zeta" in line and "from (1), ë := s²e" in line for line in evidence)
    assert any(line.startswith("    ↳ counterexample: K_D = [") for line in evidence)
    md = (tmp_path / "r1.md").read_text()
    assert "counterexample: K_D = [" in md and "residual lhs − rhs = -2*zeta" in md


def test_a_true_step_resting_on_a_failed_one_is_marked_so(tmp_path):
    """(5) follows from (4), and (4) has a sign slip: (5) is 'rests on (4)' (it holds with (4) replaced by what (4)
    cites), not failed itself; the tally counts it apart and the exit code is still 1."""
    readme = (ROOT / "README.md").read_text()
    snippet = next(s for s in readme.split("```python\n")[1:] if s.startswith("# mine.py")).split("```")[0]
    text = snippet.replace("A * zeta_prev + A * (u_prev - u)", "A * zeta_prev - A * (u_prev - u)").replace(
        'sec.add("5", A, 1, "condition", uses=(Use("4"),))',
        'sec.add("5", M * zeta, M * A * zeta_prev + M * A * (u_prev - u) + N_prev - N, "identity", uses=(Use("4"),))')
    assert text.count("- A * (u_prev - u)") == 1
    report = run(derivation=load(str(_file(tmp_path, text))))
    assert [r.status for r in _rows(report, "4")] == ["failed"]
    (row,) = _rows(report, "5")
    assert row.status == "rests on (4)" and not row.ok
    assert report.tally()["5"] == "rests on a failed entry" and report.tally()["4"] == "failed"
    assert report.summary().endswith("1 failed, 1 resting on a failed entry")
    wrong = text.replace("+ N_prev - N, \"identity\"", "+ N - N_prev, \"identity\"")  # (5) wrong as well: failed
    assert wrong != text
    (row,) = _rows(run(derivation=load(str(_file(tmp_path, wrong, "w.py")))), "5")
    assert row.status == "failed"


def test_a_delay_named_l_is_written_l_and_list_reads_the_derivation():
    joint = load(str(JOINT))
    assert joint.symbols.latex(joint.equations["3"].rhs).count("(t-L)") == 2
    assert "(t-T)" not in joint.equations["9"].latex()
    proc = _prove("--list", "--derivation", str(JOINT))
    lines = proc.stdout.splitlines()
    assert proc.returncode == 0 and len(lines) == len(joint.equations)
    assert {line.index(joint.equations[line.split()[0].strip("()")].section) for line in lines} == {
        lines[0].index("plant")}  # one column for the sections, however long
