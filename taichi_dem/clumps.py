"""Rigid clumps of 2-4 overlapping discs: the host-side geometry (plain numpy, no Taichi).

A clump template is K rows (dx, dy, r) [m] in the clump frame.  Its mass and moment of inertia
are those of the UNION of its discs (overlaps counted once), from the exact area integrals of the
union by Green's theorem over the arcs of its boundary (:func:`union_moments`): no quadrature, so
the only error is round-off.  :func:`lens_area` is the textbook closed form for two discs, kept
apart as an independent check of it.
"""
from __future__ import annotations

import math

import numpy as np

MAX_MEMBERS = 4
MIN_MEMBERS = 2


def lens_area(r1: float, r2: float, d: float) -> float:
    """Area [m^2] of the intersection of two discs of radii r1, r2 [m] whose centres are d [m]
    apart: A = r1^2 acos((d^2 + r1^2 - r2^2) / (2 d r1)) + r2^2 acos((d^2 + r2^2 - r1^2) / (2 d r2))
    - sqrt((-d + r1 + r2)(d + r1 - r2)(d - r1 + r2)(d + r1 + r2)) / 2 (Weisstein, MathWorld,
    "Circle-Circle Intersection", Eq. 14); pi min(r)^2 when one disc holds the other, 0 apart."""
    if d >= r1 + r2:
        return 0.0
    if d <= abs(r1 - r2):
        return math.pi * min(r1, r2) ** 2
    a1 = math.acos(max(-1.0, min(1.0, (d * d + r1 * r1 - r2 * r2) / (2.0 * d * r1))))
    a2 = math.acos(max(-1.0, min(1.0, (d * d + r2 * r2 - r1 * r1) / (2.0 * d * r2))))
    k = (-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2)
    return r1 * r1 * a1 + r2 * r2 * a2 - 0.5 * math.sqrt(max(k, 0.0))


def _arc_moments(cx, cy, R, t1, t2):
    """Boundary integrals over the arc c + R (cos t, sin t), t1 <= t <= t2 (counter-clockwise),
    of Green's theorem for the area moments of the region on its left:
    A = int x dy, Sx = int x^2/2 dy, Sy = -int y^2/2 dx, Jxx = int x^3/3 dy, Jyy = -int y^3/3 dx
    [m^2, m^3, m^3, m^4, m^4], from the antiderivatives of cos^k t and sin^k t (k <= 4)."""
    def c_int(k):   # int cos^k t dt from t1 to t2
        f = {1: lambda t: math.sin(t),
             2: lambda t: t / 2 + math.sin(2 * t) / 4,
             3: lambda t: math.sin(t) - math.sin(t) ** 3 / 3,
             4: lambda t: 3 * t / 8 + math.sin(2 * t) / 4 + math.sin(4 * t) / 32}[k]
        return f(t2) - f(t1)

    def s_int(k):   # int sin^k t dt from t1 to t2
        f = {1: lambda t: -math.cos(t),
             2: lambda t: t / 2 - math.sin(2 * t) / 4,
             3: lambda t: -math.cos(t) + math.cos(t) ** 3 / 3,
             4: lambda t: 3 * t / 8 - math.sin(2 * t) / 4 + math.sin(4 * t) / 32}[k]
        return f(t2) - f(t1)

    C = [t2 - t1] + [c_int(k) for k in range(1, 5)]
    S = [t2 - t1] + [s_int(k) for k in range(1, 5)]
    # x = cx + R cos t, dy = R cos t dt;  y = cy + R sin t, dx = -R sin t dt
    area = R * (cx * C[1] + R * C[2])
    sx = 0.5 * R * (cx * cx * C[1] + 2 * cx * R * C[2] + R * R * C[3])
    sy = 0.5 * R * (cy * cy * S[1] + 2 * cy * R * S[2] + R * R * S[3])
    jxx = R * (cx ** 3 * C[1] + 3 * cx * cx * R * C[2] + 3 * cx * R * R * C[3] + R ** 3 * C[4]) / 3
    jyy = R * (cy ** 3 * S[1] + 3 * cy * cy * R * S[2] + 3 * cy * R * R * S[3] + R ** 3 * S[4]) / 3
    return np.array([area, sx, sy, jxx + jyy])


