"""Case 4b: the blade cut of case 4 in a calibrated library material against McKyes with the
material's measured phi and c (issue 15, Must show).

The bed is ``configs/materials/dry_sand.yaml`` (its calibrated contact law, by the coarse-graining rule
at the bed's radius, docs/RESOLUTION.md section 4; disc-wall and disc-blade contacts take its
``wall_friction`` and no cohesion).  The McKyes reference takes phi and c from the material's
``calibrated`` section, i.e. the shear box of ``python -m coupling.calibrate dry_sand --search`` on
its verification beds, never from this cut; delta = atan(wall_friction); gamma from the settled
bed's packing; the surcharge ahead of the blade as in case 4.  A negative cohesion intercept (the
shear box's scatter about c = 0) is taken as 0.  Reported: the DEM force over McKyes at three depths.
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
    phi = math.radians(cal.friction_angle_deg)
    c = max(float(cal.cohesion_Pa or 0.0), 0.0)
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
        f_c0 = float(np.mean([mckyes_horizontal(d, phi, delta, gamma, 0.0, qq) for qq in q]))
        run = {"material": MATERIAL, "depth_m": d, "depth_in_diameters": d / (2 * bed["r_mean_m"]),
               "r_mean_m": bed["r_mean_m"], "n_discs": bed["n_discs"], "phi_deg": cal.friction_angle_deg,
               "cohesion_Pa": c, "cohesion_measured_Pa": cal.cohesion_Pa, "delta_deg": math.degrees(delta),
               "gamma_N_m3": gamma, "surcharge_Pa": float(np.mean(q)), "ratio_dem_over_mckyes": f / fm,
               "mckyes_c0_N_m": f_c0, "friction": mat.friction, "rolling_friction": mat.rolling_friction,
               "measured_by": cal.measured_by}
        out[f"cutting.mckyes_material_depth{i + 1}"] = Measured(
            f, run, reference_value=fm,
            note=f"phi = {cal.friction_angle_deg:.1f} deg and c = {c:.0f} Pa from the material's calibrated "
                 f"shear box (measured c {cal.cohesion_Pa:.0f} Pa), not from this cut; DEM / McKyes = {f / fm:.2f} "
                 f"(with c = 0: {f / f_c0:.2f}); depth {d / (2 * bed['r_mean_m']):.1f} diameters.")
        ax[0, 0].plot(r["travel"], r["force"], lw=0.8, label=f"d = {d:.2f} m: DEM / McKyes {f / fm:.2f}")
        col = ax[0, 0].lines[-1].get_color()
        ax[0, 0].plot(r["travel"], [mckyes_horizontal(d, phi, delta, gamma, c, qq) for qq in r["surcharge"]],
                      ls="--", lw=1.0, color=col)
    ax[0, 0].set_xlabel("blade travel [m]")
    ax[0, 0].set_ylabel("horizontal force [N per m width]")
    ax[0, 0].set_title(f"Blade in calibrated {MATERIAL} (dashed: McKyes, measured phi and c)")
    ax[0, 0].legend(fontsize=8)
    p = plotting.save(fig, ctx.fig_dir / "cutting_material.png")
    for m in out.values():
        m.figures.append(p)
    return out
