"""Kinematics: Eq. 5 / derived Eq. 6 against finite differences; the printed Eq. 6 typo; closure."""
import math

import numpy as np
import pytest

import mechanism as mech
from mechanism import kinematics as kin

CFG = "configs/marion7620.yaml"


@pytest.fixture(scope="module")
def model():
    return mech.load_model(CFG)


def _path(model, t):
    """A smooth prescribed motion (with r5 varying too, to exercise every Eq. 6 term):
    returns (r4, r5, r6, th5) and their first and second derivatives at time t."""
    r4 = 48 + 0.5 * t + 0.3 * math.sin(0.7 * t)
    r5 = 6 + 0.2 * math.sin(0.9 * t)
    r6 = 58 - 0.6 * t - 0.4 * math.cos(0.5 * t)
    th5 = 0.8 + 0.3 * math.sin(0.6 * t)
    d = (0.5 + 0.21 * math.cos(0.7 * t), 0.18 * math.cos(0.9 * t), -0.6 + 0.2 * math.sin(0.5 * t),
         0.18 * math.cos(0.6 * t))
    dd = (-0.147 * math.sin(0.7 * t), -0.162 * math.sin(0.9 * t), 0.1 * math.cos(0.5 * t),
          -0.108 * math.sin(0.6 * t))
    return (r4, r5, r6, th5), d, dd


def _angles(model, t, guess):
    (r4, r5, r6, th5), _, _ = _path(model, t)
    cx = model.boom_point_m[0] - model.fairlead_m[0]
    cy = model.boom_point_m[1] - model.fairlead_m[1]
    th4, th6, err, _ = kin.solve_closure(cx, cy, model.sheave_radius_m, r4, r5, r6, th5, *guess, tol=1e-13)
    assert err < 1e-11
    return th4, th6


@pytest.mark.parametrize("t", [0.0, 3.7, 11.0])
def test_velocities_and_accelerations_match_finite_differences(model, t):
    (r4, r5, r6, th5), d, dd = _path(model, t)
    r3 = model.sheave_radius_m
    g0 = kin.initial_angles(model, 48.0, 58.0, 0.8)
    h = 1e-4
    a = {s: _angles(model, t + s * h, g0) for s in (-2, -1, 0, 1, 2)}
    th4, th6 = a[0]
    om4_fd = (a[-2][0] - 8 * a[-1][0] + 8 * a[1][0] - a[2][0]) / (12 * h)
    om6_fd = (a[-2][1] - 8 * a[-1][1] + 8 * a[1][1] - a[2][1]) / (12 * h)
    al4_fd = (-a[-2][0] + 16 * a[-1][0] - 30 * a[0][0] + 16 * a[1][0] - a[2][0]) / (12 * h * h)
    al6_fd = (-a[-2][1] + 16 * a[-1][1] - 30 * a[0][1] + 16 * a[1][1] - a[2][1]) / (12 * h * h)
    om4, om6 = kin.velocities(r3, r4, r5, r6, th4, th5, th6, d[0], d[1], d[2], d[3])
    assert om4 == pytest.approx(om4_fd, abs=1e-9)
    assert om6 == pytest.approx(om6_fd, abs=1e-9)
    al4, al6 = kin.accelerations(r3, r4, r5, r6, th4, th5, th6, d[0], d[1], d[2], om4, d[3], om6,
                                 dd[0], dd[1], dd[2], dd[3])
    assert al4 == pytest.approx(al4_fd, abs=2e-6)
    assert al6 == pytest.approx(al6_fd, abs=2e-6)
    assert abs(al4) + abs(al6) > 1e-4  # the motion is not trivial


def test_printed_eq6_disagrees_with_finite_differences(model):
    """The printed Eq. 6 has 2 r6 c6 omega6 (no dot on r6): off by far more than the FD error."""
    t = 3.7
    (r4, r5, r6, th5), d, dd = _path(model, t)
    r3 = model.sheave_radius_m
    th4, th6 = _angles(model, t, kin.initial_angles(model, 48.0, 58.0, 0.8))
    om4, om6 = kin.velocities(r3, r4, r5, r6, th4, th5, th6, d[0], d[1], d[2], d[3])
    args = (r3, r4, r5, r6, th4, th5, th6, d[0], d[1], d[2], om4, d[3], om6, dd[0], dd[1], dd[2], dd[3])
    good = kin.accelerations(*args)
    bad = kin.accelerations_printed_eq6(*args)
    assert abs(bad[0] - good[0]) + abs(bad[1] - good[1]) > 1e-4


def test_stepper_rates_match_finite_differences_of_a_run(model):
    """omega and alpha reported by a prescribed projection run against FD of its own angles."""
    m = mech.replace_cfg(model, integration={"method": "projection", "dt_s": 0.005}, load={"model": "none"})
    st = mech.Stepper(m)
    s = st.initial_state()
    rows = []
    for _ in range(400):
        s, r = st.step(s)
        rows.append(r)
    dt = 0.005
    th4 = np.array([r["theta4_rad"] for r in rows])
    om4 = np.array([r["omega4_rad_s"] for r in rows])
    al4 = np.array([r["alpha4_rad_s2"] for r in rows])
    th6 = np.array([r["theta6_rad"] for r in rows])
    om6 = np.array([r["omega6_rad_s"] for r in rows])
    al6 = np.array([r["alpha6_rad_s2"] for r in rows])
    np.testing.assert_allclose((th4[2:] - th4[:-2]) / (2 * dt), om4[1:-1], atol=1e-6)
    np.testing.assert_allclose((th6[2:] - th6[:-2]) / (2 * dt), om6[1:-1], atol=1e-6)
    np.testing.assert_allclose((om4[2:] - om4[:-2]) / (2 * dt), al4[1:-1], atol=1e-5)
    np.testing.assert_allclose((om6[2:] - om6[:-2]) / (2 * dt), al6[1:-1], atol=1e-5)


def test_unreachable_lengths_are_reported(model):
    ok, msg = kin.closure_reachable(model, 5.0, 5.0, 0.8)
    assert not ok and "too short" in msg


@pytest.mark.parametrize("mode,theta5_mode", [("prescribed", "prescribed"), ("motors", "free")])
def test_bucket_pose_rates_match_finite_differences(model, mode, theta5_mode):
    """The pose handed to the DEM: its velocities are the time derivatives of its position."""
    m = mech.replace_cfg(model, mode=mode, rigging={"theta5_mode": theta5_mode},
                         integration={"method": "projection", "dt_s": 0.001}, load={"model": "none"})
    st = mech.Stepper(m)
    s = st.initial_state()
    poses = []
    for _ in range(200):
        poses.append(st.bucket_pose(s))
        s, _ = st.step(s)
    x = np.array([p.x_m for p in poses])
    y = np.array([p.y_m for p in poses])
    a = np.array([p.angle_rad for p in poses])
    vx = np.array([p.vx_m_s for p in poses])
    vy = np.array([p.vy_m_s for p in poses])
    om = np.array([p.omega_rad_s for p in poses])
    dt = 0.001
    tol = 5e-3 if mode == "motors" else 1e-6     # semi-implicit Euler: O(a dt) lag in the drive transient
    np.testing.assert_allclose((x[2:] - x[:-2]) / (2 * dt), vx[1:-1], atol=tol)
    np.testing.assert_allclose((y[2:] - y[:-2]) / (2 * dt), vy[1:-1], atol=tol)
    np.testing.assert_allclose((a[2:] - a[:-2]) / (2 * dt), om[1:-1], atol=tol)
    assert np.max(np.abs(vx)) > 0.1
