"""The bed generator: a settled bed of discs for a :class:`~coupling.core.bed_spec.BedSpec`
(cached by :mod:`coupling.core.bed`).

The bed is placed in the mechanism's world frame under the bucket's path: its surface a stated
gap below the bucket's lowest point at the start, its length reaching ``bed.behind_teeth_m``
behind the initial tooth tip (under the bucket) and the rest of ``bed.length_m`` ahead of it,
toward the machine.  It is held by a floor and two end walls (static segments).

Generation (``BED_FORMAT`` 4; ``TILED_FORMAT`` 2):

- Beds of fewer than ``TILE_MIN_DISCS`` discs, and every clump bed: discs on a hexagonal lattice
  with spacing 2 r_max, jittered by ``bed.jitter`` r, radii uniform in r (1 +- spread), settled
  under gravity until the rms disc speed falls below ``bed.settle_rms_speed_m_s`` (after at least
  ``bed.settle_min_s``).  A clump bed (``spec.clump_members``) puts one clump per site, spaced by
  its extent and turned by a random angle (:func:`add_particles`).  For a material with a
  calibrated bulk density its fill holds the mass of the bed asked for at that density
  (:func:`fill_by_mass`); one that settles more than 5 % off the depth aimed at is filled once more
  with the fill scaled by aimed / settled (:func:`clump_refill`; ``CLUMP_FILL_FORMAT`` in clump
  beds' keys).
  The lattice collapses into a random packing (settled / filled depth ~0.87), which takes a
  physical time (~0.3-0.6 s) whatever r, i.e. a number of steps ~ 1/dt ~ 1/r: the cost grows as
  N^1.5 and a ~1M-disc bed would take hours.  Then :func:`drain`: the bed's slowest elastic mode
  (the whole depth bouncing on its contacts, period ~0.16 s for the bench) is barely touched by
  the contact dashpots and left the floor load swinging by +-30 % at "settled" (format 3); a
  background drag at that mode's frequency, then switched off, brings the floor and walls to
  carry the weight within 1 %.
- Beds of at least ``TILE_MIN_DISCS`` discs (estimated) are refined from the bed of twice the
  radius (same box, law and seed; generated the same way and cached, so a scaling ladder reuses
  each rung's bed for the next): its settled packing is scaled by 1/2 about the bed's floor
  corner and laid 2 x 2, left and right halves side by side (their wall layers meet at
  mid-length), the upper pair on the lower pair's median surface, with the upper discs that
  would overlap a lower disc left out.  A random packing of discs under gravity is
  self-similar in r as long as the overlaps are small (delta / r ~ rho g h t / k_n, the same for
  every rung), so the scaled copy is a settled bed of the finer discs except near the two seams.
  The whole bed is then settled until the seams have relaxed: rms speed below
  ``bed.settle_rms_speed_m_s`` and floor and walls carrying the discs' weight to 1 %, checked
  every ``CHECK_STEPS`` steps (at most ``bed.settle_max_s``).  The discs near the seams move by
  about one radius, so this takes a few thousand steps, not the lattice's settling time: the
  cost of a rung is then ~N per step instead of N^1.5.

The settled state is written with ``sim.save`` (which carries the tangential contact history)
plus an ``.npz`` and ``meta.json`` of what the run needs (surface height, bulk density) and what
shows it settled (``rms_speed_m_s``, ``walls_over_weight``: vertical force on floor and walls /
weight).
"""
from __future__ import annotations

import logging
from dataclasses import replace
from typing import Callable

import numpy as np

from coupling.core.bed_spec import (DEPTH_TOLERANCE, BedSpec, aimed_depth_m, bed_walls, coarse_spec, lattice_shape,
                                    particle_extent_m, tiled)

log = logging.getLogger("coupling.core.bed")

# Why this module keeps its own lattice and settle loop rather than ``taichi_dem.prep``'s
# ``hex_lattice`` / ``settle``: those place the lattice points in another order of floating-point
# operations (x0 + k pitch per row, odd rows possibly one point shorter) and stop on kinetic energy
# per disc at another check interval, so the beds they give differ bit for bit from the cached
# ones every coupled result was made on (BED_FORMAT 4).  Switching is a generator change: bump
# BED_FORMAT with it and accept new results.
CHECK_STEPS = 250          # steps between settle checks of a refined bed


