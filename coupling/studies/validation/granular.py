"""Case 3: granular behaviour of the disc bed: angle of repose and packing fraction.

Angle of repose: a column of discs settled against a wall and a gate; the gate is lifted (as in the
usual container-lift heap test) and the free surface of the heap is fitted with a straight line
between 15 % and 85 % of the heap's height.  Run with and without rolling resistance.

Packing fraction: solid area fraction of the settled bed's interior (away from walls and surface).
Closed-form bound: hexagonal packing of equal discs, phi = pi / (2 sqrt(3)) = 0.9069 (Lagrange/Thue).
"""
from __future__ import annotations

import math

import numpy as np

from mechanism.model import GRAVITY_M_S2 as G   # g (m/s^2, along -y): the DEM-only cases use the mechanism's default

from coupling.studies.calibration.scene import lift, rough_floor
from coupling.studies.validation import plotting
from coupling.studies.validation.dem import Material, area_fraction, settle_after, surface_height, td
from coupling.studies.validation.report import Measured
from coupling.studies.validation.runner import Context, case_group

HEX_PACKING = math.pi / (2.0 * math.sqrt(3.0))      # area fraction of the hexagonal disc packing [-]


def repose_test(material: Material, r_mean: float, width: float, height: float, seed: int = 3,
                lift_speed_m_s: float = 0.2):
    """Lift a gate holding a column of discs and measure the heap's slope angle [deg]."""
    floor_len = width + 2.5 * height / math.tan(math.radians(15.0))
    dom = ((-0.1, -0.1), (floor_len + 0.1, 12.0 * height))
    sim = td().Simulation(law=material.law(), gravity=(0.0, -G), thickness_m=1.0, dt=None, domain=dom)
    rough_floor(sim, 0.0, floor_len, r_mean)
    sim.add_segment((0.0, 0.0), (0.0, 1.5 * height))
    sim.add_segment((floor_len, 0.0), (floor_len, 0.5 * height))   # discs that roll away stop here
    gate_h = 1.5 * height
    gate = sim.add_body(vertices=np.array([[0.0, 0.0], [0.0, gate_h]]), segments=np.array([[0, 1]]),
                        tags=["gate"])
    gate.set_pose(width, 0.0, 0.0)
    pos, rad = td().fill_region(0.0, 1.1 * r_mean, width, height * 1.2, 0.8 * r_mean, radius_max=1.2 * r_mean,
                                jitter=1.0, gap=0.02, seed=seed)       # radii r_mean (1 +- 0.2)
    sim.add_discs(x=pos, radius=rad, density=np.full(len(rad), material.density_kg_m3))
    s1 = settle_after(sim, ke_per_disc_J=1e-7, max_s=2.0, check_every_s=0.05, min_s=0.3)
    # lift the gate along its own line at a constant speed until it clears the column
    lift(sim, gate, width, 1.3 * height, lift_speed_m_s, park_y=10.0 * height, chunk_s=0.01)   # then out of reach
    s2 = settle_after(sim, ke_per_disc_J=1e-8, max_s=3.0, check_every_s=0.1, min_s=0.5)
    p = np.asarray(sim.positions())
    rr = np.asarray(sim.radii())
    xc, top = surface_height(p, rr, 0.0, float(p[:, 0].max()) + r_mean, 2.0 * r_mean)
    hmax = np.nanmax(top)
    sel = np.isfinite(top) & (top > 0.15 * hmax) & (top < 0.85 * hmax)
    if sel.sum() < 4:
        raise RuntimeError(f"heap slope has only {int(sel.sum())} bins between 15% and 85% of its "
                           "height; cannot fit an angle")
    c = np.polyfit(xc[sel], top[sel], 1)
    angle = math.degrees(math.atan(-c[0]))
    return dict(angle_deg=angle, pos=p, rad=rr, xc=xc, top=top, sel=sel, fit=c, n=len(rr), dt=sim.dt,
                settle_s=s1["settle_time_s"], collapse_s=s2["settle_time_s"],
                ke_end_J=sim.kinetic_energy())


HEAPS = (("granular.repose_no_rolling", 0.0), ("granular.repose_bench", 0.05), ("granular.repose_rolling", 0.2))


def _heap_material(mu_r: float) -> Material:
    """The bench bed's material (density, restitution, friction; coupling/config.py defaults) with the
    heap's rolling resistance."""
    from coupling.studies.validation.cutting import BED_MATERIAL

    return Material(density_kg_m3=BED_MATERIAL.density_kg_m3, k_n_N_m=5.0e5,
                    restitution=BED_MATERIAL.restitution, friction=BED_MATERIAL.friction,
                    rolling_friction=mu_r)


def _heap_size(quick: bool) -> tuple[float, float, float]:
    return (0.005, 0.3, 0.12) if quick else (0.0035, 0.5, 0.2)       # r_mean, width, height [m]


