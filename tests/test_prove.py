"""Every step of the paper: proved, and every generated mutant refuted (the checks can fail)."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import tdcsym.derivations
from tdcsym.algebra import random_value
from tdcsym.derivations import EQUATIONS
from tdcsym.derivations.findings import FINDINGS
from tdcsym.prove import arm_points, check_generic, check_instance, findings, main, mutants, refute_mutants, rules_for
from tdcsym.prove.lemmas import LEMMAS

STEPS = [n for n, e in EQUATIONS.items() if e.kind in ("identity", "approximation") and e.uses]


def test_every_number_1_to_42_is_covered():
    digits = ["".join(ch for ch in n.split()[0] if ch.isdigit())[:2] for n in EQUATIONS]
    numbers = {int(d) for d in digits if d}
    assert set(range(1, 43)) <= numbers


@pytest.mark.parametrize("number", STEPS)
def test_step_holds_generically(number):
    res, verdict = check_generic(EQUATIONS[number], EQUATIONS)
    assert res.status in ("proved", "proved under assumptions"), res.detail
    assert verdict.holds is True


@pytest.fixture(scope="module")
def points():
    return arm_points()


@pytest.mark.parametrize("number", [n for n in STEPS if EQUATIONS[n].instance])
def test_step_holds_for_the_arm(number, points):
    res = check_instance(EQUATIONS[number], EQUATIONS, points)
    assert res.status in ("checked exactly", "checked exactly under assumptions"), res.detail  # never "proved"


@pytest.mark.parametrize("number", STEPS)
def test_all_mutants_refuted(number):
    results = refute_mutants(EQUATIONS[number], EQUATIONS)
    assert results, f"no mutant generated for ({number})"
    unrefuted = [(label, v.holds) for label, v in results if v.holds is not False]
    assert not unrefuted, unrefuted
    assert all(v.counterexample for _, v in results)


def test_mutant_kinds_cover_sign_order_drop_and_time():
    labels = {label.split(" in ")[0].split(" of ")[0] for n in STEPS for label, *_ in mutants(EQUATIONS[n])}
    assert {"sign", "term 1 dropped", "factor order swapped", "t and t−T swapped"} <= labels


def test_instance_check_can_fail(points):
    """A step checked with the arm against a wrong statement (factor order swapped) must fail."""
    from dataclasses import replace

    from tdcsym.derivations.base import D_bar, D_star, inv, zeta_prev

    eq = EQUATIONS["37"]
    wrong = replace(eq, rhs=eq.rhs - (1 - inv(D_star) * D_bar) * zeta_prev + (1 - D_bar * inv(D_star)) * zeta_prev)
    res = check_instance(wrong, EQUATIONS, points)
    # with D̄* = α*I the swapped order commutes, so the instance cannot see it; a sign flip it must see
    wrong_sign = replace(eq, rhs=eq.rhs - 2 * (1 - inv(D_star) * D_bar) * zeta_prev)
    assert check_instance(wrong_sign, EQUATIONS, points).status == "failed"
    assert res.status == "checked exactly"  # documented blind spot of the instance level: αI commutes


@pytest.mark.parametrize("name", list(LEMMAS))
def test_lemma_and_its_mutant(name):
    assert LEMMAS[name]()[0] is True
    assert LEMMAS[name](mutant=True)[0] is False


def test_findings_confirmed():
    for f in FINDINGS:
        assert findings.evaluate(f)["confirmed"], f.id


def test_every_decided_finding_fails_on_a_wrong_entry_it_cites():
    """A finding is data; the prover decides its claims from the entries as given, so every mutant of an entry it
    cites (sign, term, order, t ↔ t−T, a foreign term: ``mutants``) makes it not confirmed."""
    decided = [f for f in FINDINGS if f.claims]
    assert len(decided) >= 8
    for f in decided:
        # confirmed as given (so its cites are among what it reads: a mutant's ValueError below is the mutant's)
        assert findings.evaluate(f)["confirmed"], f.id
        for number in f.cites:
            wrongs = mutants(EQUATIONS[number])
            assert wrongs, number
            for label, lhs, rhs in wrongs:
                wrong = {**EQUATIONS, number: dataclasses.replace(EQUATIONS[number], lhs=lhs, rhs=rhs)}
                try:
                    confirmed = findings.evaluate(f, wrong)["confirmed"]
                except ValueError:  # the claim cannot even be stated (e.g. nothing left to solve for): not confirmed
                    confirmed = False
                assert not confirmed, (f.id, number, label)


def test_a_finding_cites_only_what_it_reads_and_a_selection_runs_every_reader():
    """``cites`` is checked against what the claims read (a citation nothing reads is refused: a wrong entry there
    could not fail the finding); a selection of an entry that a finding reads through a step it takes whole (typo-Fd
    takes (22)'s step, which cites (4)) runs that finding."""
    typo = next(f for f in FINDINGS if f.id == "typo-Fd")
    assert findings.reads(typo, EQUATIONS) == {"22", "4"} and set(typo.cites) <= {"22", "4"}
    bogus = dataclasses.replace(typo, cites=(*typo.cites, "9"))
    with pytest.raises(ValueError, match="cites entries none of its claims reads: 9"):
        findings.evaluate(bogus)
    from tdcsym.prove import run

    report = run(select={"4"}, instance=False)
    assert "typo-Fd" in {row["id"] for row in report.findings}
    assert all(row["confirmed"] for row in report.findings)


def test_derivations_are_data():
    """derivations/ runs no check: it never imports the prover or its engine's ``prove``; every check it names exists
    in the prover, and a name the prover lacks is refused in one line."""
    import ast

    from tdcsym.derivations import PAPER
    from tdcsym.prove import arm, lemmas
    from tdcsym.prove.checks import _resolve

    folder = Path(tdcsym.derivations.__file__).parent
    for path in folder.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                names = {a.name for a in node.names}
                assert not (node.module or "").startswith("tdcsym.prove"), path.name
                assert not (node.module == "tdcsym.algebra" and "prove" in names), path.name
    assert set(arm.CHECKS) == set(PAPER.extra("checks")) and set(lemmas.LEMMAS) == set(PAPER.extra("lemmas"))
    for name, (_, check, _) in PAPER.extra("checks").items():
        assert isinstance(check, str) and _resolve(check, "arm") is arm.CHECKS[name][1]
    with pytest.raises(ValueError, match="'no_such_check'"):
        _resolve("no_such_check", "lemmas")


def test_citations_resolve():
    for eq in EQUATIONS.values():
        rules_for(eq, EQUATIONS)


def test_cli_text_json_only_list_markdown(tmp_path, capsys):
    assert main(["--only", "29-41", "--no-instance"]) == 0
    out = capsys.readouterr().out
    table = out.split("\n\nFindings")[0].splitlines()[2:]
    numbers = {line.split()[0] for line in table}
    assert {"29", "36", "37", "38", "41"} <= numbers and not numbers & {"13", "21", "27"}
    assert out.strip().splitlines()[-1].endswith(", 0 failed")
    assert main(["--json", "--only", "5-21"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {r["number"] for r in data["results"]} >= {"13", "14", "21"}
    assert main(["--list"]) == 0
    assert "(41)" in capsys.readouterr().out
    md = tmp_path / "r.md"
    assert main(["--markdown", str(md), "--only", "21-28"]) == 0
    assert "$" in md.read_text() and "21≡27" in md.read_text()


def test_cli_bad_only():
    proc = subprocess.run([sys.executable, "-m", "tdcsym.prove", "--only", "x-y"], capture_output=True, text=True)
    assert proc.returncode == 2 and "x-y" in proc.stderr


# --- every entry can fail: mutate the paper itself, not only the steps' claims ------------------------

def _entry_mutants():
    for number, eq in EQUATIONS.items():
        for label, lhs, rhs in mutants(eq):
            yield number, label, lhs, rhs


ENTRY_MUTANTS = list(_entry_mutants())


def test_every_entry_has_mutants():
    assert {n for n, *_ in ENTRY_MUTANTS} == set(EQUATIONS)


@pytest.fixture(scope="module")
def mutation(points):
    from tdcsym.prove import mutation_report

    return mutation_report(points=points, jobs=2)


@pytest.mark.parametrize("number", list(EQUATIONS))
def test_entry_mutants_make_prove_fail(number, mutation):
    """Each mutant of each entry (sign, scalar, term, order, t↔t−T, a foreign term), put back into the paper,
    makes at least one check of `python -m tdcsym.prove` fail (only the entries that read it are re-run); a
    mutant counts as equivalent only if an exact evaluation independent of the engine says it is the same
    statement."""
    mine = [m for m in mutation if m.number == number]
    survivors = [m.label for m in mine if m.outcome == "survives"]
    assert not survivors, f"({number}) survives: {survivors}"
    assert any(m.outcome == "caught" for m in mine), f"({number}) cannot fail"


def test_equivalent_mutants_are_the_same_statement(mutation):
    """Every mutant the report calls equivalent is re-checked here at fresh random exact values."""
    import random

    import sympy as sp

    from tdcsym.derivations import PAPER
    from tdcsym.prove import mutants
    from tdcsym.prove.instance import _value_under

    equivalent = [m for m in mutation if m.outcome == "equivalent"]
    assert 0 < len(equivalent) < 10
    rng = random.Random(99)
    for m in equivalent:
        eq = EQUATIONS[m.number]
        (lhs, rhs), = [(lhs, rhs) for label, lhs, rhs in mutants(eq) if label == m.label]
        rules = rules_for(eq, EQUATIONS)
        values = {x: random_value(x, 3, rng) for x in PAPER.symbols.declared}
        mutant = _value_under(rules, values, lhs - rhs)
        original = _value_under(rules, values, eq.lhs - eq.rhs)
        # the same solution set: both sides vanish together at points where the hypotheses hold
        assert (mutant == sp.zeros(*mutant.shape)) == (original == sp.zeros(*original.shape)), m


def test_certificates_recheck_for_every_proved_step():
    from tdcsym.algebra import certificate, relation

    for number in STEPS:
        eq = EQUATIONS[number]
        rels = [relation(r)[0] for r in rules_for(eq, EQUATIONS)]
        _, verdict = check_generic(eq, EQUATIONS)
        assert certificate.check(eq.lhs, eq.rhs, rels, verdict.certificate), number
        assert not certificate.check(eq.lhs, eq.rhs + eq.rhs + 1 if eq.rhs != 0 else eq.lhs, rels,
                                     verdict.certificate), number


def test_delayed_refuses_a_second_delay():
    from tdcsym.derivations.base import F, F_prev, delayed

    assert delayed(F) == F_prev
    with pytest.raises(ValueError, match="already at t − T"):
        delayed(F + F_prev)


def test_uncited_definition_fails():
    from dataclasses import replace

    from tdcsym.prove import run

    mutated = dict(EQUATIONS)
    mutated["99"] = replace(EQUATIONS["29"], number="99")
    report = run(equations=mutated, select={"99"}, instance=False)
    assert [r.detail for r in report.failed] == ["a definition that nothing cites: no check can see it"]


def test_simulator_metric_is_entry_42(monkeypatch):
    import numpy as np
    import sympy as sp

    from tdcsym.derivations.performance import N
    from tdcsym.simulator import result as simulator

    e = np.array([3.0, 4.0, 12.0])
    assert simulator.p_error(e) == pytest.approx(13.0)
    mutated = dict(EQUATIONS)
    from dataclasses import replace

    mutated["42"] = replace(EQUATIONS["42"], rhs=EQUATIONS["42"].rhs / sp.sqrt(N))
    monkeypatch.setitem(EQUATIONS, "42", mutated["42"])
    simulator._p_error_parts.cache_clear()
    try:
        assert simulator.p_error(e) == pytest.approx(13.0 / np.sqrt(3))
    finally:
        monkeypatch.undo()
        simulator._p_error_parts.cache_clear()


def test_the_bound_is_generated_from_its_entry(monkeypatch):
    """The bound's matrix (41)/(37K) comes from entry 37K: a wrong sign in the entry changes the code's matrix, a
    reordered product (M D*⁻¹, not D*⁻¹M) leaves nothing to generate from and is refused."""
    from dataclasses import replace

    from tdcsym import control
    from tdcsym.derivations import base as b

    rng = np.random.default_rng(5)
    G, alpha = rng.standard_normal((4, 3, 3)), np.diag([0.9, 1.3, 2.0])
    np.testing.assert_array_equal(control.recursion_matrix(G, alpha, 3, control.NUMPY), np.eye(3) - G @ alpha)
    entry = EQUATIONS["37K"]
    term = (1 - sp.Pow(b.D_star, -1) * b.M_KT * b.D_bar) * b.zeta_prev
    assert sp.expand(entry.rhs - term).coeff(b.zeta_prev) == 0  # the term the mutations change
    mutants = {"sign": entry.rhs - term + (1 + sp.Pow(b.D_star, -1) * b.M_KT * b.D_bar) * b.zeta_prev,
               "order": entry.rhs - term + (1 - b.M_KT * sp.Pow(b.D_star, -1) * b.D_bar) * b.zeta_prev}
    try:
        monkeypatch.setitem(EQUATIONS, "37K", replace(entry, rhs=mutants["sign"]))
        control._recursion.cache_clear()
        np.testing.assert_array_equal(control.recursion_matrix(G, alpha, 3, control.NUMPY), np.eye(3) + G @ alpha)
        monkeypatch.setitem(EQUATIONS, "37K", replace(entry, rhs=mutants["order"]))
        control._recursion.cache_clear()
        with pytest.raises(RuntimeError, match="cannot be generated"):
            control.recursion_matrix(G, alpha, 3, control.NUMPY)
    finally:
        monkeypatch.undo()
        control._recursion.cache_clear()


@pytest.mark.parametrize("only, message", [("9-5", "reversed"), ("200-300", "selects no equation"),
                                           ("x-y", "x-y")])
def test_cli_only_errors(only, message):
    proc = subprocess.run([sys.executable, "-m", "tdcsym.prove", "--only", only], capture_output=True, text=True)
    assert proc.returncode == 2 and message in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_cli_open_range(capsys):
    assert main(["--only", "40-", "--no-instance"]) == 0
    out = capsys.readouterr().out
    numbers = {line.split()[0] for line in out.split("\n\nFindings")[0].splitlines()[2:]}
    assert {"40", "41", "42"} <= numbers and "39" not in numbers


def test_cli_closed_pipe():
    """The reader gone (as with `| head -1` of the table): no traceback, exit 1 from the handler. The pipe's read
    end is closed before anything is written, so the write meets it every time (reading a line and then closing
    raced the writer: the whole table fits in a pipe's buffer)."""
    import os

    read, write = os.pipe()
    os.close(read)
    try:
        proc = subprocess.run([sys.executable, "-m", "tdcsym.prove", "--only", "29-41", "--no-instance"],
                              stdout=write, stderr=subprocess.PIPE, text=True)
    finally:
        os.close(write)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr


def test_cli_markdown_into_directory(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "tdcsym.prove", "--markdown", str(tmp_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and str(tmp_path) in proc.stderr and "Traceback" not in proc.stderr


def test_status_words_never_overclaim(capsys):
    """"proved" only for a symbolic proof: instance rows are "checked exactly" (random rational states), sampled
    lemmas and arm checks "checked numerically"; definitions counted apart; the headline says all of it."""
    from tdcsym.prove import run

    report = run()
    for r in report.results:
        if r.level.startswith("instance"):
            assert r.status.startswith("checked exactly"), r
        if "random" in r.method and "exact (SymPy" not in r.method:
            assert r.status != "proved", r
    tally = report.tally()
    assert tally["1"] == "checked numerically"  # D ≻ 0 is sampled
    # (41) holds only where D*(t) ≈ D*(t−T): its recursion's r carries the delayed state (issue 40)
    assert tally["3Λ"] == "checked exactly" and tally["41"] == "under assumptions"
    assert tally["29"] == "definition" and tally["37"] == "proved" and tally["39"] == "under assumptions"
    assert "definitions; " in report.summary() and "checked exactly" in report.summary()


def test_prove_urdf_json(capsys):
    import json
    from pathlib import Path

    from tdcsym.prove import main

    assert main(["--urdf", str(Path(__file__).parent / "data" / "rpr_arm.urdf"), "--points", "2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["robot"] == "rpr_arm" and data["points"] == 2 and data["checks"]
    assert all(c["status"] == "checked exactly" for c in data["checks"]) and "proved" not in json.dumps(data)