def lattice(spec: BedSpec) -> tuple[np.ndarray, np.ndarray]:
    """Disc centres (N, 2) and radii (N,) filling the bed box on a jittered hexagonal lattice.

    Spacing a = 2 r_max (1 + 1e-3) so no two discs overlap; jitter displaces each centre by at
    most jitter * (a/2 - r_i) in each direction, which keeps them apart.  A clump bed
    (``spec.clump_members``) puts its clumps' centroids on the sites instead, with r_max the largest
    clump's extent and r_i the sizes (each clump's extent is its size times the template's,
    :func:`add_particles`).
    """
    rng = np.random.default_rng(spec.seed)
    r0, s = spec.radius_m, spec.radius_spread
    unit = particle_extent_m(spec) / (r0 * (1.0 + s))   # a particle's extent / its size (1: a disc)
    r_max = particle_extent_m(spec)
    a = 2.0 * r_max * (1.0 + 1e-3)
    dy = a * np.sqrt(3.0) / 2.0                      # hexagonal row spacing
    width = spec.x_max_m - spec.x_min_m
    n_rows, n_cols = lattice_shape(spec)
    if n_rows < 1 or n_cols < 1:
        raise ValueError(f"bed: {width:.3g} m x {spec.fill_height_m:.3g} m holds no disc of "
                         f"radius {r_max:.3g} m; enlarge bed.length_m / bed.depth_m")
    jj, ii = np.meshgrid(np.arange(n_rows), np.arange(n_cols), indexing="ij")
    x = spec.x_min_m + r_max + ii * a + 0.5 * a * (jj % 2)
    y = spec.floor_y_m + r_max + jj * dy
    pts = np.stack([x.ravel(), y.ravel()], axis=1)
    radii = rng.uniform(r0 * (1 - s), r0 * (1 + s), len(pts)) if s > 0 else np.full(len(pts), r0)
    room = np.maximum(0.5 * a - (radii if spec.clump_members is None else unit * radii), 0.0)[:, None]
    pts = pts + spec.jitter * room * rng.uniform(-1.0, 1.0, pts.shape)
    return pts, radii


def add_particles(sim, spec: BedSpec, x: np.ndarray, size: np.ndarray) -> None:
    """The bed's particles into ``sim``: discs of radii ``size``, or for a clump bed the template
    (``spec.clump_members`` x ``radius_m``) at centroids ``x``, scaled by ``size`` / ``radius_m`` and
    turned by angles uniform in [0, 2 pi), drawn from a stream of their own off the bed's seed."""
    if spec.clump_members is None:
        sim.add_discs(x=x, radius=size, density=np.full(len(size), spec.density_kg_m3))
        return
    rng = np.random.default_rng([spec.seed, 1])
    sim.add_clumps(x=x, members=np.asarray(spec.clump_members, dtype=float) * spec.radius_m,
                   density=spec.density_kg_m3, angle=rng.uniform(0.0, 2.0 * np.pi, len(size)),
                   scale=size / spec.radius_m)


def make_law(td, spec: BedSpec, wall: bool = False):
    """The disc-disc law, or with ``wall`` the disc-wall (and disc-bucket) law: the bed's
    ``wall_friction``, no cohesion and no bonds (as :meth:`coupling.core.material.MaterialSpec.wall_law`)."""
    return td.LinearSpringDashpot(k_n=spec.k_n_N_m, restitution=spec.restitution,
                                  friction=spec.disc_wall_friction if wall else spec.friction,
                                  k_t_ratio=spec.k_t_ratio, rolling_friction=spec.rolling_friction,
                                  cohesion_N=0.0 if wall else spec.cohesion_N,
                                  cohesion_range_m=0.0 if wall else spec.cohesion_range_m,
                                  bond_strength_N=0.0 if wall else spec.bond_strength_N,
                                  bond_shear_strength_N=None if wall else spec.bond_shear_strength_N)


