"""The formation: a settled bed of discs, generated once, cached on disk by a hash of its
parameters, and reused by every run with the same parameters.

The bed is placed in the mechanism's world frame under the bucket's path: its surface a stated
gap below the bucket's lowest point at the start, its length reaching ``bed.behind_teeth_m``
behind the initial tooth tip (under the bucket) and the rest of ``bed.length_m`` ahead of it,
toward the machine.  It is held by a floor and two end walls (static segments).

Generation (``BED_FORMAT`` 4; ``TILED_FORMAT`` 2):

- Beds of fewer than ``TILE_MIN_DISCS`` discs: discs on a hexagonal lattice with spacing 2 r_max,
  jittered by ``bed.jitter`` r, radii uniform in r (1 +- spread), settled under gravity until the
  rms disc speed falls below ``bed.settle_rms_speed_m_s`` (after at least ``bed.settle_min_s``).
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

import gc
import hashlib
import json
import logging
import os
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

log = logging.getLogger("coupling.bed")

BED_FORMAT = 4          # bump when the generator changes, so old caches are not reused
TILED_FORMAT = 2        # the same for the refined (tiled) generator (in the key of tiled beds only)
G = 9.81                # gravity (m/s^2), as in make_simulation
TILE_MIN_DISCS: int | None = 150_000   # beds of at least this many discs are refined; None: never
CHECK_STEPS = 250          # steps between settle checks of a refined bed
OVERLAP_CHUNK = 1 << 18    # disc pairs per chunk in max_overlap_ratio
# Settled depth / filled depth of this generator's lattice (radius spread 0-0.2), measured on
# generated beds (0.84 at r = 0.08 m and 7 rows, 0.88 at r = 0.03 m and 60 rows); used only to aim the
# settled surface at the requested height, the real surface is measured and reported.
SETTLED_OVER_FILLED = 0.87
APRON_M = 2.5           # floor length beyond each end wall (m)


@dataclass(frozen=True)
class BedSpec:
    """Everything that determines a settled bed (and so its cache key). SI units."""
    x_min_m: float
    x_max_m: float
    floor_y_m: float
    fill_height_m: float
    wall_height_m: float
    radius_m: float
    radius_spread: float
    density_kg_m3: float
    jitter: float
    seed: int
    thickness_m: float
    k_n_N_m: float
    restitution: float
    friction: float
    k_t_ratio: float
    rolling_friction: float
    dt_s: float | None
    dt_fraction: float
    domain_m: tuple[tuple[float, float], tuple[float, float]]
    settle_rms_speed_m_s: float
    settle_min_s: float
    settle_max_s: float
    arch: str
    precision: str

    def key(self) -> str:
        """sha256 of the canonical JSON of every field (and the generator version)."""
        d = asdict(self)
        d["format"] = BED_FORMAT
        if tiled(self):                  # lattice beds keep the keys they had
            d["tiled_format"] = TILED_FORMAT
        text = json.dumps(d, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:20]


@dataclass(frozen=True)
class Bed:
    """A settled bed on disk."""
    folder: Path
    spec: BedSpec
    n_discs: int
    surface_y_m: float
    bulk_density_kg_m3: float
    settle_time_s: float
    generated: bool          # True if generated by this call, False if loaded from the cache
    generation_wall_s: float

    @property
    def sim_path(self) -> Path:
        return self.folder / "bed.sim"

    @property
    def npz_path(self) -> Path:
        return self.folder / "bed.npz"

    def arrays(self) -> dict[str, np.ndarray]:
        with np.load(self.npz_path) as z:
            return {k: z[k] for k in z.files}


def place_bed(cfg, lowest_y_m: float, tip_x_m: float, forward_x: float,
              thickness_m: float) -> BedSpec:
    """BedSpec for a coupled run from the config and the bucket's initial world placement.

    lowest_y_m: lowest point of the bucket (shell and teeth) at t = 0; tip_x_m: tooth tip x;
    forward_x: sign of the world-x component of the digging direction (toward the lip);
    thickness_m: the DEM disc thickness, the bucket's inside width.
    """
    b, d = cfg.bed, cfg.dem
    # wanted settled (median) surface; single discs stand up to ~r_max above the median
    surface = lowest_y_m - b.surface_gap_m - b.disc_radius_m * (1.0 + b.radius_spread)
    fill = b.depth_m / SETTLED_OVER_FILLED           # filled depth that settles to depth_m
    floor = surface - b.depth_m
    if forward_x <= 0:           # digging toward -x (toward the machine): bed extends to -x
        x_max = tip_x_m + b.behind_teeth_m
        x_min = x_max - b.length_m
    else:
        x_min = tip_x_m - b.behind_teeth_m
        x_max = x_min + b.length_m
    # DEM domain: the bed box and its floor aprons, with room above for the bucket and its load
    domain = ((float(x_min - APRON_M - 0.5), float(floor - 1.0)),
              (float(x_max + APRON_M + 0.5), float(surface + b.headroom_m)))
    return BedSpec(x_min_m=float(x_min), x_max_m=float(x_max), floor_y_m=float(floor),
                   fill_height_m=float(fill), wall_height_m=float(fill + 0.5),
                   radius_m=b.disc_radius_m, radius_spread=b.radius_spread,
                   density_kg_m3=b.solid_density_kg_m3, jitter=b.jitter, seed=cfg.run.seed,
                   thickness_m=float(thickness_m), k_n_N_m=d.k_n_N_m,
                   restitution=d.restitution, friction=d.friction, k_t_ratio=d.k_t_ratio,
                   rolling_friction=d.rolling_friction, dt_s=d.dt_s, dt_fraction=d.dt_fraction,
                   domain_m=domain,
                   settle_rms_speed_m_s=b.settle_rms_speed_m_s, settle_min_s=b.settle_min_s,
                   settle_max_s=b.settle_max_s,
                   arch=cfg.run.arch, precision=cfg.run.precision)


def lattice(spec: BedSpec) -> tuple[np.ndarray, np.ndarray]:
    """Disc centres (N, 2) and radii (N,) filling the bed box on a jittered hexagonal lattice.

    Spacing a = 2 r_max (1 + 1e-3) so no two discs overlap; jitter displaces each centre by at
    most jitter * (a/2 - r_i) in each direction, which keeps them apart.
    """
    rng = np.random.default_rng(spec.seed)
    r0, s = spec.radius_m, spec.radius_spread
    r_max = r0 * (1.0 + s)
    a = 2.0 * r_max * (1.0 + 1e-3)
    dy = a * np.sqrt(3.0) / 2.0                      # hexagonal row spacing
    width = spec.x_max_m - spec.x_min_m
    n_rows = int(np.floor((spec.fill_height_m - 2 * r_max) / dy)) + 1
    n_cols = int(np.floor((width - 2 * r_max - 0.5 * a) / a)) + 1
    if n_rows < 1 or n_cols < 1:
        raise ValueError(f"bed: {width:.3g} m x {spec.fill_height_m:.3g} m holds no disc of "
                         f"radius {r_max:.3g} m; enlarge bed.length_m / bed.depth_m")
    jj, ii = np.meshgrid(np.arange(n_rows), np.arange(n_cols), indexing="ij")
    x = spec.x_min_m + r_max + ii * a + 0.5 * a * (jj % 2)
    y = spec.floor_y_m + r_max + jj * dy
    pts = np.stack([x.ravel(), y.ravel()], axis=1)
    radii = rng.uniform(r0 * (1 - s), r0 * (1 + s), len(pts)) if s > 0 else np.full(len(pts), r0)
    room = np.maximum(0.5 * a - radii, 0.0)[:, None]
    pts = pts + spec.jitter * room * rng.uniform(-1.0, 1.0, pts.shape)
    return pts, radii


def bed_walls(spec: BedSpec) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Floor (with an apron beyond each end wall, catching what the bucket spills over them)
    and the two end walls, as (a, b) segment end points."""
    x0, x1, y0 = spec.x_min_m, spec.x_max_m, spec.floor_y_m
    y1 = y0 + spec.wall_height_m
    return [((x0 - APRON_M, y0), (x1 + APRON_M, y0)), ((x0, y0), (x0, y1)), ((x1, y0), (x1, y1))]


