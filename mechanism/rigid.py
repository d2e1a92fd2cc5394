"""Planar rigid-body types of the front end: a `Pose` (a frame's origin, angle and rates) and a
`Wrench` (force and moment about a stated point), and the one 2-D rotation the mechanism uses.

World frame, SI units, radians; angles counter-clockwise positive, moments counter-clockwise
positive (+z out of the plane).  Both types are `NamedTuple`s: immutable, as cheap to build as a
tuple, and equal when their floats are equal.
"""
from __future__ import annotations

import math
from typing import NamedTuple


def rotate(u: float, w: float, c: float, s: float, x0: float = 0.0, y0: float = 0.0) -> tuple[float, float]:
    """(x0, y0) + R (u, w): the vector (u, w) rotated counter-clockwise by the angle whose cosine
    and sine are (c, s), R (u, w) = (c u - s w, s u + c w), placed at (x0, y0) (same units).
    Evaluated left to right, x0 + c u - s w; with the default x0 = y0 = 0 this is the pure rotation
    to the bit (0.0 + a == a for every float a but -0.0)."""
    return x0 + c * u - s * w, y0 + s * u + c * w


class Pose(NamedTuple):
    """A planar frame in the world: origin (m), angle (rad) and their rates (m/s, rad/s)."""

    x_m: float
    y_m: float
    angle_rad: float
    vx_m_s: float = 0.0
    vy_m_s: float = 0.0
    omega_rad_s: float = 0.0

    def advanced(self, tau_s: float) -> "Pose":
        """The pose moved on at constant velocity for tau_s seconds:
        x(t + tau) = x(t) + v tau, angle(t + tau) = angle(t) + omega tau (rates unchanged)."""
        if tau_s == 0.0:
            return self
        return Pose(self.x_m + self.vx_m_s * tau_s, self.y_m + self.vy_m_s * tau_s,
                    self.angle_rad + self.omega_rad_s * tau_s, self.vx_m_s, self.vy_m_s,
                    self.omega_rad_s)

    def to_world(self, local_xy) -> tuple[float, float]:
        """A point given in this frame, in world coordinates (m): origin + R(angle) local."""
        return rotate(local_xy[0], local_xy[1], math.cos(self.angle_rad), math.sin(self.angle_rad),
                      self.x_m, self.y_m)

    def velocity_of(self, local_xy) -> tuple[float, float]:
        """World velocity (m/s) of a point fixed in this frame: v + omega k x (p - origin)."""
        wx, wy = self.to_world(local_xy)
        return (self.vx_m_s - self.omega_rad_s * (wy - self.y_m),
                self.vy_m_s + self.omega_rad_s * (wx - self.x_m))


class Wrench(NamedTuple):
    """A planar load, world frame: force (N) and the moment (N m, + CCW) about the point `about_m` (m)."""

    fx_N: float = 0.0
    fy_N: float = 0.0
    moment_Nm: float = 0.0
    about_m: tuple[float, float] = (0.0, 0.0)

    def moment_about(self, x: float, y: float) -> float:
        """Moment (N m) of this wrench about the point P = (x, y): M_P = M_Q + ((Q - P) x F)_z,
        Q = `about_m`."""
        qx, qy = self.about_m
        return self.moment_Nm + (qx - x) * self.fy_N - (qy - y) * self.fx_N

    def shifted(self, x: float, y: float) -> "Wrench":
        """The same load stated about the point (x, y) (force unchanged, moment by `moment_about`)."""
        return Wrench(self.fx_N, self.fy_N, self.moment_about(x, y), (x, y))


ZERO_WRENCH = Wrench()
