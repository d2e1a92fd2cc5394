"""Optional physics (rolling resistance, cohesion) and output (VTK)."""
import math

import numpy as np
import pytest


def test_rolling_resistance_decelerates_at_two_thirds_mu_r_g_and_stops(taichi_runtime):
    td = taichi_runtime
    g, r, mu_r, v0 = 9.81, 0.03, 0.05, 0.3
    law = td.LinearSpringDashpot(k_n=1e6, restitution=0.5, friction=0.8, rolling_friction=mu_r)
    sim = td.Simulation(law=law, gravity=(0.0, -g), thickness_m=0.1, domain=((-1, -1), (3, 1)))
    sim.add_segment((-1.0, 0.0), (3.0, 0.0))
    m = 2000 * math.pi * r * r * 0.1
    # start rolling without slip: v = -omega r
    sim.add_discs(x=[[0.0, r - m * g / law.k_n]], radius=[r], density=2000.0, v=[[v0, 0.0]],
                  omega=[-v0 / r])
    # rolling: m a = F_t, I alpha = -F_t r + M_r, a = -alpha r, |M_r| = mu_r r m g (Ai et al. 2011)
    # -> a = -(2/3) mu_r g for I = m r^2 / 2
    a_th = 2.0 / 3.0 * mu_r * g
    t_stop = v0 / a_th
    ts, vs = [], []
    while sim.time < 0.7 * t_stop:
        sim.advance(0.02)
        ts.append(sim.time)
        vs.append(sim.velocities()[0, 0])
    assert -np.polyfit(ts, vs, 1)[0] == pytest.approx(a_th, rel=0.03)
    sim.advance(0.6 * t_stop)
    x_rest = sim.positions()[0, 0]
    assert abs(sim.velocities()[0, 0]) < 1e-3 * v0 and abs(sim.spins()[0]) < 1e-3 * v0 / r
    sim.advance(0.2)
    assert abs(sim.positions()[0, 0] - x_rest) < 1e-4 * r          # stays put: no creeping or rocking
    assert x_rest == pytest.approx(v0 ** 2 / (2 * a_th), rel=0.03)


@pytest.mark.parametrize("pull_over_weight", [2.0, 0.5])
def test_cohesion_holds_a_disc_under_a_ceiling_only_if_strong_enough(taichi_runtime, pull_over_weight):
    td = taichi_runtime
    g, r, k = 9.81, 0.02, 1e6
    m = 2000 * math.pi * r * r * 0.1
    c = pull_over_weight * m * g
    law = td.LinearSpringDashpot(k_n=k, restitution=0.3, friction=0.5, cohesion_N=c)
    sim = td.Simulation(law=law, gravity=(0.0, -g), thickness_m=0.1, domain=((-1, -2), (1, 1)))
    sim.add_segment((-1.0, 0.0), (1.0, 0.0))
    sim.add_discs(x=[[0.0, -r + 1e-5]], radius=[r], density=2000.0)
    sim.advance(0.3)
    y = sim.positions()[0, 1]
    if c > m * g:
        # equilibrium: c - k delta = m g  ->  delta = (c - m g) / k
        assert -r + (c - m * g) / k == pytest.approx(y, abs=1e-3 * (c - m * g) / k + 1e-12)
    else:
        assert y < -r - 0.1


def test_vtk_output_has_the_disc_fields(taichi_runtime, tmp_path):
    td = taichi_runtime
    law = td.LinearSpringDashpot(k_n=1e6, restitution=0.5, friction=0.5)
    sim = td.Simulation(law=law, thickness_m=0.1)
    x, r = td.fill_region(0, 0, 0.3, 0.2, 0.01, seed=2)
    sim.add_discs(x=x, radius=r, density=2000.0)
    for a, b in [((0, 0), (0.3, 0)), ((0, 0), (0, 0.3)), ((0.3, 0), (0.3, 0.3))]:
        sim.add_segment(a, b)
    td.settle(sim, ke_per_disc_J=1e-6, max_time_s=2.0)
    f = td.write_vtk(sim, tmp_path / "frame_0001")
    text = open(f, "rb").read()
    assert f.endswith(".vtu") and f"NumberOfPoints=\"{sim.n_discs}\"".encode() in text
    for name in td.output.VTK_FIELDS:
        name = name.encode()
        assert name in text
    assert sim.contact_force_magnitudes().max() > 0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left


def test_background_damping_decays_free_motion_and_counts_as_dissipated(taichi_runtime):
    # a free disc under drag -gamma m v: v_n = v0 / (1 + gamma dt)^n -> v0 exp(-gamma t), same for
    # the spin; the kinetic energy it loses is booked as dissipated; zero damping leaves it alone
    td = taichi_runtime
    law = td.LinearSpringDashpot(k_n=1e5, restitution=0.5, friction=0.5)
    sim = td.Simulation(law=law, gravity=(0.0, 0.0), thickness_m=0.1, domain=((-1, -1), (1, 1)),
                        track_energy=True, background_damping_per_s=20.0)
    sim.add_discs(x=[[0.0, 0.0]], radius=[0.01], density=2000.0, v=[[0.01, 0.0]], omega=[3.0])
    e0 = sim.energies()
    n = sim.advance(0.05)
    f = (1.0 + 20.0 * sim.dt) ** -n
    assert sim.velocities()[0, 0] == pytest.approx(0.01 * f, rel=1e-9)
    assert sim.spins()[0] == pytest.approx(3.0 * f, rel=1e-9)
    assert f == pytest.approx(np.exp(-20.0 * 0.05), rel=0.01)
    e1 = sim.energies()
    assert e0["kinetic_J"] - e1["kinetic_J"] == pytest.approx(e1["dissipated_J"], rel=1e-9)
    sim.background_damping_per_s = 0.0
    v = sim.velocities().copy()
    sim.advance(0.01)
    np.testing.assert_array_equal(sim.velocities(), v)
    with pytest.raises(ValueError, match="background_damping_per_s"):
        sim.background_damping_per_s = -1.0
