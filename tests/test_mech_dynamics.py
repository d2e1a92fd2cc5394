"""Newton-Euler system: power balance, two-rope equilibrium (Lami), boom equilibrium, sparse == dense."""
import math

import numpy as np
import pytest

import mechanism as mech
from mechanism.dynamics import NewtonEulerSystem, energy

BASE = mech.load_model("configs/marion7620.yaml")
STILL = {"hoist_accel_m_s2": 0.0, "drag_accel_m_s2": 0.0, "alpha5_rad_s2": 0.0}   # a bucket at rest


def variant(theta5_mode="prescribed", mode="prescribed", ropes=None, **kw):
    sec = {"rigging": {"theta5_mode": theta5_mode}, "mode": mode, "load": {"model": "none"},
           "integration": {"method": "projection"}}
    if ropes is not None:
        sec["ropes"] = ropes
    sec.update(kw)
    return mech.replace_cfg(BASE, **sec)


def power_residual(st, s, wrench):
    """drives + load power minus (dE/dt - inflow), dE/dt by a central difference along (q', q'')."""
    r = st.evaluate(s, wrench)
    q = np.array(s.q())
    qd = np.array([r[k] for k in ("r4_dot_m_s", "r6_dot_m_s", "r4_ddot_m_s2", "r6_ddot_m_s2",
                                  "omega4_rad_s", "omega5_rad_s", "omega6_rad_s",
                                  "alpha4_rad_s2", "alpha5_rad_s2", "alpha6_rad_s2")])
    h = 1e-4
    ep = sum(energy(st.model, q + h * qd)[:2])
    em = sum(energy(st.model, q - h * qd)[:2])
    dE = (ep - em) / (2 * h)
    flux = energy(st.model, q)[2]
    P = r["hoist_power_W"] + r["drag_power_W"] + r["hold_power_W"] + r["load_power_W"]
    scale = abs(r["hoist_power_W"]) + abs(r["drag_power_W"]) + abs(r["hold_power_W"]) + abs(dE) + 1.0
    return (P - (dE - flux)) / scale, r


@pytest.mark.parametrize("theta5_mode", ["prescribed", "free"])
@pytest.mark.parametrize("ropes", [{"hoist_mass_per_m_kg_m": 0.0, "drag_mass_per_m_kg_m": 0.0}, None])
def test_drive_power_equals_rate_of_energy(theta5_mode, ropes):
    m = variant(theta5_mode, ropes=ropes)
    st = mech.Stepper(m)
    s = st.initial_state()
    for _ in range(300):            # move away from the start so every rate is non-zero
        s, _ = st.step(s)
    res, r = power_residual(st, s, mech.ZERO_WRENCH)
    assert abs(r["hoist_power_W"]) > 1e3 and abs(r["drag_power_W"]) > 1e3
    assert abs(res) < 1e-6
    if theta5_mode == "prescribed":
        assert abs(r["hold_power_W"]) > 1e3       # the holding torque does real work


def test_power_balance_with_a_load_wrench_and_motors():
    m = variant("free", mode="motors")
    st = mech.Stepper(m)
    s = st.initial_state()
    w = mech.Wrench(2.0e5, -1.0e5, 3.0e4, about_m=(60.0, -1.0))
    for _ in range(100):
        s, _ = st.step(s, w)
    res, r = power_residual(st, s, w)
    assert abs(r["load_power_W"]) > 1e3
    assert abs(res) < 1e-6


def test_power_balance_along_a_prescribed_trajectory():
    """Same balance with dE/dt from the run itself (prescribed motion is integrated exactly)."""
    m = variant("prescribed", integration={"method": "projection", "dt_s": 0.002})
    st = mech.Stepper(m)
    s = st.initial_state()
    E, F, P = [], [], []
    for _ in range(1500):
        ke, pe, flux = energy(m, s.q())
        s, r = st.step(s)
        E.append(ke + pe)
        F.append(flux)
        P.append(r["hoist_power_W"] + r["drag_power_W"] + r["hold_power_W"])
    E, F, P = map(np.array, (E, F, P))
    dE = (E[2:] - E[:-2]) / (2 * 0.002)
    res = P[1:-1] - (dE - F[1:-1])
    assert np.max(np.abs(res)) < 1e-5 * np.max(np.abs(P))


