import math

import pytest

from tdcsym import ArmParameters


def test_defaults_are_table_1():
    p = ArmParameters()
    assert p.masses == (10.0, 3.0, 3.0)
    assert p.lengths == (0.5, 0.3, 0.3)
    assert p.q0 == (math.pi / 4, math.pi / 4, -math.pi / 2)
    assert (p.coulomb, p.viscous, p.tau_max, p.gravity, p.mass_model) == (0.5, 0.3, 50.0, 9.81, "rod")


@pytest.mark.parametrize("kwargs, needle", [
    ({"masses": (10, -3, 3)}, "masses[1]"),
    ({"masses": (10, 3, float("nan"))}, "masses[2]"),
    ({"lengths": (0.5, 0, 0.3)}, "lengths[1]"),
    ({"lengths": (0.5, 0.3, float("inf"))}, "lengths[2]"),
    ({"coulomb": -0.1}, "coulomb"),
    ({"viscous": -1.0}, "viscous"),
    ({"mass_model": "cylinder"}, "'cylinder'"),
    ({"masses": (1, 2)}, "masses"),
    ({"tau_max": 0}, "tau_max"),
])
def test_invalid_parameters_name_field_and_value(kwargs, needle):
    with pytest.raises(ValueError, match=None) as err:
        ArmParameters(**kwargs)
    assert needle in str(err.value)


def test_frozen_and_hashable():
    p = ArmParameters(masses=[1, 2, 3])
    assert p.masses == (1, 2, 3)
    with pytest.raises(AttributeError):
        p.gravity = 1.0  # type: ignore[misc]
    assert hash(p) == hash(ArmParameters(masses=(1, 2, 3)))
