"""The bucket wrench handed to the mechanism equals the sum of all contact forces on the bucket's
segments, split by tag, with the moment about the bucket-frame origin."""
import math

import numpy as np
import pytest

from coupling.core.bucket import SHELL, TEETH, to_world
from mechanism import Pose

from coupling.core.adapters import BucketBody, ScriptedMechanism
from coupling.core.ports import BucketWrench
from coupling.core.loop import CoupledLoop

K_N = 2.0e6      # N/m
G = 9.81


def _scene(td, angle):
    """Discs resting, apart from each other, on two segments of one kinematic body whose frame
    is turned by ``angle``; the segments are drawn so that they lie level in the world."""
    law = td.LinearSpringDashpot(k_n=K_N, restitution=0.2, friction=0.5, k_t_ratio=2.0 / 7.0)
    sim = td.Simulation(law=law, gravity=(0.0, -G), thickness_m=2.0, domain=((0.0, 0.0), (20.0, 10.0)))
    x0, y0 = 9.0, 4.0
    world_pts = np.array([[x0 - 2.0, y0], [x0 + 1.0, y0], [x0 + 1.5, y0 + 0.3], [x0 + 3.0, y0 + 0.3]])
    c, s = math.cos(angle), math.sin(angle)
    local = (world_pts - (x0, y0)) @ np.array([[c, -s], [s, c]])      # Rot(-angle) applied
    body = sim.add_body(vertices=local, segments=[(0, 1), (2, 3)], tags=[SHELL, TEETH])
    body.set_pose(x0, y0, angle)
    r = np.array([0.10, 0.12, 0.09, 0.11, 0.10, 0.13])
    xs = np.array([x0 - 1.7, x0 - 1.1, x0 - 0.4, x0 + 0.5, x0 + 1.9, x0 + 2.6])
    on_teeth = xs > x0 + 1.2
    floor = np.where(on_teeth, y0 + 0.3, y0)
    rho = 2500.0
    m = rho * math.pi * r ** 2 * 2.0
    y = floor + r - m * G / K_N                      # start at the static overlap m g / k_n
    sim.add_discs(x=np.c_[xs, y], radius=r, density=rho)
    return sim, body, (x0, y0), on_teeth


@pytest.mark.parametrize("angle", [0.0, 0.4])
def test_bucket_wrench_is_the_sum_of_contact_forces(taichi_runtime, angle):
    td = taichi_runtime
    sim, body, origin, on_teeth = _scene(td, angle)
    mech = ScriptedMechanism(lambda t: Pose(origin[0], origin[1], angle))
    loop = CoupledLoop(mech, BucketBody(sim, body), exchange_every=1)
    loop.advance(200)
    x, r, m = sim.positions(), sim.radii(), sim.masses()
    assert np.max(np.abs(sim.velocities())) < 1e-6          # at rest

    # independent sum over contacts: each disc presses its segment with k_n * overlap, normal
    # to the level segment (no tangential force at rest on a level segment)
    floor_y = np.where(on_teeth, origin[1] + 0.3, origin[1])
    overlap = r - (x[:, 1] - floor_y)
    assert np.all(overlap > 0)
    f = np.zeros((len(r), 2))
    f[:, 1] = -K_N * overlap                                   # force of the disc on the body
    contact = np.c_[x[:, 0], floor_y]
    arm = contact - origin
    mom = arm[:, 0] * f[:, 1] - arm[:, 1] * f[:, 0]

    w = mech.wrenches[-1]                                      # what the mechanism received
    teeth = loop.last_wrench.teeth
    assert loop.last_wrench.total == w
    assert w.about_m == origin and teeth.about_m == origin
    assert w.fx_N == pytest.approx(f[:, 0].sum(), abs=1e-6 * np.abs(f).sum())
    assert w.fy_N == pytest.approx(f[:, 1].sum(), rel=1e-9)
    assert w.moment_Nm == pytest.approx(mom.sum(), rel=1e-9)
    assert teeth.fy_N == pytest.approx(f[on_teeth, 1].sum(), rel=1e-9)
    assert teeth.moment_Nm == pytest.approx(mom[on_teeth].sum(), rel=1e-9)
    # and equilibrium: the discs' whole weight rests on the bucket
    assert w.fy_N == pytest.approx(-G * m.sum(), rel=1e-9)
    # the moment moves with the point it is taken about: M_b = M_a + (a - b) x F
    b = (origin[0] + 3.0, origin[1] - 1.0)
    wb = BucketBody(sim, body).wrench(b).total
    assert wb.moment_Nm == pytest.approx(w.moment_Nm + (origin[0] - b[0]) * w.fy_N
                                         - (origin[1] - b[1]) * w.fx_N, rel=1e-9)