def _rest_state(m):
    st = mech.Stepper(m)
    ini = m.cfg.initial
    th5 = st.hanging_theta5(ini.hoist_length_m, ini.drag_length_m, math.radians(ini.theta5_deg))
    return st, st.state_at(ini.hoist_length_m, ini.drag_length_m, th5)


def test_hanging_bucket_tensions_follow_lami():
    m = variant("free", ropes={"hoist_mass_per_m_kg_m": 0.0, "drag_mass_per_m_kg_m": 0.0}, prescribed=STILL)
    st, s = _rest_state(m)
    r = st.evaluate(s)
    assert abs(r["alpha5_rad_s2"]) < 1e-10          # at rest in equilibrium
    W = m.cfg.bucket.mass_kg * m.gravity_m_s2
    u4 = np.array([-math.cos(s.theta4_rad), -math.sin(s.theta4_rad)])   # hoist pulls H toward T
    u6 = np.array([-math.cos(s.theta6_rad), -math.sin(s.theta6_rad)])   # drag pulls D toward F
    uw = np.array([0.0, -1.0])
    ang = lambda a, b: math.acos(np.clip(a @ b, -1, 1))
    # Lami: T4 / sin(angle(u6, uw)) = T6 / sin(angle(u4, uw)) = W / sin(angle(u4, u6))
    k = W / math.sin(ang(u4, u6))
    assert r["hoist_tension_N"] == pytest.approx(k * math.sin(ang(u6, uw)), rel=1e-9)
    assert r["drag_tension_N"] == pytest.approx(k * math.sin(ang(u4, uw)), rel=1e-9)
    # massless ropes: the joint forces are pure tensions along the ropes
    assert r["F54x_N"] == pytest.approx(-r["hoist_tension_N"] * u4[0], rel=1e-9)
    # three-force member: the two rope lines meet on the vertical through the link-5 COM
    hx = m.fairlead_m[0] + s.r6_m * math.cos(s.theta6_rad) + s.r5_m * math.cos(s.theta5_rad)
    hy = m.fairlead_m[1] + s.r6_m * math.sin(s.theta6_rad) + s.r5_m * math.sin(s.theta5_rad)
    fx, fy = m.fairlead_m
    # intersection of line H + a u4 and F + b u6
    A = np.array([[u4[0], -u6[0]], [u4[1], -u6[1]]])
    a, _ = np.linalg.solve(A, np.array([fx - hx, fy - hy]))
    ix = hx + a * u4[0]
    u, w = m.cfg.bucket.com_local_m
    c5, s5 = math.cos(s.theta5_rad), math.sin(s.theta5_rad)
    comx = fx + s.r6_m * math.cos(s.theta6_rad) + u * c5 - w * s5
    assert ix == pytest.approx(comx, abs=1e-6)


@pytest.mark.parametrize("g", [9.81, 3.71])
def test_lami_holds_in_prescribed_mode_at_any_attitude(g):
    """The holding torque is a pure couple: it cannot change the force balance.  The weight is the
    config's gravity_m_s2 (Mars' 3.71 m/s^2 as well as the default)."""
    m = variant("prescribed", ropes={"hoist_mass_per_m_kg_m": 0.0, "drag_mass_per_m_kg_m": 0.0},
                prescribed=STILL, gravity_m_s2=g)
    assert m.gravity_m_s2 == g
    st = mech.Stepper(m)
    s = st.state_at(48.0, 58.0, 1.3)
    r = st.evaluate(s)
    assert abs(r["hold_torque_Nm"]) > 1e4
    e4 = np.array([math.cos(s.theta4_rad), math.sin(s.theta4_rad)])
    e6 = np.array([math.cos(s.theta6_rad), math.sin(s.theta6_rad)])
    A = np.column_stack([-e4, -e6])
    T = np.linalg.solve(A, np.array([0.0, m.cfg.bucket.mass_kg * g]))
    assert r["hoist_tension_N"] == pytest.approx(T[0], rel=1e-9)
    assert r["drag_tension_N"] == pytest.approx(T[1], rel=1e-9)


