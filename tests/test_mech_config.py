"""Config parsing: degrees -> radians once, clear errors naming the key path."""
import copy
import math

import pytest
import yaml

import mechanism as mech

with open("configs/marion7620.yaml") as fh:
    RAW = yaml.safe_load(fh)


def with_(path, value):
    d = copy.deepcopy(RAW)
    node = d
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value
    return d


def test_degrees_are_converted_once_and_geometry_resolves():
    m = mech.model_from_dict(RAW)
    assert m.theta2_rad == pytest.approx(math.radians(32.0))
    bx, by = m.boom_point_m
    fx, fy = m.boom_foot_m
    assert math.hypot(bx - fx, by - fy) == pytest.approx(91.4)
    assert m.boom_weight_N == pytest.approx(RAW["boom"]["mass_kg"] * 9.81)
    g = m.resolved_geometry()
    for k in ("fairlead_m", "boom_foot_m", "boom_point_m", "sheave_radius_m", "boom_weight_N"):
        assert k in g


@pytest.mark.parametrize("path,value", [
    ("geometry.boom_length_m", -91.4),
    ("geometry.rigging_length_m", 0.0),
    ("initial.hoist_length_m", -3.0),
    ("ropes.drag_mass_per_m_kg_m", -1.0),
    ("geometry.boom_angle_deg", 95.0),
    ("integration.method", "euler"),
    ("integration.linear_solver", "superlu"),
    ("gravity_m_s2", -9.81),
])
def test_bad_values_name_the_key(path, value):
    with pytest.raises(mech.ConfigError, match=path.replace(".", r"\.")):
        mech.model_from_dict(with_(path, value))


def test_splu_is_a_deprecated_alias_of_the_block_elimination():
    """`linear_solver: splu` (the old, misleading name) still loads, warns, and selects `block`."""
    with pytest.warns(DeprecationWarning, match="'splu' is a deprecated alias of 'block'"):
        old = mech.model_from_dict(with_("integration.linear_solver", "splu"))
    assert old.cfg.integration.linear_solver == "block"
    assert old.cfg == mech.model_from_dict(with_("integration.linear_solver", "block")).cfg
    assert mech.Stepper(old).ne.solver == "block"


def test_gravity_comes_from_the_config():
    m = mech.model_from_dict(with_("gravity_m_s2", 3.71))
    assert m.gravity_m_s2 == 3.71
    assert m.boom_weight_N == pytest.approx(RAW["boom"]["mass_kg"] * 3.71)


def test_unknown_key_is_an_error():
    d = with_("geometry.boom_lenght_m", 90.0)
    with pytest.raises(mech.ConfigError, match=r"geometry\.boom_lenght_m"):
        mech.model_from_dict(d)


def test_geometry_that_cannot_close():
    with pytest.raises(mech.ConfigError, match=r"initial\.hoist_length_m.*too short"):
        mech.model_from_dict(with_("initial.drag_length_m", 10.0))


def test_unknown_motor_model():
    with pytest.raises(mech.ConfigError, match=r"motors\.drag\.model.*'hydraulic'"):
        mech.model_from_dict(with_("motors.drag.model", "hydraulic"))


def test_state_round_trips_through_a_dict():
    st = mech.Stepper(mech.model_from_dict(RAW))
    s = st.initial_state()
    s2, _ = st.step(s)
    assert mech.FrontEndState.from_dict(s2.to_dict()) == s2
    with pytest.raises(ValueError, match="unknown keys"):
        mech.FrontEndState.from_dict({**s2.to_dict(), "bogus": 1.0})