def make_simulation(td, spec: BedSpec):
    """An empty Simulation with the bed's contact law, thickness, time step and domain (a wall law
    of its own only where it differs from the disc law, so beds without a material are as before)."""
    kw = {}
    if spec.wall_friction is not None or spec.cohesion_N > 0.0:
        kw["wall_law"] = make_law(td, spec, wall=True)
    return td.Simulation(law=make_law(td, spec), gravity=(0.0, -spec.gravity_m_s2),
                         thickness_m=spec.thickness_m,
                         dt=spec.dt_s, dt_fraction=spec.dt_fraction, domain=spec.domain_m, **kw)


def surface_height(x: np.ndarray, r: np.ndarray, x_min: float, x_max: float) -> float:
    """Median over columns (width 4 r, 2 r in from the walls) of the highest disc top (m)."""
    r_mean = float(np.mean(r))
    edges = np.arange(x_min + 2 * r_mean, x_max - 2 * r_mean, 4 * r_mean)
    if len(edges) < 2:
        return float(np.max(x[:, 1] + r))
    idx = np.digitize(x[:, 0], edges)
    tops = [np.max(x[idx == k, 1] + r[idx == k]) for k in range(1, len(edges)) if np.any(idx == k)]
    return float(np.median(tops))


def _settle_from_lattice(td, spec: BedSpec):
    """A Simulation of the bed box filled by :func:`lattice` and settled under gravity until the
    rms disc speed is below ``settle_rms_speed_m_s`` (after at least ``settle_min_s``); returns
    (sim, settle time s, rms speed m/s)."""
    x, r = lattice(spec)
    sim = make_simulation(td, spec)
    for a, b in bed_walls(spec):
        sim.add_segment(a, b)
    add_particles(sim, spec, x, r)
    del x, r
    m_total = float(sim.masses().sum())
    chunk = 0.05
    t = 0.0
    v_rms = np.inf
    while t < spec.settle_max_s - 1e-9:
        sim.advance(chunk)
        t += chunk
        v_rms = float(np.sqrt(2.0 * sim.kinetic_energy() / m_total))   # KE = m_total v_rms^2 / 2
        log.debug("settling: t = %.2f s, rms speed %.3g m/s", t, v_rms)
        if v_rms < spec.settle_rms_speed_m_s and t >= spec.settle_min_s:
            break
    else:
        log.warning("bed: rms speed %.3g m/s after %.2f s is above bed.settle_rms_speed_m_s = %.3g; "
                    "using it anyway", v_rms, t, spec.settle_rms_speed_m_s)
    t0 = sim.time
    v_rms = drain(sim, spec, sim.walls)
    return sim, t + (sim.time - t0), v_rms


def strain_per_depth(spec: BedSpec, bulk_density_kg_m3: float) -> float:
    """Vertical elastic strain per metre of depth of a settled bed, 1/m: a layer at depth z carries
    p = rho_bulk g z (Pa, hydrostatic); on a hexagonal packing each disc rests on two contacts at
    30 deg from the vertical, F = p r t / cos 30 (N), each overlapping delta = F / k_n, which
    shortens the row spacing sqrt(3) r by delta cos 30: strain = p t / (sqrt(3) k_n)."""
    return bulk_density_kg_m3 * spec.gravity_m_s2 * spec.thickness_m / (np.sqrt(3.0) * spec.k_n_N_m)


