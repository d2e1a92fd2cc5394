"""Rigid clumps of 2-4 overlapping discs (Simulation.add_clumps): the union geometry against closed
forms, validation, rigid-body conservation laws, resting contact, persistence, a mixed bed."""
import json
import math
import zipfile

import numpy as np
import pytest

from taichi_dem.clumps import lens_area, union_moments

G = 9.81
T = 0.1                    # thickness, m
RHO = 2500.0
PAIR = np.array([[-0.006, 0.0, 0.01], [0.006, 0.0, 0.01]])               # 2 discs, 1.2 r apart
TRI = np.array([[0.0, 0.0, 0.01], [0.014, 0.0, 0.008], [0.006, 0.011, 0.009]])
QUAD = np.array([[0.0, 0.0, 0.01], [0.012, 0.0, 0.01], [0.012, 0.012, 0.01], [0.0, 0.012, 0.01]])


def _segment_moments(R, h):
    """Area, first moment along the axis and polar moment about the circle's centre of the part
    of a circle of radius R beyond a chord at signed distance h: alpha = acos(h / R),
    A = R^2 (alpha - sin 2alpha / 2), S = 2 R^3 sin^3 alpha / 3,
    J = R^4 (alpha / 2 - sin 2alpha / 6 - sin 4alpha / 24) (integrals in polar coordinates)."""
    a = math.acos(h / R)
    return (R * R * (a - math.sin(2 * a) / 2), 2 * R ** 3 * math.sin(a) ** 3 / 3,
            R ** 4 * (a / 2 - math.sin(2 * a) / 6 - math.sin(4 * a) / 24))


def _two_disc_closed_form(r1, r2, d):
    """Area, centroid x and polar moment about the centroid of the union of discs at (0, 0) and
    (d, 0): the two discs minus the lens, the lens being circle 1's segment beyond the chord
    x = a and circle 2's before it, a = (d^2 + r1^2 - r2^2) / (2 d)."""
    a = (d * d + r1 * r1 - r2 * r2) / (2 * d)
    A1, S1, J1 = _segment_moments(r1, a)
    A2, S2, J2 = _segment_moments(r2, d - a)
    area = math.pi * (r1 * r1 + r2 * r2) - A1 - A2
    sx = d * math.pi * r2 * r2 - S1 - (d * A2 - S2)
    j_o = math.pi * r1 ** 4 / 2 + math.pi * r2 ** 4 / 2 + d * d * math.pi * r2 * r2 - J1 - (J2 - 2 * d * S2 + d * d * A2)
    gx = sx / area
    return area, gx, j_o - area * gx * gx


def _sim(td, gravity=(0.0, -G), law=None, **kw):
    law = law or td.LinearSpringDashpot(k_n=1e5, restitution=0.5, friction=0.5)
    return td.Simulation(law=law, gravity=gravity, thickness_m=T, **kw)


# ------------------------------------------------------------------ geometry (no Taichi)
@pytest.mark.parametrize("r1, r2, d", [(1.0, 1.0, 1.0), (1.0, 1.0, 1.9), (1.0, 0.6, 0.7), (0.5, 1.2, 1.0),
                                       (1.0, 1.0, 0.2)])
def test_two_disc_union_is_the_lens_closed_form(r1, r2, d):
    area, g, j = union_moments(np.array([[0.0, 0.0], [d, 0.0]]), np.array([r1, r2]))
    assert area == pytest.approx(math.pi * (r1 ** 2 + r2 ** 2) - lens_area(r1, r2, d), rel=1e-12)
    a_c, gx_c, j_c = _two_disc_closed_form(r1, r2, d)
    assert area == pytest.approx(a_c, rel=1e-12)
    assert g[0] == pytest.approx(gx_c, rel=1e-12) and abs(g[1]) < 1e-14
    assert j == pytest.approx(j_c, rel=1e-11)


