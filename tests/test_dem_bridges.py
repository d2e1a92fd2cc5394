"""Capillary-style bridges (LinearSpringDashpot.cohesion_range_m > 0): closed forms for the pull,
the well a bridge costs to break, its hysteresis and the energy ledger."""
import math

import numpy as np
import pytest


R = 0.01            # disc radius, m
RHO = 2500.0        # kg/m^3
F0 = 2.0            # contact pull, N (for the 0.1 m thickness below)
S_RUP = 0.002       # rupture gap, m


def _law(td, e=1.0, coh=F0, rng=S_RUP, mu=0.0):
    return td.LinearSpringDashpot(k_n=1e5, restitution=e, friction=mu, cohesion_N=coh,
                                  cohesion_range_m=rng)


def _pair(td, law, gap, v_rel, track_energy=True):
    """Two discs on the x axis, centres 2 R + gap apart, closing at v_rel (m/s, > 0 toward each other)."""
    sim = td.Simulation(law=law, gravity=(0.0, 0.0), thickness_m=0.1, dt_fraction=1 / 50,
                        domain=((-1.0, -1.0), (1.0, 1.0)), track_energy=track_energy)
    h = R + 0.5 * gap
    sim.add_discs(x=[[-h, 0.0], [h, 0.0]], radius=R, density=RHO,
                  v=[[0.5 * v_rel, 0.0], [-0.5 * v_rel, 0.0]])
    return sim


def test_bridge_force_and_energy_closed_forms(taichi_runtime):
    td = taichi_runtime
    lam = S_RUP / td.BRIDGE_DECAY
    assert td.bridge_force_N(0.0, F0, S_RUP) == F0
    assert td.bridge_force_N(0.5 * S_RUP, F0, S_RUP) == pytest.approx(F0 * math.exp(-0.5 * td.BRIDGE_DECAY))
    assert td.bridge_force_N(S_RUP, F0, S_RUP) == 0.0
    assert td.bridge_force_N(0.0, F0, 0.0) == 0.0
    # the well is the integral of the pull from s to rupture (quadrature, independent of the formula)
    from scipy.integrate import quad

    work, _ = quad(lambda x: td.bridge_force_N(x, F0, S_RUP), 0.3 * S_RUP, S_RUP)
    assert td.bridge_energy_J(0.3 * S_RUP, F0, S_RUP) == pytest.approx(work, rel=1e-9)
    assert td.bridge_energy_J(0.0, F0, S_RUP) == pytest.approx(F0 * lam * (1 - math.exp(-td.BRIDGE_DECAY)))


def test_a_bridge_forms_only_on_contact(taichi_runtime):
    # two discs at rest within the range but never touched: no pull (hysteresis), so they stay put
    td = taichi_runtime
    sim = _pair(td, _law(td), gap=0.5 * S_RUP, v_rel=0.0)
    x0 = sim.positions().copy()
    sim.advance(0.05)
    assert np.array_equal(sim.positions(), x0)


def test_parting_pair_loses_the_well_and_no_more(taichi_runtime):
    # elastic (e = 1) head-on pair: it meets, a bridge forms, and it parts beyond the range. Energy:
    # 1/2 m_eff v_out^2 = 1/2 m_eff v_in^2 - W0, W0 = F0 lambda (1 - e^-4) (the constant contact pull
    # does no net work in and out); without the range the pair leaves at its own speed
    td = taichi_runtime
    m = RHO * math.pi * R * R * 0.1
    m_eff = 0.5 * m
    w0 = td.bridge_energy_J(0.0, F0, S_RUP)
    v_in = math.sqrt(2.0 * 4.0 * w0 / m_eff)          # four times the escape energy
    out, ke = {}, {}
    for rng in (S_RUP, 0.0):
        sim = _pair(td, _law(td, rng=rng), gap=1e-4, v_rel=v_in)
        sim.advance(0.3)
        v = sim.velocities()
        gap = float(sim.positions()[1, 0] - sim.positions()[0, 0] - 2 * R)
        assert gap > S_RUP                               # parted past the rupture distance
        out[rng] = float(v[1, 0] - v[0, 0])              # relative speed, m/s (> 0: parting)
        e = sim.energies()
        ke[rng] = e["kinetic_J"]
        assert e["elastic_J"] == 0.0
        # the well went into "dissipated" when the bridge formed (the only loss at e = 1)
        assert e["dissipated_J"] == pytest.approx(w0 if rng > 0 else 0.0, rel=1e-9, abs=1e-12)
        dt = sim.dt
    ke_in = 0.5 * m_eff * v_in ** 2
    # with bridges the pull is continuous at touch (F0 on both sides), so the ledger closes to O(dt^2)
    assert ke[S_RUP] + w0 == pytest.approx(ke_in, rel=2e-3)
    assert out[S_RUP] == pytest.approx(math.sqrt(v_in ** 2 - 2.0 * w0 / m_eff), rel=3e-3)
    # the constant pull alone jumps from F0 to 0 as the discs part: its energy error is the jump's
    # work over about a step, F0 v dt, on the way in and out
    assert abs(ke[0.0] - ke_in) <= 2.0 * F0 * v_in * dt
    assert out[0.0] == pytest.approx(v_in, rel=0.01)


