"""Case 6: the coupled bench (``python -m coupling.run``): energy balance and the carried payload.

Energy (open system, integrated over the run; mechanism.energy documents the rate form):
    W_winch + W_load = Delta(KE + PE)_front end - integral(flux) dt
with W_winch = integral(P_hoist + P_drag + P_hold) dt (winches and any torque holding a prescribed
angle), W_load = integral(P_load) dt the work of the bed's wrench on the bucket (negative while
cutting: -W_load is the work the bucket does on the bed), front-end KE + PE of the ropes and the
bucket with rigging from ``mech.energy`` evaluated on the recorded state, and the rope-material flux
term.  The winch work is thus compared with the potential-energy rise of the bucket (front-end term)
plus the work done on the bed; the bed turns that work into the payload's potential energy, kinetic
energy and dissipation (contact damping and friction).  When the run records the DEM's energy
accounting (columns ``bed_dissipated_J``, ``bed_potential_J``, ``bed_kinetic_J``, optionally
``bed_elastic_J``), the work on the bed is also checked against it.

Carrying: the run's operating schedule (config section ``schedule``, coupling.core.schedule) lifts the
bucket out of the bed after the fill and stops it; once its last phase has ramped down and the
payload has settled (``CARRY_SETTLE_S``), with the bucket's lowest point at least ``CARRY_CLEARANCE_M``
above the bed's initial surface and the teeth force at most 5 % of its peak, the bucket hangs at rest
and the ropes hold bucket, rigging and payload: the vertical rope support on link 5,
-(F54y + F56y) (F_ij is the force link i exerts on link j; N), equals (m_bucket + m_payload) g
(static equilibrium of link 5 and its load, Newton's first law; m_payload = mass of the discs whose
centres lie in the bucket's payload region, coupling.core.bucket.payload).  The rope side comes from the
mechanism's Newton-Euler solve under the DEM wrench, the weight side from counting discs, so the case
checks that the payload's weight reaches the ropes through the contacts.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from coupling.core.bucket import to_world
from coupling.studies.validation import plotting
from coupling.io.files import read_csv
from coupling.studies.validation.data import REPO, need, read_json
from coupling.studies.validation.report import Measured
from coupling.studies.validation.runner import Context, case_group

CARRY_SETTLE_S = 0.3        # s after the last schedule phase's ramp before the carry window opens
CARRY_CLEARANCE_M = 1.0     # m, lowest bucket point above the bed's initial surface while carrying


def _trapz(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def _coupled_run(ctx: Context) -> tuple[Path, Path, list[str]]:
    """The run folder to validate: ``--coupled-run DIR`` if given, else run the config now."""
    given = ctx.options.get("coupled_run")
    cfg = Path(ctx.options.get("coupled_config") or
               REPO / "configs" / ("smoke_carry.yaml" if ctx.quick else "bench_carry.yaml"))
    overrides = list(ctx.options.get("coupled_set") or [])
    if given:
        return Path(given), cfg, overrides
    if not cfg.is_file():
        raise FileNotFoundError(f"coupled config {cfg} not found (issue 4 provides it)")
    # quick: scratch space; full: kept under runs/ (git-ignored) so the report's run can be inspected
    out = (ctx.work_dir if ctx.quick else REPO / "runs" / "validation") / f"coupled_{cfg.stem}"
    from coupling import run as crun

    argv = [str(cfg), "--out", str(out), "--quiet", "--overwrite"] + sum((["--set", s] for s in overrides), [])
    ctx.log("[validate]   coupling.run.main(" + " ".join(argv) + ")")
    rc = crun.main(argv)
    summary = out / "summary.json"
    if rc != 0 or not summary.is_file():
        why = ""
        if summary.is_file():
            s = read_json(summary)
            why = f": status {s.get('status')!r}, {s.get('error') or s.get('message') or ''}"
        raise RuntimeError(f"coupling.run exited {rc} for {cfg.name} (run folder {out.name})"
                           + (why or "; no summary.json written"))
    return out, cfg, overrides


def _model_for(cfg_path: Path, overrides: list[str]):
    import mechanism as mech
    from coupling.core.config import load_config, mechanism_dict

    cfg, cfg_dir = load_config(cfg_path, overrides)
    return mech.model_from_dict(mechanism_dict(cfg, cfg_dir))


@case_group("coupled", [
    ("coupled.energy_balance", "Winch work vs front-end energy rise plus work done on the bed"),
    ("coupled.bed_energy", "Work done on the bed vs its potential + kinetic energy rise + dissipation"),
    ("coupled.carry_support", "Vertical rope support vs bucket + payload weight while carrying"),
    ("coupled.bed_packing", "Packing fraction of the coupled run's settled bed (bed_initial.npz)"),
])
def bench(ctx: Context) -> dict[str, Measured]:
    import mechanism as mech

    run_dir, cfg_path, overrides = _coupled_run(ctx)
    ts = read_csv(run_dir / "timeseries.csv")
    summary = read_json(run_dir / "summary.json")
    need(ts, "t_s", "hoist_power_W", "drag_power_W", "load_power_W", "payload_kg", "F54y_N", "F56y_N",
         "r4_m", "r6_m", "r4_dot_m_s", "r6_dot_m_s", "theta4_rad", "theta5_rad", "theta6_rad",
         "omega4_rad_s", "omega5_rad_s", "omega6_rad_s", "cutting_resistance_N", "bucket_fy_N",
         "bucket_y_m", "bucket_angle_rad", "hoist_tension_N", "drag_tension_N")
    model = _model_for(cfg_path, overrides)
    t = ts["t_s"]
    shown = run_dir.relative_to(REPO) if run_dir.is_relative_to(REPO) else run_dir.name
    run = {"run": str(shown), "config": cfg_path.name, "n_discs": summary.get("n_discs"),
           "disc_radius_m": summary.get("disc_radius_m"), "simulated_time_s": summary.get("simulated_time_s"),
           "rows": int(t.size)}
    out: dict[str, Measured] = {}

    # ---- energy balance of the front end
    p_w = ts["hoist_power_W"] + ts["drag_power_W"] + ts.get("hold_power_W", np.zeros_like(t))
    W_winch = _trapz(p_w, t)                              # J
    W_load = _trapz(ts["load_power_W"], t)                # J, work of the bed on the bucket
    E, flux = [], []
    for k in range(t.size):
        q = tuple(float(ts[c][k]) for c in ("r4_m", "r6_m", "r4_dot_m_s", "r6_dot_m_s", "theta4_rad",
                                             "theta5_rad", "theta6_rad", "omega4_rad_s",
                                             "omega5_rad_s", "omega6_rad_s"))
        ke, pe, fl = mech.energy(model, q)
        E.append(ke + pe)
        flux.append(fl)
    E, flux = np.asarray(E), np.asarray(flux)
    dE = float(E[-1] - E[0])
    rhs = dE - _trapz(flux, t) - W_load                   # = winch work if energy is conserved, J
    extra = {}
    if "hoist_net_energy_J" in summary and "drag_net_energy_J" in summary:
        # the run's own per-substep integral of the winch powers (no holding torque)
        extra["winch_net_energy_per_substep_J"] = summary["hoist_net_energy_J"] + summary["drag_net_energy_J"]
    out["coupled.energy_balance"] = Measured(
        W_winch, dict(run, front_end_energy_rise_J=dE, work_on_bed_J=-W_load,
                      rope_flux_J=_trapz(flux, t), **extra),
        reference_value=rhs,
        note="rows are sampled at the output interval, so the trapezoidal integrals carry a sampling "
             "error that shrinks with the output interval.")

    # ---- the bed's own balance, if the run recorded the DEM's energy accounting
    bed_cols = ("bed_dissipated_J", "bed_potential_J", "bed_kinetic_J")
    if all(c in ts for c in bed_cols):
        cols = bed_cols + (("bed_elastic_J",) if "bed_elastic_J" in ts else ())
        d_bed = sum(float(ts[c][-1] - ts[c][0]) for c in cols)
        if "bucket_work_on_bed_J" in ts:
            # the DEM's own ledger: the bucket's work on the discs summed every substep (exact in the
            # discrete scheme), not the output rows' load power, whose trapezoid misses the impacts
            w_bed = float(ts["bucket_work_on_bed_J"][-1] - ts["bucket_work_on_bed_J"][0])
            how = "bucket_work_on_bed_J (per-substep DEM ledger)"
        else:
            w_bed, how = -W_load, "trapezoid of load_power_W over the output rows"
        out["coupled.bed_energy"] = Measured(w_bed, dict(run, bed_energy_rise_plus_dissipation_J=d_bed,
                                                         work_from=how, work_from_rows_J=-W_load),
                                             reference_value=d_bed)
    else:
        out["coupled.bed_energy"] = RuntimeError(
            f"the run's timeseries.csv has no {', '.join(bed_cols)} columns: coupling.run does not record "
            "the DEM's energy accounting (Simulation(track_energy=True), sim.energies()), so the bed side "
            f"of the balance cannot be checked (work done on the bed by the bucket: {-W_load:.4g} J)")

    # ---- carrying: rope support vs weight
    cut = ts["cutting_resistance_N"]
    pk = ts["payload_kg"]
    m5 = float(model.cfg.bucket.mass_kg)
    g = model.gravity_m_s2                               # m/s^2, g of the run's mechanism model
    support = -(ts["F54y_N"] + ts["F56y_N"])             # N, vertical rope force on link 5
    weight = (m5 + pk) * g                                # N, bucket + rigging + counted payload
    carry, why_not, window = carry_rows(run_dir, ts, summary)
    fig, ax = plotting.new(2, 1, size=(7, 6), sharex=True)
    ax[0, 0].plot(t, support / 1e3, label="rope support -(F54y + F56y)")
    ax[0, 0].plot(t, weight / 1e3, label="(m_bucket + payload) g")
    if "hoist_tension_N" in ts:
        ax[0, 0].plot(t, ts["hoist_tension_N"] / 1e3, label="hoist tension", lw=0.8)
    ax[0, 0].fill_between(t, 0, np.where(carry, np.nanmax(support) / 1e3, 0), alpha=0.1, label="carrying")
    ax[0, 0].set_ylabel("kN"); ax[0, 0].legend(fontsize=8)
    ax[1, 0].plot(t, np.cumsum(np.r_[0, 0.5 * (p_w[1:] + p_w[:-1]) * np.diff(t)]) / 1e3, label="winch work")
    ax[1, 0].plot(t, (E - E[0]) / 1e3, label="front-end KE + PE rise")
    ax[1, 0].plot(t, -np.cumsum(np.r_[0, 0.5 * (ts['load_power_W'][1:] + ts['load_power_W'][:-1]) * np.diff(t)]) / 1e3,
                  label="work on the bed")
    ax[1, 0].set_xlabel("t [s]"); ax[1, 0].set_ylabel("kJ"); ax[1, 0].legend(fontsize=8)
    path = plotting.save(fig, ctx.fig_dir / "coupled_bench.png")
    for m in out.values():
        if isinstance(m, Measured):
            m.figures.append(path)
    if carry.sum() >= 3:
        n = int(carry.sum())
        mp = float(np.mean(pk[carry]))
        sup, wt = float(np.mean(support[carry])), float(np.mean(weight[carry]))
        detail = dict(run, carrying_rows=n, window_s=window, bucket_mass_kg=m5, payload_kg=mp,
                      payload_weight_N=mp * g,
                      # the part of the rope support beyond the empty bucket's weight, per payload weight
                      rope_support_beyond_bucket_per_payload_weight=(sup - m5 * g) / max(mp * g, 1e-9),
                      # the DEM side alone: the discs' vertical push on the bucket per payload weight
                      disc_load_per_payload_weight=float(-np.mean(ts["bucket_fy_N"][carry]))
                      / max(mp * g, 1e-9),
                      support_standard_error_N=float(np.std(support[carry]) / np.sqrt(n)),
                      mean_hoist_tension_N=float(np.mean(ts["hoist_tension_N"][carry])),
                      mean_drag_tension_N=float(np.mean(ts["drag_tension_N"][carry])),
                      mean_teeth_force_N=float(np.mean(cut[carry])))
        if "outside_contact_discs" in ts:
            detail["outside_contact_discs_mean"] = float(np.mean(ts["outside_contact_discs"][carry]))
        if "outside_contact_kg" in ts:
            lodged = float(np.mean(ts["outside_contact_kg"][carry]))
            detail["outside_contact_kg_mean"] = lodged
            # the same balance with the lodged discs' weight added (they hang on the bucket too)
            detail["support_per_weight_with_lodged_discs"] = sup / ((m5 + mp + lodged) * g)
        out["coupled.carry_support"] = Measured(
            sup, detail, reference_value=wt, figures=[path],
            note=f"payload {mp:.0f} kg ({100 * mp / (m5 + mp):.1f} % of the hung mass); rope support beyond "
                 f"the empty bucket's weight / payload weight = {detail['rope_support_beyond_bucket_per_payload_weight']:.3f}; "
                 f"hoist tension / (bucket + payload) weight = {detail['mean_hoist_tension_N'] / wt:.3f} "
                 "(the drag rope and the rope angles carry the rest). Discs lodged on the outside of the "
                 "shell or on the teeth (column outside_contact_discs) are carried but not counted as payload.")
    else:
        out["coupled.carry_support"] = Measured(
            None, dict(run, max_payload_kg=float(np.nanmax(pk))), figures=[path],
            note=f"the run never carries: {why_not}")
    out["coupled.bed_packing"] = _bed_packing(run_dir, run, ctx)
    return out


def carry_rows(run_dir: Path, ts: dict, summary: dict):
    """(mask of the rows where the bucket hangs at rest with its payload, why none, [t0, t1] s)."""
    t = ts["t_s"]
    none = np.zeros(t.size, dtype=bool)
    started = [p for p in (summary.get("schedule") or []) if p.get("start_s") is not None]
    if not started:
        return none, ("no schedule phase started (config section schedule: the run only digs)"), None
    last = started[-1]
    t0 = float(last["start_s"]) + float(last["ramp_s"]) + CARRY_SETTLE_S
    rows = t >= t0
    cut = ts["cutting_resistance_N"]
    rows &= cut <= 0.05 * max(float(np.nanmax(cut)), 1e-9)
    rows &= ts["payload_kg"] > 0
    f = run_dir / "bed_initial.npz"
    surf = summary.get("bed_surface_y_m")
    if f.is_file() and surf is not None:
        with np.load(f) as z:
            local = np.vstack([z["bucket_vertices_m"], z["teeth_vertices_m"]])
        # lowest world y of the bucket's outline in each row (bucket frame -> world, the run's pose;
        # x does not move y, so the pose's x is left at 0)
        low = np.array([to_world(local, 0.0, y, a)[:, 1].min()
                        for y, a in zip(ts["bucket_y_m"], ts["bucket_angle_rad"])])
        rows &= low >= float(surf) + CARRY_CLEARANCE_M
    if not rows.any():
        return none, (f"no row after t = {t0:.2f} s (last phase {last['name']!r} ramped down + {CARRY_SETTLE_S} s) "
                      f"with the bucket {CARRY_CLEARANCE_M} m clear of the bed, the teeth free and a payload"), None
    return rows, "", [round(float(t[rows][0]), 3), round(float(t[rows][-1]), 3)]


def _bed_packing(run_dir: Path, run: dict, ctx: Context):
    """Solid area fraction of the run's settled bed, away from its walls, floor and surface."""
    from coupling.studies.validation.dem import area_fraction, surface_height

    f = run_dir / "bed_initial.npz"
    if not f.is_file():
        return FileNotFoundError(f"{f} not found: the run did not write its initial bed")
    with np.load(f) as z:
        pos, rad = np.asarray(z["x_m"], float), np.asarray(z["radius_m"], float)
    r = float(np.mean(rad))
    x0, x1 = float(np.min(pos[:, 0] - rad)), float(np.max(pos[:, 0] + rad))
    y0 = float(np.min(pos[:, 1] - rad))
    _, top = surface_height(pos, rad, x0 + 4 * r, x1 - 4 * r, 3.0 * r)
    surf = float(np.nanmedian(top))
    box = (x0 + 4 * r, x1 - 4 * r, y0 + 4 * r, surf - 4 * r)
    phi = area_fraction(pos, rad, box, n_side=500)
    path = plotting.packing_figure(
        pos, rad, box, f"coupled run's bed: {len(rad)} discs, area fraction {phi:.3f} in the box",
        ctx.fig_dir / "coupled_bed_packing.png", size=(9, 2.8), marker_size=0.2)
    return Measured(phi, dict(run, n_discs=int(len(rad)), r_mean_m=r, window_m=[round(b, 3) for b in box]),
                    figures=[path])
