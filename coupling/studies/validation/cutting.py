"""Case 4: a flat vertical blade pushed horizontally at constant speed through a settled bed.

The steady horizontal force per metre of width at several depths d is compared with
* the McKyes fundamental earthmoving equation (McKyes 1985, Soil Cutting and Tillage, ch. 4; Reece
  1964), cohesionless: F = w (gamma d^2 N_gamma + q d N_q), horizontal F sin(beta + delta), with the
  surcharge q [Pa] measured as the weight of the material heaped ahead of the blade, and
  beta = 90 deg (vertical blade), delta = atan(mu_wall) and phi measured on the same material by the
  repose test (case 3).  The pure function is ``mech.mckyes_cutting_force`` (reused, not
  rewritten);
* Rankine passive thrust on a smooth vertical wall, (0.5 gamma d^2 + q d) K_p w,
  K_p = (1 + sin phi)/(1 - sin phi) (Rankine 1857), gravity part ``mech.rankine_passive_force``;
and the exponent of F against d is fitted (gravity term of both models: F ~ d^2).

gamma is the bed's bulk unit weight [N/m^3] = packing fraction x solid density x g (2-D: the area
fraction of discs times their density is the mass per volume of a slab of the disc thickness).
"""
from __future__ import annotations

import math

import numpy as np

from mechanism.model import GRAVITY_M_S2 as G   # g (m/s^2, along -y): the DEM-only cases use the mechanism's default

from coupling.studies.validation import plotting
from coupling.studies.validation.dem import Material, area_fraction, surface_height, td
from coupling.studies.validation.report import Measured
from coupling.studies.validation.runner import Context, case_group

# Bed material: the bench's disc parameters (coupling/config.py defaults: density 2200 kg/m^3,
# restitution 0.3, friction 0.5, rolling friction 0.05, radius spread 0.1) on a smaller disc size.
BED_MATERIAL = Material(density_kg_m3=2200.0, k_n_N_m=5.0e5, restitution=0.3, friction=0.5,
                        rolling_friction=0.05, wall_friction=0.5)
SPREAD = 0.1


def _sizes(quick: bool, radius_m: float | None = None) -> dict:
    r = radius_m if radius_m is not None else (0.008 if quick else 0.005)
    return dict(r_mean_m=r, length_m=1.3 if quick else 1.6, fill_height_m=0.22 if quick else 0.3,
                depths_m=(0.05, 0.08, 0.11) if quick else (0.05, 0.09, 0.13),
                speed_m_s=0.2, travel_per_depth=3.6)


def settled_bed(ctx: Context, radius_m: float | None = None, length_m: float | None = None,
                fill_height_m: float | None = None, seed: int = 5, material=None,
                spread: float | None = None) -> dict:
    """A bed settled in a box [0, L] x [0, ..] with the bench's disc parameters (cached in ctx), or
    with ``material`` (an object with ``law()``, ``density_kg_m3``, ``friction``, ``rolling_friction``,
    ``wall_friction`` and optionally ``wall_law()`` and ``name``) and radius ``spread``."""
    sz = _sizes(ctx.quick, radius_m)
    mat = BED_MATERIAL if material is None else material
    spread = SPREAD if spread is None else spread
    r = sz["r_mean_m"]
    L = length_m if length_m is not None else sz["length_m"]
    H = fill_height_m if fill_height_m is not None else sz["fill_height_m"]
    key = ("cut_bed", r, L, H, seed) + (() if material is None else (getattr(mat, "name", id(mat)), spread))
    if key in ctx.shared:
        return ctx.shared[key]
    sim = td().Simulation(law=mat.law(), gravity=(0.0, -G), thickness_m=1.0, dt=None, **_wall(mat))
    sim.add_segment((0.0, 0.0), (L, 0.0))
    sim.add_segment((0.0, 0.0), (0.0, 2.0 * H))
    sim.add_segment((L, 0.0), (L, 2.0 * H))
    x, rad = td().fill_region(0.0, 0.0, L, 1.12 * H, r * (1 - spread), method="hex", jitter=0.5,
                              gap=0.04, radius_max=r * (1 + spread), seed=seed)
    sim.add_discs(x=x, radius=rad, density=np.full(len(rad), mat.density_kg_m3))
    t_settle = td().settle(sim, ke_per_disc_J=2e-7 * (r / 0.008) ** 3, max_time_s=4.0, check_every_s=0.05)
    pos, vel, w = np.asarray(sim.positions()), np.asarray(sim.velocities()), np.asarray(sim.spins())
    xc, top = surface_height(pos, rad, 4 * r, L - 4 * r, 3.0 * r)
    surf = float(np.nanmedian(top))
    margin = 4.0 * r
    phi_a = area_fraction(pos, rad, (margin, L - margin, margin, surf - margin), n_side=300)
    bed = dict(pos=pos, vel=vel, spin=w, rad=rad, surface_m=surf, length_m=L, r_mean_m=r,
               radius_spread=spread, n_discs=int(len(rad)), packing=phi_a,
               bulk_density_kg_m3=phi_a * mat.density_kg_m3, settle_time_s=float(t_settle),
               dt_s=sim.dt, material=mat)
    ctx.shared[key] = bed
    if radius_m is None and length_m is None and fill_height_m is None and material is None:
        ctx.shared["cut_bed"] = bed
    return bed


