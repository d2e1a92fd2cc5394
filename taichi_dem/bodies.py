"""Static walls and kinematic rigid bodies: narrow handles onto the segments a Simulation owns.

A body is a polygon of segments given in its own frame; code sets its pose and velocity (world
frame, SI) each substep and reads back the wrench the discs exert on it.  The engine never
integrates a body.  A static wall is a body of one segment that never moves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class BodyRecord:
    """Host-side description of one body (static wall or kinematic polygon)."""

    index: int
    seg_start: int
    seg_stop: int
    tag_names: tuple
    tag_ids: tuple              # global tag index of each name
    radius_m: float             # largest distance of a vertex from the body origin
    static: bool
    pose: list = field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # x y angle vx vy w
    pose_at_rebuild: tuple = (0.0, 0.0, 0.0)

    def displacement_since_rebuild(self) -> float:
        """Bound on any vertex's displacement since the wall table was last listed (a full or a
        wall-table rebuild) [m]: |dX| + |d angle| * radius (rigid motion)."""
        x0, y0, a0 = self.pose_at_rebuild
        x, y, a = self.pose[0], self.pose[1], self.pose[2]
        return math.hypot(x - x0, y - y0) + abs(a - a0) * self.radius_m


class Wrench:
    """Force [N] and moment [N m] about ``about`` exerted by the discs, per tag and in total."""

    __slots__ = ("tags", "per_tag", "about")

    def __init__(self, tags, per_tag, about):
        self.tags = tuple(tags)
        self.per_tag = per_tag          # (n_tags, 3): fx_N, fy_N, moment_Nm
        self.about = about

    @property
    def total(self) -> np.ndarray:
        return self.per_tag.sum(axis=0)

    @property
    def fx_N(self) -> float:
        return float(self.per_tag[:, 0].sum())

    @property
    def fy_N(self) -> float:
        return float(self.per_tag[:, 1].sum())

    @property
    def moment_Nm(self) -> float:
        return float(self.per_tag[:, 2].sum())

    def __getitem__(self, tag) -> np.ndarray:
        try:
            return self.per_tag[self.tags.index(tag)]
        except ValueError:
            raise KeyError(f"unknown tag {tag!r}; this body has tags {list(self.tags)}") from None

    def __repr__(self):
        return (f"Wrench(fx_N={self.fx_N:.6g}, fy_N={self.fy_N:.6g}, moment_Nm={self.moment_Nm:.6g}, "
                f"about={self.about}, tags={list(self.tags)})")


class Wall:
    """Handle to a static segment."""

    def __init__(self, sim, record: BodyRecord):
        self._sim = sim
        self._rec = record

    def force(self) -> np.ndarray:
        """(fx, fy) [N] the discs exert on this wall (contacts of the last step)."""
        out = self._sim._reduce_wrench((0.0, 0.0))
        return out[self._rec.tag_ids[0], :2].copy()


class Body:
    """Handle to a kinematic polygon body (moved by code, never integrated)."""

    def __init__(self, sim, record: BodyRecord):
        self._sim = sim
        self._rec = record

    @property
    def tags(self) -> tuple:
        return self._rec.tag_names

    @property
    def pose(self) -> tuple:
        """(x, y, angle, vx, vy, omega), world frame, SI."""
        return tuple(self._rec.pose)

    def set_pose(self, x, y, angle, vx=0.0, vy=0.0, omega=0.0) -> None:
        """Place the body: origin at (x, y) [m], rotated by angle [rad], moving at (vx, vy) [m/s]
        and omega [rad/s].  Cheap: one serial kernel with scalar arguments."""
        self._sim._set_body_pose(self._rec, float(x), float(y), float(angle), float(vx), float(vy),
                                 float(omega))

    def wrench(self, about=(0.0, 0.0)) -> Wrench:
        """Every tag's force and moment about ``about`` [m] plus the total, from one reduction."""
        out = self._sim._reduce_wrench(about)
        return Wrench(self._rec.tag_names, out[list(self._rec.tag_ids)].copy(),
                      (float(about[0]), float(about[1])))

    def force(self, tag=None) -> np.ndarray:
        """(fx, fy) [N] exerted by the discs on the body, or on the segments carrying ``tag``."""
        w = self.wrench((0.0, 0.0))
        return (w.total if tag is None else w[tag])[:2].copy()

    def moment(self, about=(0.0, 0.0), tag=None) -> float:
        """Moment [N m] about ``about`` of the disc forces on the body (or on ``tag``)."""
        w = self.wrench(about)
        return float((w.total if tag is None else w[tag])[2])

    def work_J(self) -> float:
        """Work [J] this body has done on the discs (needs Simulation(track_energy=True))."""
        return self._sim._body_work(self._rec.index)