@pytest.mark.parametrize("theta5_mode,mode", [("prescribed", "prescribed"), ("free", "motors")])
def test_boom_forces_and_moments_balance(theta5_mode, mode):
    m = variant(theta5_mode, mode=mode)
    st = mech.Stepper(m)
    s = st.initial_state()
    for _ in range(50):
        s, r = st.step(s, mech.Wrench(1e5, -2e5, 0.0, about_m=(60.0, 0.0)))
    W = m.boom_weight_N
    fsum = np.array([r["F12x_N"] + r["F32x_N"] + r["pendant_x_N"], r["F12y_N"] + r["F32y_N"] + r["pendant_y_N"] - W])
    assert np.max(np.abs(fsum)) < 1e-6 * W
    cross = lambda p, f: p[0] * f[1] - p[1] * f[0]
    O = np.array([13.0, -7.0])                        # any point: moments must vanish about it
    mom = (cross(np.array(m.boom_foot_m) - O, (r["F12x_N"], r["F12y_N"]))
           + cross(np.array(m.boom_point_m) - O, (r["F32x_N"], r["F32y_N"]))
           + cross(np.array(m.pendant_point_m) - O, (r["pendant_x_N"], r["pendant_y_N"]))
           + cross(np.array(m.boom_com_m) - O, (0.0, -W)))
    assert abs(mom) < 1e-6 * W * m.r2_m
    assert r["pendant_tension_N"] > 0                # the suspension is in tension


@pytest.mark.parametrize("free", [False, True])
@pytest.mark.parametrize("motors", [False, True])
def test_sparse_solve_equals_dense(free, motors):
    m = variant("free" if free else "prescribed", mode="motors" if motors else "prescribed")
    st = mech.Stepper(m)
    s = st.initial_state()
    ne = NewtonEulerSystem(m, free, motors, "block")
    mf = (3e5, 1e5) if motors else (0.0, 0.0)
    x, _ = ne.solve(s.q(), st.prescribed_accelerations, mech.Wrench(5e4, -1e4, 2e3, about_m=(61.0, 0.5)), mf)
    xd = ne.dense_solve()
    np.testing.assert_allclose(x, xd, rtol=1e-10, atol=1e-6)
    A = ne.A.toarray()
    np.testing.assert_allclose(A @ x, ne.b, rtol=1e-10, atol=1e-5)
    assert ne.A.nnz < A.size                         # genuinely sparse


@pytest.mark.parametrize("free", [False, True])
@pytest.mark.parametrize("motors", [False, True])
def test_block_elimination_equals_superlu(free, motors):
    """The sparse path's block elimination gives SuperLU's solution of the same CSC system to
    rounding, at the initial state and at a loaded, turned one."""
    m = variant("free" if free else "prescribed", mode="motors" if motors else "prescribed")
    st = mech.Stepper(m)
    s0 = st.initial_state()
    ne = NewtonEulerSystem(m, free, motors, "block")
    for s, w in ((s0, mech.Wrench()), (st.state_at(s0.r4_m + 3.0, s0.r6_m - 5.0, s0.theta5_rad + 0.3,
                                                    0.4, -1.1, 0.05), mech.Wrench(-2e5, 7e4, -3e4, about_m=(55.0, -2.0)))):
        mf = (4e5, 2e5) if motors else (0.0, 0.0)
        x, _ = ne.solve(s.q(), st.prescribed_accelerations, w, mf)
        xs = ne.superlu_solve()
        scale = np.abs(xs).max()
        np.testing.assert_allclose(x, xs, rtol=0, atol=1e-12 * scale)
        assert scale > 1e4
