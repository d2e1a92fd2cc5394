"""Kinematic bodies: wrench reduction, tags, impulse balance, convex corners, energy bookkeeping."""

import numpy as np
import pytest


def _law(td, **kw):
    return td.LinearSpringDashpot(k_n=kw.pop("k_n", 1e6), restitution=kw.pop("e", 0.3),
                                  friction=kw.pop("mu", 0.5), **kw)


def test_discs_resting_on_a_body_load_it_by_their_weight(taichi_runtime):
    td = taichi_runtime
    sim = td.Simulation(law=_law(td), thickness_m=0.1, domain=((-2, -2), (2, 2)))
    table = sim.add_body(vertices=[[-0.5, -0.1], [0.5, -0.1], [0.5, 0.0], [-0.5, 0.0]],
                         tags=["bottom", "right", "top", "left"])
    table.set_pose(0.2, 0.3, 0.0)
    xs = np.array([-0.2, 0.1, 0.45])
    r = 0.02
    sim.add_discs(x=np.c_[0.2 + xs, np.full(3, 0.3 + r)], radius=r, density=2000.0)
    sim.advance(0.3)
    w = sim.masses() * 9.81
    wr = table.wrench(about=(0.0, 0.0))
    assert wr["top"][:2] == pytest.approx([0.0, -w.sum()], rel=1e-3, abs=1e-6 * w.sum())
    assert np.all(wr["bottom"] == 0) and np.all(wr["left"] == 0)
    # moment about the origin of weights at x = 0.2 + xs: sum(-w x)
    assert wr.moment_Nm == pytest.approx(-(w * (0.2 + xs)).sum(), rel=1e-3)
    # the same reduction about another point differs by (p - q) x F
    p = (0.7, -0.4)
    assert table.moment(about=p) == pytest.approx(wr.moment_Nm - (p[0] * wr.fy_N - p[1] * wr.fx_N), rel=1e-9)
    assert table.force() == pytest.approx(wr.total[:2])
    assert table.force("top") == pytest.approx(wr.total[:2])


def test_pushing_body_impulse_equals_momentum_given_to_discs(taichi_runtime):
    td = taichi_runtime
    sim = td.Simulation(law=_law(td, e=0.5, mu=0.4), gravity=(0.0, 0.0), thickness_m=0.1,
                        domain=((-1, -1), (2, 1)))
    x, r = td.fill_region(0.1, -0.2, 0.5, 0.2, 0.015, gap=0.1, jitter=0.5, seed=3)
    sim.add_discs(x=x, radius=r, density=2000.0)
    blade = sim.add_body(vertices=[[0, -0.25], [0.02, -0.25], [0.02, 0.25], [0, 0.25]],
                         tags=["back", "top", "front", "bottom"])
    m = sim.masses()
    impulse = np.zeros(2)
    ang_imp = 0.0
    v_b, w_b = 0.8, 0.5
    for k in range(1500):
        t = sim.time
        blade.set_pose(0.05 + v_b * t, 0.0, w_b * t, vx=v_b, vy=0.0, omega=w_b)
        sim.step(1)
        impulse += blade.force() * sim.dt
    p = (m[:, None] * sim.velocities()).sum(0)
    assert np.linalg.norm(impulse) > 0.1 * m.sum() * v_b        # it pushed hard
    np.testing.assert_allclose(p, -impulse, rtol=1e-9, atol=1e-9 * np.abs(impulse).max())


def test_convex_corner_counts_one_contact(taichi_runtime):
    td = taichi_runtime
    # a disc dropped on the apex of a wedge: the two segments share the apex, force = weight once
    sim = td.Simulation(law=_law(td, e=0.2, mu=0.0), thickness_m=0.1, domain=((-1, -1), (1, 1)))
    wedge = sim.add_body(vertices=[[-0.2, -0.2], [0.0, 0.0], [0.2, -0.2]], segments=[[0, 1], [1, 2]])
    r = 0.02
    sim.add_discs(x=[[0.0, r]], radius=r, density=2000.0)
    sim.advance(0.2)
    assert wedge.force()[1] == pytest.approx(-sim.masses()[0] * 9.81, rel=1e-3)
    assert sim.positions()[0, 1] == pytest.approx(r - sim.masses()[0] * 9.81 / 1e6, rel=1e-4)