def test_slow_pair_is_caught_by_its_bridge(taichi_runtime):
    # below the escape speed the bridge holds: the pair oscillates and never parts past the range
    td = taichi_runtime
    m_eff = 0.5 * RHO * math.pi * R * R * 0.1
    w0 = td.bridge_energy_J(0.0, F0, S_RUP)
    v_in = math.sqrt(2.0 * 0.5 * w0 / m_eff)          # half the escape energy
    sim = _pair(td, _law(td, e=1.0), gap=1e-4, v_rel=v_in, track_energy=False)
    widest = 0.0
    for _ in range(60):
        sim.advance(0.005)
        widest = max(widest, float(sim.positions()[1, 0] - sim.positions()[0, 0] - 2 * R))
    assert 0.0 < widest < S_RUP
    # furthest gap: the well left at it equals what the pair brought, W(s_max) = W0 - 1/2 m_eff v_in^2
    # (the contact pull's work in and out cancels); energy is checked to the sampling (every 5 ms)
    assert td.bridge_energy_J(widest, F0, S_RUP) >= w0 - 0.5 * m_eff * v_in ** 2 - 1e-9


def test_bridge_skin_and_wall_law_checks(taichi_runtime):
    td = taichi_runtime
    with pytest.raises(ValueError, match="cohesion_range_m"):
        td.LinearSpringDashpot(k_n=1e5, cohesion_range_m=-1e-3)
    with pytest.raises(ValueError, match="skin"):
        td.Simulation(law=_law(td), skin=0.5 * S_RUP)
    with pytest.raises(ValueError, match="disc-disc only"):
        td.Simulation(law=_law(td), wall_law=_law(td))
    sim = td.Simulation(law=_law(td), domain=((-1, -1), (1, 1)))
    sim.add_discs(x=[[0.0, 0.0]], radius=0.001, density=RHO)
    assert sim.skin > S_RUP                              # the default skin outgrows the range
    assert sim.wall_law.cohesion_range_m == 0.0


def test_bridges_survive_save_and_load(taichi_runtime, tmp_path):
    # a bridged pair apart across a gap keeps its pull through save/load (the history carries it)
    td = taichi_runtime
    m_eff = 0.5 * RHO * math.pi * R * R * 0.1
    w0 = td.bridge_energy_J(0.0, F0, S_RUP)
    v_in = math.sqrt(2.0 * 0.6 * w0 / m_eff)
    a = _pair(td, _law(td), gap=1e-4, v_rel=v_in, track_energy=False)
    a.advance(0.02)
    p = tmp_path / "pair.npz"
    a.save(p)
    b = td.Simulation.load(p)
    a.advance(0.05)
    b.advance(0.05)
    np.testing.assert_allclose(b.positions(), a.positions(), rtol=0, atol=1e-12)



def _bed(td, coh=2.0, rng=0.1 * R, pair_block=None):
    law = td.LinearSpringDashpot(k_n=2e6, restitution=0.4, friction=0.5, cohesion_N=coh, cohesion_range_m=rng)
    sim = td.Simulation(law=law, thickness_m=0.1, dt_fraction=1 / 50, track_energy=True,
                        domain=((-0.5, -0.5), (0.8, 1.0)), pair_block=pair_block)
    x, r = td.fill_region(0.0, 0.0, 0.3, 0.3, R, gap=0.05, seed=3)
    sim.add_discs(x=x, radius=r, density=RHO)
    for a, b in [((0, 0), (0.3, 0)), ((0, 0), (0, 0.5)), ((0.3, 0), (0.3, 0.5))]:
        sim.add_segment(a, b)
    return sim


def _ledger(sim, seconds):
    """(mechanical energy lost, dissipated) over ``seconds`` [J]."""
    e0 = sim.energies()
    total0 = e0["kinetic_J"] + e0["gravity_potential_J"] + e0["elastic_J"]
    sim.advance(seconds)
    e1 = sim.energies()
    return total0 - (e1["kinetic_J"] + e1["gravity_potential_J"] + e1["elastic_J"]), e1["dissipated_J"]


def test_bed_with_bridges_ledger_and_pair_schemes(taichi_runtime):
    # a bed falling into a box with bridges, friction and damping
    td = taichi_runtime
    a, plain = _bed(td), _bed(td, coh=0.0, rng=0.0)
    lost, diss = _ledger(a, 0.4)
    lost0, diss0 = _ledger(plain, 0.4)
    # the bridges' wells (a few hundred formed, ~9 % of the dissipation) are in the ledger: its
    # mismatch is the cohesionless bed's own (the impacts' integration error, ~5 % at this step)
    assert lost / diss - lost0 / diss0 == pytest.approx(0.0, abs=0.015)
    # the computed-once pair scheme (blocks and rings) gives the trajectory of every pair computed
    # twice, over the first 0.1 s (later the pile's chaos grows the rounding of the sums' order)
    a1, b = _bed(td), _bed(td, pair_block=1)
    a1.advance(0.1)
    b.advance(0.1)
    np.testing.assert_allclose(b.positions(), a1.positions(), rtol=0, atol=1e-8)
    # some pairs are bridged across a gap at the end
    x, r = a.positions(), a.radii()
    d = np.hypot(*(x[:, None, :] - x[None, :, :]).transpose(2, 0, 1)) - (r[:, None] + r[None, :])
    iu = np.triu_indices(len(r), 1)
    assert np.count_nonzero((d[iu] > 0) & (d[iu] < 0.1 * R)) > 0
