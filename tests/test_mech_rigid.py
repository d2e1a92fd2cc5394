"""mechanism.rigid: the rotation, Pose and Wrench; rigid-body kinematics and statics identities."""
import math

import numpy as np
import pytest

import mechanism as mech
from mechanism.rigid import Pose, Wrench, rotate

RNG = np.random.default_rng(7)


def test_rotation_composes_preserves_length_and_turns_counter_clockwise():
    for a, b in RNG.uniform(-4.0, 4.0, (20, 2)):
        u, w = RNG.uniform(-3.0, 3.0, 2)
        once = rotate(*rotate(u, w, math.cos(a), math.sin(a)), math.cos(b), math.sin(b))
        assert once == pytest.approx(rotate(u, w, math.cos(a + b), math.sin(a + b)), abs=1e-12)
        assert math.hypot(*once) == pytest.approx(math.hypot(u, w), rel=1e-14)
    x, y = rotate(1.0, 0.0, math.cos(math.pi / 2), math.sin(math.pi / 2))
    assert (x, y) == pytest.approx((0.0, 1.0), abs=1e-15)      # +x turns onto +y (CCW)


def test_pure_rotation_is_the_placed_one_at_the_origin_to_the_bit():
    """x0 = 0 adds nothing: rotate(u, w, c, s) == (c u - s w, s u + c w) exactly, which is what the
    stepper's pose and the Newton-Euler assembly rely on to keep earlier results bit for bit."""
    for u, w, a in RNG.uniform(-5.0, 5.0, (200, 3)):
        c, s = math.cos(a), math.sin(a)
        assert rotate(u, w, c, s) == (c * u - s * w, s * u + c * w)


def test_pose_advances_at_constant_velocity_and_is_a_value():
    p = Pose(1.0, -2.0, 0.3, 0.5, -0.25, 0.1)
    assert p.advanced(0.0) is p
    q = p.advanced(0.4).advanced(0.6)
    assert q == pytest.approx(p.advanced(1.0), abs=1e-15)
    assert q[:3] == pytest.approx((1.5, -2.25, 0.4), abs=1e-15) and q[3:] == p[3:]
    assert Pose(1.0, 2.0, 3.0) == Pose(1.0, 2.0, 3.0, 0.0, 0.0, 0.0)      # rates default to rest
    assert mech.BucketPose is mech.Pose                                     # old scripts keep working


def test_point_velocity_is_the_time_derivative_of_its_world_position():
    """v_P = v_O + omega k x (P - O) (rigid body) against a central difference of to_world along
    the pose's own motion, x(t) = x0 + v t, angle(t) = angle0 + omega t."""
    p = Pose(3.0, 1.0, 0.7, -1.2, 0.4, 0.9)
    local = (2.5, -1.1)
    h = 1e-6
    ahead, behind = p.advanced(h).to_world(local), p.advanced(-h).to_world(local)
    fd = ((ahead[0] - behind[0]) / (2 * h), (ahead[1] - behind[1]) / (2 * h))
    assert p.velocity_of(local) == pytest.approx(fd, rel=1e-8)
    assert p.to_world((0.0, 0.0)) == (p.x_m, p.y_m)


def test_wrench_moment_transfer_and_power_do_not_depend_on_the_reference_point():
    """M_P = M_Q + ((Q - P) x F)_z; shifting twice equals shifting once, and the power F . v_P +
    M_P omega of a wrench on a rigid body is the same whichever point P it is stated about."""
    w = Wrench(2.0e5, -1.0e5, 3.0e4, about_m=(60.0, -1.0))
    assert w.moment_about(*w.about_m) == w.moment_Nm
    # a pure force through Q has moment (Q - P) x F about P
    f = Wrench(0.0, -10.0, 0.0, about_m=(2.0, 0.0))
    assert f.moment_about(0.0, 0.0) == pytest.approx(-20.0)          # clockwise: weight right of P
    pose = Pose(58.0, 0.5, 0.2, 0.8, -0.3, 0.15)
    powers = []
    for x, y in ((0.0, 0.0), (58.0, 0.5), (-10.0, 7.0)):
        s = w.shifted(x, y)
        assert (s.fx_N, s.fy_N, s.about_m) == (w.fx_N, w.fy_N, (x, y))
        assert s.shifted(61.0, 2.0).moment_Nm == pytest.approx(w.moment_about(61.0, 2.0), rel=1e-12)
        vx = pose.vx_m_s - pose.omega_rad_s * (y - pose.y_m)       # rigid velocity field at (x, y)
        vy = pose.vy_m_s + pose.omega_rad_s * (x - pose.x_m)
        powers.append(s.fx_N * vx + s.fy_N * vy + s.moment_Nm * pose.omega_rad_s)
    assert powers == pytest.approx([powers[0]] * 3, rel=1e-12)
    assert mech.ZERO_WRENCH == Wrench(0.0, 0.0, 0.0, (0.0, 0.0))
