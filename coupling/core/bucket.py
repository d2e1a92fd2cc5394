"""The bucket seen in section: shell (floor, back, lip, arch) and teeth as tagged segments.

Frames.  The section is drawn in a *drawing frame* (u toward the lip, i.e. the digging direction,
v up from the inside floor, origin at the inside heel corner where floor meets back wall), then
placed in the mechanism's bucket frame (fixed to the rigging link R5; its origin and angle come
from the mechanism model) by ``bucket.heel_in_frame_m``, ``bucket.forward_sign`` and
``bucket.angle_offset_deg``:  p_frame = heel + Rot(-forward_sign offset) diag(forward_sign, 1) p_draw
(a positive offset pitches the lip down, whichever way it faces).
World points follow from the mechanism's bucket pose: p_world = x_pose + Rot(angle) p_frame.

The DEM sees the bucket as one kinematic body whose segments carry a tag, ``"teeth"`` or
``"shell"``; the teeth force is the cutting resistance, reported apart from the shell force.

Payload.  A disc belongs to the payload when its centre lies inside the *inner polygon*: the
inside surface of floor, back wall and lip, closed at the top by the side plates' strike line
(back top to arch) and at the front by the mouth (lip top to arch).  The struck capacity is the
inner polygon's area times the inside width (the DEM thickness), so a full section is a full
bucket.  A MARION 7620 carries a 15-27 m^3 bucket (Demirel and Frimpong, Section 4); the default
section is sized to sit inside that range at the default 3.0 m width.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TEETH = "teeth"
SHELL = "shell"


@dataclass(frozen=True)
class BucketGeometry:
    """Section of the bucket in the mechanism's bucket frame (metres)."""
    vertices_m: np.ndarray            # (M, 2) bucket frame
    segments: np.ndarray              # (S, 2) int, indices into vertices_m
    tags: tuple[str, ...]             # (S,) TEETH or SHELL
    inner_polygon_m: np.ndarray       # (P, 2) bucket frame, counter-clockwise: the payload region
    teeth_polygon_m: np.ndarray       # (K, 2) bucket frame, for drawing
    tip_m: np.ndarray                 # (2,) tooth tip, bucket frame
    inner_width_m: float

    @property
    def inner_area_m2(self) -> float:
        return polygon_area(self.inner_polygon_m)

    @property
    def capacity_m3(self) -> float:
        """Struck capacity: inner section area times inside width (m^3)."""
        return self.inner_area_m2 * self.inner_width_m

    def outline_m(self) -> np.ndarray:
        """The shell contour (closed polygon, bucket frame) for drawing."""
        return self.vertices_m[: self._n_shell_contour]

    _n_shell_contour: int = 0
    heel_m: np.ndarray | None = None  # (2,) inside heel corner (floor meets back), bucket frame
    lip_base_m: np.ndarray | None = None  # (2,) where the inside floor meets the lip, bucket frame

    @property
    def floor_angle_in_frame_rad(self) -> float:
        """Direction of the inside floor, heel to lip, in the bucket frame (rad)."""
        d = self.lip_base_m - self.heel_m
        return float(np.arctan2(d[1], d[0]))

    @property
    def length_m(self) -> float:
        """Bucket length: inside heel corner to tooth tip (m), the unit of ``bucket_lengths_dragged``."""
        return float(np.hypot(*(self.tip_m - self.heel_m)))


