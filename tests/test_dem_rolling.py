"""Discs on segments: rolling down an incline and a slipping launch along a floor."""
import math

import numpy as np
import pytest


def test_rolling_down_incline_without_slip(taichi_runtime):
    td = taichi_runtime
    g, ang, r = 9.81, math.radians(20.0), 0.05
    law = td.LinearSpringDashpot(k_n=1e6, restitution=0.5, friction=0.6)
    sim = td.Simulation(law=law, gravity=(0.0, -g), thickness_m=0.1, dt_fraction=1 / 40,
                        domain=((-1, -4), (6, 1)))
    t_hat = np.array([math.cos(ang), -math.sin(ang)])     # down-slope direction
    n_hat = np.array([math.sin(ang), math.cos(ang)])      # outward normal of the slope
    sim.add_segment((0.0, 0.0), tuple(6.0 * t_hat))
    m = 2000 * math.pi * r * r * 0.1
    delta0 = m * g * math.cos(ang) / law.k_n              # static overlap, m
    sim.add_discs(x=[0.2 * t_hat + (r - delta0) * n_hat], radius=[r], density=2000.0)
    sim.advance(0.05)                                      # let the contact spring settle
    s0 = sim.positions()[0] @ t_hat
    t0 = sim.time
    ts, ss = [], []
    for _ in range(20):
        sim.advance(0.05)
        ts.append(sim.time - t0)
        ss.append(sim.positions()[0] @ t_hat - s0)
    # s = s0' + v0 t + a t^2 / 2: fit, compare a with (2/3) g sin(angle)
    a = 2 * np.polyfit(ts, ss, 2)[0]
    assert a == pytest.approx(2.0 / 3.0 * g * math.sin(ang), rel=0.02)
    v = sim.velocities()[0] @ t_hat
    assert -sim.spins()[0] * r == pytest.approx(v, rel=0.01)   # rolling: v = -omega r (clockwise)


def test_launched_disc_slips_then_rolls_at_two_thirds(taichi_runtime):
    td = taichi_runtime
    g, mu, r, v0 = 9.81, 0.3, 0.04, 2.0
    law = td.LinearSpringDashpot(k_n=1e6, restitution=0.5, friction=mu)
    sim = td.Simulation(law=law, gravity=(0.0, -g), thickness_m=0.1, dt_fraction=1 / 40,
                        domain=((-1, -1), (6, 1)))
    sim.add_segment((-1.0, 0.0), (6.0, 0.0))
    m = 2000 * math.pi * r * r * 0.1
    sim.add_discs(x=[[0.0, r - m * g / law.k_n]], radius=[r], density=2000.0)
    sim.advance(0.02)                                      # settle the contact, then launch a copy
    sim2 = td.Simulation(law=law, gravity=(0.0, -g), thickness_m=0.1, dt_fraction=1 / 40,
                         domain=((-1, -1), (6, 1)))
    sim2.add_segment((-1.0, 0.0), (6.0, 0.0))
    sim2.add_discs(x=sim.positions(), radius=[r], density=2000.0, v=[[v0, 0.0]])
    t_slip = v0 / (3 * mu * g)                             # v0 - mu g t = 2 mu g t
    ts, vs = [], []
    while sim2.time < 0.8 * t_slip:
        sim2.advance(0.01)
        ts.append(sim2.time)
        vs.append(sim2.velocities()[0, 0])
    decel = -np.polyfit(ts, vs, 1)[0]
    assert decel == pytest.approx(mu * g, rel=0.02)
    sim2.advance(1.5 * t_slip)
    assert sim2.velocities()[0, 0] == pytest.approx(2.0 / 3.0 * v0, rel=0.01)
    assert -sim2.spins()[0] * r == pytest.approx(2.0 / 3.0 * v0, rel=0.01)