def _wall(mat) -> dict:
    """``wall_law`` for the Simulation when the material has its own (else walls take ``law``)."""
    return {"wall_law": mat.wall_law()} if hasattr(mat, "wall_law") else {}


def blade_cut(bed: dict, depth_m: float, speed_m_s: float, travel_m: float, zone_m: float,
              sample_every: int = 20, track_energy: bool = False, wall_k_n_N_m: float | None = None):
    """Push a vertical blade through ``bed`` at depth d.  Returns per sample the travel [m], the
    resistance -F_x on the blade [N] and the surcharge q [Pa]: the weight, per metre of length, of
    the discs heaped above the original surface over ``zone_m`` ahead of the blade (the top of the
    failure wedge), which the McKyes equation takes as its surcharge term.  ``wall_k_n_N_m``: the
    disc-wall normal stiffness of the blade (and of the box's walls) when it is not the material's
    (N/m for the whole thickness; the bed's own law otherwise)."""
    mat: Material = bed["material"]
    L, ys = bed["length_m"], bed["surface_m"]
    h_up = 0.12 + depth_m
    dom = ((-0.1, -0.1), (L + 0.1, ys + h_up + 0.4))
    wall = _wall(mat)
    if wall_k_n_N_m is not None:
        wall = {"wall_law": (mat.wall_law(k_n=wall_k_n_N_m) if hasattr(mat, "wall_law")
                             else mat.law(k_n=wall_k_n_N_m))}
    sim = td().Simulation(law=mat.law(), gravity=(0.0, -G), thickness_m=1.0, dt=None, domain=dom,
                          track_energy=track_energy, **wall)
    sim.add_segment((0.0, 0.0), (L, 0.0))
    sim.add_segment((L, 0.0), (L, ys + h_up))
    sim.add_segment((0.0, 0.0), (0.0, ys - depth_m))            # holds the bed below the cut
    blade = sim.add_body(vertices=np.array([[0.0, -depth_m], [0.0, h_up]]), segments=np.array([[0, 1]]),
                         tags=["blade"])
    blade.set_pose(0.0, ys, 0.0)
    sim.add_discs(x=bed["pos"], radius=bed["rad"], density=np.full(len(bed["rad"]), mat.density_kg_m3),
                  v=bed["vel"], omega=bed["spin"])
    sim.advance(0.05)                                            # re-seat contacts (history not carried)
    m = np.asarray(sim.masses())
    # baseline: the rough top layer of the undisturbed bed already has disc centres above the
    # median surface; its weight per metre (away from the walls) is subtracted from q
    p0 = np.asarray(sim.positions())
    lo, hi = 0.3 * L, L - 0.05
    sel0 = (p0[:, 0] > lo) & (p0[:, 0] < hi) & (p0[:, 1] > ys)
    q0 = float(np.sum(m[sel0])) * G / (hi - lo)                  # Pa
    e0 = sim.energies() if track_energy else None
    w0 = blade.work_J() if track_energy else 0.0
    dt = sim.dt
    n = int(round(travel_m / speed_m_s / dt))
    xs, fs, qs = [], [], []
    x = 0.0
    for k in range(n):
        x += speed_m_s * dt
        blade.set_pose(x, ys, 0.0, vx=speed_m_s, vy=0.0, omega=0.0)
        sim.step(1)
        if (k + 1) % sample_every == 0:
            fs.append(-float(blade.force()[0]))                 # resistance opposes +x motion, N
            xs.append(x)
            p = np.asarray(sim.positions())
            sel = (p[:, 0] > x) & (p[:, 0] < x + zone_m) & (p[:, 1] > ys)
            qs.append(max(float(np.sum(m[sel])) * G / zone_m - q0, 0.0))   # Pa (per 1 m thickness)
    energy = None
    if track_energy:
        e1 = sim.energies()
        energy = {k: e1[k] - e0[k] for k in ("kinetic_J", "gravity_potential_J", "elastic_J", "dissipated_J")}
        energy["blade_work_J"] = blade.work_J() - w0
    return dict(travel=np.asarray(xs), force=np.asarray(fs), surcharge=np.asarray(qs), dt=dt, n_steps=n,
                pos=np.asarray(sim.positions()), rad=np.asarray(sim.radii()), blade_x=x, surface=ys,
                energy=energy)


