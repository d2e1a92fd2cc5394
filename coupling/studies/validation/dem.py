"""Small scene helpers for the DEM cases, written only against the public ``taichi_dem`` API.

The 2-D convention of the engine: discs are cylinders of out-of-plane thickness ``thickness_m``,
masses m = rho pi r^2 t [kg]; with t = 1 m every force is per metre of width [N/m].  The DEM-only
cases fill their boxes with ``taichi_dem.fill_region`` and settle them with ``taichi_dem.settle``
(:func:`settle_after`); their gravity is the mechanism's default, ``mechanism.model.GRAVITY_M_S2``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


def settle_after(sim, ke_per_disc_J: float, max_s: float, check_every_s: float = 0.05,
                 min_s: float = 0.0) -> dict:
    """Advance ``min_s`` [s], then settle with the engine's loop (``taichi_dem.settle``) until the
    kinetic energy per disc is below ``ke_per_disc_J`` [J]; RuntimeError if ``max_s`` [s] in all
    is not enough.  Returns the settle time [s] and the kinetic energy per disc [J] reached."""
    if min_s > 0.0:
        sim.advance(min_s)
    t = td().settle(sim, ke_per_disc_J=ke_per_disc_J, max_time_s=max(max_s - min_s, check_every_s),
                    check_every_s=check_every_s)
    return {"settle_time_s": float(min_s + t), "ke_per_disc_J": float(sim.kinetic_energy() / sim.n_discs)}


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
