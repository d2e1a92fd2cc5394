"""Binary collisions against the closed forms of the linear spring-dashpot."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp


@pytest.mark.parametrize("e", [0.2, 0.5, 0.9])
def test_clipped_restitution_formula_matches_ode(e):
    # integrate m x'' = -max(k x + c x', 0) independently and read the exit speed
    import taichi_dem as td

    zeta = td.damping_ratio_clipped(e)
    k, m, v0 = 1.0, 1.0, 1.0
    c = 2 * zeta * math.sqrt(k * m)

    def rhs(t, y):
        return [y[1], -max(k * y[0] + c * y[1], 0.0) / m]

    def out(t, y):
        return y[0] if t > 0.1 else 1.0
    out.terminal, out.direction = True, -1
    sol = solve_ivp(rhs, (0, 20), [0.0, v0], events=out, rtol=1e-11, atol=1e-13, max_step=1e-3)
    assert abs(-sol.y_events[0][0][1] / v0 - e) < 1e-6
    assert abs(td.restitution_clipped(zeta) - e) < 1e-9


def _two_disc(td, law, r=0.01, v0=0.5, frac=1.0 / 400):
    sim = td.Simulation(law=law, gravity=(0.0, 0.0), thickness_m=0.1, dt_fraction=frac,
                        domain=((-0.2, -0.1), (0.2, 0.1)))
    sim.add_discs(x=[[-r - 1e-4, 0.0], [r + 1e-4, 0.0]], radius=[r, r], density=2000.0,
                  v=[[v0, 0.0], [-v0, 0.0]])
    force_steps = 0
    overlap_steps = 0
    for _ in range(4000):
        sim.step(1)
        x = sim.positions()
        if sim.contact_force_magnitudes()[0] > 0:
            force_steps += 1
        if x[1, 0] - x[0, 0] < 2 * r:
            overlap_steps += 1
        elif overlap_steps:
            break
    v = sim.velocities()
    e_meas = (v[1, 0] - v[0, 0]) / (2 * v0)
    meff = 0.5 * sim.masses()[0]
    return sim, e_meas, force_steps * sim.dt, overlap_steps * sim.dt, meff


@pytest.mark.parametrize("clip", [True, False])
@pytest.mark.parametrize("e", [0.3, 0.5, 0.8])
def test_two_disc_normal_impact(taichi_runtime, clip, e):
    td = taichi_runtime
    law = td.LinearSpringDashpot(k_n=2e5, restitution=e, friction=0.0, clip_normal=clip)
    sim, e_meas, t_force, t_overlap, meff = _two_disc(td, law)
    assert e_meas == pytest.approx(e, rel=0.01)
    zeta = law.damping_ratio
    tc = td.contact_duration(law.k_n, meff, zeta, clipped=clip)
    # force acts for t* (clipped) or the whole overlap (unclipped); resolution is one step
    assert abs(t_force - tc) <= 2 * sim.dt + 0.01 * tc
    if not clip:
        assert t_overlap == pytest.approx(math.pi / (math.sqrt(law.k_n / meff) * math.sqrt(1 - zeta ** 2)),
                                          abs=2 * sim.dt)


def test_momentum_and_energy_conserved_elastic_frictionless(taichi_runtime):
    td = taichi_runtime
    rng = np.random.default_rng(3)
    law = td.LinearSpringDashpot(k_n=1e5, restitution=1.0, friction=0.0)
    sim = td.Simulation(law=law, gravity=(0.0, 0.0), thickness_m=0.05, dt_fraction=1 / 50,
                        domain=((-1, -1), (2, 2)))
    x, r = td.fill_region(0.0, 0.0, 1.0, 1.0, 0.015, radius_max=0.025, gap=0.3, jitter=0.5, seed=1)
    v = rng.normal(0, 0.5, x.shape)
    w0 = rng.normal(0, 5, r.size)
    sim.add_discs(x=x, radius=r, density=1500.0, v=v, omega=w0)
    m = sim.masses()
    p0 = (m[:, None] * sim.velocities()).sum(0)
    e0 = sim.energies()
    sim.step(3000)
    p1 = (m[:, None] * sim.velocities()).sum(0)
    e1 = sim.energies()
    scale = (m[:, None] * np.abs(v)).sum()
    assert np.all(np.abs(p1 - p0) < 1e-12 * scale)
    assert sim.rebuilds > 2                     # the lists were rebuilt while it ran
    tot0 = e0["kinetic_J"] + e0["elastic_J"]
    tot1 = e1["kinetic_J"] + e1["elastic_J"]
    assert tot1 == pytest.approx(tot0, rel=2e-3)
    # without friction nothing exerts a torque
    assert np.allclose(sim.spins(), w0, rtol=0, atol=1e-12)


# ---------------------------------------------------------------- the contact law, pointwise
# One contact at a chosen overlap and relative velocity, stepped once from fresh history (spring
# xi = 0, rolling moment 0): the force the engine applied, read back from the velocity change
# (F = m dv/dt, torque = I dw/dt, I = m r^2 / 2), against the closed form of contact.py's law:
#   F_n = k_n delta + gamma_n v_n,  gamma_n = 2 zeta sqrt(k_n m_eff)          (Schwager & Poeschel 2008)
#   xi = v_t dt, F_t = -k_t xi - gamma_t v_t,  |F_t| <= mu F_n                 (Cundall & Strack 1979)
#   M_r = -k_r w_rel dt, k_r = k_t R*^2, |M_r| <= mu_r R* F_n                  (Ai et al. 2011, model C)
# force on disc i: -F_n n + F_t t (t = (-n_y, n_x)), torque r_i F_t + M_r.

def _closed_form(law, delta, vn, vt, wrel, m_eff, r_eff, dt):
    """(F_n, F_t, M_r) [N, N, N m] of law at one step from fresh history."""
    zeta = law.damping_ratio
    fn = law.k_n * delta + 2.0 * zeta * math.sqrt(law.k_n * m_eff) * vn
    if law.clip_normal:
        fn = max(fn, 0.0)
    ft = -law.k_t * vt * dt - 2.0 * zeta * math.sqrt(law.k_t * m_eff) * vt
    cap = law.friction * max(fn, 0.0)
    ft = max(-cap, min(cap, ft))
    mr = 0.0
    if law.rolling_friction > 0:
        mr = -law.k_t * r_eff ** 2 * wrel * dt
        mcap = law.rolling_friction * r_eff * max(fn, 0.0)
        mr = max(-mcap, min(mcap, mr))
    return fn - law.cohesion_N, ft, mr


def _applied(sim, k, dt):
    """(F (2,), torque) [N, N m] the first step applied to disc k, from its velocity change."""
    v0, w0 = sim.velocities()[k], sim.spins()[k]
    m, r = sim.masses()[k], sim.radii()[k]
    sim.step(1)
    return m * (sim.velocities()[k] - v0) / dt, 0.5 * m * r * r * (sim.spins()[k] - w0) / dt


@pytest.mark.parametrize("case", ["stick", "slide", "rolling", "rolling_capped"])
def test_disc_pair_force_is_the_closed_form_law(taichi_runtime, case):
    td = taichi_runtime
    mu_r = {"rolling": 0.05, "rolling_capped": 0.002}.get(case, 0.0)
    law = td.LinearSpringDashpot(k_n=2e5, restitution=0.4, friction=0.5, k_t_ratio=2.0 / 7.0,
                                 rolling_friction=mu_r)
    r1, r2, rho, t = 0.012, 0.018, 2500.0, 0.05
    delta = 4e-4                                          # overlap, m
    theta = 0.6                                           # direction of the line of centres
    n = np.array([math.cos(theta), math.sin(theta)])
    tv = np.array([-n[1], n[0]])
    vn, vt_lin = 0.08, {"stick": 0.002, "slide": 3.0}.get(case, 0.01)   # m/s
    w1, w2 = {"rolling": (3.0, -1.0), "rolling_capped": (40.0, -10.0)}.get(case, (0.0, 0.0))
    sim = td.Simulation(law=law, gravity=(0.0, 0.0), thickness_m=t, domain=((-1, -1), (1, 1)))
    x1 = np.zeros(2)
    x2 = x1 + (r1 + r2 - delta) * n
    v1 = vn * n + vt_lin * tv                              # disc 2 at rest: relative = v1
    sim.add_discs(x=[x1, x2], radius=[r1, r2], density=rho, v=[v1, [0.0, 0.0]], omega=[w1, w2])
    dt = sim.dt
    m1, m2 = sim.masses()
    vt = vt_lin + w1 * r1 + w2 * r2                        # sliding speed at the contact
    fn, ft, mr = _closed_form(law, delta, vn, vt, w1 - w2, m1 * m2 / (m1 + m2), r1 * r2 / (r1 + r2), dt)
    if case == "slide":
        assert abs(ft) == pytest.approx(law.friction * fn, rel=1e-12)    # at the Coulomb cap
    elif case == "stick":
        assert abs(ft) < 0.5 * law.friction * fn
    if case == "rolling_capped":
        assert abs(mr) == pytest.approx(mu_r * r1 * r2 / (r1 + r2) * fn, rel=1e-12)
    elif case == "rolling":
        assert 0.0 < abs(mr) < mu_r * r1 * r2 / (r1 + r2) * fn
    f, tq = _applied(sim, 0, dt)
    want = -fn * n + ft * tv
    np.testing.assert_allclose(f, want, rtol=1e-7, atol=1e-9 * fn)
    assert tq == pytest.approx(r1 * ft + mr, rel=1e-7, abs=1e-9 * fn * r1)
    assert sim.contact_force_magnitudes()[0] == pytest.approx(abs(fn), rel=1e-12)


@pytest.mark.parametrize("vt_lin", [0.003, 0.7])
def test_disc_segment_force_is_the_closed_form_law(taichi_runtime, vt_lin):
    """A disc on a static segment (m_eff = m, R* = r, the wall law); the wall feels the opposite."""
    td = taichi_runtime
    law = td.LinearSpringDashpot(k_n=3e5, restitution=0.6, friction=0.4, k_t_ratio=0.3,
                                 rolling_friction=0.03)
    wall_law = td.LinearSpringDashpot(k_n=5e5, restitution=0.3, friction=0.6, k_t_ratio=0.4,
                                      rolling_friction=0.02)
    r, delta, w = 0.015, 3e-4, 2.0
    sim = td.Simulation(law=law, wall_law=wall_law, gravity=(0.0, 0.0), thickness_m=0.1,
                        domain=((-1, -1), (1, 1)))
    wall = sim.add_segment((-0.5, 0.0), (0.5, 0.0))
    vn = 0.05                                              # approaching the wall (moving -y)
    sim.add_discs(x=[[0.1, r - delta]], radius=[r], density=2000.0, v=[[vt_lin, -vn]], omega=[w])
    dt = sim.dt
    m = sim.masses()[0]
    nvec = np.array([0.0, -1.0])                           # from the disc to its contact point
    tv = np.array([-nvec[1], nvec[0]])                     # (1, 0)
    vt = vt_lin + w * r
    fn, ft, mr = _closed_form(wall_law, delta, vn, vt, w, m, r, dt)
    f, tq = _applied(sim, 0, dt)
    want = -fn * nvec + ft * tv
    np.testing.assert_allclose(f, want, rtol=1e-7, atol=1e-9 * fn)
    assert tq == pytest.approx(r * ft + mr, rel=1e-7, abs=1e-9 * fn * r)
    np.testing.assert_allclose(wall.force(), -want, rtol=1e-12, atol=1e-12 * fn)