def test_energy_balance_closes_with_damping_friction_and_body_work(taichi_runtime):
    td = taichi_runtime
    law = _law(td, k_n=2e6, e=0.4, mu=0.5)
    sim = td.Simulation(law=law, thickness_m=0.1, dt_fraction=1 / 50, track_energy=True,
                        domain=((-0.5, -0.5), (1.5, 1.5)))
    x, r = td.fill_region(0.0, 0.0, 0.6, 0.4, 0.012, gap=0.05, seed=1)
    sim.add_discs(x=x, radius=r, density=2000.0)
    for a, b in [((0, 0), (1.0, 0)), ((0, 0), (0, 1.0)), ((1.0, 0), (1.0, 1.0))]:
        sim.add_segment(a, b)
    blade = sim.add_body(vertices=[[0, 0], [0.03, 0], [0.03, 0.2], [0, 0.2]])
    blade.set_pose(-0.04, 0.005, 0.0, vx=0.5)
    e0 = sim.energies()
    total0 = e0["kinetic_J"] + e0["gravity_potential_J"] + e0["elastic_J"]
    for k in range(3000):
        t = sim.time
        blade.set_pose(-0.04 + 0.5 * t, 0.005, 0.0, vx=0.5)
        sim.step(1)
    e1 = sim.energies()
    work = sum(e1["body_work_J"])
    lost = total0 - (e1["kinetic_J"] + e1["gravity_potential_J"] + e1["elastic_J"])
    assert work > 0.05 * e1["dissipated_J"] > 0
    # lost mechanical energy + work in = dissipated, to within the step's O(dt) error
    assert lost + work == pytest.approx(e1["dissipated_J"], rel=0.03)
    assert blade.work_J() == pytest.approx(e1["body_work_J"][3])


def test_in_kernel_tag_sums_match_per_contact_reduction(taichi_runtime):
    # the wrench accumulated inside the substep equals the sum over the stored contact forces
    td = taichi_runtime
    sim = td.Simulation(law=_law(td), thickness_m=0.1, domain=((-1, -1), (2, 2)))
    x, r = td.fill_region(0.0, 0.02, 0.6, 0.3, 0.012, seed=5)
    sim.add_discs(x=x, radius=r, density=2000.0)
    sim.add_segment((-0.1, 0.0), (0.8, 0.0))
    box = sim.add_body(vertices=[[0, 0], [0.1, 0], [0.1, 0.1], [0, 0.1]], tags=["a", "b", "c", "a"])
    top = float((x[:, 1] + r).max())
    for k in range(2500):
        box.set_pose(0.25, top + 0.002 - 0.5 * sim.time, 0.4, vy=-0.5)
        sim.step(1)
    about = np.array([0.3, -0.2])
    c = sim.wall_contacts()                  # every stored contact: force on the segment, point
    arm = c["point_m"] - about
    mom = arm[:, 0] * c["force_N"][:, 1] - arm[:, 1] * c["force_N"][:, 0]
    names = sim.tag_names
    slow = {names[t]: (c["force_N"][c["tag"] == t].sum(0), mom[c["tag"] == t].sum())
            for t in range(len(names))}
    w = box.wrench(tuple(about))
    assert w.tags == ("a", "b", "c")
    scale = np.abs(c["force_N"]).sum()
    for k, tag in enumerate(w.tags):
        f, m = slow[(1, tag)]
        np.testing.assert_allclose(w.per_tag[k, :2], f, rtol=1e-9, atol=1e-9 * scale)
        assert w.per_tag[k, 2] == pytest.approx(m, rel=1e-9, abs=1e-9 * scale)
    assert np.abs(w.per_tag).max() > 1.0 and np.abs(sim.walls[0].force()).max() > 1.0   # loaded
    np.testing.assert_allclose(sim.walls[0].force(), slow[(0, "wall")][0], rtol=1e-9)
    # and the forces are the contacts' added one after the other in disc order, bit for bit (the
    # same every run, whatever thread computed which disc: the floor's contacts span every block)
    fx = fy = 0.0
    for t, (cfx, cfy) in zip(c["tag"], c["force_N"].tolist()):
        if t == 0:
            fx += cfx
            fy += cfy
    assert sim.walls[0].force().tolist() == [fx, fy]
    # the total is tag 0 + (0 + tag 1 + tag 2), in that order, bit for bit
    p = w.per_tag
    assert (w.fx_N, w.fy_N, w.moment_Nm) == tuple(p[0, q] + (0.0 + p[1, q] + p[2, q]) for q in range(3))


