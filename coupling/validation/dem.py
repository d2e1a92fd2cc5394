"""Small scene helpers for the DEM cases, written only against the public ``taichi_dem`` API.

The 2-D convention of the engine: discs are cylinders of out-of-plane thickness ``thickness_m``,
masses m = rho pi r^2 t [kg]; with t = 1 m every force is per metre of width [N/m].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

G = 9.81  # m/s^2


def td():
    import taichi_dem as td_
    return td_


@dataclass(frozen=True)
class Material:
    """Disc material of the granular cases (a sandy overburden stand-in)."""

    density_kg_m3: float = 2650.0     # quartz grain density
    k_n_N_m: float = 5.0e5            # normal stiffness per 1 m thickness [N/m]
    restitution: float = 0.5
    friction: float = 0.5
    rolling_friction: float = 0.0
    wall_friction: float = 0.5

    def law(self, **over):
        d = dict(k_n=self.k_n_N_m, restitution=self.restitution, friction=self.friction,
                 rolling_friction=self.rolling_friction)
        d.update(over)
        return td().LinearSpringDashpot(**d)

    def as_run(self) -> dict:
        return {"density_kg_m3": self.density_kg_m3, "k_n_N_m": self.k_n_N_m,
                "restitution": self.restitution, "friction": self.friction,
                "rolling_friction": self.rolling_friction}


def hex_fill(x0: float, x1: float, y0: float, y1: float, r_mean: float, spread: float,
             seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Discs on a hexagonal lattice in [x0,x1]x[y0,y1], radii uniform in r_mean (1 +- spread),
    centres jittered within the lattice gap so that no two discs overlap at insertion."""
    rng = np.random.default_rng(seed)
    r_max = r_mean * (1.0 + spread)
    a = 2.0 * r_max * 1.02                       # lattice pitch [m]
    dy = a * np.sqrt(3.0) / 2.0
    pts = []
    row = 0
    y = y0 + r_max
    while y <= y1 - r_max:
        off = 0.5 * a if row % 2 else 0.0
        x = x0 + r_max + off
        while x <= x1 - r_max:
            pts.append((x, y))
            x += a
        y += dy
        row += 1
    pos = np.asarray(pts, dtype=float)
    rad = r_mean * (1.0 + spread * rng.uniform(-1.0, 1.0, len(pos)))
    slack = np.maximum(0.5 * a - rad, 0.0) * 0.9
    ang = rng.uniform(0.0, 2.0 * np.pi, len(pos))
    pos = pos + (rng.uniform(0.0, 1.0, len(pos)) * slack)[:, None] * np.c_[np.cos(ang), np.sin(ang)]
    return pos, rad


def kinetic_energy(sim) -> float:
    """Translational plus rotational kinetic energy [J]; I = m r^2 / 2 for a disc."""
    m = np.asarray(sim.masses())
    v = np.asarray(sim.velocities())
    w = np.asarray(sim.spins())
    r = np.asarray(sim.radii())
    return float(0.5 * np.sum(m * np.sum(v * v, axis=1)) + 0.25 * np.sum(m * r * r * w * w))


def settle(sim, ke_per_disc_J: float, max_s: float, chunk_s: float = 0.05, min_s: float = 0.0) -> dict:
    """Advance until the kinetic energy per disc falls below a threshold (or max_s passes)."""
    n = len(np.asarray(sim.radii()))
    t0 = sim.time
    ke = np.inf
    while sim.time - t0 < max_s:
        sim.advance(chunk_s)
        ke = kinetic_energy(sim) / n
        if ke < ke_per_disc_J and sim.time - t0 >= min_s:
            break
    return {"settle_time_s": float(sim.time - t0), "ke_per_disc_J": float(ke)}


def surface_height(pos: np.ndarray, rad: np.ndarray, x0: float, x1: float, bin_m: float) -> tuple:
    """Top of the pile: max(y + r) of the discs whose centre is in each bin [m] (NaN if empty)."""
    edges = np.arange(x0, x1 + bin_m, bin_m)
    xc = 0.5 * (edges[:-1] + edges[1:])
    top = np.full(xc.shape, np.nan)
    idx = np.digitize(pos[:, 0], edges) - 1
    ok = (idx >= 0) & (idx < len(xc))
    for i, h in zip(idx[ok], (pos[:, 1] + rad)[ok]):
        if not h <= top[i]:
            top[i] = h
    return xc, top


def area_fraction(pos: np.ndarray, rad: np.ndarray, box: tuple[float, float, float, float],
                  n_side: int = 300) -> float:
    """Solid area fraction inside box=(x0,x1,y0,y1): share of a regular grid of sample points covered
    by a disc (exact as n_side grows; error about 1/n_side of the boundary share)."""
    from scipy.spatial import cKDTree

    x0, x1, y0, y1 = box
    gx, gy = np.meshgrid(np.linspace(x0, x1, n_side), np.linspace(y0, y1, n_side))
    pts = np.c_[gx.ravel(), gy.ravel()]
    tree = cKDTree(pos)
    k = min(8, len(pos))
    dist, idx = tree.query(pts, k=k)
    dist, idx = dist.reshape(len(pts), k), idx.reshape(len(pts), k)
    # a point is covered when it lies inside one of its k nearest discs (k = 8 holds every disc that
    # can cover it for radius spreads well below a factor of two)
    covered = np.any(dist <= rad[idx], axis=1)
    return float(covered.mean())