def make_law(td, spec: BedSpec):
    return td.LinearSpringDashpot(k_n=spec.k_n_N_m, restitution=spec.restitution,
                                  friction=spec.friction, k_t_ratio=spec.k_t_ratio,
                                  rolling_friction=spec.rolling_friction)


def make_simulation(td, spec: BedSpec):
    """An empty Simulation with the bed's contact law, thickness, time step and domain."""
    return td.Simulation(law=make_law(td, spec), gravity=(0.0, -G), thickness_m=spec.thickness_m,
                         dt=spec.dt_s, dt_fraction=spec.dt_fraction, domain=spec.domain_m)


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
    sim.add_discs(x=x, radius=r, density=np.full(len(r), spec.density_kg_m3))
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


def estimated_discs(spec: BedSpec) -> float:
    """Discs the lattice puts in the bed box (hexagonal, spacing 2 r_max): box area / (2 sqrt(3) r_max^2)."""
    r_max = spec.radius_m * (1.0 + spec.radius_spread)
    return (spec.x_max_m - spec.x_min_m) * spec.fill_height_m / (2.0 * np.sqrt(3.0) * r_max ** 2)


def tiled(spec: BedSpec) -> bool:
    """Whether the bed is refined from the bed of twice the radius rather than settled from a lattice."""
    return TILE_MIN_DISCS is not None and bool(estimated_discs(spec) >= TILE_MIN_DISCS)


def coarse_spec(spec: BedSpec) -> BedSpec:
    """The bed a refined bed is made from: the same in every field but twice the radius."""
    return replace(spec, radius_m=2.0 * spec.radius_m)


