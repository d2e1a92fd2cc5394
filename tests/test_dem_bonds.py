"""Contact bonds (LinearSpringDashpot.bond_strength_N > 0, Simulation.bond_contacts): closed forms
for a bonded pair's oscillation and its tensile and shear breaks, a bonded face that stands where
an unbonded one falls, the energy ledger across breaks, and the bond's survival of rebuilds and
save/load."""
import math

import numpy as np
import pytest


R = 0.01            # disc radius, m
RHO = 2500.0        # kg/m^3
T = 0.1             # thickness, m
K_N = 1e5           # N/m


def _mass():
    return RHO * math.pi * R * R * T            # kg


def _law(td, fb, fs=None, mu=0.0, e=1.0, k_t_ratio=2.0 / 7.0):
    return td.LinearSpringDashpot(k_n=K_N, restitution=e, friction=mu, k_t_ratio=k_t_ratio,
                                  bond_strength_N=fb, bond_shear_strength_N=fs)


def _pair(td, law, v, track_energy=True, dt_fraction=1 / 50, **kw):
    """Two touching discs on the x axis; disc 1 moves at v (m/s, 2-vector) relative to disc 0."""
    sim = td.Simulation(law=law, gravity=(0.0, 0.0), thickness_m=T, dt_fraction=dt_fraction,
                        domain=((-1.0, -1.0), (1.0, 1.0)), track_energy=track_energy, **kw)
    v = np.asarray(v, dtype=float)
    sim.add_discs(x=[[-R, 0.0], [R, 0.0]], radius=R, density=RHO, v=[-0.5 * v, 0.5 * v])
    return sim


