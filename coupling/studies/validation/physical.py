"""Case 7: the physical dig (issue 14): the bucket on elastic, tension-only ropes reeled by winch
drives, its pitch free, coupled to the DEM.

- ``physical.energy_ledger`` (conservation): the motor work of both drives against the change of
  the bucket's kinetic and potential energy, the ropes' strain energy and the drums' kinetic energy,
  plus the rope damping, the work done on the bed and the reeling term (mechanism/physical.py),
  each accumulated step by step by the front end.
- ``physical.work_on_bed`` (cross-check of two integrals): the work the bucket does on the bed as
  the front end counts it, -integral (F v + M omega) dt over its steps, against the DEM's own
  ledger, the contact forces times the bucket surface's velocity summed every substep
  (``bucket_work_on_bed_J``).
- ``physical.min_rope_tension`` (consistency check: the rope law is tension-only by construction;
  the case shows the coupled run keeps it): the least hoist or drag tension of any row.
- ``physical.pitch_change``: how far the bucket's pitch moves by itself during the dig, deg.
- ``physical.hanging_statics``: the bucket hanging at rest at the run's initial position, checked
  by an independent construction of the three equilibrium equations (rope directions from the
  geometry alone, the hoist tangent point found by a root solve, tensions from a 2x2 solve),
  relative residual of sum F and sum M.
- Against real machines (full runs only; the figures are not tuned to): ``physical.carry_angle``
  (the floor against the horizontal, lip up, while carrying) and ``physical.fill_at_3_bucket_lengths``
  from ``configs/marion7620_cycle.yaml`` (the mean over the cycle's bed and the beds of the envelope
  study's cell at the cycle's own dig commands, docs/img/envelope/envelope.json, when that record is
  there: the record is trusted to be of the current cycle config), and ``physical.dumped_fraction``, the share of the payload
  its dump phase empties (a dump empties the bucket); ``physical.drag_pull_per_stall_pull``, the peak drag
  tension per the drag drive's stall pull, from the bench.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from coupling.io.files import read_csv
from coupling.studies.validation import plotting
from coupling.studies.validation.data import REPO, read_json, repo_relative
from coupling.studies.validation.report import Measured
from coupling.studies.validation.runner import Context, case_group


def _run(ctx: Context, config: str, extra: list[str] = ()) -> Path:
    from coupling import run as crun

    cfg = REPO / "configs" / config
    out = (ctx.work_dir if ctx.quick else REPO / "runs" / "validation") / f"physical_{cfg.stem}"
    argv = [str(cfg), "--out", str(out), "--quiet", "--overwrite", *extra]
    ctx.log("[validate]   coupling.run.main(" + " ".join(argv) + ")")
    rc = crun.main(argv)
    if rc != 0 or not (out / "summary.json").is_file():
        raise RuntimeError(f"coupling.run exited {rc} for {cfg.name} (run folder {out})")
    return out


# the envelope study's record (docs/SWEEPS.md): its cells are the cycle's dig on other beds
ENVELOPE_RECORD = REPO / "docs" / "img" / "envelope" / "envelope.json"


def envelope_cell_fill(path: Path) -> dict:
    """The envelope record's fill after 3 bucket lengths (mean, 95 % interval, n) for the cell whose
    dig commands are the cycle's own, as ``envelope_*`` keys; {} without a record or such a cell.
    The cycle is one bed: the cell is an ensemble of other beds at the same commands."""
    import yaml

    if not path.is_file():
        return {}
    doc = read_json(path)
    cfg = yaml.safe_load((REPO / "configs" / "marion7620_cycle.yaml").read_text())
    k, dig = next(((k, p) for k, p in enumerate(cfg["schedule"]["phases"]) if p.get("name") == "dig"), (None, None))
    if dig is None:
        return {}
    for cell in doc.get("cells", []):
        st = cell.get("settings", {})   # the envelope's factors are key paths into the phases list
        if (st.get(f"schedule.phases.{k}.drag_command") == dig.get("drag_command")
                and st.get(f"schedule.phases.{k}.hoist_command") == dig.get("hoist_command")):
            q = cell["quantities"].get("fill_factor_at_3_bucket_lengths", {})
            return {"envelope_fill_factor_at_3_mean": q.get("mean"),
                    "envelope_fill_factor_at_3_ci95": [q.get("ci_lo"), q.get("ci_hi")],
                    "envelope_fill_factor_at_3_n": q.get("n"),
                    "envelope_fill_factor_at_3_values": [float(v) for v in q.get("values") or []],
                    "envelope_record": repo_relative(path)}
    return {}


def pooled_fill(cycle_value, ens: dict) -> tuple[float | None, dict]:
    """The fill after 3 bucket lengths over every bed there is: the cycle's own and the envelope
    cell's (the same config and commands, other seeds, the first 14 s of the same run): the mean,
    its 95 % Student-t interval and n (coupling.studies.ensemble_stats.t_interval)."""
    from coupling.studies.ensemble_stats import t_interval

    vals = ([float(cycle_value)] if cycle_value is not None else []) + list(ens.get("envelope_fill_factor_at_3_values", []))
    if not vals:
        return None, {}
    t = t_interval(vals)
    return t["mean"], {"beds": t["n"], "pooled_ci95": t["ci95"], "per_bed": vals}


def independent_hanging_residual(model, com_m=None) -> dict:
    """The hanging state's equilibrium, rebuilt from the geometry alone: the hoist rope leaves the
    sheave (centre B, radius r) at the tangent point T with (T - B).(H - T) = 0 on the far side,
    the drag rope runs from the hitch D to the fairlead F; the tensions solve sum F = 0 along those
    directions (2x2); returns the residual moment about the COM relative to W x R (weight times the
    bounding radius) and the force residual relative to W, and the pitch checked."""
    from scipy.optimize import brentq

    st = model.hanging_state(com_m)
    c = model.cfg
    b = c.body
    W = b.mass_kg * model.gravity_m_s2
    phi = st.pitch_rad
    R = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    com = np.array([st.com_x_m, st.com_y_m])
    H = com + R @ (np.array(b.hoist_hitch_local_m) - b.com_local_m)
    D = com + R @ (np.array(b.drag_hitch_local_m) - b.com_local_m)
    B, r = np.array(model.front.boom_point_m), model.front.sheave_radius_m
    # tangent point T = B + r n(a): n.(H - T) = 0; of the two, the one where the rope, wrapped
    # clockwise over the sheave (the lead comes from the house), leaves: (T - B) x (H - T) < 0
    f = lambda a: float(np.dot([math.cos(a), math.sin(a)], H - B)) - r     # noqa: E731
    grid = np.linspace(-math.pi, math.pi, 1441)
    vals = [f(a) for a in grid]
    roots = [brentq(f, grid[i], grid[i + 1], xtol=1e-15) for i in range(1440) if vals[i] * vals[i + 1] < 0]
    pts = [B + r * np.array([math.cos(a), math.sin(a)]) for a in roots]
    T = next(p for p in pts if (p - B)[0] * (H - p)[1] - (p - B)[1] * (H - p)[0] < 0)
    e_h = (T - H) / np.linalg.norm(T - H)                 # hoist pull on H (toward the sheave)
    e_d = (np.array(model.front.fairlead_m) - D)
    e_d /= np.linalg.norm(e_d)                           # drag pull on D (toward the fairlead)
    Th, Td = np.linalg.solve(np.column_stack([e_h, e_d]), np.array([0.0, W]))
    rh, rd = H - com, D - com
    M = Th * (rh[0] * e_h[1] - rh[1] * e_h[0]) + Td * (rd[0] * e_d[1] - rd[1] * e_d[0])
    return dict(moment_residual_per_W_R=abs(M) / (W * b.bounding_radius_m), hoist_tension_N=float(Th),
                drag_tension_N=float(Td), pitch_rad=phi, model_row=model.row(st))


@case_group("physical", [
    ("physical.energy_ledger", "Motor work vs energy stored + rope damping + work on the bed (physical front end)"),
    ("physical.work_on_bed", "Work on the bed: front-end integral vs the DEM's own ledger"),
    ("physical.min_rope_tension", "Least rope tension of the physical dig (tension-only ropes)"),
    ("physical.pitch_change", "The bucket's pitch moves by itself during the dig"),
    ("physical.hanging_statics", "Hanging at rest: independent equilibrium of ropes and weight"),
    ("physical.drag_pull_per_stall_pull", "Peak drag tension per drag stall pull (bench)"),
    ("physical.carry_angle", "Carry angle (floor to horizontal, lip up) of the cycle"),
    ("physical.fill_at_3_bucket_lengths", "Fill factor after 3 bucket lengths of drag (cycle)"),
    ("physical.dumped_fraction", "Share of the payload the dump phase empties (cycle, chained rigging)"),
])
def physical(ctx: Context) -> dict[str, Measured]:
    from coupling.core.config import load_config, mechanism_dict
    from coupling.core.world import front_end_model

    config = "smoke_physical.yaml" if ctx.quick else "bench.yaml"
    run_dir = _run(ctx, config)
    ts, s = read_csv(run_dir / "timeseries.csv"), read_json(run_dir / "summary.json")
    run = {"run": run_dir.name, "config": config, "n_discs": s.get("n_discs"),
           "disc_radius_m": s.get("disc_radius_m"), "simulated_time_s": s.get("simulated_time_s")}
    e = s["energy_balance"]
    out: dict[str, Measured] = {}
    accounted = e["stored_change_J"] + e["rope_damping_J"] + e["work_on_bed_J"] - e["rope_reeling_J"]
    out["physical.energy_ledger"] = Measured(e["motor_work_J"], dict(run, **e), reference_value=accounted)
    out["physical.work_on_bed"] = Measured(e["work_on_bed_J"], dict(run), reference_value=e["dem_bucket_work_on_bed_J"])
    out["physical.min_rope_tension"] = Measured(min(s["min_hoist_tension_N"], s["min_drag_tension_N"]), dict(
        run, slack_rows_hoist=int(ts["hoist_slack"].sum()), slack_rows_drag=int(ts["drag_slack"].sum())),
        note="consistency check: the rope law clips at zero by construction")
    dig = ts["schedule_phase"] >= 1
    pitch = np.degrees(ts["bucket_pitch_rad"][dig])
    out["physical.pitch_change"] = Measured(float(np.ptp(pitch)), dict(run, pitch_min_deg=float(pitch.min()),
                                                                       pitch_max_deg=float(pitch.max())))
    cfg, d = load_config(REPO / "configs" / config)
    model = front_end_model(cfg, mechanism_dict(cfg, d))
    h = independent_hanging_residual(model)
    out["physical.hanging_statics"] = Measured(h["moment_residual_per_W_R"], dict(
        run, independent_hoist_tension_N=h["hoist_tension_N"], model_hoist_tension_N=h["model_row"]["hoist_tension_N"],
        independent_drag_tension_N=h["drag_tension_N"], model_drag_tension_N=h["model_row"]["drag_tension_N"],
        pitch_deg=math.degrees(h["pitch_rad"])))
    stall = model.drag_winch.stall_pull_N
    out["physical.drag_pull_per_stall_pull"] = Measured(float(ts["drag_tension_N"].max()) / stall,
                                                        dict(run, drag_stall_pull_N=stall))
    fig, ax = plotting.new(3, 1, size=(7, 7), sharex=True)
    t = ts["t_s"]
    ax[0, 0].plot(t, ts["hoist_tension_N"] / 1e3, label="hoist")
    ax[0, 0].plot(t, ts["drag_tension_N"] / 1e3, label="drag")
    ax[0, 0].set_ylabel("tension (kN)"); ax[0, 0].legend(fontsize=8)
    ax[1, 0].plot(t, np.degrees(ts["bucket_pitch_rad"])); ax[1, 0].set_ylabel("pitch (deg)")
    ax[2, 0].plot(t, ts["payload_kg"] / 1e3); ax[2, 0].set_ylabel("payload (t)"); ax[2, 0].set_xlabel("t (s)")
    path = plotting.save(fig, ctx.fig_dir / "physical_dig.png")
    for m in out.values():
        m.figures.append(path)
    if ctx.quick:
        why = "quick mode: the 27 s cycle (configs/marion7620_cycle.yaml) runs in the full report only"
        out["physical.carry_angle"] = Measured(None, dict(run), note=why)
        out["physical.fill_at_3_bucket_lengths"] = Measured(None, dict(run), note=why)
        out["physical.dumped_fraction"] = Measured(None, dict(run), note=why)
        return out
    cyc = _run(ctx, "marion7620_cycle.yaml")
    cs = read_json(cyc / "summary.json")
    crun_ = {"run": cyc.name, "config": "marion7620_cycle.yaml", "n_discs": cs.get("n_discs")}
    out["physical.carry_angle"] = Measured(cs.get("carry_angle_deg"), dict(crun_, schedule=cs.get("schedule")),
                                           note="" if cs.get("carry_angle_deg") is not None else "the cycle never carried")
    # one bed is one sample: the case judges the mean over the cycle's bed and the envelope cell's
    # beds at the cycle's own commands (docs/SWEEPS.md), when that record is there
    ens = envelope_cell_fill(ENVELOPE_RECORD)
    own = cs.get("fill_factor_at_3_bucket_lengths")
    pooled, pool = pooled_fill(own, ens)
    out["physical.fill_at_3_bucket_lengths"] = Measured(
        pooled,
        dict(crun_, cycle_bed_fill_factor_at_3=own, fill_factor_at_1=cs.get("fill_factor_at_1_bucket_length"),
             fill_factor_at_2=cs.get("fill_factor_at_2_bucket_lengths"),
             bucket_lengths_dragged=cs.get("bucket_lengths_dragged"), **pool, **ens),
        note=("" if own is not None else "the cycle dragged under 3 bucket lengths; ")
        + (f"mean over {pool['beds']} beds: the cycle's and the envelope cell's at the same commands"
           if ens else "one bed (no envelope record)"))
    out["physical.dumped_fraction"] = Measured(
        cs.get("dumped_fraction"), dict(crun_, final_payload_kg=cs.get("final_payload_kg")),
        note="" if cs.get("dumped_fraction") is not None else "the cycle never dumped")
    return out