def test_union_reaches_the_disjoint_and_the_one_disc_limits():
    r = np.array([1.0, 0.7, 0.8])
    c = np.array([[0.0, 0.0], [1.7 - 1e-9, 0.0], [0.0, 1.8 - 1e-9]])    # just touching
    area, g, j = union_moments(c, r)
    a_sep = math.pi * r ** 2
    g_sep = (a_sep[:, None] * c).sum(axis=0) / a_sep.sum()
    j_sep = float((a_sep * r ** 2 / 2 + a_sep * ((c - g_sep) ** 2).sum(axis=1)).sum())
    assert area == pytest.approx(a_sep.sum(), rel=1e-7)
    np.testing.assert_allclose(g, g_sep, rtol=1e-7)
    assert j == pytest.approx(j_sep, rel=1e-7)
    # a disc inside another adds nothing, equal discs count once
    area, g, j = union_moments(np.array([[0.0, 0.0], [0.2, 0.1], [0.0, 0.0]]), np.array([1.0, 0.5, 1.0]))
    assert (area, j) == (pytest.approx(math.pi), pytest.approx(math.pi / 2))
    np.testing.assert_allclose(g, 0.0, atol=1e-15)


@pytest.mark.parametrize("tmpl", [TRI, QUAD], ids=["3", "4"])
def test_three_and_four_disc_unions_match_a_fine_grid(tmpl):
    c, r = tmpl[:, :2], tmpl[:, 2]
    area, g, j = union_moments(c, r)
    n = 1600                                      # midpoint rule: error ~ boundary cells / all, < 2e-3
    lo, hi = (c - r[:, None]).min(axis=0), (c + r[:, None]).max(axis=0)
    xs = lo[0] + (np.arange(n) + 0.5) * (hi[0] - lo[0]) / n
    ys = lo[1] + (np.arange(n) + 0.5) * (hi[1] - lo[1]) / n
    X, Y = np.meshgrid(xs, ys)
    inside = np.zeros(X.shape, bool)
    for (cx, cy), rr in zip(c, r):
        inside |= (X - cx) ** 2 + (Y - cy) ** 2 < rr * rr
    da = (hi[0] - lo[0]) * (hi[1] - lo[1]) / n ** 2
    a_q = inside.sum() * da
    g_q = np.array([X[inside].mean(), Y[inside].mean()])
    j_q = (((X[inside] - g_q[0]) ** 2 + (Y[inside] - g_q[1]) ** 2).sum()) * da
    assert area == pytest.approx(a_q, rel=2e-3)
    np.testing.assert_allclose(g, g_q, atol=2e-3 * r.max())
    assert j == pytest.approx(j_q, rel=2e-3)
    assert area < math.pi * (r ** 2).sum()          # the overlaps are counted once


# ------------------------------------------------------------------ model: mass, inertia, validation
def test_public_clump_geometry_is_the_union_and_its_bounding_circle():
    """taichi_dem.clump_geometry: for two equal discs r at distance d the union is 2 pi r^2 minus the
    lens, its centroid the midpoint, and the bounding circle about it d / 2 + r; for an unequal pair
    the extent is the farther member's reach from the area centroid (closed form above); bad input
    is refused as by add_clumps."""
    from taichi_dem import clump_geometry

    r, d = 0.75, 0.8
    g = clump_geometry([[-0.4, 0.3, r], [0.4, 0.3, r]])
    assert g["area_m2"] == pytest.approx(2 * math.pi * r * r - lens_area(r, r, d), rel=1e-12)
    assert g["centroid_m"] == pytest.approx([0.0, 0.3], abs=1e-14)
    assert g["extent_m"] == pytest.approx(d / 2 + r, rel=1e-12)
    a_c, gx_c, j_c = _two_disc_closed_form(1.0, 0.6, 0.7)
    g2 = clump_geometry([[0.0, 0.0, 1.0], [0.7, 0.0, 0.6]])
    assert g2["polar_moment_m4"] == pytest.approx(j_c, rel=1e-11)
    assert g2["extent_m"] == pytest.approx(max(gx_c + 1.0, 0.7 - gx_c + 0.6), rel=1e-12)
    with pytest.raises(ValueError, match="members"):
        clump_geometry([[0.0, 0.0, 1.0], [3.0, 0.0, 1.0]])