def test_tip_of_a_turned_frame_lands_where_the_pose_says(taichi_runtime):
    """The DEM body and coupling.core.bucket.to_world agree on the bucket frame (pose angle CCW)."""
    td = taichi_runtime
    law = td.LinearSpringDashpot(k_n=K_N, restitution=0.5, friction=0.0, k_t_ratio=2.0 / 7.0)
    sim = td.Simulation(law=law, gravity=(0.0, 0.0), thickness_m=1.0, domain=((-5, -5), (5, 5)))
    local = np.array([[0.0, 0.0], [1.0, 0.0]])
    body = sim.add_body(vertices=local, segments=[(0, 1)], tags=[TEETH])
    x, y, a = 0.5, -0.2, 0.9
    body.set_pose(x, y, a)
    tip = to_world(local[1:], x, y, a)[0]
    # a disc pushed against the far end of the segment along its normal feels the body there
    n = np.array([-math.sin(a), math.cos(a)])
    rad = 0.1
    sim.add_discs(x=[tip - 0.05 * np.array([math.cos(a), math.sin(a)]) + (rad - 1e-3) * n],
                  radius=[rad], density=1000.0)
    sim.step(1)
    w = BucketBody(sim, body).wrench((x, y)).total
    f = np.array([w.fx_N, w.fy_N])
    assert np.linalg.norm(f) > 0
    assert np.allclose(f / np.linalg.norm(f), -n, atol=1e-6)      # pushes the body away from the disc
    # lever arm ~0.95 m along the segment
    assert w.moment_Nm == pytest.approx(0.95 * np.dot(f, -n) * -1.0, rel=2e-2)


@pytest.mark.parametrize("angle", [0.0, 0.4])
def test_the_port_hands_over_what_the_engine_api_gives_bit_for_bit(taichi_runtime, angle):
    """BucketBody (the DEM port) hands over exactly ``body.wrench(about)``'s total and teeth rows,
    and its pose goes to the body unchanged."""
    td = taichi_runtime
    sim, body, origin, _ = _scene(td, angle)
    dem = BucketBody(sim, body)
    sim.step(20)
    for about in (origin, (origin[0] + 0.37, origin[1] - 1.3), (0.0, 0.0)):
        got = dem.wrench(about)
        ref = body.wrench(about)
        assert isinstance(got, BucketWrench)
        assert tuple(got.total) == (ref.fx_N, ref.fy_N, ref.moment_Nm, about)
        assert tuple(got.teeth)[:3] == tuple(ref[TEETH].tolist()) and got.teeth.about_m == about
        assert any(v != 0.0 for v in got.total[:3])
    p = Pose(origin[0] + 0.01, origin[1] - 0.002, angle + 0.01, 0.5, -0.1, 0.2)
    dem.set_pose(p)
    assert body.pose == tuple(p)


def test_loop_counters_integrate_the_teeth_force_the_mechanism_was_handed(taichi_runtime):
    """A scripted bucket pressing into resting discs: the loop's cutting impulse, engaged time and
    peak are the integrals and maximum of |F_teeth| over the wrenches it handed over (summed in
    substep order), and the total it handed to the mechanism is the port's."""
    td = taichi_runtime
    sim, body, origin, _ = _scene(td, 0.4)

    class Recording(BucketBody):
        seen = []

        def wrench(self, about):
            w = super().wrench(about)
            self.seen.append(w)
            return w

    mech = ScriptedMechanism(lambda t: Pose(origin[0], origin[1] - 0.05 * t, 0.4, 0.0, -0.05, 0.0))
    dem = Recording(sim, body)
    loop = CoupledLoop(mech, dem, exchange_every=1)
    loop.advance(150)
    dt = loop.dt_s
    assert len(dem.seen) == 150 and [w.total for w in dem.seen] == mech.wrenches
    impulse = engaged = peak = 0.0
    for w in dem.seen:
        f = math.hypot(w.teeth.fx_N, w.teeth.fy_N)
        impulse += f * dt
        if f > 0.0:
            engaged += dt
            peak = max(peak, f)
    assert impulse > 0.0 and engaged > 0.0
    assert (loop.c.cutting_impulse_Ns, loop.c.engaged_time_s, loop.c.cutting_peak_N) == (impulse, engaged, peak)
    assert loop.last_wrench == dem.seen[-1]