def polygon_area(poly: np.ndarray) -> float:
    """Signed shoelace area (m^2), positive for counter-clockwise vertices (Gauss's area formula)."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _rot(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def default_bucket(cfg, inner_width_m: float | None = None,
                   tip_in_frame_m: tuple[float, float] | None = None) -> BucketGeometry:
    """The default 7620-class section from a ``BucketSection`` config (see module docstring);
    ``inner_width_m`` (the DEM thickness) replaces ``cfg.inner_width_m`` when given; with
    ``cfg.heel_in_frame_m`` unset the section is shifted so its tooth tip sits at ``tip_in_frame_m``
    (the mechanism's ``bucket.teeth_local_m``), or at the frame origin without it."""
    width = float(inner_width_m if inner_width_m is not None else cfg.inner_width_m)
    L, H, b = cfg.floor_length_m, cfg.back_height_m, cfg.back_rake_m
    hl, rl, t = cfg.lip_rise_m, cfg.lip_reach_m, cfg.shell_thickness_m
    # inside surface, drawing frame (u forward, v up)
    back_top = np.array([-b, H])
    heel = np.array([0.0, 0.0])
    lip_base = np.array([L, 0.0])
    lip_top = np.array([L + rl, hl])
    # outside surface: the inside polyline moved out by the plate thickness t
    inner_path = np.array([back_top, heel, lip_base, lip_top])
    outer_path = _offset_polyline(inner_path, t)
    shell = np.vstack([inner_path, outer_path[::-1]])          # closed contour, 8 vertices
    n_shell = len(shell)
    # arch: a bar across the top of the mouth, in section a small box above the lip
    arch_h = max(0.85 * H, hl + 0.5)
    a = 0.5 * t + 0.1
    arch_c = np.array([L + rl, arch_h])
    arch = arch_c + np.array([[-a, -a], [a, -a], [a, a], [-a, a]])
    # one tooth profile (all teeth across the width look alike in section): a wedge from the
    # outside front of the lip plate, pitched by tooth_pitch_deg from the floor direction
    root_top = lip_top + np.array([t, 0.0]) * 0.5 + (lip_base - lip_top) * 0.45
    root_bot = outer_path[2] + np.array([0.25 * t, 0.0])
    pitch = np.radians(cfg.tooth_pitch_deg)
    axis = np.array([np.cos(pitch), np.sin(pitch)])
    mid = 0.5 * (root_top + root_bot)
    half = 0.5 * cfg.tooth_depth_m * np.array([-axis[1], axis[0]])
    root_top, root_bot = mid + half, mid - half
    tip = mid + (cfg.tooth_length_m + rl) * axis
    teeth = np.array([root_bot, tip, root_top])
    # payload region: inside surface, mouth (lip top up to the arch), strike line back to the back top
    inner = np.array([heel, lip_base, lip_top, [L + rl, arch_h - a], back_top])

    verts = np.vstack([shell, arch, teeth])
    segs, tags = [], []
    for i in range(n_shell):
        segs.append((i, (i + 1) % n_shell)); tags.append(SHELL)
    for i in range(4):
        segs.append((n_shell + i, n_shell + (i + 1) % 4)); tags.append(SHELL)
    k = n_shell + 4
    segs += [(k, k + 1), (k + 1, k + 2)]; tags += [TEETH, TEETH]

    # drawing frame -> bucket frame
    # mirror first, then pitch: + angle_offset_deg turns the lip down whichever way it faces
    sgn = float(cfg.forward_sign)
    m = _rot(-sgn * np.radians(cfg.angle_offset_deg)) @ np.diag([sgn, 1.0])
    if cfg.heel_in_frame_m is not None:
        origin = np.asarray(cfg.heel_in_frame_m, dtype=float)
    else:
        want = np.zeros(2) if tip_in_frame_m is None else np.asarray(tip_in_frame_m, dtype=float)
        origin = want - m @ tip
    place = lambda p: np.asarray(p, float) @ m.T + origin  # noqa: E731
    inner_f = place(inner)
    if polygon_area(inner_f) < 0:           # a mirror reverses the winding
        inner_f = inner_f[::-1].copy()
    geo = BucketGeometry(vertices_m=place(verts), segments=np.asarray(segs, dtype=np.int32),
                         tags=tuple(tags), inner_polygon_m=inner_f, teeth_polygon_m=place(teeth),
                         tip_m=place(tip), inner_width_m=width,
                         _n_shell_contour=n_shell, heel_m=place(heel),
                         lip_base_m=place(lip_base))
    if not np.all(np.isfinite(geo.vertices_m)):
        raise ValueError("bucket: geometry is not finite; check the bucket.* lengths")
    return geo


def _offset_polyline(path: np.ndarray, t: float) -> np.ndarray:
    """Move an open polyline sideways by t (to the right of its direction of travel), mitred."""
    d = np.diff(path, axis=0)
    n = np.stack([d[:, 1], -d[:, 0]], axis=1) / np.linalg.norm(d, axis=1)[:, None]
    out = [path[0] + t * n[0]]
    for i in range(1, len(path) - 1):
        m = n[i - 1] + n[i]
        m = m / np.linalg.norm(m)
        out.append(path[i] + t * m / max(np.dot(m, n[i]), 0.3))
    out.append(path[-1] + t * n[-1])
    return np.array(out)


# --------------------------------------------------------------------------------------------
# frames and payload


def to_world(points_m: np.ndarray, x: float, y: float, angle: float) -> np.ndarray:
    """Bucket-frame points -> world: p_w = (x, y) + Rot(angle) p."""
    return np.asarray(points_m, float) @ _rot(angle).T + np.array([x, y])


def to_local(points_w: np.ndarray, x: float, y: float, angle: float) -> np.ndarray:
    """World points -> bucket frame: p = Rot(-angle) (p_w - (x, y))."""
    return (np.asarray(points_w, float) - np.array([x, y])) @ _rot(angle)


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Boolean mask of ``points`` (N, 2) inside the simple polygon (P, 2), by the crossing-number
    rule (a horizontal ray to +x crosses the boundary an odd number of times); vectorised over
    points, a Python loop over the few polygon edges only."""
    px, py = points[:, 0], points[:, 1]
    inside = np.zeros(len(points), dtype=bool)
    xs, ys = polygon[:, 0], polygon[:, 1]
    n = len(polygon)
    for i in range(n):
        x0, y0, x1, y1 = xs[i], ys[i], xs[(i + 1) % n], ys[(i + 1) % n]
        straddle = (y0 > py) != (y1 > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
        inside ^= straddle & (px < x_cross)
    return inside


def payload(positions_w: np.ndarray, masses_kg: np.ndarray, geo: BucketGeometry,
            x: float, y: float, angle: float) -> tuple[float, int]:
    """(mass in kg, count) of discs whose centres lie inside the bucket's inner polygon."""
    local = to_local(positions_w, x, y, angle)
    lo, hi = geo.inner_polygon_m.min(axis=0), geo.inner_polygon_m.max(axis=0)
    near = np.all((local >= lo) & (local <= hi), axis=1)      # cheap box test first
    idx = np.nonzero(near)[0]
    mask = points_in_polygon(local[idx], geo.inner_polygon_m)
    return float(masses_kg[idx[mask]].sum()), int(mask.sum())