def test_clump_mass_and_inertia_are_the_union_scaled(taichi_runtime):
    td = taichi_runtime
    sim = _sim(td)
    sim.add_clumps(x=[[0.0, 0.1], [0.1, 0.1]], members=PAIR, density=[RHO, 2 * RHO], scale=[1.0, 1.5])
    a, gx, j = _two_disc_closed_form(0.01, 0.01, 0.012)
    np.testing.assert_allclose(sim.clump_masses(), [RHO * a * T, 2 * RHO * a * T * 1.5 ** 2], rtol=1e-12)
    np.testing.assert_allclose(sim.clump_inertias(), [RHO * j * T, 2 * RHO * j * T * 1.5 ** 4], rtol=1e-11)
    # members: discs, each with its share of the clump's mass; they add up to the clump
    assert sim.n_discs == 4 and sim.n_clumps == 2
    np.testing.assert_array_equal(sim.clump_of_disc(), [0, 0, 1, 1])
    np.testing.assert_allclose(sim.masses().reshape(2, 2).sum(axis=1), sim.clump_masses(), rtol=1e-14)
    np.testing.assert_allclose(sim.radii(), [0.01, 0.01, 0.015, 0.015])
    np.testing.assert_allclose(sim.positions(), [[-0.006, 0.1], [0.006, 0.1], [0.091, 0.1], [0.109, 0.1]])


def test_two_equal_discs_at_full_overlap_are_one_disc(taichi_runtime):
    td = taichi_runtime
    r, m1 = 0.01, RHO * math.pi * 0.01 ** 2 * T
    for d in (0.0, 1e-7):
        sim = _sim(td)
        sim.add_clumps(x=[[0.0, 0.0]], members=[[0.0, 0.0, r], [d, 0.0, r]], density=RHO)
        assert sim.clump_masses()[0] == pytest.approx(m1, rel=2e-5)
        assert sim.clump_inertias()[0] == pytest.approx(0.5 * m1 * r * r, rel=2e-5)


def test_template_offsets_are_taken_from_its_centroid(taichi_runtime):
    td = taichi_runtime
    sim = _sim(td)
    sim.add_clumps(x=[[0.3, 0.2]], members=TRI + [0.05, -0.02, 0.0], density=RHO, angle=[0.7])
    x, m = sim.positions(), sim.masses()
    area, g, _ = union_moments(TRI[:, :2], TRI[:, 2])
    # the clump centre is the union's centroid, not the members' mass-weighted mean
    centre = np.array([0.3, 0.2])
    c, s = math.cos(0.7), math.sin(0.7)
    want = centre + (TRI[:, :2] - g) @ np.array([[c, s], [-s, c]])
    np.testing.assert_allclose(x, want, atol=1e-15)
    np.testing.assert_allclose(sim.clump_positions(), [centre])
    assert m.sum() == pytest.approx(RHO * area * T, rel=1e-12)


@pytest.mark.parametrize("kwargs, word", [
    (dict(members=[[0.0, 0.0, 0.01]]), "members"),                                         # K = 1
    (dict(members=[[0.0, 0.0, 0.01]] * 5), "members"),                                     # K = 5
    (dict(members=[[0.0, 0.0, 0.01], [0.01, 0.0, 0.0]]), "members"),                        # r = 0
    (dict(members=[[0.0, 0.0, 0.01], [0.01, 0.0, -0.01]]), "members"),                      # r < 0
    (dict(members=[[0.0, 0.0, 0.01], [0.02, 0.0, 0.01]]), "members"),                       # touching only
    (dict(members=[[0, 0, 0.01], [0.015, 0, 0.01], [0.06, 0, 0.01], [0.075, 0, 0.01]]), "members"),  # 2 bodies
    (dict(members=[[0.0, 0.0], [0.01, 0.0]]), "members"),                                  # shape
    (dict(x=[[0.0, 0.0, 0.0]]), "x"),
    (dict(angle=[0.0, 1.0]), "angle"),
    (dict(scale=[0.0]), "scale"),
    (dict(scale=[1.0, 1.0]), "scale"),
    (dict(v=[[0.0, 0.0], [1.0, 0.0]]), "v"),
    (dict(omega=[0.0, 1.0]), "omega"),
    (dict(density=-1.0), "density"),
    (dict(density=[RHO, RHO]), "density"),
])
def test_bad_clump_input_names_the_argument(taichi_runtime, kwargs, word):
    td = taichi_runtime
    sim = _sim(td)
    args = dict(x=[[0.0, 0.0]], members=PAIR, density=RHO) | kwargs
    with pytest.raises(ValueError, match=rf"^{word}\b"):
        sim.add_clumps(**args)
    assert sim.n_clumps == 0 and sim.n_discs == 0