def strain_per_depth(spec: BedSpec, bulk_density_kg_m3: float) -> float:
    """Vertical elastic strain per metre of depth of a settled bed, 1/m: a layer at depth z carries
    p = rho_bulk g z (Pa, hydrostatic); on a hexagonal packing each disc rests on two contacts at
    30 deg from the vertical, F = p r t / cos 30 (N), each overlapping delta = F / k_n, which
    shortens the row spacing sqrt(3) r by delta cos 30: strain = p t / (sqrt(3) k_n)."""
    return bulk_density_kg_m3 * G * spec.thickness_m / (np.sqrt(3.0) * spec.k_n_N_m)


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
    weight = m_total * G                                  # N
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


def _settle_refined(td, spec: BedSpec, cache_dir: Path):
    """Large beds: the coarse bed (from the cache, or generated and cached first), refined 2 x 2,
    then settled as a whole until the seams have relaxed (module docstring)."""
    coarse = get_bed(td, coarse_spec(spec), cache_dir)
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


def generate(td, spec: BedSpec, folder: Path) -> dict:
    """Fill (or refine), settle, and write the bed to ``folder``, a new folder inside the cache;
    returns the metadata."""
    if tiled(spec):
        sim, t, v_rms = _settle_refined(td, spec, folder.parent)
    else:
        sim, t, v_rms = _settle_from_lattice(td, spec)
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
    return dict(n_discs=int(n), surface_y_m=surf, bulk_density_kg_m3=bulk, settle_time_s=t,
                ke_per_disc_J=float(ke), rms_speed_m_s=v_rms, dt_s=float(sim.dt),
                walls_over_weight=walls_N / float(m.sum() * G), tiled=tiled(spec))


def get_bed(td, spec: BedSpec, cache_dir: str | Path) -> Bed:
    """The settled bed for ``spec``: from the cache if there, else generated and cached.

    The cache entry is written in a temporary folder and renamed into place, so a generation
    that dies leaves nothing a later run would mistake for a bed.
    """
    cache = Path(cache_dir)
    folder = cache / spec.key()
    meta_path = folder / "meta.json"
    t0 = time.perf_counter()
    if meta_path.is_file():
        meta = json.loads(meta_path.read_text())
        log.info("bed: reusing %s (%d discs)", folder, meta["n_discs"])
        generated = False
    else:
        cache.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{spec.key()}-", dir=cache))
        try:
            log.info("bed: generating %s", folder)
            meta = generate(td, spec, tmp)
            # the generating Simulation and its wall handles form reference cycles: collect them
            # now, or its engine arrays stay alive while the run loads the bed (2x the peak memory)
            gc.collect()
            meta["spec"] = asdict(spec)
            meta["key"] = spec.key()
            (tmp / "meta.json").write_text(json.dumps(meta, indent=1))
            try:
                os.replace(tmp, folder)
            except OSError:           # another process cached the same bed meanwhile
                shutil.rmtree(tmp, ignore_errors=True)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        generated = True
    return Bed(folder=folder, spec=spec, n_discs=int(meta["n_discs"]),
               surface_y_m=float(meta["surface_y_m"]), bulk_density_kg_m3=float(meta["bulk_density_kg_m3"]),
               settle_time_s=float(meta["settle_time_s"]), generated=generated,
               generation_wall_s=time.perf_counter() - t0)


def max_overlap_ratio(x: np.ndarray, r: np.ndarray, segments_world: np.ndarray) -> float:
    """Largest contact overlap as a fraction of radius: disc-disc (r_i + r_j - d) / min(r_i, r_j)
    and disc-segment (r - d) / r, over all discs and the given (S, 2, 2) segments. 0 if none touch."""
    from scipy.spatial import cKDTree

    worst = 0.0
    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    # in chunks: the temporaries of a whole-array evaluation would cost ~100 B per disc at 1M discs
    for k in range(0, len(pairs), OVERLAP_CHUNK):
        i, j = pairs[k:k + OVERLAP_CHUNK, 0], pairs[k:k + OVERLAP_CHUNK, 1]
        ov = r[i] + r[j] - np.hypot(x[i, 0] - x[j, 0], x[i, 1] - x[j, 1])
        worst = max(worst, float(np.max(ov / np.minimum(r[i], r[j]))))
    del pairs
    for a, b in segments_world:
        lo, hi = np.minimum(a, b) - r.max(), np.maximum(a, b) + r.max()
        near = np.nonzero(np.all((x >= lo) & (x <= hi), axis=1))[0]
        if not len(near):
            continue
        e = b - a
        u = np.clip(((x[near] - a) @ e) / (e @ e), 0.0, 1.0)
        d = np.hypot(*(a + u[:, None] * e - x[near]).T)
        worst = max(worst, float(np.max((r[near] - d) / r[near])))
    return max(worst, 0.0)
