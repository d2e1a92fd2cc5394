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
    """Force [N] and moment [N m] about ``about`` exerted by the discs, per tag and in total.

    ``total`` is tag 0 + (0 + tag 1 + ... + tag n-1), added in that order (:meth:`Body.wrench_into`)."""

    __slots__ = ("tags", "per_tag", "about", "_total")

    def __init__(self, tags, per_tag, about, total=None):
        self.tags = tuple(tags)
        self.per_tag = per_tag          # (n_tags, 3): fx_N, fy_N, moment_Nm
        self.about = about
        self._total = tuple(total) if total is not None else tuple(float(v) for v in per_tag.sum(axis=0))

    @property
    def total(self) -> np.ndarray:
        """(fx_N, fy_N, moment_Nm) over all tags."""
        return np.array(self._total)

    @property
    def fx_N(self) -> float:
        return self._total[0]

    @property
    def fy_N(self) -> float:
        return self._total[1]

    @property
    def moment_Nm(self) -> float:
        return self._total[2]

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
    """Handle to a kinematic polygon body (moved by code, never integrated).

    The per-substep exchange of a co-simulation is :meth:`set_pose` (staged: the pose rides in the
    next substep launch, no kernel of its own) and :meth:`wrench_into` (the per-tag sums the last
    substep accumulated inside its kernel, reduced into a caller's buffer); both are plain float
    arithmetic on the host, a few microseconds."""

    def __init__(self, sim, record: BodyRecord):
        self._sim = sim
        self._rec = record
        self._ids = tuple(int(i) for i in record.tag_ids)
        self._first, self._rest = self._ids[0], self._ids[1:]

    @property
    def tags(self) -> tuple:
        """The body's tag names, in the order of :meth:`wrench_into`'s rows."""
        return self._rec.tag_names

    @property
    def pose(self) -> tuple:
        """(x, y, angle, vx, vy, omega), world frame, SI."""
        return tuple(self._rec.pose)

    def set_pose(self, x, y, angle, vx=0.0, vy=0.0, omega=0.0) -> None:
        """Place the body: origin at (x, y) [m], rotated by angle [rad] (world = R(angle) local +
        (x, y)), moving at (vx, vy) [m/s] and omega [rad/s].  Staged: written into the geometry by
        the next substep launch (or by the first thing that reads it), so a call costs no kernel."""
        isf = math.isfinite                          # (real numbers only: a string raises TypeError)
        if not (isf(x) and isf(y) and isf(angle) and isf(vx) and isf(vy) and isf(omega)):
            raise ValueError(f"set_pose: every value must be finite, got x={x!r}, y={y!r}, angle={angle!r}, "
                             f"vx={vx!r}, vy={vy!r}, omega={omega!r}")
        rec, sim = self._rec, self._sim
        p = rec.pose
        p[0], p[1], p[2], p[3], p[4], p[5] = x, y, angle, vx, vy, omega
        if not sim._built or sim._geo_dirty:
            return                                   # packed with the geometry on the next step
        if sim._pending_pose is not None and sim._pending_pose[0] != rec.index:
            sim._flush_pose()                        # one pose rides in a launch; others go alone
        sim._pending_pose = (rec.index, x, y, math.cos(angle), math.sin(angle), vx, vy, omega)
        d = rec.displacement_since_rebuild()         # the wall table is relisted past half the skin
        if d > sim._body_disp:
            sim._body_disp = d

    def wrench_into(self, out, about):
        """The force and moment of the discs on this body in the last step, reduced into ``out``
        (a caller-owned list, or any sequence taking float items, of 3 (1 + len(tags)) slots; no
        allocation besides the floats): out[0:3] = total (fx N, fy N, moment N m about
        ``about`` = (x, y) [m]), out[3 + 3 k: 6 + 3 k] = the same for tag k of :attr:`tags`.
        Returns ``out``.

        Per tag the substep kernel sums moments about the domain centre X, shifted here:
        M_p = M_X - ((p - X) x F)_z [N m].  The total is added in this fixed order, for any number
        of tags: tag 0 + (0.0 + tag 1 + ... + tag n-1) (numpy's order for a short sum, kept so that
        results are those of earlier versions bit for bit)."""
        sim = self._sim
        if sim._geo_dirty:                           # (also true before the first build)
            sim._ensure()
        acc = sim._tagacc.tolist()
        cx, cy = sim._centre
        ox = about[0] - cx
        oy = about[1] - cy
        f0, f1, m = acc[self._first]
        m0 = m - (ox * f1 - oy * f0)
        out[3] = fx0 = f0
        out[4] = fy0 = f1
        out[5] = m0
        fx = fy = mz = 0.0
        k = 6
        for i in self._rest:
            f0, f1, m = acc[i]
            m = m - (ox * f1 - oy * f0)
            out[k] = f0
            out[k + 1] = f1
            out[k + 2] = m
            fx += f0
            fy += f1
            mz += m
            k += 3
        out[0] = fx0 + fx
        out[1] = fy0 + fy
        out[2] = m0 + mz
        return out

    def wrench(self, about=(0.0, 0.0)) -> Wrench:
        """Every tag's force and moment about ``about`` [m] plus the total (:meth:`wrench_into`)."""
        buf = self.wrench_into([0.0] * (3 + 3 * len(self._ids)), about)
        return Wrench(self._rec.tag_names, np.array(buf[3:], dtype=np.float64).reshape(-1, 3),
                      (float(about[0]), float(about[1])), buf[:3])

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