def test_clumps_come_before_the_first_step(taichi_runtime):
    td = taichi_runtime
    sim = _sim(td, domain=((-1, -1), (1, 1)))
    sim.add_clumps(x=[[0.0, 0.0]], members=PAIR, density=RHO)
    sim.step(1)
    with pytest.raises(RuntimeError, match="add_clumps"):
        sim.add_clumps(x=[[0.5, 0.5]], members=PAIR, density=RHO)


def test_time_step_uses_the_lightest_effective_mass_of_a_clump(taichi_runtime):
    td = taichi_runtime
    law = td.LinearSpringDashpot(k_n=1e5, restitution=0.5, friction=0.5)
    sim = _sim(td, law=law)
    sim.add_clumps(x=[[0.0, 0.0]], members=PAIR, density=RHO)
    m, i = sim.clump_masses()[0], sim.clump_inertias()[0]
    rho = 0.006 + 0.01                              # farthest surface point from the centre, m
    m_c = 1.0 / (1.0 / m + rho ** 2 / i)
    assert m_c < sim.masses().min()                 # below a member's share
    k = max(law.k_n, 3 * law.k_t)
    want = min(math.pi / (math.sqrt(k / (0.5 * m_c)) * math.sqrt(1 - law.damping_ratio ** 2)),
               math.pi / (math.sqrt(k / m_c) * math.sqrt(1 - law.damping_ratio ** 2)))
    assert sim.contact_time() == pytest.approx(want, rel=1e-12)


# ------------------------------------------------------------------ dynamics
def _rigid_distances(x, k):
    return np.array([[np.hypot(*(c[a] - c[b])) for a in range(k) for b in range(a + 1, k)]
                     for c in x.reshape(-1, k, 2)])


def test_free_flight_keeps_momenta_energy_and_shape(taichi_runtime):
    td = taichi_runtime
    sim = _sim(td, gravity=(0.0, 0.0), domain=((-1, -1), (1, 1)), track_energy=True)
    v0, w0 = np.array([0.3, -0.1]), 7.0
    sim.add_clumps(x=[[0.0, 0.05]], members=TRI, density=RHO, v=[v0], omega=[w0], angle=[0.3])
    m, i = sim.clump_masses()[0], sim.clump_inertias()[0]
    ke = 0.5 * m * v0 @ v0 + 0.5 * i * w0 * w0
    assert sim.kinetic_energy() == pytest.approx(ke, rel=1e-14)       # the clump's, not its members'
    d0 = _rigid_distances(sim.positions(), 3)

    def moments(s):
        x, v = s.clump_positions()[0], s.clump_velocities()[0]
        return m * v, i * s.clump_spins()[0] + m * (x[0] * v[1] - x[1] * v[0])

    p0, l0 = moments(sim)
    n = 3001
    sim.step(n)
    p1, l1 = moments(sim)
    np.testing.assert_allclose(p1, p0, rtol=1e-14)
    assert l1 == pytest.approx(l0, rel=1e-12)
    assert sim.kinetic_energy() == pytest.approx(ke, rel=1e-13)
    np.testing.assert_allclose(_rigid_distances(sim.positions(), 3), d0, rtol=1e-12)
    np.testing.assert_allclose(sim.clump_positions()[0], [0.0, 0.05] + v0 * n * sim.dt, rtol=1e-12)
    assert sim.clump_angles()[0] == pytest.approx(0.3 + w0 * n * sim.dt, rel=1e-12)
    # members move with the clump: v + omega x r, spin omega, about the centre of mass
    r = sim.positions() - sim.clump_positions()[0]
    np.testing.assert_allclose(sim.velocities(), v0 + w0 * np.c_[-r[:, 1], r[:, 0]], rtol=1e-12)
    np.testing.assert_allclose(sim.spins(), w0)
    assert np.hypot(*(sim.masses() @ sim.positions() / m - sim.clump_positions()[0])) > 1e-5  # not the COM