def _gaps(sim, seconds, every=5):
    out = []
    n = int(round(seconds / sim.dt))
    for _ in range(n // every):
        sim.step(every)
        x = sim.positions()
        out.append(float(np.hypot(*(x[1] - x[0])) - 2 * R))
    return np.array(out)


def test_bonded_pair_oscillates_in_tension_and_compression(taichi_runtime):
    # bonded, undamped (e = 1): the pair is a harmonic oscillator of k_n and m_eff = m/2 about
    # touch, in tension as in compression: gap amplitude A = v / omega, omega = sqrt(k_n / m_eff)
    td = taichi_runtime
    m_eff = 0.5 * _mass()
    omega = math.sqrt(K_N / m_eff)
    v = 0.05
    amp = v / omega
    sim = _pair(td, _law(td, fb=3.0 * K_N * amp), v=[v, 0.0])
    assert sim.bond_contacts() == 1
    g = _gaps(sim, 6 * 2 * math.pi / omega, every=1)
    assert sim.bond_count() == 1
    assert g.max() == pytest.approx(amp, rel=5e-3)
    assert g.min() == pytest.approx(-amp, rel=5e-3)
    e = sim.energies()
    ke0 = 0.5 * m_eff * v * v
    assert e["kinetic_J"] + e["elastic_J"] == pytest.approx(ke0, rel=2e-3)
    assert e["dissipated_J"] == pytest.approx(0.0, abs=1e-12 * ke0)
    # without the bond the same pair simply parts at its own speed
    free = _pair(td, _law(td, fb=3.0 * K_N * amp), v=[v, 0.0])
    free.advance(0.01)
    assert free.bond_count() == 0
    vv = free.velocities()
    assert float(vv[1, 0] - vv[0, 0]) == pytest.approx(v, rel=1e-9)


def test_tensile_break_costs_the_stored_spring_energy(taichi_runtime):
    # a pair parting at v breaks where k_n |delta| = F_b; from there it flies free, so
    # 1/2 m_eff v_out^2 = 1/2 m_eff v^2 - F_b^2 / (2 k_n), and the ledger books F_b^2 / (2 k_n).
    # The break comes at the first step past F_b, up to v dt beyond the gap F_b / k_n: a fine step
    # (omega dt = pi / 1000) keeps that overshoot under 0.3 % of the gap
    td = taichi_runtime
    m_eff = 0.5 * _mass()
    omega = math.sqrt(K_N / m_eff)
    v = 0.05
    fb = 0.5 * K_N * v / omega                   # half the tension the undamped swing would reach
    sim = _pair(td, _law(td, fb=fb), v=[v, 0.0], dt_fraction=1 / 1000)
    sim.bond_contacts()
    sim.advance(0.02)
    assert sim.bond_count() == 0
    vv = sim.velocities()
    v_out = float(vv[1, 0] - vv[0, 0])
    assert v_out == pytest.approx(math.sqrt(v * v - fb * fb / (K_N * m_eff)), rel=5e-3)
    e = sim.energies()
    assert e["elastic_J"] == 0.0
    w_break = fb * fb / (2.0 * K_N)
    assert e["dissipated_J"] == pytest.approx(w_break, rel=1e-2)
    assert e["kinetic_J"] + e["dissipated_J"] == pytest.approx(0.5 * m_eff * v * v, rel=2e-3)


def test_shear_strength_holds_below_and_breaks_above(taichi_runtime):
    # a bonded pair sliding past each other at v_t: the contact point's relative motion has the
    # effective mass m/6 for two equal discs (1/m_t = 2/m + 2 r^2 / I, I = m r^2 / 2), so the
    # tangential spring swings to k_t v_t / omega_t, omega_t = sqrt(6 k_t / m).  A shear strength a
    # little above that holds the bond, a little below breaks it (frictionless: the pair then parts)
    td = taichi_runtime
    m = _mass()
    k_t = K_N * 2.0 / 7.0
    omega_t = math.sqrt(6.0 * k_t / m)
    v = 0.02
    f_peak = k_t * v / omega_t
    kept = {}
    for factor in (1.1, 0.9):
        sim = _pair(td, _law(td, fb=1e3, fs=factor * f_peak), v=[0.0, v])
        sim.bond_contacts()
        sim.advance(3 * 2 * math.pi / omega_t)
        kept[factor] = sim.bond_count()
    assert kept == {1.1: 1, 0.9: 0}


def _column(td, bonded, gx):
    """A square stack of discs (5 wide, 10 high, touching) on a floor, gravity tilted by gx."""
    law = td.LinearSpringDashpot(k_n=1e6, restitution=0.3, friction=0.5, bond_strength_N=200.0)
    wall = td.LinearSpringDashpot(k_n=1e6, restitution=0.3, friction=0.8)
    sim = td.Simulation(law=law, wall_law=wall, gravity=(gx, -9.81), thickness_m=T,
                        domain=((-2.0, -0.1), (2.0, 0.5)))
    xs, ys = np.meshgrid(np.arange(5) * 2 * R, R + np.arange(10) * 2 * R)
    sim.add_discs(x=np.c_[xs.ravel(), ys.ravel()], radius=R, density=RHO)
    sim.add_segment((-2.0, 0.0), (2.0, 0.0))
    if bonded:
        assert sim.bond_contacts(max_gap_m=1e-9) == 4 * 10 + 5 * 9     # every touching pair
    return sim


def test_a_bonded_face_stands_where_an_unbonded_one_falls(taichi_runtime):
    # cementation is what makes a cut face stand: a square stack sheared by tilted gravity folds
    # over unbonded (a square packing of discs is a mechanism), and stands bonded
    td = taichi_runtime
    drift = {}
    for bonded in (True, False):
        sim = _column(td, bonded, gx=1.5)
        top0 = sim.positions()[-1].copy()
        sim.advance(0.6)
        drift[bonded] = float(np.hypot(*(sim.positions()[-1] - top0)))
        if bonded:
            assert sim.bond_count() == 4 * 10 + 5 * 9
    assert drift[True] < 0.1 * R
    assert drift[False] > 3 * R


def test_ledger_closes_through_breaking_bonds(taichi_runtime):
    # a bonded stack dropped on the floor breaks bonds; the energy ledger (kinetic + potential +
    # elastic incl. bonds in tension + dissipated incl. the breaks) closes as the unbonded drop's does
    td = taichi_runtime
    err, broke = {}, {}
    for bonded in (True, False):
        law = td.LinearSpringDashpot(k_n=1e6, restitution=0.3, friction=0.5, bond_strength_N=2.0)
        wall = td.LinearSpringDashpot(k_n=1e6, restitution=0.3, friction=0.5)
        sim = td.Simulation(law=law, wall_law=wall, gravity=(0.0, -9.81), thickness_m=T,
                            domain=((-0.5, -0.1), (0.5, 0.8)), track_energy=True)
        xs, ys = np.meshgrid(np.arange(5) * 2 * R, 0.2 + np.arange(8) * 2 * R)
        sim.add_discs(x=np.c_[xs.ravel(), ys.ravel()], radius=R, density=RHO,
                      v=np.tile([0.0, -2.0], (40, 1)))
        sim.add_segment((-0.5, 0.0), (0.5, 0.0))
        n0 = sim.bond_contacts(max_gap_m=1e-9) if bonded else 0
        e0 = sim.energies()
        tot0 = e0["kinetic_J"] + e0["gravity_potential_J"] + e0["elastic_J"]
        sim.advance(0.3)
        e = sim.energies()
        tot = e["kinetic_J"] + e["gravity_potential_J"] + e["elastic_J"] + e["dissipated_J"]
        err[bonded] = abs(tot - tot0) / e["dissipated_J"]
        broke[bonded] = n0 - sim.bond_count()
    assert broke[True] > 20                           # the impact broke most bonds
    assert err[True] < max(2.0 * err[False], 0.01)


def test_bonds_survive_rebuilds_and_save_load(taichi_runtime, tmp_path):
    td = taichi_runtime
    m_eff = 0.5 * _mass()
    omega = math.sqrt(K_N / m_eff)
    v = 0.05
    amp = v / omega
    law = _law(td, fb=3.0 * K_N * amp)
    ref = _pair(td, law, v=[v, 0.01])
    ref.bond_contacts()
    ref.step(400)
    a = _pair(td, law, v=[v, 0.01])
    a.bond_contacts()
    a.step(150)
    a.rebuild()                                       # the lists again: the flag is carried
    a.step(50)
    a.save(tmp_path / "bonded.npz")
    b = td.Simulation.load(tmp_path / "bonded.npz")
    assert b.bond_count() == 1
    b.step(200)
    assert np.allclose(b.positions(), ref.positions(), rtol=0, atol=1e-13)


def test_bond_refusals(taichi_runtime):
    td = taichi_runtime
    with pytest.raises(ValueError, match="exclusive"):
        td.LinearSpringDashpot(k_n=1e5, cohesion_N=1.0, cohesion_range_m=1e-3, bond_strength_N=1.0)
    with pytest.raises(ValueError, match="bond_shear_strength_N needs"):
        td.LinearSpringDashpot(k_n=1e5, bond_shear_strength_N=1.0)
    with pytest.raises(ValueError, match="bond_strength_N"):
        td.LinearSpringDashpot(k_n=1e5, bond_strength_N=-1.0)
    law = _law(td, fb=10.0)                           # breaks at a gap of 1e-4 m
    with pytest.raises(ValueError, match="disc-disc"):
        td.Simulation(law=law, wall_law=law)
    with pytest.raises(ValueError, match="must exceed"):
        td.Simulation(law=law, skin=5e-5)
    plain = _pair(td, td.LinearSpringDashpot(k_n=1e5), v=[0.0, 0.0])
    with pytest.raises(ValueError, match="needs a law"):
        plain.bond_contacts()
    assert plain.bond_count() == 0
    sim = _pair(td, law, v=[0.0, 0.0])
    with pytest.raises(ValueError, match="max_gap_m"):
        sim.bond_contacts(max_gap_m=1e-3)
    assert sim.skin >= 2.0 * law.bond_break_gap_m
