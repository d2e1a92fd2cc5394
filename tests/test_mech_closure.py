"""Loop-closure error over a 20 s prescribed run (paper: 4e-8 m with RK45; tolerance 1e-6 m)."""
import numpy as np
import pytest

import mechanism as mech


def _max_closure(method, **integ):
    m = mech.replace_cfg(mech.load_model("configs/marion7620.yaml"),
                         integration={"method": method, "dt_s": 0.02, **integ}, load={"model": "none"})
    st = mech.Stepper(m)
    s = st.initial_state()
    worst = 0.0
    for _ in range(1000):                        # 20 s
        s, r = st.step(s)
        worst = max(worst, r["closure_error_m"])
    worst = max(worst, st.evaluate(s)["closure_error_m"])
    return worst, s


def test_rk45_closure_below_paper_tolerance_over_20_s():
    worst, s = _max_closure("rk45", rtol=1e-8, atol=1e-10)
    assert s.t_s == pytest.approx(20.0)
    assert worst < 1e-6
    assert worst > 0.0        # the angles are integrated, not solved: some drift must show


def test_projection_closure_below_1e_9_over_20_s():
    worst, _ = _max_closure("projection")
    assert worst < 1e-9


def test_rk45_and_projection_agree_on_the_trajectory():
    _, a = _max_closure("rk45", rtol=1e-10, atol=1e-12)
    _, b = _max_closure("projection")
    assert a.theta4_rad == pytest.approx(b.theta4_rad, abs=1e-7)
    assert a.theta6_rad == pytest.approx(b.theta6_rad, abs=1e-7)
    # Table 1's alpha5 = 0.05 rad/s^2 turns the rigging by 0.5*0.05*20^2 = 10 rad
    assert b.theta5_rad - mech.load_model("configs/marion7620.yaml").cfg.initial.theta5_deg * np.pi / 180 \
        == pytest.approx(10.0, rel=1e-9)
