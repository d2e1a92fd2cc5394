"""Linked cells and Verlet lists against brute force."""
import numpy as np


def _brute_pairs(x, r, cut):
    d = np.hypot(x[:, None, 0] - x[None, :, 0], x[:, None, 1] - x[None, :, 1])
    i, j = np.nonzero((d < r[:, None] + r[None, :] + cut) & np.triu(np.ones_like(d, bool), 1))
    return set(zip(i.tolist(), j.tolist()))


def _pairs(sim):
    return set(map(tuple, sim.neighbour_pairs().tolist()))


def test_random_polydisperse_lists_match_brute_force(taichi_runtime):
    td = taichi_runtime
    law = td.LinearSpringDashpot(k_n=1e5, restitution=0.5, friction=0.4)
    x, r = td.fill_region(0.0, 0.0, 1.0, 0.7, 0.01, radius_max=0.025, method="random", n_max=600, seed=4)
    sim = td.Simulation(law=law, gravity=(0.0, 0.0), skin=0.004, domain=((-0.1, -0.1), (1.1, 0.8)))
    sim.add_discs(x=x, radius=r, density=1000.0)
    assert _pairs(sim) == _brute_pairs(sim.positions(), r, 0.004)


def test_discs_on_cell_edges_and_domain_edges(taichi_runtime):
    td = taichi_runtime
    law = td.LinearSpringDashpot(k_n=1e5, restitution=0.5, friction=0.4)
    r, skin = 0.01, 0.005
    cell = 2 * r + skin
    lo = np.array([0.0, 0.0])
    hi = lo + 6 * cell
    # centres exactly on cell boundaries, on the domain edges and just inside them
    pts = [[k * cell, 0.0] for k in range(0, 7, 2)] + [[0.0, k * cell] for k in (2, 4, 6)]
    pts += [[6 * cell, 6 * cell], [6 * cell - 1e-12, 3 * cell], [3 * cell, 3 * cell],
            [3 * cell + 2 * r + skin * 0.999, 3 * cell], [3 * cell, 3 * cell - 2 * r - skin * 0.999],
            [3 * cell - 2 * r - skin * 1.001, 3 * cell]]
    x = np.array(pts)
    sim = td.Simulation(law=law, gravity=(0.0, 0.0), skin=skin, domain=(tuple(lo), tuple(hi)),
                        max_overlap_fraction=0.9)
    sim.add_discs(x=x, radius=np.full(len(x), r), density=1000.0)
    got = _pairs(sim)
    want = _brute_pairs(x, np.full(len(x), r), skin)
    assert got == want
    assert len(want) >= 2          # the pairs a skin-width apart across a cell edge are found


def test_contacts_stay_exact_while_discs_move(taichi_runtime):
    td = taichi_runtime
    rng = np.random.default_rng(7)
    law = td.LinearSpringDashpot(k_n=2e6, restitution=0.7, friction=0.3)
    x, r = td.fill_region(0.0, 0.0, 0.6, 0.6, 0.01, radius_max=0.02, gap=0.2, jitter=1.0, seed=2)
    sim = td.Simulation(law=law, gravity=(0.0, -9.81), domain=((-0.2, -0.2), (0.8, 0.8)))
    sim.add_discs(x=x, radius=r, density=1000.0, v=rng.normal(0, 0.5, x.shape))
    for w in [((0, 0), (0.6, 0)), ((0, 0), (0, 0.7)), ((0.6, 0), (0.6, 0.7))]:
        sim.add_segment(*w)
    seen_contacts = 0
    for _ in range(12):
        sim.step(97)
        xx = sim.positions()
        got = set(map(tuple, sim.contact_pairs().tolist()))
        want = _brute_pairs(xx, r, 0.0)
        assert got == want
        seen_contacts += len(want)
    assert seen_contacts > 40 and sim.rebuilds > 3


def test_spring_history_survives_rebuilds(taichi_runtime):
    # a disc held on a 10 degree slope by static friction and rolling resistance (tan 10 deg < both):
    # with a skin so thin that the lists are rebuilt at nearly every step, only carried-over
    # tangential and rolling springs keep it in place
    import math
    td = taichi_runtime
    ang, r, g = math.radians(10.0), 0.02, 9.81
    law = td.LinearSpringDashpot(k_n=1e6, restitution=0.5, friction=0.6, rolling_friction=0.5)
    sim = td.Simulation(law=law, gravity=(0.0, -g), thickness_m=0.1, skin=1e-9,
                        domain=((-1, -1), (1, 1)))
    t_hat = np.array([math.cos(ang), -math.sin(ang)])
    n_hat = np.array([math.sin(ang), math.cos(ang)])
    sim.add_segment(tuple(-0.5 * t_hat), tuple(0.5 * t_hat))
    m = 2000 * math.pi * r * r * 0.1
    sim.add_discs(x=[(r - m * g * math.cos(ang) / law.k_n) * n_hat], radius=[r], density=2000.0)
    sim.advance(0.05)
    x0 = sim.positions()[0].copy()
    rb0 = sim.rebuilds
    sim.advance(0.2)
    assert sim.rebuilds - rb0 > 100
    assert np.linalg.norm(sim.positions()[0] - x0) < 1e-3 * r
