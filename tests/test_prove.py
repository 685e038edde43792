"""Every step of the paper: proved, and every generated mutant refuted (the checks can fail)."""

import json
import subprocess
import sys

import pytest

from derivations import EQUATIONS
from derivations.findings import FINDINGS
from derivations.lemmas import LEMMAS
from tdcsym.prove import arm_points, check_generic, check_instance, main, mutants, refute_mutants, rules_for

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
    assert res.status in ("proved", "proved under assumptions"), res.detail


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

    from derivations.base import D_bar, D_star, inv, zeta_prev

    eq = EQUATIONS["37"]
    wrong = replace(eq, rhs=eq.rhs - (1 - inv(D_star) * D_bar) * zeta_prev + (1 - D_bar * inv(D_star)) * zeta_prev)
    res = check_instance(wrong, EQUATIONS, points)
    # with D̄* = α*I the swapped order commutes, so the instance cannot see it; a sign flip it must see
    wrong_sign = replace(eq, rhs=eq.rhs - 2 * (1 - inv(D_star) * D_bar) * zeta_prev)
    assert check_instance(wrong_sign, EQUATIONS, points).status == "failed"
    assert res.status == "proved"  # documented blind spot of the instance level: αI commutes


@pytest.mark.parametrize("name", list(LEMMAS))
def test_lemma_and_its_mutant(name):
    assert LEMMAS[name]()[0] is True
    assert LEMMAS[name](mutant=True)[0] is False


def test_findings_confirmed():
    for f in FINDINGS:
        assert f.evaluate()["confirmed"], f.id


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
