"""Bed preparation: fill a region with discs and settle them under gravity."""
from __future__ import annotations

import math

import numpy as np


def hex_lattice(xmin, ymin, xmax, ymax, pitch, margin=0.0) -> np.ndarray:
    """Centres (N, 2) [m] of a hexagonal lattice of spacing ``pitch`` [m] in the box [xmin, xmax] x
    [ymin, ymax], every point at least ``margin`` [m] inside it: rows pitch sqrt(3)/2 apart from
    y = ymin + margin up, each from x = xmin + margin, odd rows shifted by pitch / 2; row by row."""
    h = pitch * math.sqrt(3.0) / 2.0                  # row spacing of a hexagonal lattice, m
    ys = np.arange(ymin + margin, ymax - margin + 1e-12, h)
    pts = []
    for k, y in enumerate(ys):
        x0 = xmin + margin + (0.5 * pitch if k % 2 else 0.0)
        xs = np.arange(x0, xmax - margin + 1e-12, pitch)
        pts.append(np.c_[xs, np.full(xs.size, y)])
    return np.vstack(pts) if pts else np.zeros((0, 2))


def fill_region(xmin, ymin, xmax, ymax, radius, *, method="hex", jitter=0.1, gap=0.02,
                radius_max=None, n_max=None, seed=0):
    """Centres and radii of discs filling the box [xmin, xmax] x [ymin, ymax] [m].

    method="hex": a hexagonal lattice of spacing 2 r_max (1 + gap), each centre moved by up to
    ``jitter`` x gap x r_max so no two discs touch; method="random": random sequential addition
    (rejecting overlaps) up to ``n_max`` discs or 2000 consecutive rejections.  With
    ``radius_max`` > ``radius`` radii are uniform in [radius, radius_max] (polydisperse).
    Every disc lies fully inside the box.  Returns (x (N, 2), r (N,)).
    """
    for name, v in (("radius", radius), ("xmin", xmin), ("ymin", ymin), ("xmax", xmax), ("ymax", ymax)):
        if not math.isfinite(v):
            raise ValueError(f"fill_region: {name}={v!r} is not finite")
    if radius <= 0:
        raise ValueError(f"fill_region: radius={radius!r} must be > 0 (m)")
    rmax = radius if radius_max is None else float(radius_max)
    if rmax < radius:
        raise ValueError(f"fill_region: radius_max={radius_max!r} must be >= radius={radius!r}")
    if xmax - xmin < 2 * rmax or ymax - ymin < 2 * rmax:
        raise ValueError("fill_region: the box is smaller than one disc")
    if not (0.0 <= jitter <= 1.0):
        raise ValueError(f"fill_region: jitter={jitter!r} must be in [0, 1]")
    if gap < 0:
        raise ValueError(f"fill_region: gap={gap!r} must be >= 0")
    rng = np.random.default_rng(seed)
    if method == "hex":
        a = 2.0 * rmax * (1.0 + gap)                  # lattice spacing, m
        x = hex_lattice(xmin, ymin, xmax, ymax, a, rmax)
        if jitter > 0 and gap > 0:
            amp = 0.5 * jitter * gap * rmax               # keeps neighbours apart: |dx_i|+|dx_j| < gap a/2
            x = x + rng.uniform(-amp, amp, x.shape)
        if n_max is not None:
            x = x[:int(n_max)]
        r = np.full(x.shape[0], float(radius)) if rmax == radius else rng.uniform(radius, rmax, x.shape[0])
        x[:, 0] = np.clip(x[:, 0], xmin + r, xmax - r)
        x[:, 1] = np.clip(x[:, 1], ymin + r, ymax - r)
        return x, r
    if method == "random":
        from scipy.spatial import cKDTree

        cap = int(n_max) if n_max is not None else int((xmax - xmin) * (ymax - ymin) / (math.pi * radius ** 2))
        xs, rs = [], []
        rejects = 0
        tree, built = None, 0
        while len(xs) < cap and rejects < 2000:
            r = radius if rmax == radius else rng.uniform(radius, rmax)
            p = rng.uniform([xmin + r, ymin + r], [xmax - r, ymax - r])
            ok = True
            if tree is not None:
                for j in tree.query_ball_point(p, r + rmax):
                    if np.hypot(*(xs[j] - p)) < r + rs[j]:
                        ok = False
                        break
            if ok:
                for j in range(built, len(xs)):
                    if np.hypot(*(xs[j] - p)) < r + rs[j]:
                        ok = False
                        break
            if ok:
                xs.append(p)
                rs.append(r)
                rejects = 0
                if len(xs) - built > 256:
                    tree, built = cKDTree(np.array(xs)), len(xs)
            else:
                rejects += 1
        return np.array(xs).reshape(-1, 2), np.array(rs)
    raise ValueError(f"fill_region: method={method!r}; allowed: 'hex', 'random'")


def settle(sim, ke_per_disc_J=1e-6, *, max_time_s=10.0, check_every_s=0.01, quench=False):
    """Step ``sim`` until its kinetic energy per disc is below ``ke_per_disc_J`` [J] (checked every
    ``check_every_s`` of simulated time) or ``max_time_s`` passes.  With ``quench=True`` every disc
    is stopped at each check during the first half of ``max_time_s`` (kinetic-energy quenching:
    elastic waves in a tall bed die in a few checks instead of many traversals).  Returns the
    simulated time spent [s]; raises RuntimeError if the threshold was not reached."""
    if ke_per_disc_J <= 0:
        raise ValueError(f"settle: ke_per_disc_J={ke_per_disc_J!r} must be > 0 (J)")
    t = 0.0
    n = max(1, int(round(check_every_s / sim.dt)))
    while True:
        sim.step(n)
        t += n * sim.dt
        ke = sim.kinetic_energy() / max(sim.n_discs, 1)
        if ke < ke_per_disc_J:
            return t
        if quench and t < 0.5 * max_time_s:
            sim.zero_velocities()
        if t >= max_time_s:
            raise RuntimeError(f"settle: kinetic energy per disc {ke:.3g} J still above {ke_per_disc_J:.3g} J "
                               f"after max_time_s={max_time_s} s")