def refine(spec: BedSpec, x: np.ndarray, r: np.ndarray, kappa_per_m: float = 0.0
           ) -> tuple[np.ndarray, np.ndarray]:
    """Centres and radii of the bed ``spec`` laid 2 x 2 from the settled bed (x, r) of
    ``coarse_spec(spec)``, scaled by 1/2 about (x_min, floor); upper discs overlapping a lower one
    are left out (see the module docstring).

    A scaled copy carries the elastic compression of the full-depth bed in half its depth, so the
    lower pair is too little compressed near its top and the upper pair too much; with
    ``kappa_per_m`` (strain per metre of depth, :func:`strain_per_depth`) heights are corrected by
    the integral of the strain difference, so the joined bed starts near equilibrium instead of
    the upper half dropping onto the lower one and ringing:
    lower y -> y - kappa y^2 / 2, upper (y from its base) y -> y + kappa (h y - y^2) / 2, h the
    coarse bed's depth."""
    from scipy.spatial import cKDTree

    o = np.array([spec.x_min_m, spec.floor_y_m])
    xs = 0.5 * (x - o)                               # scaled, from the floor corner, m
    rs = 0.5 * r
    half = 0.5 * (spec.x_max_m - spec.x_min_m)
    h = float(np.max(x[:, 1] + r) - spec.floor_y_m)  # coarse depth, m
    lower = np.concatenate([xs, xs + (half, 0.0)])
    r_lower = np.concatenate([rs, rs])
    upper = lower.copy()
    lower[:, 1] -= 0.5 * kappa_per_m * lower[:, 1] ** 2
    upper[:, 1] += 0.5 * kappa_per_m * (h * upper[:, 1] - upper[:, 1] ** 2)
    lift = surface_height(lower, r_lower, 0.0, 2.0 * half)     # median surface of the lower pair, m
    upper[:, 1] += lift
    # an upper disc is kept if it overlaps no lower disc: nearest lower centres within 2 r_max
    tree = cKDTree(lower)
    nb = tree.query_ball_point(upper, 2.0 * float(rs.max()))
    keep = np.ones(len(upper), dtype=bool)
    for k, js in enumerate(nb):
        if js:
            d = np.hypot(*(lower[js] - upper[k]).T)
            keep[k] = bool(np.all(d >= r_lower[js] + r_lower[k]))
    xf = np.concatenate([lower, upper[keep]]) + o
    rf = np.concatenate([r_lower, r_lower[keep]])
    return xf, rf


def column_mode_rad_s(spec: BedSpec) -> float:
    """Angular frequency [rad/s] of the slowest elastic mode of the bed's depth (a column fixed at
    the floor, free at the top): omega_1 = pi c / (2 h), with the wave speed of a chain of discs
    c = 2 r sqrt(k_n / m) (m = rho pi r^2 t).  The contact dashpots damp it by ~zeta omega_1 /
    omega_contact only, so a refined bed's seams set it ringing; a background drag of this rate
    (about half-critical for that mode) drains it in a few periods."""
    m = spec.density_kg_m3 * np.pi * spec.radius_m ** 2 * spec.thickness_m        # kg
    c = 2.0 * spec.radius_m * np.sqrt(spec.k_n_N_m / m)                           # m/s
    return float(np.pi * c / (2.0 * spec.fill_height_m))


def drain(sim, spec: BedSpec, walls) -> float:
    """Damp a bed at rest to equilibrium: with a background drag at :func:`column_mode_rad_s`,
    step until the rms speed is below a tenth of ``settle_rms_speed_m_s`` and the floor and walls
    carry the discs' weight to 1 % (checked every CHECK_STEPS steps, at most ``settle_max_s``),
    then drag off and 2 CHECK_STEPS more steps.  Returns the final rms speed, m/s."""
    m_total = float(sim.masses().sum())
    weight = m_total * spec.gravity_m_s2                                  # N
    steps, v_rms, balance = 0, np.inf, np.inf
    max_steps = int(spec.settle_max_s / sim.dt)
    sim.background_damping_per_s = column_mode_rad_s(spec)
    while steps < max_steps:
        sim.step(CHECK_STEPS)
        steps += CHECK_STEPS
        v_rms = float(np.sqrt(2.0 * sim.kinetic_energy() / m_total))   # KE = m_total v_rms^2 / 2
        carried = -sum(float(w.force()[1]) for w in walls)             # force of the discs, N
        balance = carried / weight - 1.0
        log.debug("bed: draining, %d steps, rms speed %.3g m/s, walls/weight - 1 = %.3g",
                  steps, v_rms, balance)
        if steps >= 2 * CHECK_STEPS and v_rms < 0.1 * spec.settle_rms_speed_m_s and abs(balance) < 0.01:
            break
    else:
        log.warning("bed: after %d steps rms speed %.3g m/s, walls/weight - 1 = %.3g; using it anyway",
                    steps, v_rms, balance)
    sim.background_damping_per_s = 0.0       # the saved bed has the physics' law alone
    sim.step(2 * CHECK_STEPS)
    v_rms = float(np.sqrt(2.0 * sim.kinetic_energy() / m_total))
    log.info("bed: drained in %d steps (walls/weight - 1 = %.3g); then undamped for %d steps: rms "
             "speed %.3g m/s", steps, balance, 2 * CHECK_STEPS, v_rms)
    return v_rms


