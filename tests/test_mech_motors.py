"""Winch drives: the force-speed laws, stall and no-load behaviour, load slowing the drag."""

import numpy as np
import pytest

import mechanism as mech
from mechanism.motors import REGISTRY, Winch
from mechanism.model import WinchCfg

BASE = mech.load_model("configs/marion7620.yaml")


def winch(model="ward_leonard", **kw):
    c = dict(model=model, no_load_speed_m_s=2.0, stall_pull_N=1.0e6, equivalent_mass_kg=1.0e4)
    c.update(kw)
    return Winch.from_cfg("drag", WinchCfg(**c))


@pytest.mark.parametrize("name,extra", [("ward_leonard", {}), ("droop_power_limit", {"power_limit_W": 1.2e6})])
def test_stall_and_no_load_points(name, extra):
    w = winch(name, **extra)
    assert w.steady_speed(1.0, 1.0e6) == pytest.approx(0.0, abs=1e-9)     # stall pull: rope stops
    assert w.steady_speed(1.0, 0.0) == pytest.approx(2.0, rel=1e-9)      # no load: no-load speed
    v = [w.steady_speed(1.0, p) for p in np.linspace(0, 1e6, 11)]
    assert all(b < a for a, b in zip(v, v[1:]))                          # higher pull, slower rope


def test_ward_leonard_droop_is_linear_and_power_limit_caps_it():
    w = winch()
    assert w.steady_speed(1.0, 2.5e5) == pytest.approx(2.0 * (1 - 0.25), rel=1e-9)
    assert w.steady_speed(0.5, 0.0) == pytest.approx(1.0, rel=1e-9)     # command scales the no-load speed
    p = winch("droop_power_limit", power_limit_W=4e5)
    for pull in (3e5, 4e5):          # droop alone would exceed 4e5 W here
        v = p.steady_speed(1.0, pull)
        assert pull * v <= 4e5 * (1 + 1e-9)
        assert v < w.steady_speed(1.0, pull)


def test_unloaded_drum_accelerates_to_no_load_speed():
    w = winch()
    v, dt = 0.0, 0.001
    for _ in range(20000):
        v += w.drum_acceleration(1.0, v, 0.0) * dt
    assert v == pytest.approx(2.0, rel=1e-6)


def _motor_model(hoist_stall, drag_stall, cmd_h=1.0, cmd_d=1.0, **kw):
    m = mech.replace_cfg(
        BASE, mode="motors", rigging={"theta5_mode": "free"}, load={"model": "none"},
        initial={"hoist_speed_m_s": 0.0, "drag_speed_m_s": 0.0, "rest_equilibrium": True},
        integration={"method": "projection", "dt_s": 0.01},
        motors={"hoist": {**BASE.cfg.motors.hoist.model_dump(), "stall_pull_N": hoist_stall},
                "drag": {**BASE.cfg.motors.drag.model_dump(), "stall_pull_N": drag_stall},
                "setpoints": {"t_s": [0.0], "hoist": [cmd_h], "drag": [cmd_d]}}, **kw)
    return m


def test_ropes_stop_when_the_tension_is_the_stall_pull():
    # static tensions of the hanging bucket (ropes held still, theta5 free at its equilibrium)
    still = mech.replace_cfg(_motor_model(1e6, 1e6), mode="prescribed",
                             prescribed={"hoist_accel_m_s2": 0.0, "drag_accel_m_s2": 0.0, "alpha5_rad_s2": 0.0})
    probe = mech.Stepper(still)
    s0 = probe.initial_state()
    r0 = probe.evaluate(s0)
    assert abs(r0["alpha5_rad_s2"]) < 1e-9
    m = _motor_model(r0["hoist_tension_N"], r0["drag_tension_N"])
    st = mech.Stepper(m)
    s = st.initial_state()
    for _ in range(300):
        s, r = st.step(s)
    assert abs(s.r4_dot_m_s) < 1e-6 and abs(s.r6_dot_m_s) < 1e-6
    assert abs(s.r4_m - s0.r4_m) < 1e-5 and abs(s.r6_m - s0.r6_m) < 1e-5
    # and with a larger stall pull the same drive hauls in
    st2 = mech.Stepper(_motor_model(r0["hoist_tension_N"], 1.3 * r0["drag_tension_N"]))
    s2 = st2.initial_state()
    for _ in range(300):
        s2, _ = st2.step(s2)
    assert s2.r6_dot_m_s < -0.05


def test_cutting_resistance_slows_the_drag():
    m = mech.replace_cfg(BASE, mode="motors", rigging={"theta5_mode": "free"}, load={"model": "none"},
                         initial={"rest_equilibrium": True}, integration={"method": "projection"})
    speeds, tensions = [], []
    for fx in (0.0, 2.0e5, 4.0e5):
        st = mech.Stepper(m)
        s = st.initial_state()
        w = mech.Wrench(fx, 0.0, 0.0, about_m=(0.0, 0.0))
        for _ in range(500):
            pose = st.bucket_pose(s)
            s, r = st.step(s, mech.Wrench(fx, 0.0, 0.0, about_m=(pose.x_m, pose.y_m)))
        speeds.append(-s.r6_dot_m_s)                  # haul-in speed
        tensions.append(r["drag_tension_N"])
    assert speeds[0] > speeds[1] > speeds[2]
    assert tensions[0] < tensions[1] < tensions[2]


def test_registry_names():
    assert {"ward_leonard", "droop_power_limit"} <= set(REGISTRY)
