"""The bed's specification: everything that determines a settled bed (:class:`BedSpec`, whose
hash is the cache key), its placement under the bucket's path (:func:`place_bed`), its walls and
the size estimates made before anything is generated.  The generator is
:mod:`coupling.core.bed_generation`, the cache :mod:`coupling.core.bed`.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, replace

import numpy as np

BED_FORMAT = 4          # bump when the generator changes, so old caches are not reused
TILED_FORMAT = 2        # the same for the refined (tiled) generator (in the key of tiled beds only)
CLUMP_FILL_FORMAT = 3   # the same for clump beds (in their keys only): 2 = filled again when off the
                        # depth; 3 = a material's clumps filled by mass (bed_generation.fill_by_mass)
TILE_MIN_DISCS: int | None = 150_000   # beds of at least this many discs are refined; None: never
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
    gravity_m_s2: float          # g (m/s^2, along -y): the mechanism model's ``gravity_m_s2``
    cohesion_N: float = 0.0      # constant pull of an overlapping disc pair, whole thickness (N)
    wall_friction: float | None = None   # disc-wall and disc-bucket friction; None: ``friction``
    material: str | None = None  # the materials-library file the contact law came from (bed.material)
    cohesion_range_m: float = 0.0  # rupture gap of the disc-disc bridges (m; 0: pull in contact only)
    bond_strength_N: float = 0.0   # contact bonds' tensile strength, whole thickness (N; 0: no bonds)
    bond_shear_strength_N: float | None = None   # their shear strength (N; None: bond_strength_N)
    # a clump material's template: rows (dx, dy, r) in units of radius_m (None: discs); each
    # particle is the template scaled by its size r (1 +- spread) / radius_m, at a random angle
    clump_members: tuple[tuple[float, float, float], ...] | None = None
    # the settled depth the fill aims at (m), where the fill was sized for it by the lattice's mass
    # (bed_generation.fill_by_mass); None: fill_height_m x settled_over_filled
    aim_depth_m: float | None = None

    @property
    def disc_wall_friction(self) -> float:
        """The friction of disc-wall and disc-bucket contacts: ``wall_friction``, else ``friction``."""
        return self.friction if self.wall_friction is None else self.wall_friction

    def contact_summary(self) -> dict:
        """The bed's contact law and particles as the DEM runs them (SI, forces for the whole
        thickness) and the material they came from (None: the config's dem keys): summary.json."""
        return dict(material=self.material, k_n_N_m=self.k_n_N_m, restitution=self.restitution,
                    friction=self.friction, wall_friction=self.disc_wall_friction, k_t_ratio=self.k_t_ratio,
                    rolling_friction=self.rolling_friction, cohesion_N=self.cohesion_N,
                    cohesion_range_m=self.cohesion_range_m, bond_strength_N=self.bond_strength_N,
                    bond_shear_strength_N=self.bond_shear_strength_N,
                    solid_density_kg_m3=self.density_kg_m3, radius_spread=self.radius_spread,
                    disc_radius_m=self.radius_m, thickness_m=self.thickness_m,
                    shape="disc" if self.clump_members is None else "clump",
                    clump_members=None if self.clump_members is None else [list(m) for m in self.clump_members])

    def key(self) -> str:
        """sha256 of the canonical JSON of every field (and the generator version); the fields
        added for bed.material are left out at their defaults, so older beds keep their keys."""
        d = asdict(self)
        for k, default in (("cohesion_N", 0.0), ("wall_friction", None), ("material", None),
                           ("cohesion_range_m", 0.0), ("bond_strength_N", 0.0), ("bond_shear_strength_N", None),
                           ("clump_members", None), ("aim_depth_m", None)):
            if d[k] == default:
                del d[k]
        d["format"] = BED_FORMAT
        if self.clump_members is not None:      # clump beds are filled again when they settle off
            d["clump_fill"] = CLUMP_FILL_FORMAT  # their depth (bed_generation.clump_refill)
        if tiled(self):                  # lattice beds keep the keys they had
            d["tiled_format"] = TILED_FORMAT
        text = json.dumps(d, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:20]



def place_bed(cfg, lowest_y_m: float, tip_x_m: float, forward_x: float,
              thickness_m: float, gravity_m_s2: float) -> BedSpec:
    """BedSpec for a coupled run from the config and the bucket's initial world placement.

    lowest_y_m: lowest point of the bucket (shell and teeth) at t = 0; tip_x_m: tooth tip x;
    forward_x: sign of the world-x component of the digging direction (toward the lip);
    thickness_m: the DEM disc thickness, the bucket's inside width; gravity_m_s2: g (m/s^2), the
    mechanism model's, so that the bed settles and the run steps under the same gravity.
    """
    b, d = cfg.bed, cfg.dem
    law = bed_contact(cfg, thickness_m)
    members = law["clump_members"]
    # wanted settled (median) surface; single particles stand up to ~their extent above the median
    extent = 1.0 if members is None else _template(members)["extent_m"]    # / size
    surface = lowest_y_m - b.surface_gap_m - b.disc_radius_m * (1.0 + law["radius_spread"]) * extent
    # filled depth that settles to depth_m: the lattice of clumps is looser than that of discs
    fill = b.depth_m / settled_over_filled(members)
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
    spec = BedSpec(x_min_m=float(x_min), x_max_m=float(x_max), floor_y_m=float(floor),
                   fill_height_m=float(fill), wall_height_m=float(fill + 0.5),
                   radius_m=b.disc_radius_m, radius_spread=law["radius_spread"],
                   density_kg_m3=law["solid_density_kg_m3"], jitter=b.jitter, seed=cfg.run.seed,
                   thickness_m=float(thickness_m), k_n_N_m=law["k_n_N_m"],
                   restitution=law["restitution"], friction=law["friction"], k_t_ratio=law["k_t_ratio"],
                   rolling_friction=law["rolling_friction"], dt_s=d.dt_s, dt_fraction=d.dt_fraction,
                   domain_m=domain,
                   settle_rms_speed_m_s=b.settle_rms_speed_m_s, settle_min_s=b.settle_min_s,
                   settle_max_s=b.settle_max_s,
                   arch=cfg.run.arch, precision=cfg.run.precision, gravity_m_s2=float(gravity_m_s2),
                   cohesion_N=law["cohesion_N"], wall_friction=law["wall_friction"],
                   material=law["material"], cohesion_range_m=law["cohesion_range_m"],
                   bond_strength_N=law["bond_strength_N"], bond_shear_strength_N=law["bond_shear_strength_N"],
                   clump_members=law["clump_members"])
    if members is not None and law["bulk_density_kg_m3"] is not None:
        from coupling.core.bed_generation import fill_by_mass

        spec = fill_by_mass(spec, b.depth_m, law["bulk_density_kg_m3"])
    return spec


DEPTH_TOLERANCE = 0.05  # settled depth within this fraction of bed.depth_m, else a warning [-]


def settled_bed_warnings(cfg, spec: BedSpec, surface_y_m: float, bulk_density_kg_m3: float) -> list[str]:
    """What a user should know about the settled bed before trusting the run's figures, each
    message naming its key: its depth against ``bed.depth_m`` (the fill only aims at it,
    :data:`SETTLED_OVER_FILLED`), and for ``bed.material`` its bulk density (the bed's mass over
    its box up to the median surface, kg/m^3) against the material's bulk-density target.  The
    calibration measures that density in a box settled as this bed is, by a free fall from its
    lattice (docs/CALIBRATION.md, "Bulk density"); a bed that packs otherwise carries other masses
    and another bank volume per tonne."""
    out = []
    depth = surface_y_m - spec.floor_y_m
    asked = cfg.bed.depth_m
    if asked > 0 and abs(depth / asked - 1.0) > DEPTH_TOLERANCE:
        out.append(f"bed.depth_m: the bed settled {depth:.3g} m deep against {asked:.3g} m asked "
                   f"({100 * (depth / asked - 1):+.0f} %); the lattice fill aims at the depth and the run "
                   "uses the settled surface")
    if cfg.bed.material is not None:
        from coupling.core.material import load_material

        mat = load_material(cfg.bed.material)
        t = mat.targets.bulk_density_kg_m3
        if t is not None and not t.passes(bulk_density_kg_m3):
            cal = mat.calibrated.bulk_density_kg_m3
            out.append(f"bed.material: the settled bed's bulk density {bulk_density_kg_m3:.0f} kg/m^3 is "
                       f"{100 * (bulk_density_kg_m3 / t.value - 1):+.1f} % from {mat.name}'s target "
                       f"{t.value:.0f} +- {t.tolerance:.0f} kg/m^3"
                       + (f" (its calibration box measured {cal:.0f})" if cal is not None else "")
                       + ": this bed packs otherwise than the calibration's, so its payload mass and bank "
                       "volumes are at this density")
    return out


def bed_contact(cfg, thickness_m: float) -> dict:
    """The coupled bed's contact law and particles, SI, for discs ``thickness_m`` thick (the
    bucket's inside width): from the materials library when ``bed.material`` names a file
    (:meth:`coupling.core.material.MaterialSpec.contact_at`, its coarse-graining rule applied at
    ``bed.disc_radius_m``), else from the config's ``dem`` and ``bed`` keys.  The summary records it."""
    b, d = cfg.bed, cfg.dem
    if b.material is None:
        return dict(material=None, k_n_N_m=d.k_n_N_m, restitution=d.restitution, friction=d.friction,
                    k_t_ratio=d.k_t_ratio, rolling_friction=d.rolling_friction, cohesion_N=0.0,
                    cohesion_range_m=0.0, bond_strength_N=0.0, bond_shear_strength_N=None,
                    wall_friction=None, solid_density_kg_m3=b.solid_density_kg_m3,
                    radius_spread=b.radius_spread, clump_members=None, bulk_density_kg_m3=None)
    from coupling.core.material import load_material

    mat = load_material(b.material)
    c = mat.contact_at(radius_m=b.disc_radius_m, thickness_m=thickness_m)
    g = mat.coarse_graining
    return dict(material=mat.name, k_n_N_m=c["k_n"], restitution=c["restitution"], friction=c["friction"],
                k_t_ratio=c["k_t_ratio"], rolling_friction=c["rolling_friction"], cohesion_N=c["cohesion_N"],
                cohesion_range_m=c["cohesion_range_m"], bond_strength_N=c["bond_strength_N"],
                bond_shear_strength_N=c["bond_shear_strength_N"],
                wall_friction=mat.contact.wall_friction, solid_density_kg_m3=mat.contact.solid_density_kg_m3,
                radius_spread=mat.bed.radius_spread, reference_radius_m=g.reference_radius_m,
                clump_members=mat.shape.member_rows
                if mat.shape.kind == "clump" else None,
                k_n_exponent=g.k_n_exponent, cohesion_exponent=g.cohesion_exponent,
                # the calibrated bulk density the fill of a clump bed is sized by (None: not measured)
                bulk_density_kg_m3=mat.calibrated.bulk_density_kg_m3)


def bed_walls(spec: BedSpec) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Floor (with an apron beyond each end wall, catching what the bucket spills over them)
    and the two end walls, as (a, b) segment end points."""
    x0, x1, y0 = spec.x_min_m, spec.x_max_m, spec.floor_y_m
    y1 = y0 + spec.wall_height_m
    return [((x0 - APRON_M, y0), (x1 + APRON_M, y0)), ((x0, y0), (x0, y1)), ((x1, y0), (x1, y1))]



def _template(members) -> dict:
    from taichi_dem import clump_geometry

    return clump_geometry(np.asarray(members, dtype=float))


def settled_over_filled(members) -> float:
    """The settled depth over the filled lattice's height that the fill aims with [-]: the discs'
    measured ratio times the lattice's area fraction of clumps over discs (a clump bed that settles
    otherwise is filled again, :func:`coupling.core.bed_generation.clump_refill`)."""
    return SETTLED_OVER_FILLED * lattice_fraction_over_discs(members)


def aimed_depth_m(spec: BedSpec) -> float:
    """The settled depth [m] that ``spec``'s fill height aims at (``bed.depth_m`` for a coupled bed):
    ``spec.aim_depth_m`` where the fill was sized for it, else the fill times :func:`settled_over_filled`."""
    if spec.aim_depth_m is not None:
        return spec.aim_depth_m
    return spec.fill_height_m * settled_over_filled(spec.clump_members)


def lattice_fraction_over_discs(members) -> float:
    """Area fraction of :func:`~coupling.core.bed_generation.lattice` filled with clumps of this
    template (None: discs) over that filled with discs, at the same sizes. A site of the hexagonal
    lattice of spacing 2 e holds 2 sqrt(3) e^2 of area; e = size x extent; so the ratio is
    (template area / pi) / extent^2 (both per size^2; the radius spread scales them alike)."""
    if members is None:
        return 1.0
    g = _template(members)
    return float(g["area_m2"] / np.pi / g["extent_m"] ** 2)


def particle_extent_m(spec: BedSpec) -> float:
    """The largest particle's radius [m] about its centre: r_max = r (1 + spread) for discs, the
    template's extent (``taichi_dem.clump_geometry``) times (1 + spread) for clumps."""
    scale = spec.radius_m * (1.0 + spec.radius_spread)
    if spec.clump_members is None:
        return scale
    return scale * _template(spec.clump_members)["extent_m"]