def lattice_mass_kg(spec: BedSpec) -> float:
    """Mass [kg] of the particles :func:`lattice` puts in ``spec``'s box: discs rho pi r_i^2 t, or
    clumps rho A (s_i)^2 t with A the template's union area at ``radius_m`` and s_i = size / radius_m
    (as :func:`add_particles` scales them)."""
    _, size = lattice(spec)
    t, rho = spec.thickness_m, spec.density_kg_m3
    if spec.clump_members is None:
        return float(rho * np.pi * np.sum(size ** 2) * t)
    from taichi_dem import clump_geometry

    area = clump_geometry(np.asarray(spec.clump_members, dtype=float) * spec.radius_m)["area_m2"]
    return float(rho * area * np.sum((size / spec.radius_m) ** 2) * t)


def _fill_fits(spec: BedSpec, fill_m: float) -> bool:
    """Whether a lattice ``fill_m`` high and its walls (0.5 m above it) stay under the domain's top."""
    return spec.floor_y_m + fill_m + 0.5 <= spec.domain_m[1][1]


def fill_by_mass(spec: BedSpec, depth_m: float, bulk_density_kg_m3: float, iterations: int = 4) -> BedSpec:
    """``spec`` with the fill height that holds the mass of a bed ``depth_m`` deep at the material's
    calibrated bulk density (which the calibration's box measures on a bed settled as this one is,
    docs/CALIBRATION.md, "Bulk density"): settled depth = lattice mass / (rho_bulk W t), by mass
    conservation, the fill scaled by depth_m / that depth until the lattice's whole rows settle it
    (a few passes; each row is about 2 extents).  The ratio of settled to filled depth depends on
    how the particles pack (the common earth's low-friction clumps settled 13-15 % below the disc
    ratio's aim, and were filled twice), their mass does not.  ``aim_depth_m`` records depth_m.
    A fill that would reach past the domain's top is left as it was (with a warning)."""
    width = spec.x_max_m - spec.x_min_m
    out = spec
    for _ in range(iterations):
        settled = lattice_mass_kg(out) / (bulk_density_kg_m3 * width * out.thickness_m)
        fill = out.fill_height_m * depth_m / settled
        out = replace(out, fill_height_m=float(fill), wall_height_m=float(fill + 0.5),
                      aim_depth_m=float(depth_m))
    if not _fill_fits(spec, out.fill_height_m):
        log.warning("bed: a fill of %.3g m (by the material's bulk density) would reach past the domain "
                    "(raise bed.headroom_m); filling %.3g m as the disc ratio aims", out.fill_height_m,
                    spec.fill_height_m)
        return spec
    return out