def bench_heap(ctx: Context) -> dict:
    """The heap of the bench material alone (used by case 4 when case 3 is not selected)."""
    return repose_test(_heap_material(0.05), *_heap_size(ctx.quick))


@case_group("granular", [
    ("granular.repose_no_rolling", "Angle of repose of a 2-D disc heap, no rolling resistance"),
    ("granular.repose_bench", "Angle of repose of the bench material (rolling resistance mu_r = 0.05)"),
    ("granular.repose_rolling", "Angle of repose with strong rolling resistance (EPSD, mu_r = 0.2)"),
])
def repose(ctx: Context) -> dict[str, Measured]:
    r_mean, width, height = _heap_size(ctx.quick)
    out, angles = {}, {}
    fig, ax = plotting.new(len(HEAPS), 1, size=(9, 2.6 * len(HEAPS)))
    seeds = (3,) if ctx.quick else (3, 4)          # the full run averages two heaps per material
    for i, (key, mu_r) in enumerate(HEAPS):
        mat = _heap_material(mu_r)
        heaps = [repose_test(mat, r_mean, width, height, seed=sd) for sd in seeds]
        r = heaps[0]
        each = [h["angle_deg"] for h in heaps]
        angles[mu_r] = float(np.mean(each))
        a = ax[i, 0]
        a.scatter(r["pos"][:, 0], r["pos"][:, 1], s=1.5, c="tab:brown")
        xs = r["xc"][r["sel"]]
        a.plot(xs, np.polyval(r["fit"], xs), "k-", lw=1.5, label=f"fit: {r['angle_deg']:.1f} deg")
        a.set_aspect("equal")
        a.set_xlim(0, float(np.nanmax(r["xc"][np.isfinite(r["top"])])) + 0.02)
        a.set_title(f"mu = {mat.friction}, mu_r = {mu_r} (seed {seeds[0]})", fontsize=9)
        a.legend(loc="upper right", fontsize=8)
        run = dict(mat.as_run(), n_discs=r["n"], r_mean_m=r_mean, radius_spread=0.2,
                   column_width_m=width, column_height_m=height, gate_lift_m_s=0.2, dt_s=r["dt"],
                   floor="sawtooth, teeth r_mean high", fit="free surface, 15-85% of heap height",
                   heaps=len(seeds))
        note = "" if len(seeds) == 1 else ("mean of heaps with seeds " + ", ".join(map(str, seeds)) + ": "
                                          + ", ".join(f"{x:.1f}" for x in each) + " deg")
        out[key] = Measured(angles[mu_r], run, note=note)
    path = plotting.save(fig, ctx.fig_dir / "granular_repose.png")
    ctx.shared["repose_deg"] = {"no_rolling": angles[0.0], "bench": angles[0.05], "rolling": angles[0.2]}
    for m in out.values():
        m.figures.append(path)
    return out


@case_group("granular", [
    ("granular.repose_increase", "Rolling resistance raises the angle of repose (difference of the two heaps)"),
])
def repose_trend(ctx: Context) -> dict[str, Measured]:
    rep = ctx.shared.get("repose_deg")
    if rep is None:
        raise RuntimeError("repose heaps did not run (see granular.repose_*)")
    return {"granular.repose_increase": Measured(rep["rolling"] - rep["no_rolling"],
                                                 {"angle_no_rolling_deg": rep["no_rolling"],
                                                  "angle_rolling_mu_r_0.2_deg": rep["rolling"]})}


@case_group("granular", [
    ("granular.packing_fraction", "Solid area fraction of the settled cutting bed's interior"),
])
def packing(ctx: Context) -> dict[str, Measured]:
    bed = ctx.shared.get("cut_bed")
    if bed is None:
        from coupling.studies.validation.cutting import settled_bed
        bed = settled_bed(ctx)
    pos, rad, surf = bed["pos"], bed["rad"], bed["surface_m"]
    margin = 4.0 * bed["r_mean_m"]
    box = (margin, bed["length_m"] - margin, margin, surf - margin)
    phi = area_fraction(pos, rad, box, n_side=400)
    path = plotting.packing_figure(pos, rad, box, f"settled bed, area fraction {phi:.3f} in the box",
                                   ctx.fig_dir / "granular_packing.png")
    run = {k: bed[k] for k in ("n_discs", "r_mean_m", "radius_spread", "length_m", "surface_m")}
    run["window_m"] = [round(b, 4) for b in box]
    return {"granular.packing_fraction": Measured(
        phi, run, figures=[path],
        note=f"hexagonal packing of equal discs would give {HEX_PACKING:.4f}; the bed is polydisperse "
             "(radius +-20%) and frictional, so it settles looser than random close packing.")}
