"""A soil material file (``configs/materials/NAME.yaml``) parsed once into frozen, validated objects.

Validation is pydantic 2 in the style of :mod:`coupling.core.config` (``extra="forbid"``,
``frozen=True``); every error is a ``key.path: what is wrong (got ...; allowed: ...)`` line of a
:class:`coupling.core.config.ConfigError` (exit 2 at the command line, nothing written).

Sections:

- ``contact``: the DEM contact micro-parameters (SI).  2-D convention of the engine (discs are
  cylinders of thickness t, see ``taichi_dem``): ``k_n_N_m`` and ``cohesion_N`` are for a disc 1 m
  thick, i.e. per metre of depth; a run with thickness t uses t k_n and t cohesion_N.  The
  calibration tests use t = 1 m, so their stresses are force per metre / length [Pa].
- ``bed``: mean particle radius and spread (radii uniform in r (1 +- spread)) of the calibration beds.
- ``shape``: ``kind: disc``, or ``kind: clump`` with 2-4 ``members`` rows (dx, dy, r) in units of
  the bed's ``radius_m`` (each clump is the template scaled by its size, r (1 +- spread) / radius_m,
  at a random angle, built by ``taichi_dem.Simulation.add_clumps``); members must overlap into one
  connected body.  :func:`require_engine_shape` refuses clumps on an engine without ``add_clumps``.
- ``coarse_graining``: how the contact parameters follow the mean radius r (issue 18;
  docs/RESOLUTION.md, section 4): each is stated at ``reference_radius_m`` (default: the file's
  ``bed.radius_m``) and a bed of radius r uses p(r) = p_ref (r / r_ref)^n.  The 2-D similarity rule
  is the default, n = 0 for ``k_n_N_m`` and n = 1 for ``cohesion_N``; friction, rolling friction and
  restitution are dimensionless and do not scale.  :meth:`MaterialSpec.contact_at` applies it.
- ``targets``: what the calibration should reach, each ``{value, tolerance, source}`` in the units of
  its key name; pass = |measured - value| <= tolerance.
- ``calibrated``: values measured by ``python -m coupling.calibrate`` (the search writes them into
  the calibrated copy of the file it writes; never invented); ``null`` until measured.
- ``tests``: settings of the calibration tests (normal stresses of the shear box, compression steps).
- ``search``: the calibration search (:class:`SearchSection`): the contact keys searched and their
  bounds, the targets fitted, the design's size and seed, the refit rounds and the verification beds.

:func:`load_material` takes a path or a bare name (``common_earth`` -> configs/materials/common_earth.yaml).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal, Optional

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, model_validator

from coupling.core.config import ConfigError, format_validation_error

MATERIALS_DIR = Path(__file__).resolve().parents[2] / "configs" / "materials"
# the materials library (configs/materials/NAME.yaml): the names every library check iterates
LIBRARY = ("dry_sand", "dry_sand_clumps", "moist_sand", "moist_sand_clumps", "common_earth", "common_earth_clumps",
           "gravel", "gravel_clumps", "blasted_overburden", "blasted_overburden_clumps")
TARGET_KEYS = ("repose_deg", "friction_angle_deg", "residual_friction_angle_deg", "cohesion_Pa",
               "bulk_density_kg_m3", "bulk_stiffness_Pa")


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ContactSection(_Section):
    solid_density_kg_m3: float = Field(2650.0, ge=100.0, le=20000.0, description="particle solid density")
    k_n_N_m: float = Field(1.0e6, ge=1e2, le=1e12,
                           description="normal contact stiffness of a disc 1 m thick (N/m per m of depth)")
    k_t_ratio: float = Field(2.0 / 7.0, gt=0.0, le=1.0, description="tangential / normal stiffness")
    restitution: float = Field(0.3, ge=0.01, le=1.0, description="normal coefficient of restitution")
    friction: float = Field(0.5, ge=0.0, le=2.0, description="Coulomb friction coefficient, particle-particle")
    wall_friction: float = Field(0.5, ge=0.0, le=2.0, description="Coulomb friction coefficient, particle-wall")
    rolling_friction: float = Field(0.0, ge=0.0, le=1.0, description="rolling resistance coefficient mu_r")
    cohesion_N: float = Field(0.0, ge=0.0, le=1e9,
                              description="pull-off force: constant pull while two particles overlap "
                                          "(N per m of depth)")
    cohesion_range_m: float = Field(
        0.0, ge=0.0, le=0.1,
        description="capillary-style bridges: rupture gap (m) at the reference radius, scaled with r "
                    "(a length); the pull cohesion_N exp(-4 s / range) holds across a gap s after "
                    "contact (taichi_dem.LinearSpringDashpot); 0: the pull ends when the particles part")
    bond_strength_N: float = Field(
        0.0, ge=0.0, le=1e9,
        description="contact bonds of the settled bank: tensile strength of a bond (N per m of depth, "
                    "at the reference radius, scaled with r as cohesion_N); the beds that stand for "
                    "the bank (bench bed, shear box, compression) bond every touching pair once "
                    "settled, a poured heap (spoil) never (taichi_dem.LinearSpringDashpot); 0: none")
    bond_shear_strength_N: Optional[float] = Field(
        None, gt=0.0, le=1e9,
        description="a bond's shear strength (N per m of depth, scaled as bond_strength_N); "
                    "null: bond_strength_N")

    @model_validator(mode="after")
    def _one_cohesion_kind(self):
        if self.bond_strength_N > 0.0 and self.cohesion_range_m > 0.0:
            raise ValueError("bond_strength_N and cohesion_range_m are exclusive (contact bonds or "
                             "capillary-style bridges, not both)")
        if self.bond_shear_strength_N is not None and not self.bond_strength_N > 0.0:
            raise ValueError("bond_shear_strength_N needs bond_strength_N > 0")
        return self


class CoarseGrainingSection(_Section):
    """The coarse-graining rule p(r) = p_ref (r / r_ref)^n of the radius-dependent contact parameters.

    Why these exponents (2-D, discs of thickness t; docs/RESOLUTION.md, section 4): a bed of mean radius
    r under a stress sigma [Pa] carries F ~ sigma 2 r t per contact over ~1 / r^2 contacts per unit
    area.  The overlap per radius is then delta / r = F / (k_n r) ~ 2 sigma t / k_n, the same at every r
    when k_n (N/m for the whole thickness) does not change: n_k = 0 (in 3-D it would be 1).  A bond
    that resists a pull F_c gives a tensile strength ~ F_c / (2 r t), the same at every r when
    F_c ~ r: n_c = 1.  The rolling torque cap mu_r R* F_n and stiffness k_t R*^2 (taichi_dem.contact)
    and the damping set by the restitution scale with r by construction.  Not covered: rate effects
    (the inertial number I = gamma' d sqrt(rho / p) grows with d), which quasi-static tests avoid.
    """
    reference_radius_m: Optional[float] = Field(
        None, ge=1e-4, le=1.0,
        description="mean radius at which contact.k_n_N_m and contact.cohesion_N are stated; default "
                    "bed.radius_m of this file")
    k_n_exponent: float = Field(0.0, ge=-3.0, le=3.0,
                                description="n in k_n(r) = k_n (r / r_ref)^n (2-D similarity: 0)")
    cohesion_exponent: float = Field(1.0, ge=-3.0, le=3.0,
                                     description="n in cohesion_N(r) = cohesion_N (r / r_ref)^n (2-D similarity: 1)")


class BedSection(_Section):
    radius_m: float = Field(0.01, ge=1e-4, le=1.0, description="mean particle radius of the calibration beds")
    radius_spread: float = Field(0.2, ge=0.0, le=0.5, description="radii uniform in r (1 +- spread)")


class ShapeSection(_Section):
    kind: Literal["disc", "clump"] = "disc"
    members: tuple[tuple[float, float, float], ...] = Field(
        (), max_length=4,
        description="clump template rows (dx, dy, r) in units of the particle radius, 2 to 4 members "
                    "(taichi_dem's limit); kind: clump only")
    spacing: float = Field(
        1.0, gt=0.0, le=4.0,
        description="factor on the members' centre offsets (dx, dy): the clump's shape as one number that "
                    "the calibration search can vary (1 = the template as written; above 1 a longer, more "
                    "angular clump, below 1 a rounder one; the members must still overlap); kind: clump only")

    @property
    def member_rows(self) -> tuple[tuple[float, float, float], ...]:
        """The clump's members as built: rows (dx spacing, dy spacing, r), in units of the particle radius."""
        s = self.spacing
        return tuple((float(dx) * s, float(dy) * s, float(r)) for dx, dy, r in self.members)

    @model_validator(mode="after")
    def _members(self):
        if self.kind == "disc":
            if self.members:
                raise ValueError("members: only for kind: clump (a disc has none)")
            if self.spacing != 1.0:
                raise ValueError(f"spacing: {self.spacing} is only for kind: clump (a disc has no members)")
            return self
        m = self.member_rows
        if len(m) < 2:
            raise ValueError(f"members: a clump needs at least 2 member rows (dx, dy, r); got {len(m)}")
        for k, (_, _, r) in enumerate(m):
            if not r > 0.0:
                raise ValueError(f"members.{k}: radius {r} must be > 0 (units of the particle radius)")
        # members must form one connected body through overlaps (a union-find over the pairs)
        parent = list(range(len(m)))

        def root(i):
            while parent[i] != i:
                i = parent[i]
            return i

        for i in range(len(m)):
            for j in range(i + 1, len(m)):
                if math.hypot(m[i][0] - m[j][0], m[i][1] - m[j][1]) < m[i][2] + m[j][2]:
                    parent[root(i)] = root(j)
        lone = [k for k in range(len(m)) if root(k) != root(0)]
        if lone:
            at = "" if self.spacing == 1.0 else f" at spacing {self.spacing:g}"
            raise ValueError(f"members.{lone[0]}: does not overlap the clump of member 0{at} (members "
                             f"{', '.join(map(str, lone))} are apart); members must overlap into one body")
        return self


def clump_aspect_ratio(rows) -> float:
    """Length over width of a clump of member rows (dx, dy, r): its extents along the principal axes of
    the members' centres (second moments weighted by the member areas, r^2), each the span of
    (centre . axis +- r) over the members [-]; 1 for a disc, (L + 2 r) / (2 r) for two equal discs L apart.
    Where the second moments are isotropic (an equilateral triangle) the axes are arbitrary and the
    ratio is near 1: such a shape is better described by its spacing."""
    a = np.asarray(rows, float)
    c, w = a[:, :2], a[:, 2] ** 2
    g = (w[:, None] * c).sum(0) / w.sum()
    d = c - g
    _, vecs = np.linalg.eigh((w[:, None, None] * d[:, :, None] * d[:, None, :]).sum(0))
    ext = [float(np.max(d @ v + a[:, 2]) - np.min(d @ v - a[:, 2])) for v in vecs.T]
    return max(ext) / min(ext)


class _Target(_Section):
    tolerance: float = Field(ge=0.0, description="pass when |measured - value| <= tolerance (same units); issue "
                                                 "15 asks 2 deg for angles and 3 % for the bulk density")
    range: Optional[tuple[float, float]] = Field(
        None, description="the cited range of real soils [lo, hi] (same units); the value lies in it")
    source: str = Field(min_length=3, description="citation of the target value")

    @model_validator(mode="after")
    def _in_range(self):
        if self.range is not None:
            lo, hi = self.range
            if not lo <= self.value <= hi:
                raise ValueError(f"value: {self.value} lies outside its cited range [{lo}, {hi}]")
        return self

    def passes(self, measured: Optional[float]) -> bool:
        return measured is not None and math.isfinite(measured) and abs(measured - self.value) <= self.tolerance


class AngleTarget(_Target):
    value: float = Field(gt=0.0, lt=90.0, description="angle in degrees")


class CohesionTarget(_Target):
    value: float = Field(ge=0.0, le=1e7, description="Mohr-Coulomb cohesion in Pa")


class DensityTarget(_Target):
    value: float = Field(gt=0.0, le=2e4, description="bulk density in kg/m^3")


class StiffnessTarget(_Target):
    value: float = Field(gt=0.0, le=1e12, description="constrained (oedometric) modulus in Pa")


class TargetsSection(_Section):
    """Every key is optional; a missing target is reported as not set (no pass flag)."""
    # the annotations are the target types themselves (not Optional) so that error messages can
    # name the allowed range; a missing key is None and never validated
    repose_deg: AngleTarget = None
    friction_angle_deg: AngleTarget = None
    residual_friction_angle_deg: AngleTarget = None
    cohesion_Pa: CohesionTarget = None
    bulk_density_kg_m3: DensityTarget = None
    bulk_stiffness_Pa: StiffnessTarget = None


class CalibratedSection(_Section):
    """Measured values (from calibration.json); null until measured."""
    repose_deg: Optional[float] = Field(None, ge=0.0, le=90.0)
    friction_angle_deg: Optional[float] = Field(None, ge=0.0, le=90.0)
    # the peak line through the origin (c = 0): the friction angle of a soil without cohesion
    friction_angle_origin_deg: Optional[float] = Field(None, ge=0.0, le=90.0)
    residual_friction_angle_deg: Optional[float] = Field(None, ge=0.0, le=90.0)
    cohesion_Pa: Optional[float] = None
    bulk_density_kg_m3: Optional[float] = Field(None, gt=0.0)
    bulk_stiffness_Pa: Optional[float] = None
    measured_by: Optional[str] = Field(None, description="the command and commit that measured them")


class TestsSection(_Section):
    normal_stresses_Pa: tuple[float, ...] = Field(
        (5.0e3, 1.0e4, 2.0e4), min_length=3, max_length=8,
        description="normal stresses of the direct shear box (at least three)")
    compression_stresses_Pa: tuple[float, float] = Field(
        (2.0e3, 2.0e4), description="confined compression: seating stress and largest stress (keep the "
                                    "largest below about 0.02 k_n / d so overlaps stay a few per cent)")

    @model_validator(mode="after")
    def _positive(self):
        for k, s in enumerate(self.normal_stresses_Pa):
            if not 0.0 < s <= 1e8:
                raise ValueError(f"normal_stresses_Pa.{k}: {s} must be in (0, 1e8] Pa")
        a, b = self.compression_stresses_Pa
        if not 0.0 < a < b <= 1e9:
            raise ValueError(f"compression_stresses_Pa: need 0 < seating {a} < largest {b} <= 1e9 Pa")
        return self


SEARCHABLE_CONTACT = ("friction", "wall_friction", "rolling_friction", "cohesion_N", "cohesion_range_m", "k_n_N_m",
                      "restitution", "k_t_ratio", "bond_strength_N")
# the clump's shape, searched as shape.spacing (ShapeSection.spacing; a clump material only)
SEARCHABLE_SHAPE = ("shape.spacing",)
SEARCHABLE = SEARCHABLE_CONTACT + SEARCHABLE_SHAPE
# bulk density is met in closed form (solid_density_kg_m3 = target / area fraction), never searched
FITTABLE = tuple(k for k in TARGET_KEYS if k != "bulk_density_kg_m3")


class SearchSection(_Section):
    """The calibration search (``python -m coupling.calibrate NAME --search``, issue 15 item 4;
    docs/CALIBRATION.md): a Latin-hypercube design over ``parameters``, a quadratic response surface
    per target fitted to the trials, its weighted misfit minimised, the choice verified on
    ``verify_seeds`` beds, repeated up to ``rounds`` times."""
    parameters: dict[str, tuple[float, float]] = Field(
        default_factory=dict,
        description=f"contact key -> [low, high] searched (keys: {', '.join(SEARCHABLE)})")
    fit: tuple[str, ...] = Field((), description="target keys the search fits (default: every target set "
                                                 "but the bulk density, which the solid density meets)")
    trials: int = Field(12, ge=3, le=500, description="trials of the Latin-hypercube design")
    rounds: int = Field(3, ge=1, le=20, description="most refit-and-verify rounds after the design")
    seed: int = Field(0, ge=0, description="seed of the design")
    verify_seeds: tuple[int, ...] = Field((1, 2), min_length=1, max_length=16,
                                          description="bed seeds of each verification")
    design_seeds: tuple[int, ...] = Field(
        (1,), min_length=1, max_length=8,
        description="bed seeds of every design trial: each design point is calibrated on each of them (the "
                    "same beds for every point: common random numbers), and the surfaces fit every bed, so "
                    "k seeds cut the beds' scatter in the fit by sqrt(k) at k times the cost")

    @model_validator(mode="after")
    def _check(self):
        for k, (lo, hi) in self.parameters.items():
            if k not in SEARCHABLE:
                raise ValueError(f"parameters.{k}: not a searchable contact key (allowed: {', '.join(SEARCHABLE)}; "
                                 "solid_density_kg_m3 follows from the bulk density target)")
            if not lo < hi:
                raise ValueError(f"parameters.{k}: need low < high (got [{lo}, {hi}])")
            section, key = k.split(".") if k in SEARCHABLE_SHAPE else ("contact", k)
            for v in (lo, hi):
                try:
                    if section == "shape":
                        TypeAdapter(Annotated[float, ShapeSection.model_fields[key]]).validate_python(v)
                    else:
                        ContactSection(**{k: v})
                except ValidationError as exc:
                    msg = exc.errors()[0]["msg"]
                    raise ValueError(f"parameters.{k}: bound {v} is outside {section}.{key}'s range ({msg})") from None
        for name in ("verify_seeds", "design_seeds"):
            seeds = getattr(self, name)
            if any(k < 0 for k in seeds) or len(set(seeds)) != len(seeds):
                raise ValueError(f"{name}: need distinct non-negative bed seeds (got {list(seeds)})")
        for k in self.fit:
            if k not in FITTABLE:
                raise ValueError(f"fit: {k!r} cannot be fitted (allowed: {', '.join(FITTABLE)}; "
                                 "bulk_density_kg_m3 is met by the solid density)")
        if len(set(self.fit)) != len(self.fit):
            raise ValueError(f"fit: a key is named twice ({list(self.fit)})")
        return self


class MaterialSpec(_Section):
    name: str = Field(min_length=1, max_length=60, pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    contact: ContactSection = ContactSection()
    bed: BedSection = BedSection()
    shape: ShapeSection = ShapeSection()
    coarse_graining: CoarseGrainingSection = CoarseGrainingSection()
    targets: TargetsSection = TargetsSection()
    calibrated: CalibratedSection = CalibratedSection()
    tests: TestsSection = TestsSection()
    search: SearchSection = SearchSection()

    @model_validator(mode="after")
    def _search_targets(self):
        for k in self.search.fit:
            if getattr(self.targets, k) is None:
                raise ValueError(f"search.fit: {k!r} has no target (set targets.{k})")
        return self

    @model_validator(mode="after")
    def _search_shape(self):
        # a searched shape must be a clump at both bounds: a disc has no members to space, and a
        # spacing that parts the members is no clump (the trials would fail one by one)
        for k in SEARCHABLE_SHAPE:
            if k not in self.search.parameters:
                continue
            if self.shape.kind != "clump":
                raise ValueError(f"search.parameters.{k}: only for shape.kind: clump (this material is of discs)")
            key = k.split(".")[1]
            for v in self.search.parameters[k]:
                try:
                    ShapeSection(**dict(self.shape.model_dump(), **{key: v}))
                except ValidationError as exc:
                    msg = exc.errors()[0]["msg"].removeprefix("Value error, ")
                    raise ValueError(f"search.parameters.{k}: bound {v} gives no clump (shape: {msg})") from None
        return self

    def searched_value(self, key: str) -> float:
        """The value of a searchable key (:data:`SEARCHABLE`) in this material: ``contact.KEY``, or
        ``shape.spacing`` for the key ``shape.spacing``."""
        if key in SEARCHABLE_SHAPE:
            return float(getattr(self.shape, key.split(".")[1]))
        return float(getattr(self.contact, key))

    def with_searched(self, **params: float) -> "MaterialSpec":
        """A copy with searchable keys replaced (contact keys, and ``shape.spacing`` as ``**{"shape.spacing": s}``)."""
        shape = {k.split(".")[1]: v for k, v in params.items() if k in SEARCHABLE_SHAPE}
        contact = {k: v for k, v in params.items() if k not in SEARCHABLE_SHAPE}
        m = replace_section(self, "contact", **contact) if contact else self
        return replace_section(m, "shape", **shape) if shape else m

    def search_fit_keys(self) -> tuple[str, ...]:
        """The targets the calibration search fits: ``search.fit``, or every target set but the
        bulk density (met by the solid density) and the bulk stiffness (k_n, when searched, names it)."""
        if self.search.fit:
            return self.search.fit
        return tuple(k for k in FITTABLE if k != "bulk_stiffness_Pa" and getattr(self.targets, k) is not None)

    @model_validator(mode="before")
    @classmethod
    def _pin_reference_radius(cls, raw):
        # the contact values are stated at one radius; pin it, so that a variant at another bed
        # radius (with_bed) scales them by the rule instead of moving the reference with it
        if isinstance(raw, dict):
            cg = raw.get("coarse_graining")
            cg = dict(cg) if isinstance(cg, dict) else ({} if cg is None else cg)
            if isinstance(cg, dict) and cg.get("reference_radius_m") is None:
                bed = raw.get("bed") if isinstance(raw.get("bed"), dict) else {}
                cg["reference_radius_m"] = bed.get("radius_m", BedSection.model_fields["radius_m"].default)
                raw = dict(raw, coarse_graining=cg)
        return raw

    def contact_at(self, radius_m: Optional[float] = None, thickness_m: float = 1.0) -> dict:
        """The contact law's parameters (``taichi_dem.LinearSpringDashpot`` keywords) for a bed of mean
        radius ``radius_m`` (default: this file's ``bed.radius_m``) and discs ``thickness_m`` thick,
        by the coarse-graining rule (:class:`CoarseGrainingSection`):
        k_n = t k_n_N_m (r / r_ref)^n_k [N/m], cohesion = t cohesion_N (r / r_ref)^n_c [N], and the
        bonds' strengths as the cohesion (a pull-off force: F ~ r keeps the strength F / (2 r t))."""
        c, g = self.contact, self.coarse_graining
        r = self.bed.radius_m if radius_m is None else float(radius_m)
        if not (r > 0.0 and thickness_m > 0.0):
            raise ValueError(f"contact_at: radius_m {r} and thickness_m {thickness_m} must be > 0")
        s = r / g.reference_radius_m                       # radius ratio r / r_ref [-]
        return dict(k_n=thickness_m * c.k_n_N_m * s ** g.k_n_exponent, restitution=c.restitution,
                    friction=c.friction, k_t_ratio=c.k_t_ratio, rolling_friction=c.rolling_friction,
                    cohesion_N=thickness_m * c.cohesion_N * s ** g.cohesion_exponent,
                    cohesion_range_m=c.cohesion_range_m * s,     # a length: scales as r
                    bond_strength_N=thickness_m * c.bond_strength_N * s ** g.cohesion_exponent,
                    bond_shear_strength_N=None if c.bond_shear_strength_N is None else
                    thickness_m * c.bond_shear_strength_N * s ** g.cohesion_exponent)

    def law(self, **over):
        """The particle-particle contact law (``taichi_dem.LinearSpringDashpot``, thickness 1 m) at this
        file's bed radius (:meth:`contact_at`); keyword arguments replace its fields (``friction=0.0``)."""
        import taichi_dem as td

        d = self.contact_at()
        d.update(over)
        return td.LinearSpringDashpot(**d)

    def wall_law(self, **over):
        """The particle-wall law: the particle law with ``wall_friction``, no cohesion and no bonds."""
        d = dict(friction=self.contact.wall_friction, cohesion_N=0.0, cohesion_range_m=0.0,
                 bond_strength_N=0.0, bond_shear_strength_N=None)
        d.update(over)
        return self.law(**d)


def replace_section(mat: MaterialSpec, section: str, **changes) -> MaterialSpec:
    """A copy of ``mat`` with keys of one section replaced, validated like the file (a variant is a
    replace): ``replace_section(mat, "contact", friction=0.0)``."""
    raw = mat.model_dump(mode="python", exclude_none=True)
    raw[section] = dict(raw.get(section, {}), **changes)
    return _validate(raw)


def with_contact(mat: MaterialSpec, **changes) -> MaterialSpec:
    return replace_section(mat, "contact", **changes)


def with_bed(mat: MaterialSpec, **changes) -> MaterialSpec:
    return replace_section(mat, "bed", **changes)


def stored_spec(raw: dict) -> dict:
    """A material stored by an earlier run (the ``material_spec`` of a study or a verify file), as this
    code validates and dumps it: a key added since (``shape.spacing``) appears at its default, so
    the record compares equal to the material that ran it."""
    return MaterialSpec.model_validate(raw).model_dump(mode="json")


def material_path(name_or_path: str | Path) -> Path:
    """A path as given, or a bare name resolved to ``configs/materials/NAME.yaml``."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.parent != Path("."):
        return p
    return MATERIALS_DIR / f"{p.name}.yaml"


def load_material(name_or_path: str | Path) -> MaterialSpec:
    """Read and validate a material file (path, or name in configs/materials/).  Raises ConfigError."""
    path = material_path(name_or_path)
    if not path.is_file():
        known = sorted(q.stem for q in MATERIALS_DIR.glob("*.yaml"))
        raise ConfigError([f"material file {str(path)!r} does not exist (library: {', '.join(known)})"])
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError([f"{path}: not valid YAML ({exc})"]) from exc
    if not isinstance(raw, dict):
        raise ConfigError([f"{path}: top level must be a mapping (keys: {', '.join(MaterialSpec.model_fields)})"])
    raw = dict(raw)
    raw.setdefault("name", path.stem)
    return _validate(raw)


def _validate(raw: dict) -> MaterialSpec:
    try:
        return MaterialSpec.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, MaterialSpec)) from None


def require_engine_shape(mat: MaterialSpec) -> None:
    """ConfigError unless the engine can build the material's particles (clumps need
    ``Simulation.add_clumps``, which this taichi_dem does not have yet)."""
    if mat.shape.kind == "clump":
        import taichi_dem as td

        if getattr(td.Simulation, "add_clumps", None) is None:
            raise ConfigError(["shape.kind: 'clump' needs taichi_dem.Simulation.add_clumps, which this "
                               "engine does not have yet (allowed now: disc)"])
