"""Case 4b: the blade cut of case 4 in a calibrated library material against McKyes with the
material's measured phi and c (issue 15, Must show).

The bed is ``configs/materials/dry_sand.yaml`` (its calibrated contact law, by the coarse-graining rule
at the bed's radius, docs/RESOLUTION.md section 4; disc-wall and disc-blade contacts take its
``wall_friction`` and no cohesion).  The McKyes reference takes phi and c from the material's
``calibrated`` section, i.e. the shear box of ``python -m coupling.calibrate dry_sand --verify`` (or
of its search) on its verification beds, never from this cut; delta = atan(wall_friction); gamma from the settled
bed's packing; the surcharge ahead of the blade as in case 4.  Reported: the DEM force over McKyes at
three depths.

Which phi and c (:func:`strength_of`): a material whose contacts pull on nothing (``cohesion_N`` and
``bond_strength_N`` zero) has no strength at zero normal stress, so its envelope passes through the
origin.  Its shear box's free line over 5-20 kPa has an intercept all the same (dry_sand: 721 Pa,
95 % interval 455-988 Pa on 4 beds), the curvature of a granular peak envelope, whose dilatancy falls
as the stress rises (Bolton 1986, Geotechnique 36, 65), and not a cohesion the bed has at the cut's
1-2 kPa.  For such a material the reference is the same shear box's line through the origin
(``calibrated.friction_angle_origin_deg``, c = 0), as a clean sand is reported with c' = 0 (Das 2010).
A material with cohesive contacts takes the free line's phi and c; a negative intercept (its scatter
about 0) is taken as 0.  The other reading is reported beside each ratio.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coupling.studies.validation import plotting
from coupling.studies.validation.cutting import (G, blade_cut, mckyes, settled_bed, window)
from coupling.studies.validation.report import Measured
from coupling.studies.validation.runner import Context, case_group

MATERIAL = "dry_sand"


@dataclass(frozen=True)
class SpecMaterial:
    """A library material (``coupling.core.material.MaterialSpec``) in the shape of case 4's bed
    material, its contact law taken at ``radius_m`` by the material's coarse-graining rule."""
    spec: object
    radius_m: float

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def density_kg_m3(self) -> float:
        return self.spec.contact.solid_density_kg_m3

    @property
    def friction(self) -> float:
        return self.spec.contact.friction

    @property
    def rolling_friction(self) -> float:
        return self.spec.contact.rolling_friction

    @property
    def wall_friction(self) -> float:
        return self.spec.contact.wall_friction

    def law(self):
        import taichi_dem as td

        return td.LinearSpringDashpot(**self.spec.contact_at(self.radius_m))

    def wall_law(self):
        import taichi_dem as td

        d = self.spec.contact_at(self.radius_m)
        d.update(friction=self.spec.contact.wall_friction, cohesion_N=0.0)
        return td.LinearSpringDashpot(**d)


def _sizes(quick: bool) -> dict:
    # r = 5 mm (half the material's calibration radius) so that the deepest cut is 14 diameters
    return dict(r_mean_m=0.008 if quick else 0.005, length_m=1.3 if quick else 1.6,
                fill_height_m=0.22 if quick else 0.3,
                depths_m=(0.05, 0.08, 0.11) if quick else (0.06, 0.10, 0.14), speed_m_s=0.2, travel_per_depth=3.6)


def mckyes_horizontal(depth_m, phi_rad, delta_rad, gamma_N_m3, cohesion_Pa, surcharge_Pa) -> float:
    """Horizontal McKyes force per metre width, vertical blade, cohesion c, no adhesion [N/m]
    (McKyes 1985 ch. 4 through ``mech.mckyes_cutting_force``)."""
    import mechanism as mech

    return float(mech.mckyes_cutting_force(width_m=1.0, depth_m=depth_m, rake_rad=math.pi / 2,
                                           unit_weight_N_m3=gamma_N_m3, cohesion_Pa=cohesion_Pa, adhesion_Pa=0.0,
                                           surcharge_Pa=surcharge_Pa, phi_rad=phi_rad,
                                           delta_rad=delta_rad).horizontal_N)


CASES = [(f"cutting.mckyes_material_depth{i + 1}",
          f"Blade force per metre at depth {i + 1} of 3 in calibrated {MATERIAL} vs McKyes with its measured phi and c")
         for i in range(3)]


FREE_LINE = "free line"


def _free_line(cal) -> tuple[float, float]:
    """(phi [deg], c [Pa]) of the calibrated free Mohr-Coulomb line, a negative intercept as 0."""
    return float(cal.friction_angle_deg), max(float(cal.cohesion_Pa or 0.0), 0.0)