def estimated_discs(spec: BedSpec) -> float:
    """Discs the lattice puts in the bed box (hexagonal, spacing 2 e for the largest particle's
    extent e): box area / (2 sqrt(3) e^2) sites, times the members of a clump."""
    e = particle_extent_m(spec)
    per_site = 1 if spec.clump_members is None else len(spec.clump_members)
    return per_site * (spec.x_max_m - spec.x_min_m) * spec.fill_height_m / (2.0 * np.sqrt(3.0) * e ** 2)


def tiled(spec: BedSpec) -> bool:
    """Whether the bed is refined from the bed of twice the radius rather than settled from a lattice
    (never a clump bed: the refinement copies a disc packing)."""
    return (TILE_MIN_DISCS is not None and spec.clump_members is None
            and bool(estimated_discs(spec) >= TILE_MIN_DISCS))


def coarse_spec(spec: BedSpec) -> BedSpec:
    """The bed a refined bed is made from: the same in every field but twice the radius."""
    return replace(spec, radius_m=2.0 * spec.radius_m)



def lattice_shape(spec: BedSpec) -> tuple[int, int]:
    """(rows, columns) of the hexagonal lattice :func:`lattice` fills the bed box with."""
    r_max = particle_extent_m(spec)
    a = 2.0 * r_max * (1.0 + 1e-3)
    dy = a * np.sqrt(3.0) / 2.0
    width = spec.x_max_m - spec.x_min_m
    return (int(np.floor((spec.fill_height_m - 2 * r_max) / dy)) + 1,
            int(np.floor((width - 2 * r_max - 0.5 * a) / a)) + 1)