def window(travel: np.ndarray, depth_m: float) -> np.ndarray:
    """Samples in the travel window [1.5 d, 3.5 d]: after the failure wedge has formed (it reaches
    about d cot(rho) ~ 1.5-2 d ahead of the blade), before the heap pushed ahead of the blade
    reaches the far wall."""
    sel = (travel >= 1.5 * depth_m) & (travel <= 3.5 * depth_m)
    if sel.sum() < 3:
        raise RuntimeError(f"travel window [1.5 d, 3.5 d] at d={depth_m} m has {int(sel.sum())} samples")
    return sel


def steady_force(travel: np.ndarray, force: np.ndarray, depth_m: float) -> float:
    """Mean blade force over :func:`window` [N]."""
    return float(np.mean(force[window(travel, depth_m)]))


def mckyes(depth_m: float, phi_rad: float, delta_rad: float, unit_weight_N_m3: float,
           surcharge_Pa: float = 0.0):
    """McKyes result per metre width, vertical blade (beta = 90 deg), c = c_a = 0 (mech's function)."""
    import mechanism as mech

    return mech.mckyes_cutting_force(width_m=1.0, depth_m=depth_m, rake_rad=math.pi / 2,
                                     unit_weight_N_m3=unit_weight_N_m3, cohesion_Pa=0.0, adhesion_Pa=0.0,
                                     surcharge_Pa=surcharge_Pa, phi_rad=phi_rad, delta_rad=delta_rad)


def mckyes_horizontal_per_m(depth_m, phi_rad, delta_rad, unit_weight_N_m3, surcharge_Pa=0.0) -> float:
    """Horizontal McKyes force F sin(beta + delta) per metre width [N/m]."""
    return float(mckyes(depth_m, phi_rad, delta_rad, unit_weight_N_m3, surcharge_Pa).horizontal_N)