def test_clump_dropped_on_a_floor_rests_with_its_weight_on_it(taichi_runtime):
    td = taichi_runtime
    law = td.LinearSpringDashpot(k_n=1e5, restitution=0.2, friction=0.5)
    sim = _sim(td, law=law, domain=((-0.5, -0.1), (0.5, 0.5)))
    sim.add_clumps(x=[[0.0, 0.05]], members=QUAD, density=RHO, angle=[0.4], omega=[3.0])
    floor = sim.add_segment((-0.5, 0.0), (0.5, 0.0))
    sim.advance(1.5)                       # it falls, rocks from edge to edge, and stops
    weight = sim.clump_masses()[0] * G
    assert sim.kinetic_energy() < 1e-9 * weight
    assert floor.force()[1] == pytest.approx(-weight, rel=1e-4)
    assert abs(floor.force()[0]) < 1e-4 * weight
    assert sim.clump_positions()[0, 1] < 0.02                       # it fell


def test_two_disc_clump_lying_on_a_slope_stays_where_a_disc_rolls_down(taichi_runtime):
    # a slope of 10 degrees (tan = 0.18 < friction 0.5) as a tilted gravity over a flat floor: a
    # disc rolls down at (2/3) g sin(theta) (x = g sin(theta) t^2 / 3); the clump sticks on both members
    td = taichi_runtime
    r, th = 0.01, math.radians(10.0)
    sim = _sim(td, gravity=(G * math.sin(th), -G * math.cos(th)), domain=((-0.5, -0.1), (0.5, 0.5)))
    sim.add_clumps(x=[[0.0, r - 2e-5]], members=PAIR, density=RHO)
    sim.add_discs(x=[[-0.2, r - 2e-5]], radius=r, density=RHO)
    floor = sim.add_segment((-0.5, 0.0), (0.5, 0.0))
    t = 0.3
    sim.advance(t)
    assert sim.positions()[2, 0] + 0.2 == pytest.approx(G * math.sin(th) * sim.time ** 2 / 3, rel=0.02)
    assert abs(sim.clump_positions()[0, 0]) < 1e-4                  # the clump stays
    assert abs(sim.clump_angles()[0]) < 1e-3                         # lying flat
    assert np.abs(sim.clump_velocities()[0]).max() < 1e-3
    c = sim.wall_contacts()
    on = np.isin(c["disc"], [0, 1])
    assert sorted(c["disc"][on]) == [0, 1]                           # both members on the floor
    w = sim.clump_masses()[0] * G
    f = c["force_N"][on].sum(axis=0)                                 # the clump's weight, normal and along
    np.testing.assert_allclose(f, [w * math.sin(th), -w * math.cos(th)], rtol=0.02)
    assert c["force_N"][on][:, 1].max() < -0.2 * w                  # each member carries part of it


def _two_clumps(td, law, track_energy=False):
    sim = _sim(td, gravity=(0.0, 0.0), law=law, domain=((-1, -1), (1, 1)), track_energy=track_energy)
    sim.add_clumps(x=[[-0.03, 0.0], [0.03, 0.008]], members=TRI, density=RHO, angle=[0.0, 2.0],
                   v=[[0.5, 0.0], [-0.4, 0.05]], omega=[2.0, -5.0])
    sim.add_clumps(x=[[0.0, 0.045]], members=PAIR, density=RHO, v=[[0.0, -0.6]])
    return sim


def test_clump_collision_conserves_momentum(taichi_runtime):
    td = taichi_runtime
    sim = _two_clumps(td, td.LinearSpringDashpot(k_n=1e5, restitution=0.5, friction=0.5))
    m = sim.clump_masses()
    p0 = m @ sim.clump_velocities()
    w0 = sim.clump_spins().copy()
    touched = False
    for _ in range(40):
        sim.step(25)
        touched |= len(sim.contact_pairs()) > 0
    assert touched
    np.testing.assert_allclose(m @ sim.clump_velocities(), p0, atol=1e-14 * np.abs(m).sum())
    assert not np.allclose(sim.clump_spins(), w0)                     # the contacts turned them