def strength_of(spec) -> tuple[float, float, str]:
    """(phi [deg], c [Pa], which) of the McKyes reference for a library material (module docstring):
    the calibrated line through the origin with c = 0 where the contact law has neither cohesion nor
    bonds and that angle was measured, the calibrated free line's phi and max(c, 0) otherwise."""
    cal, con = spec.calibrated, spec.contact
    if con.cohesion_N == 0.0 and con.bond_strength_N == 0.0 and cal.friction_angle_origin_deg is not None:
        return float(cal.friction_angle_origin_deg), 0.0, "line through the origin; no cohesive contacts"
    return (*_free_line(cal), FREE_LINE)


@case_group("cutting", CASES)
def blade_in_material(ctx: Context) -> dict[str, Measured]:
    from coupling.core.material import load_material

    spec = load_material(MATERIAL)
    cal = spec.calibrated
    if cal.friction_angle_deg is None:
        err = RuntimeError(f"configs/materials/{MATERIAL}.yaml has no calibrated friction angle: run "
                           f"`python -m coupling.calibrate {MATERIAL} --search` and adopt its calibrated file")
        return {cid: err for cid, _ in CASES}
    sz = _sizes(ctx.quick)
    mat = SpecMaterial(spec, sz["r_mean_m"])
    bed = settled_bed(ctx, radius_m=sz["r_mean_m"], length_m=sz["length_m"], fill_height_m=sz["fill_height_m"],
                      material=mat, spread=spec.bed.radius_spread)
    phi_deg, c, which = strength_of(spec)
    phi = math.radians(phi_deg)
    phi_free_deg, c_free = _free_line(cal)
    on_origin = which != FREE_LINE
    delta = math.atan(mat.wall_friction)
    gamma = bed["bulk_density_kg_m3"] * G
    out = {}
    fig, ax = plotting.new(1, 1, size=(7, 4))
    for i, d in enumerate(sz["depths_m"]):
        zone = d / math.tan(mckyes(d, phi, delta, gamma).rho_rad)      # top of the failure wedge, m
        r = blade_cut(bed, d, sz["speed_m_s"], sz["travel_per_depth"] * d, zone)
        sel = window(r["travel"], d)
        f = float(np.mean(r["force"][sel]))
        q = r["surcharge"][sel]
        fm = float(np.mean([mckyes_horizontal(d, phi, delta, gamma, c, qq) for qq in q]))
        # the other reading of the same shear box: the free line (phi, c) where the reference is the
        # origin's, and its phi with c = 0 where the reference is the free line
        f_alt = float(np.mean([mckyes_horizontal(d, math.radians(phi_free_deg), delta, gamma,
                                                 c_free if on_origin else 0.0, qq) for qq in q]))
        alt = (f"free line phi {phi_free_deg:.1f} deg, c {c_free:.0f} Pa" if on_origin
               else f"phi {phi_deg:.1f} deg, c = 0")
        run = {"material": MATERIAL, "depth_m": d, "depth_in_diameters": d / (2 * bed["r_mean_m"]),
               "r_mean_m": bed["r_mean_m"], "n_discs": bed["n_discs"], "phi_deg": phi_deg,
               "cohesion_Pa": c, "strength_line": which, "phi_free_deg": cal.friction_angle_deg,
               "cohesion_measured_Pa": cal.cohesion_Pa, "phi_origin_deg": cal.friction_angle_origin_deg,
               "delta_deg": math.degrees(delta),
               "gamma_N_m3": gamma, "surcharge_Pa": float(np.mean(q)), "ratio_dem_over_mckyes": f / fm,
               "mckyes_other_reading_N_m": f_alt, "ratio_other_reading": f / f_alt,
               "friction": mat.friction, "rolling_friction": mat.rolling_friction,
               "measured_by": cal.measured_by}
        out[f"cutting.mckyes_material_depth{i + 1}"] = Measured(
            f, run, reference_value=fm,
            note=f"phi = {phi_deg:.1f} deg and c = {c:.0f} Pa from the material's calibrated shear box "
                 f"({which}), not from this cut; DEM / McKyes = {f / fm:.2f} (the {alt}: {f / f_alt:.2f}); "
                 f"depth {d / (2 * bed['r_mean_m']):.1f} diameters.")
        ax[0, 0].plot(r["travel"], r["force"], lw=0.8, label=f"d = {d:.2f} m: DEM / McKyes {f / fm:.2f}")
        col = ax[0, 0].lines[-1].get_color()
        ax[0, 0].plot(r["travel"], [mckyes_horizontal(d, phi, delta, gamma, c, qq) for qq in r["surcharge"]],
                      ls="--", lw=1.0, color=col)
    ax[0, 0].set_xlabel("blade travel [m]")
    ax[0, 0].set_ylabel("horizontal force [N per m width]")
    ax[0, 0].set_title(f"Blade in calibrated {MATERIAL}; dashed: McKyes, phi {phi_deg:.1f} deg, c {c:.0f} Pa\n"
                       f"({which})", fontsize=9)
    ax[0, 0].legend(fontsize=8)
    p = plotting.save(fig, ctx.fig_dir / "cutting_material.png")
    for m in out.values():
        m.figures.append(p)
    return out
