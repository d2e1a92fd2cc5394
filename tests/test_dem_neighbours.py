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


def _pile_on_a_big_disc(td, tmp_path=None, **kw):
    """Small discs (r = 0.05 m) falling onto a big one (r = 0.3 m) on a floor: the big disc's
    partners grow from 0 to well over NBR_AUTO_START while the pile forms."""
    law = td.LinearSpringDashpot(k_n=5e6, restitution=0.3, friction=0.5, rolling_friction=0.05)
    sim = td.Simulation(law=law, gravity=(0.0, -9.81), domain=((-1.0, -0.1), (1.0, 2.0)), **kw)
    sim.add_segment((-1.0, 0.0), (1.0, 0.0))
    sim.add_segment((-1.0, 0.0), (-1.0, 2.0))
    sim.add_segment((1.0, 0.0), (1.0, 2.0))
    gx, gy = np.meshgrid(np.linspace(-0.6, 0.6, 11), np.linspace(0.72, 1.2, 5))
    x = np.vstack([[0.0, 0.3], np.column_stack([gx.ravel(), gy.ravel()])])
    r = np.r_[0.3, np.full(gx.size, 0.05)]
    sim.add_discs(x=x, radius=r, density=1000.0)
    return sim


def test_neighbour_rows_grow_mid_run_without_changing_the_trajectory(taichi_runtime, tmp_path):
    """max_neighbours=None starts with NBR_AUTO_START slots and widens the rows when a rebuild
    finds more partners: the run is bit for bit the one with wide rows from the start (same sorted
    lists, history copied across), and a save after the growth loads and continues exactly."""
    td = taichi_runtime
    from taichi_dem import layout as L

    grown = _pile_on_a_big_disc(td)
    wide = _pile_on_a_big_disc(td, max_neighbours=40)
    grown.step(10)
    assert grown.neighbour_slots == L.NBR_AUTO_START and grown.neighbour_row_growths == 0
    n_steps = int(round(0.5 / grown.dt))
    grown.step(n_steps)
    wide.step(10 + n_steps)
    partners = np.bincount(grown.neighbour_pairs().ravel(), minlength=grown.n_discs)
    assert partners[0] > L.NBR_AUTO_START                  # the pile formed on the big disc
    assert grown.neighbour_row_growths >= 1 and grown.neighbour_slots >= partners[0]
    assert np.array_equal(grown.positions(), wide.positions())
    assert np.array_equal(grown.spins(), wide.spins())
    grown.save(tmp_path / "grown.sim")
    again = td.Simulation.load(tmp_path / "grown.sim")     # rows cut to the slots in use
    in_use = np.bincount(grown.neighbour_pairs().ravel(), minlength=grown.n_discs).max()
    assert again.neighbour_slots == max(L.NBR_AUTO_START, in_use) <= grown.neighbour_slots
    assert again.neighbour_row_growths == grown.neighbour_row_growths
    grown.step(200)
    again.step(200)
    assert np.array_equal(grown.positions(), again.positions())


def _stirred_bed(td, **kw):
    """A dense polydisperse bed, stirred (random velocities and spins), with friction and rolling
    resistance: most pairs in contact and sliding or rolling at their caps."""
    law = td.LinearSpringDashpot(k_n=1e5, restitution=0.4, friction=0.5, rolling_friction=0.1)
    x, r = td.fill_region(0.0, 0.0, 1.0, 0.5, 0.012, radius_max=0.02, method="random", seed=3)
    sim = td.Simulation(law=law, gravity=(0.0, -9.81), domain=((-0.05, -0.05), (1.05, 1.0)), **kw)
    for a, b in (((0.0, 0.0), (1.0, 0.0)), ((0.0, 0.0), (0.0, 1.0)), ((1.0, 0.0), (1.0, 1.0))):
        sim.add_segment(a, b)
    rng = np.random.default_rng(5)
    sim.add_discs(x=x, radius=r, density=2000.0, v=rng.normal(0.0, 0.3, (len(r), 2)),
                  omega=rng.normal(0.0, 20.0, len(r)))
    return sim


def test_pairs_computed_once_match_pairs_computed_by_both_discs(taichi_runtime):
    """The substep computes a pair inside a block once and hands the partner its share (force -F,
    torque r_j f_t - m_r); with blocks of one disc every pair is computed by both discs.  The two
    must give the same motion up to the order of the force sums."""
    td = taichi_runtime
    once = _stirred_bed(td, pair_block=64)     # many blocks: pairs inside and across them
    twice = _stirred_bed(td, pair_block=1)
    once.step(300)
    twice.step(300)
    assert once.pair_block_size == 64 and twice.pair_block_size == 1 and once.n_discs > 5 * 64
    assert np.abs(once.positions() - twice.positions()).max() < 1e-10
    assert np.abs(once.spins() - twice.spins()).max() < 1e-6 * np.abs(twice.spins()).max()


def test_a_save_continues_under_other_blocks(taichi_runtime, tmp_path):
    """A pair computed once keeps its spring only in the lower id's slot; a load copies it into
    the higher id's, so a run saved with one block size continues under another (here blocks of
    one disc, where every slot is read) as it would have gone on."""
    td = taichi_runtime
    sim = _stirred_bed(td, pair_block=64)
    sim.step(150)
    sim.save(tmp_path / "b64.sim")
    other = td.Simulation.load(tmp_path / "b64.sim", pair_block=1)
    assert other.pair_block_size == 1
    sim.step(150)
    other.step(150)
    assert np.abs(sim.positions() - other.positions()).max() < 1e-10


def test_a_load_cuts_rows_wider_than_their_discs_use(taichi_runtime, tmp_path):
    """A save whose rows are wider than its discs need (a bed cached before rows were sized to use)
    loads with rows of max(NBR_AUTO_START, slots in use), the wall slot moved to the new row end,
    and continues bit for bit."""
    import json

    td = taichi_runtime
    from taichi_dem import layout as L

    sim = _stirred_bed(td)
    sim.step(50)
    sim.save(tmp_path / "narrow.sim")
    with np.load(tmp_path / "narrow.sim") as z:
        data = {k: z[k] for k in z.files}
    meta = json.loads(str(data["meta"]))
    maxn, wide = meta["maxn"], meta["maxn"] + 5
    hw = data["hist"].shape[1] // maxn
    nbr = np.zeros((data["nbr"].shape[0], wide + 2), np.int32)
    nbr[:, :maxn + 1] = data["nbr"][:, :maxn + 1]
    nbr[:, wide + 1] = data["nbr"][:, maxn + 1]
    hist = np.zeros((data["hist"].shape[0], hw * wide))
    hist[:, :hw * maxn] = data["hist"]
    assert (nbr[:, wide + 1] >= 0).any()                   # some discs have wall-table rows
    meta["maxn"] = wide
    data.update(nbr=nbr, hist=hist, meta=np.array(json.dumps(meta)))
    np.savez(tmp_path / "wide.npz", **data)
    again = td.Simulation.load(tmp_path / "wide.npz")
    in_use = int(data["nbr"][:, 0].max())
    assert again.neighbour_slots == max(L.NBR_AUTO_START, in_use) < wide
    sim.step(100)
    again.step(100)
    assert np.array_equal(sim.positions(), again.positions())
    assert np.array_equal(sim.walls[0].force(), again.walls[0].force())
