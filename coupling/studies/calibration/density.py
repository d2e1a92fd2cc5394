"""Bulk density of a settled bed.

A box of width W (rigid floor and walls) is filled with the material's discs on a loose lattice
and settled under gravity as the coupled bed is (:mod:`coupling.core.bed_generation`): the lattice
falls freely and the discs are never stopped (``taichi_dem.settle`` without quenching) until their
kinetic energy is spent.  The box used to be quench-settled (every disc stopped every 0.02 s for
the first 3 s), which arrests the collapse of the lattice in a looser packing than a free fall
or a consolidated shear box reaches (common_earth_clumps: area fraction 0.763 quenched, 0.832
free, 0.802 in the shear box at 10 kPa; dry_sand: 0.797, 0.811, 0.812; three beds each,
docs/CALIBRATION.md, "Bulk density"), so a material calibrated on it packed 9 % denser in the
coupled bed than its target.

In an interior window (4 mean radii from the walls and floor, 4 below the median surface) the solid
area fraction phi_2D is measured by sampling points
(:func:`coupling.studies.validation.dem.area_fraction`), and

    rho_bulk = phi_2D rho_s                                                       [kg/m^3]

is the 2-D bulk density: the mass of the discs per unit volume of the 1 m thick slab they are
cylinders of.  A second estimate counts the mass of the discs whose centres lie in the window,
sum m_i / (A_window t) (biased by the discs cut by the window's edge, which cancel on average).
2-D packings are denser than 3-D ones (random close packing about 0.82-0.84 in 2-D, 0.64 in 3-D),
so matching a handbook bulk density sets the disc density to rho_bulk / phi_2D, not the grain density.
"""
from __future__ import annotations

import math
import time

import numpy as np

from mechanism.model import GRAVITY_M_S2 as G

from coupling.core.material import MaterialSpec
from coupling.studies.calibration.scene import add_particles, fill_bed, lattice_height, td
from coupling.studies.validation.dem import area_fraction, surface_height


def settled_box(mat: MaterialSpec, *, width_m: float, height_m: float, seed: int = 1,
                gravity_m_s2: float = G, positions=None, radii=None, angles=None,
                law_over: dict | None = None, max_overlap_fraction: float = 0.25,
                settle: bool | None = None):
    """A box (floor y = 0, walls x = 0 and x = W, 3 H high) with the material's discs: a loose
    lattice settled under gravity to about ``height_m``, or the given positions and radii (for clumps:
    centres, bounding radii and ``angles`` [rad], as :func:`~.scene.add_particles` takes them), as they
    are or, with ``settle=True``, settled as the lattice is.  ``max_overlap_fraction``: the engine's
    overlap guard (its default 0.25 r).  Returns the Simulation and a dict of its preparation."""
    t0 = time.perf_counter()
    W, H = float(width_m), float(height_m)
    law_over = dict(law_over or {})
    wall_over = {k: v for k, v in law_over.items()
                 if k not in ("cohesion_N", "bond_strength_N", "bond_shear_strength_N")}
    sim = td().Simulation(law=mat.law(**law_over), wall_law=mat.wall_law(**wall_over),
                          gravity=(0.0, -gravity_m_s2), thickness_m=1.0, dt=None,
                          domain=((-0.5 * W, -0.5 * H), (1.5 * W, 4.0 * H)),
                          max_overlap_fraction=max_overlap_fraction)
    sim.add_segment((0.0, 0.0), (W, 0.0))
    sim.add_segment((0.0, 0.0), (0.0, 3.0 * H))
    sim.add_segment((W, 0.0), (W, 3.0 * H))
    prep = {"width_m": W, "seed": seed, "gravity_m_s2": gravity_m_s2}
    if positions is None:
        x, r = fill_bed(mat, 0.0, 0.0, W, lattice_height(mat, H), seed)
        add_particles(sim, mat, x, r, seed=seed)
    else:
        add_particles(sim, mat, np.asarray(positions, float), np.asarray(radii, float), seed=seed,
                      angle=angles)
    prep["settle_s"] = 0.0
    if settle is None:
        settle = positions is None
    if settle:
        m_g_r = mat.contact.solid_density_kg_m3 * math.pi * mat.bed.radius_m ** 3 * max(gravity_m_s2, 1.0)
        # free fall from the lattice, as the coupled bed settles (module docstring)
        prep["settle_s"] = float(td().settle(sim, ke_per_disc_J=1e-6 * m_g_r, max_time_s=10.0,
                                             check_every_s=0.02, quench=False))
    prep["n_discs"] = int(sim.n_discs)
    prep["wall_s"] = time.perf_counter() - t0
    return sim, prep


def interior_window(p, rr, r_mean: float, x0_m: float, x1_m: float, floor_m: float = 0.0,
                    margin_radii: float = 4.0) -> tuple[tuple[float, float, float, float], float]:
    """The window (x0, x1, y0, y1) [m] ``margin_radii`` mean radii inside the walls x0_m and x1_m, the
    floor and the median surface (tops in bins 2 r wide) of a settled bed of discs at p, radii rr;
    and that surface's height [m].  The density box's window, and the one a coupled bed is held to."""
    xc, top = surface_height(p, rr, x0_m, x1_m, 2.0 * r_mean)
    surf = float(np.nanmedian(top))
    g = margin_radii * r_mean
    box = (x0_m + g, x1_m - g, floor_m + g, surf - g)
    if box[3] - box[2] < 4.0 * r_mean:
        raise RuntimeError(f"bulk density: the bed ({surf - floor_m:.3g} m) is too shallow for a window "
                           f"{g:.3g} m inside it")
    return box, surf


def bulk_density_of(sim, rho_s: float, r_mean: float, width_m: float, margin_radii: float = 4.0) -> dict:
    """Area fraction and 2-D bulk density in the interior window of a settled box bed (module docstring)."""
    p, rr, m = np.asarray(sim.positions()), np.asarray(sim.radii()), np.asarray(sim.masses())
    box, surf = interior_window(p, rr, r_mean, 0.0, width_m, margin_radii=margin_radii)
    phi = area_fraction(p, rr, box, n_side=400)
    inside = (p[:, 0] > box[0]) & (p[:, 0] < box[1]) & (p[:, 1] > box[2]) & (p[:, 1] < box[3])
    a_win = (box[1] - box[0]) * (box[3] - box[2])
    return {"area_fraction": phi, "bulk_density_kg_m3": phi * rho_s,
            "bulk_density_counted_kg_m3": float(m[inside].sum() / (a_win * sim.thickness_m)),
            "window_m": [float(b) for b in box], "surface_m": surf, "n_discs": int(sim.n_discs)}


def bulk_density(mat: MaterialSpec, *, width_m: float, height_m: float, seed: int = 1) -> dict:
    """Settle a box bed and measure its bulk density (module docstring)."""
    t0 = time.perf_counter()
    sim, prep = settled_box(mat, width_m=width_m, height_m=height_m, seed=seed)
    out = bulk_density_of(sim, mat.contact.solid_density_kg_m3, mat.bed.radius_m, width_m)
    out.update(prep=prep, seed=seed, wall_s=time.perf_counter() - t0, simulated_s=float(sim.time))
    return out