def clump_refill(spec: BedSpec, surface_y_m: float) -> tuple[BedSpec, float] | None:
    """A clump bed that settled more than ``DEPTH_TOLERANCE`` off the depth its fill aimed at
    (:func:`~coupling.core.bed_spec.aimed_depth_m`) is filled once more, from the lattice, with the
    fill height scaled by aimed / settled: (the spec to fill, settled / aimed - 1), or None.  The
    fill's aim assumes that clumps settle from their lattice as discs do, and they need not: a
    low-friction two-disc clump packs denser (the sixteenth session's common earth bed settled
    15 % short); a material with a calibrated bulk density is filled by mass instead
    (:func:`fill_by_mass`), and this is its safety net.  Discs are never refilled (their ratio is
    measured: ``SETTLED_OVER_FILLED``); nor is a bed whose new lattice would reach past the domain's
    top or its walls."""
    if spec.clump_members is None:
        return None
    aim = aimed_depth_m(spec)
    off = (surface_y_m - spec.floor_y_m) / aim - 1.0
    if abs(off) <= DEPTH_TOLERANCE:
        return None
    fill = spec.fill_height_m / (1.0 + off)
    if not _fill_fits(spec, fill):
        log.warning("bed: the clumps settled %.0f %% off the depth aimed at; a refill %.3g m high would "
                    "reach past the domain (raise bed.headroom_m)", 100 * off, fill)
        return None
    return (replace(spec, fill_height_m=float(fill), wall_height_m=float(fill + 0.5), aim_depth_m=float(aim)),
            off)


def _settle_refined(td, spec: BedSpec, coarse_bed: Callable):
    """Large beds: the coarse bed (``coarse_bed(spec)``: from the cache, or generated and cached
    first), refined 2 x 2, then settled as a whole until the seams have relaxed (module docstring)."""
    coarse = coarse_bed(coarse_spec(spec))
    a = coarse.arrays()
    x, r = refine(spec, a["x_m"], a["radius_m"], strain_per_depth(spec, coarse.bulk_density_kg_m3))
    del a
    log.info("bed: refining %s (%d discs) into %d discs", coarse.folder.name, coarse.n_discs, len(r))
    sim = make_simulation(td, spec)
    walls = [sim.add_segment(p, q) for p, q in bed_walls(spec)]
    sim.add_discs(x=x, radius=r, density=np.full(len(r), spec.density_kg_m3))
    del x, r
    t0 = sim.time
    v_rms = drain(sim, spec, walls)
    return sim, coarse.settle_time_s + (sim.time - t0), v_rms


def generate(td, spec: BedSpec, folder, coarse_bed: Callable) -> dict:
    """Fill (or refine), settle, and write the bed to ``folder``, a new folder inside the cache;
    returns the metadata.  ``coarse_bed(spec) -> Bed``: the cached bed a refined one is made from."""
    refill_m = None
    if tiled(spec):
        sim, t, v_rms = _settle_refined(td, spec, coarse_bed)
    else:
        sim, t, v_rms = _settle_from_lattice(td, spec)
        again = clump_refill(spec, surface_height(sim.positions(), sim.radii(), spec.x_min_m, spec.x_max_m))
        if again is not None:
            log.info("bed: the clumps settled %.0f %% off the depth aimed at; filling again %.3g m high "
                     "(was %.3g m)", 100 * again[1], again[0].fill_height_m, spec.fill_height_m)
            del sim
            spec, refill_m = again[0], again[0].fill_height_m
            sim, t2, v_rms = _settle_from_lattice(td, spec)
            t += t2
    n = sim.n_discs
    ke = sim.kinetic_energy() / n
    walls_N = -sum(float(w.force()[1]) for w in sim.walls)
    pos, rad, m = sim.positions(), sim.radii(), sim.masses()
    surf = surface_height(pos, rad, spec.x_min_m, spec.x_max_m)
    area = (spec.x_max_m - spec.x_min_m) * (surf - spec.floor_y_m)
    bulk = float(m.sum() / (area * spec.thickness_m))   # 2-D bulk density: mass / (area * thickness)
    sim.save(str(folder / "bed.sim"))
    np.savez(folder / "bed.npz", x_m=pos, radius_m=rad, v_m_s=sim.velocities(),
             omega_rad_s=sim.spins(), mass_kg=m)
    return dict(n_discs=int(n), surface_y_m=surf, bulk_density_kg_m3=bulk, settle_time_s=t, refill_height_m=refill_m,
                ke_per_disc_J=float(ke), rms_speed_m_s=v_rms, dt_s=float(sim.dt),
                walls_over_weight=walls_N / float(m.sum() * spec.gravity_m_s2), tiled=tiled(spec))