def rankine_per_m(depth_m: float, phi_rad: float, unit_weight_N_m3: float, surcharge_Pa: float = 0.0) -> float:
    """Rankine passive thrust per metre width with a uniform surcharge q [N/m]:
    sigma_p(z) = K_p (gamma z + q) integrated over the depth gives 0.5 gamma d^2 K_p + q d K_p
    (Rankine 1857; e.g. Craig, Soil Mechanics, ch. on lateral pressure); the gravity part is mech's
    ``rankine_passive_force``, K_p = (1 + sin phi) / (1 - sin phi)."""
    import mechanism as mech

    kp = (1.0 + math.sin(phi_rad)) / (1.0 - math.sin(phi_rad))
    return float(mech.rankine_passive_force(width_m=1.0, depth_m=depth_m, unit_weight_N_m3=unit_weight_N_m3,
                                            phi_rad=phi_rad)) + surcharge_Pa * depth_m * kp


def friction_angle(ctx: Context) -> tuple[float, str]:
    """phi [rad] of the bed material: the repose angle of the heap with the bed's rolling resistance."""
    rep = ctx.shared.get("repose_deg")
    if rep is not None:
        return math.radians(rep["bench"]), "repose angle of the same material (case 3, granular.repose_bench)"
    from coupling.studies.validation.granular import bench_heap  # case 3 not selected: build the same heap here

    a = bench_heap(ctx)["angle_deg"]
    return math.radians(a), "repose angle of the same material (heap of case 3, run for this case)"


CASES = [(f"cutting.mckyes_depth{i + 1}", f"Blade force per metre at depth {i + 1} of 3 vs McKyes")
         for i in range(3)] + \
        [(f"cutting.rankine_depth{i + 1}", f"Blade force per metre at depth {i + 1} of 3 vs Rankine passive")
         for i in range(3)] + \
        [("cutting.depth_exponent", "Exponent n of F ~ d^n fitted over the three depths"),
         ("cutting.energy_balance", "Blade work on the bed vs its energy rise plus dissipation (depth 2)")]


