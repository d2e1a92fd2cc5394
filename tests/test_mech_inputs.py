"""The prescribed accelerations are an input of a step, not a mutation of the Stepper: a step with
explicit `accelerations` equals, bit for bit, a step of a model whose config carries them, and
leaves the stepper as it was."""
import pytest

import mechanism as mech

BASE = mech.load_model("configs/marion7620.yaml")
ACC = (0.13, -0.27, 0.011)                 # r4'' (m/s^2), r6'' (m/s^2), alpha5 (rad/s^2): not Table 1's
LOAD = mech.Wrench(1.5e5, -2.0e5, 4.0e4, about_m=(60.0, -1.0))


def _model(method, theta5_mode="prescribed", prescribed=None):
    sec = dict(mode="prescribed", rigging={"theta5_mode": theta5_mode}, integration={"method": method},
               load={"model": "none"})
    if prescribed is not None:
        sec["prescribed"] = dict(zip(("hoist_accel_m_s2", "drag_accel_m_s2", "alpha5_rad_s2"), prescribed))
    return mech.replace_cfg(BASE, **sec)


def _run(stepper, n, dt, accelerations=None):
    s = stepper.initial_state()
    rows = []
    for _ in range(n):
        s, row = stepper.step(s, LOAD, dt, accelerations=accelerations)
        rows.append(row)
    return s, rows


@pytest.mark.parametrize("method,n", [("projection", 40), ("rk45", 4)])
@pytest.mark.parametrize("theta5_mode", ["prescribed", "free"])
def test_explicit_accelerations_equal_a_model_configured_with_them(method, n, theta5_mode):
    configured = mech.Stepper(_model(method, theta5_mode, prescribed=ACC))
    default = mech.Stepper(_model(method, theta5_mode))
    assert default.prescribed_accelerations != ACC
    s_cfg, rows_cfg = _run(configured, n, 0.01)
    s_in, rows_in = _run(default, n, 0.01, accelerations=ACC)
    assert s_in == s_cfg and rows_in == rows_cfg                 # bit for bit: same floats
    # the input mattered (the model's own accelerations give another trajectory) ...
    s_own, _ = _run(default, n, 0.01)
    assert s_own.r4_m != s_cfg.r4_m and s_own.r6_m != s_cfg.r6_m
    # ... and advance / evaluate take it the same way as step
    s0 = default.initial_state()
    s1, p_h, p_d = default.advance(s0, LOAD, 0.01, accelerations=ACC)
    row = default.evaluate(s0, LOAD, accelerations=ACC)
    assert s1 == configured.step(s0, LOAD, 0.01)[0]
    assert (p_h, p_d) == (row["hoist_power_W"], row["drag_power_W"])
    assert row == configured.evaluate(s0, LOAD)


def test_a_step_with_accelerations_leaves_the_stepper_unchanged():
    """Two steppers of one model: one first takes a step with other accelerations; afterwards both
    give the same results with the model's own, and still report the model's accelerations."""
    model = _model("projection")
    a, b = mech.Stepper(model), mech.Stepper(model)
    s0 = a.initial_state()
    a.step(s0, LOAD, 0.01, accelerations=ACC)
    a.advance(s0, LOAD, 0.01, accelerations=ACC)
    assert a.prescribed_accelerations == b.prescribed_accelerations == (
        model.cfg.prescribed.hoist_accel_m_s2, model.cfg.prescribed.drag_accel_m_s2,
        model.cfg.prescribed.alpha5_rad_s2)
    assert _run(a, 20, 0.01) == _run(b, 20, 0.01)
