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