@case_group("cutting", CASES)
def blade(ctx: Context) -> dict[str, Measured]:
    sz = _sizes(ctx.quick)
    bed = settled_bed(ctx)
    phi, phi_src = friction_angle(ctx)
    mat: Material = bed["material"]
    delta = math.atan(mat.wall_friction)              # soil-tool friction angle [rad]
    gamma = bed["bulk_density_kg_m3"] * G             # unit weight [N/m^3]
    out = {}
    fig, ax = plotting.new(1, 2, size=(11, 4))
    F, D = [], []
    for i, d in enumerate(sz["depths_m"]):
        zone = d / math.tan(mckyes(d, phi, delta, gamma).rho_rad)      # top of the failure wedge, m
        r = blade_cut(bed, d, sz["speed_m_s"], sz["travel_per_depth"] * d, zone, track_energy=(i == 1))
        sel = window(r["travel"], d)
        f = float(np.mean(r["force"][sel]))
        q = float(np.mean(r["surcharge"][sel]))
        F.append(f)
        D.append(d)
        ctx.shared.setdefault("cut_results", {})[(bed["r_mean_m"], d)] = f
        if r["energy"] is not None:
            e = r["energy"]
            rise = e["kinetic_J"] + e["gravity_potential_J"] + e["elastic_J"] + e["dissipated_J"]
            out["cutting.energy_balance"] = Measured(
                e["blade_work_J"], {"depth_m": d, **{k: round(v, 4) for k, v in e.items()}},
                reference_value=rise,
                note="work done by the kinematic blade on the discs (engine's body work) against the rise "
                     "of kinetic, gravitational and elastic energy of the bed plus the energy dissipated by "
                     "contact damping and friction (Simulation(track_energy=True)).")
        run = {"depth_m": d, "blade": "vertical, rake 90 deg", "speed_m_s": sz["speed_m_s"],
               "travel_m": sz["travel_per_depth"] * d, "window": "travel 1.5 d to 3.5 d", "n_discs": bed["n_discs"],
               "r_mean_m": bed["r_mean_m"], "depth_in_diameters": d / (2 * bed["r_mean_m"]),
               "phi_deg": math.degrees(phi), "delta_deg": math.degrees(delta), "gamma_N_m3": gamma,
               "surcharge_Pa": q, "wedge_length_m": zone, "dt_s": r["dt"], "friction": mat.friction,
               "rolling_friction": mat.rolling_friction}
        # reference: the equation evaluated with the surcharge measured at each sample, then averaged
        fm = float(np.mean([mckyes_horizontal_per_m(d, phi, delta, gamma, qq) for qq in r["surcharge"][sel]]))
        fr = float(np.mean([rankine_per_m(d, phi, gamma, qq) for qq in r["surcharge"][sel]]))
        f0 = mckyes_horizontal_per_m(d, phi, delta, gamma)
        out[f"cutting.mckyes_depth{i + 1}"] = Measured(
            f, run, reference_value=fm,
            note=f"phi from the {phi_src}; delta = atan(mu_wall); gamma = packing {bed['packing']:.3f} x "
                 f"{mat.density_kg_m3:.0f} kg/m^3 x g; surcharge q = weight of the discs heaped above the "
                 f"original surface over the wedge length ahead of the blade (without it McKyes gives "
                 f"{f0:.4g} N/m).")
        out[f"cutting.rankine_depth{i + 1}"] = Measured(
            f, run, reference_value=fr,
            note="Rankine (with the same surcharge) assumes a smooth wall (delta = 0); the DEM blade has "
                 "wall friction, so McKyes (which includes delta) is the closer model and Rankine a lower "
                 "estimate.")
        ax[0, 0].plot(r["travel"], r["force"], lw=0.8, label=f"d = {d:.2f} m")
        col = ax[0, 0].lines[-1].get_color()
        ax[0, 0].plot(r["travel"], [mckyes_horizontal_per_m(d, phi, delta, gamma, qq) for qq in r["surcharge"]],
                      ls="--", lw=1.0, color=col)
        ax[0, 0].axvspan(1.5 * d, 3.5 * d, alpha=0.05, color=col)
        if i == len(sz["depths_m"]) - 1:
            ax[0, 1].scatter(r["pos"][:, 0], r["pos"][:, 1], s=1, c="tab:brown")
            ax[0, 1].plot([r["blade_x"]] * 2, [r["surface"] - d, r["surface"] + 0.12 + d], "k-", lw=2)
            ax[0, 1].axhline(r["surface"], color="k", lw=0.5, ls=":")
            ax[0, 1].set_aspect("equal")
            ax[0, 1].set_title(f"end of the cut at d = {d:.2f} m")
    ax[0, 0].set_xlabel("blade travel [m]"); ax[0, 0].set_ylabel("horizontal force [N per m width]")
    ax[0, 0].set_title("Blade force (dashed: McKyes with the measured surcharge)"); ax[0, 0].legend(fontsize=8)
    p1 = plotting.save(fig, ctx.fig_dir / "cutting_blade.png")
    c = np.polyfit(np.log(D), np.log(F), 1)
    fig, ax = plotting.new()
    dd = np.linspace(min(D) * 0.8, max(D) * 1.2, 50)
    ax[0, 0].loglog(D, F, "o", label=f"DEM, fitted exponent {c[0]:.2f}")
    ax[0, 0].loglog(dd, [mckyes_horizontal_per_m(x, phi, delta, gamma) for x in dd], "-", label="McKyes, q = 0")
    ax[0, 0].loglog(dd, [rankine_per_m(x, phi, gamma) for x in dd], ":", label="Rankine passive, q = 0")
    ax[0, 0].set_xlabel("depth d [m]"); ax[0, 0].set_ylabel("steady horizontal force [N/m]")
    ax[0, 0].legend()
    p2 = plotting.save(fig, ctx.fig_dir / "cutting_depth.png")
    for m in out.values():
        m.figures += [p1, p2]
    out["cutting.depth_exponent"] = Measured(float(c[0]), {"depths_m": list(D), "forces_N_m": [round(f, 2) for f in F]},
                                             figures=[p2])
    ctx.shared["cut_depth_forces"] = dict(zip(D, F))
    return out