def test_wall_table_grows_without_changing_the_trajectory(taichi_runtime):
    # Discs near segments keep their segment history in a separate table that starts small and
    # grows when a body sweeps into the bed: a run that has to grow it many times follows the same
    # trajectory, bit for bit, as one whose table was large from the start.
    td = taichi_runtime

    def run(rows):
        sim = td.Simulation(law=_law(td), thickness_m=0.1, domain=((-1, -1), (2, 2)), wall_rows=rows)
        x, r = td.fill_region(0.0, 0.02, 0.6, 0.3, 0.012, seed=5)
        sim.add_discs(x=x, radius=r, density=2000.0)
        sim.add_segment((-0.1, 0.0), (0.8, 0.0))
        box = sim.add_body(vertices=[[0, 0], [0.1, 0], [0.1, 0.1], [0, 0.1]])
        top = float((x[:, 1] + r).max())
        for k in range(2500):
            box.set_pose(0.25, top + 0.002 - 0.5 * sim.time, 0.4, vy=-0.5)
            sim.step(1)
        return sim, box

    small, box_s = run(1)
    large, box_l = run(100_000)
    assert small.wall_table_rows > 40 and small.wall_table_growths >= 1   # grew past the floor's discs
    assert large.wall_table_growths == 0
    assert abs(box_s.force()[1]) > 1.0             # the box is in the bed
    np.testing.assert_array_equal(small.positions(), large.positions())
    np.testing.assert_array_equal(box_s.force(), box_l.force())


def test_a_moving_body_relists_only_the_wall_table_and_misses_no_contact(taichi_runtime):
    # A body's motion alone relists only the wall table (segments within r + skin + the disc's own
    # displacement since the full rebuild); the discs' lists are rebuilt only when a disc has moved
    # half the skin.  A turning box sweeping through a loose field of discs (no gravity, so the
    # discs ahead of it sit still while it closes on them) must follow, bit for bit, the
    # trajectory of a run that rebuilds everything before every step: no contact missed, none
    # listed late.
    td = taichi_runtime

    def run(full_every_step):
        sim = td.Simulation(law=_law(td, rolling_friction=0.05), gravity=(0.0, 0.0), thickness_m=0.1,
                            domain=((-1, -1), (2, 2)))
        x, r = td.fill_region(0.0, 0.0, 0.6, 0.3, 0.01, gap=1.0, jitter=0.5, seed=3)
        sim.add_discs(x=x, radius=r, density=2000.0)
        box = sim.add_body(vertices=[[0, 0], [0.08, 0], [0.08, 0.06], [0, 0.06]])
        fmax = 0.0
        for k in range(5000):                     # 0.13 s: 0.2 m into the field
            t = sim.time
            box.set_pose(-0.09 + 1.5 * t, 0.12, 3.0 * t, vx=1.5, vy=0.0, omega=3.0)
            if full_every_step and k:
                sim.rebuild()
            sim.step(1)
            fmax = max(fmax, abs(box.force()[0]))
        return sim, box, fmax

    lazy, box_a, fmax = run(False)
    eager, box_b, _ = run(True)
    assert fmax > 1.0                                      # the box hit discs [N]
    assert lazy.wall_rebuilds > 20                         # the body's motion alone relisted the table
    assert lazy.rebuilds < eager.rebuilds / 10
    np.testing.assert_array_equal(lazy.positions(), eager.positions())
    np.testing.assert_array_equal(lazy.spins(), eager.spins())