def test_clump_motion_does_not_depend_on_the_pair_blocks(taichi_runtime):
    # default blocks: every pair in one block, computed once; pair_block=1: every pair computed by
    # both discs (as off the CPU); pair_block=2: clumps whose members lie in two blocks
    td = taichi_runtime
    law = td.LinearSpringDashpot(k_n=1e5, restitution=0.5, friction=0.5)
    got = []
    for pb in (None, 1, 2):
        sim = _sim(td, gravity=(0.0, 0.0), law=law, domain=((-1, -1), (1, 1)), pair_block=pb)
        sim.add_clumps(x=[[-0.03, 0.0], [0.03, 0.008]], members=TRI, density=RHO, angle=[0.0, 2.0],
                       v=[[0.5, 0.0], [-0.4, 0.05]], omega=[2.0, -5.0])
        sim.add_clumps(x=[[0.0, 0.045]], members=PAIR, density=RHO, v=[[0.0, -0.6]])
        sim.step(1000)
        got.append(np.c_[sim.clump_positions(), sim.clump_angles(), sim.clump_velocities()])
    assert not np.allclose(got[0][:, 3:], [[0.5, 0.0], [-0.4, 0.05], [0.0, -0.6]])   # they collided
    np.testing.assert_allclose(got[1], got[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got[2], got[0], rtol=1e-9, atol=1e-12)


def test_elastic_frictionless_clump_collision_keeps_its_energy(taichi_runtime):
    td = taichi_runtime
    law = td.LinearSpringDashpot(k_n=1e5, restitution=1.0, friction=0.0)
    sim = _two_clumps(td, law, track_energy=True)
    e0 = sim.kinetic_energy()
    v0 = sim.clump_velocities()
    worst = 0.0
    for _ in range(70):
        sim.step(25)
        e = sim.energies()
        worst = max(worst, abs(e["kinetic_J"] + e["elastic_J"] - e0) / e0)
    assert len(sim.contact_pairs()) == 0                             # apart again
    assert not np.allclose(sim.clump_velocities(), v0)               # they did collide
    assert abs(sim.kinetic_energy() - e0) < 2e-3 * e0
    assert worst < 2e-2                                              # during contact: O(dt) error


def test_background_damping_of_a_clump_is_booked_as_dissipated(taichi_runtime):
    # a free clump under drag -gamma M v, -gamma I omega: v_n = v0 / (1 + gamma dt)^n, and the
    # kinetic energy (the clump's) it loses is the dissipated energy
    td = taichi_runtime
    sim = _sim(td, gravity=(0.0, 0.0), domain=((-1, -1), (1, 1)), track_energy=True,
               background_damping_per_s=20.0)
    sim.add_clumps(x=[[0.0, 0.0]], members=QUAD, density=RHO, v=[[0.05, 0.0]], omega=[3.0])
    e0 = sim.energies()
    n = sim.advance(0.05)
    f = (1.0 + 20.0 * sim.dt) ** -n
    assert sim.clump_velocities()[0, 0] == pytest.approx(0.05 * f, rel=1e-9)
    assert sim.clump_spins()[0] == pytest.approx(3.0 * f, rel=1e-9)
    e1 = sim.energies()
    assert e0["kinetic_J"] - e1["kinetic_J"] == pytest.approx(e1["dissipated_J"], rel=1e-9)
    sim.zero_velocities()
    assert sim.kinetic_energy() == 0.0 and np.all(sim.velocities() == 0.0)


def _mixed_bed(td, n_clumps=60, n_discs=80, **kw):
    sim = _sim(td, law=td.LinearSpringDashpot(k_n=1e5, restitution=0.3, friction=0.5), **kw)
    x = td.hex_lattice(0.03, 0.03, 0.37, 0.6, 0.036)
    rng = np.random.default_rng(3)
    rng.shuffle(x)
    cl, ds = x[:n_clumps], x[n_clumps:n_clumps + n_discs]
    tm = [TRI, QUAD, PAIR]
    for k in range(3):
        sel = cl[k::3]
        sim.add_clumps(x=sel, members=tm[k], density=RHO, angle=rng.uniform(0, 6.3, len(sel)),
                       scale=rng.uniform(0.8, 1.0, len(sel)))
    sim.add_discs(x=ds, radius=rng.uniform(0.008, 0.012, len(ds)), density=RHO)
    walls = [sim.add_segment((0.0, 0.0), (0.4, 0.0)), sim.add_segment((0.0, 0.0), (0.0, 0.8)),
             sim.add_segment((0.4, 0.0), (0.4, 0.8))]
    return sim, walls


def test_members_of_one_clump_are_never_listed(taichi_runtime):
    td = taichi_runtime
    sim, _ = _mixed_bed(td)
    sim.advance(0.2)
    cof = sim.clump_of_disc()
    for pairs in (sim.neighbour_pairs(), sim.contact_pairs()):
        a, b = cof[pairs[:, 0]], cof[pairs[:, 1]]
        assert not np.any((a >= 0) & (a == b))
    c = sim.contact_pairs()
    assert np.any((cof[c[:, 0]] >= 0) & (cof[c[:, 1]] >= 0))        # clumps do touch each other
    assert np.any((cof[c[:, 0]] < 0) != (cof[c[:, 1]] < 0))         # and the discs
    assert np.all(_rigid_distances(sim.positions()[:40], 4) > 0)


def test_mixed_bed_settles_with_its_weight_on_the_walls(taichi_runtime):
    td = taichi_runtime
    sim, walls = _mixed_bed(td)
    free = sim.clump_of_disc() < 0
    total = sim.masses()[free].sum() + sim.clump_masses().sum()
    assert sim.masses().sum() == pytest.approx(total, rel=1e-14)
    sim.settle(ke_per_disc_J=1e-9, max_time_s=3.0)
    f = sum(w.force() for w in walls)
    assert f[1] == pytest.approx(-total * G, rel=0.01)
    assert abs(f[0]) < 0.01 * total * G


def test_save_load_continues_bit_for_bit(taichi_runtime, tmp_path):
    td = taichi_runtime
    sim, _ = _mixed_bed(td, n_clumps=30, n_discs=30)
    sim.advance(0.25)                      # landed: contacts with history
    path = tmp_path / "clumps.npz"
    sim.save(path)
    sim.step(600)
    sim2 = td.Simulation.load(path)
    sim2.step(600)
    assert sim2.n_clumps == sim.n_clumps == 30
    for q in ("positions", "velocities", "spins", "clump_positions", "clump_angles", "clump_velocities",
              "clump_spins", "clump_masses", "clump_inertias", "clump_of_disc", "masses"):
        np.testing.assert_array_equal(getattr(sim2, q)(), getattr(sim, q)(), err_msg=q)
    assert len(sim.contact_pairs()) > 0


def test_a_format2_save_still_loads(taichi_runtime, tmp_path):
    td = taichi_runtime
    law = td.LinearSpringDashpot(k_n=1e5, restitution=0.5, friction=0.5)
    sim = td.Simulation(law=law, gravity=(0.0, -G), thickness_m=T)
    x, r = td.fill_region(0.0, 0.0, 0.2, 0.2, 0.01, n_max=40, seed=1)
    sim.add_discs(x=x, radius=r, density=RHO)
    sim.add_segment((0.0, 0.0), (0.2, 0.0))
    sim.step(100)
    new = tmp_path / "v3.npz"
    sim.save(new)
    old = tmp_path / "v2.npz"                  # the same save as format 2 wrote it: no clump arrays
    with zipfile.ZipFile(new) as zi, zipfile.ZipFile(old, "w") as zo:
        for name in zi.namelist():
            if name.startswith("clump"):
                continue
            data = zi.read(name)
            if name == "meta.npy":
                with zi.open(name) as f:
                    meta = json.loads(str(np.lib.format.read_array(f)))
                assert meta["config"]["format_version"] == 3
                meta["config"]["format_version"] = 2
                with zo.open(name, "w") as out:
                    np.lib.format.write_array(out, np.array(json.dumps(meta)))
                continue
            zo.writestr(name, data)
    sim.step(200)
    sim2 = td.Simulation.load(old)
    sim2.step(200)
    assert sim2.n_clumps == 0
    np.testing.assert_array_equal(sim2.positions(), sim.positions())
    np.testing.assert_array_equal(sim2.clump_of_disc(), np.full(sim.n_discs, -1))
