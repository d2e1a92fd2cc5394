"""A settled bed in a box; save, load and continue."""
from pathlib import Path

import numpy as np
import pytest


def _box_bed(td, n_max=400, seed=0, **kw):
    law = td.LinearSpringDashpot(k_n=5e6, restitution=0.4, friction=0.5)
    sim = td.Simulation(law=law, gravity=(0.0, -9.81), thickness_m=0.2, **kw)
    x, r = td.fill_region(0.0, 0.0, 0.8, 0.5, 0.01, radius_max=0.013, n_max=n_max, seed=seed)
    sim.add_discs(x=x, radius=r, density=2600.0)
    walls = [sim.add_segment((0.0, 0.0), (0.8, 0.0)), sim.add_segment((0.0, 0.0), (0.0, 0.8)),
             sim.add_segment((0.8, 0.0), (0.8, 0.8))]
    return sim, walls


def test_settled_bed_wall_forces_carry_its_weight(taichi_runtime):
    td = taichi_runtime
    sim, walls = _box_bed(td)
    sim.settle(ke_per_disc_J=1e-9, max_time_s=5.0)
    weight = sim.masses().sum() * 9.81
    f = sum(w.force() for w in walls)
    assert f[1] == pytest.approx(-weight, rel=0.005)
    assert abs(f[0]) < 0.005 * weight
    assert walls[0].force()[1] < -0.9 * weight          # mostly on the floor


def test_save_load_continue_reproduces_trajectory(taichi_runtime, tmp_path):
    td = taichi_runtime
    sim, walls = _box_bed(td, n_max=250)
    paddle = sim.add_body(vertices=[[-0.05, -0.02], [0.05, -0.02], [0.05, 0.02], [-0.05, 0.02]],
                          tags=["front", "top", "back", "bottom"])

    top = float((sim.positions()[:, 1] + sim.radii()).max())

    def move(s, b, k):                 # pressed down into the bed while turning
        t = s.time
        b.set_pose(0.3 + 0.2 * t, top + 0.021 - 1.5 * t, 0.3 * t, vx=0.2, vy=-1.5, omega=0.3)

    for k in range(300):
        move(sim, paddle, k)
        sim.step(1)
    path = tmp_path / "bed.npz"
    sim.save(path)
    ref = []
    for k in range(300):
        move(sim, paddle, k)
        sim.step(1)
    ref = (sim.positions(), sim.velocities(), sim.spins(), paddle.wrench((0.3, 0.1)).per_tag)
    sim2 = td.Simulation.load(path)
    paddle2 = sim2.bodies[0]
    assert len(sim2.walls) == 3 and paddle2.tags == ("front", "top", "back", "bottom")
    for k in range(300):
        move(sim2, paddle2, k)
        sim2.step(1)
    got = (sim2.positions(), sim2.velocities(), sim2.spins(), paddle2.wrench((0.3, 0.1)).per_tag)
    for a, b in zip(ref, got):
        np.testing.assert_array_equal(a, b)
    assert np.abs(ref[3]).sum() > 0             # the paddle was in contact
    assert sim2.time == pytest.approx(sim.time, rel=1e-12)


def test_load_then_add_body_keeps_bed_history(taichi_runtime, tmp_path):
    td = taichi_runtime
    sim, walls = _box_bed(td, n_max=200)
    td.settle(sim, ke_per_disc_J=1e-9, max_time_s=5.0)
    sim.save(tmp_path / "b.npz")
    sim2 = td.Simulation.load(tmp_path / "b.npz")
    far = sim2.add_body(vertices=[[0, 0], [0.1, 0], [0.1, 0.1]])
    far.set_pose(0.3, 0.6, 0.0)                 # above the bed, not touching
    sim.step(200)
    sim2.step(200)
    # the added body touches nothing, so the bed evolves as without it
    np.testing.assert_allclose(sim2.positions(), sim.positions(), rtol=0, atol=1e-12)
    assert np.all(far.force() == 0)


def test_format1_save_loads_and_continues_as_the_old_engine_did(taichi_runtime):
    # tests/data/format1_bed.npz was written by the format-1 engine (segment slots inside each
    # disc's rows), with a pad pressed into a small bed with rolling resistance; the _after300 file
    # is what that engine computed over the next 300 steps.  The upgraded state must continue the
    # same way (the reduced mass it no longer stores is recomputed by the same formula).  Bit for
    # bit until the pad's segments were placed inside the substep launch: Taichi compiles with fast
    # math, so R(angle) local + X may now round differently in the last bit; an upgrade that lost or
    # misplaced a spring would differ by 1e-6 and more, so 1e-13 still pins the continuation.
    td = taichi_runtime
    data = Path(__file__).parent / "data"
    sim = td.Simulation.load(data / "format1_bed.npz")
    ref = np.load(data / "format1_bed_after300.npz")
    pad = sim.bodies[0]
    t0, top = float(ref["t0"]), float(ref["top"])
    for k in range(300):                     # the writer's motion: pressed in while turning
        t = sim.time - t0
        pad.set_pose(0.15, top + 0.012 - 0.4 * t, 0.2 * t, vy=-0.4, omega=0.2)
        sim.step(1)
    assert float(ref["f"][1]) > 10.0         # the pad is loaded
    np.testing.assert_allclose(sim.positions(), ref["x"], rtol=0, atol=1e-13)        # m
    np.testing.assert_allclose(sim.velocities(), ref["v"], rtol=0, atol=1e-10)       # m/s
    np.testing.assert_allclose(sim.spins(), ref["w"], rtol=0, atol=1e-8)             # rad/s
    np.testing.assert_allclose(pad.force(), ref["f"], rtol=1e-9, atol=1e-9)          # N
    assert sim.time == float(ref["t"])