def union_moments(c: np.ndarray, r: np.ndarray):
    """Exact area A [m^2], centroid (2,) [m] and polar second moment J about the centroid [m^4] of
    the union of discs with centres c (K, 2) and radii r (K,).

    Green's theorem: each area integral is a line integral over the union's boundary, which is
    made of the arcs of each circle not inside any other; taken counter-clockwise around their own
    circle, those arcs leave the union on their left, holes included.  Each circle is cut at its
    intersections with the others, and a piece is kept when its mid-point is outside every other
    disc.  A disc inside another (or equal to an earlier one) has no boundary arc."""
    c = np.asarray(c, dtype=np.float64).reshape(-1, 2)
    r = np.asarray(r, dtype=np.float64).reshape(-1)
    k = r.size
    tot = np.zeros(4)
    for i in range(k):
        covered = False
        cuts = [0.0, 2.0 * math.pi]
        for j in range(k):
            if j == i:
                continue
            d = math.hypot(*(c[j] - c[i]))
            if d + r[i] <= r[j] and not (d == 0.0 and r[i] == r[j] and j > i):
                covered = True              # inside disc j (an equal disc: the first one counts)
                break
            if abs(r[i] - r[j]) < d < r[i] + r[j]:
                base = math.atan2(c[j, 1] - c[i, 1], c[j, 0] - c[i, 0])
                half = math.acos(max(-1.0, min(1.0, (r[i] ** 2 + d * d - r[j] ** 2) / (2.0 * r[i] * d))))
                cuts += [(base + half) % (2.0 * math.pi), (base - half) % (2.0 * math.pi)]
        if covered:
            continue
        cuts = sorted(cuts)
        for t1, t2 in zip(cuts[:-1], cuts[1:]):
            if t2 - t1 <= 0.0:
                continue
            tm = 0.5 * (t1 + t2)
            p = c[i] + r[i] * np.array([math.cos(tm), math.sin(tm)])
            inside = any(j != i and math.hypot(*(p - c[j])) < r[j] for j in range(k))
            if not inside:
                tot += _arc_moments(c[i, 0], c[i, 1], r[i], t1, t2)
    area = tot[0]
    g = np.array([tot[1], tot[2]]) / area
    j_c = tot[3] - area * float(g @ g)              # parallel axes: J_G = J_O - A |G|^2
    return float(area), g, float(j_c)


def check_template(members) -> np.ndarray:
    """The template rows (K, 3) (dx, dy, r) as floats, validated: 2 <= K <= 4, finite, radii > 0,
    and the discs one connected body (each overlaps another: centres closer than r_i + r_j, and
    every member reached from the first through overlapping ones).  ValueError names ``members``."""
    try:
        m = np.array(members, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"members must be numeric rows (dx, dy, r), got {type(members).__name__}") from None
    if m.ndim != 2 or m.shape[1] != 3:
        raise ValueError(f"members must have shape (K, 3) rows (dx, dy, r) [m], got {m.shape}")
    if not (MIN_MEMBERS <= m.shape[0] <= MAX_MEMBERS):
        raise ValueError(f"members has {m.shape[0]} rows: a clump has {MIN_MEMBERS} to {MAX_MEMBERS} discs")
    if not np.all(np.isfinite(m)):
        raise ValueError("members must be finite")
    if np.any(m[:, 2] <= 0):
        k = int(np.argmax(m[:, 2] <= 0))
        raise ValueError(f"members[{k}] radius {float(m[k, 2])!r} must be > 0 (m)")
    k = m.shape[0]
    d = np.hypot(m[:, None, 0] - m[None, :, 0], m[:, None, 1] - m[None, :, 1])
    touch = d < m[:, None, 2] + m[None, :, 2]
    seen, todo = {0}, [0]
    while todo:
        a = todo.pop()
        for b in range(k):
            if touch[a, b] and b not in seen:
                seen.add(b)
                todo.append(b)
    if len(seen) < k:
        lone = min(set(range(k)) - seen)
        raise ValueError(f"members: disc {lone} does not overlap the others into one connected body "
                         "(each member must overlap at least one other: |d_ij| < r_i + r_j)")
    return m


def template_properties(members: np.ndarray):
    """(offsets (K, 2) from the union's area centroid [m], radii (K,) [m], area [m^2], polar
    second moment about the centroid [m^4], share (K,)): share_k = r_k^2 / sum r^2, each
    member's part of the clump mass (overlaps shared in proportion to the disc areas)."""
    area, g, j = union_moments(members[:, :2], members[:, 2])
    off = members[:, :2] - g
    r = members[:, 2].copy()
    share = r * r / float(np.sum(r * r))
    return off, r, area, j, share


def clump_geometry(members) -> dict:
    """The geometry of a clump template (K rows (dx, dy, r) [m], checked as by ``add_clumps``):
    ``area_m2`` of the union of its discs (overlaps once), ``centroid_m`` (2,) of that union (the
    point ``add_clumps`` places at x), ``polar_moment_m4`` about it (J = int |p - G|^2 dA) and
    ``extent_m`` = max_k (|d_k - G| + r_k), the radius of the smallest circle about G holding it."""
    m = check_template(members)
    area, g, j = union_moments(m[:, :2], m[:, 2])
    extent = float(np.max(np.hypot(m[:, 0] - g[0], m[:, 1] - g[1]) + m[:, 2]))
    return {"area_m2": float(area), "centroid_m": np.asarray(g, float), "polar_moment_m4": float(j),
            "extent_m": extent}
