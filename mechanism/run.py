"""`python -m mechanism.run CONFIG --out DIR`: the front end alone (default 20 s).

Writes DIR/timeseries.csv (every column of mechanism.COLUMNS plus payload_m3), DIR/summary.json (peaks of
each force with times, maximum closure error, resolved geometry) and the PNG figures of mechanism.plots.
Files are written to temporary names and renamed, summary.json last. Exit 2 on a bad config.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from .files import atomic_path
from .loads import AnalyticCuttingLoad, CsvLoad
from .model import ConfigError, load_model, replace_cfg
from .plots import plot_all
from .rigid import ZERO_WRENCH, rotate
from .stepper import COLUMNS, FORCE_COLUMNS, Stepper


def simulate(model, duration_s=None, progress=False):
    """Run the standalone front end; returns (columns dict of arrays, info dict)."""
    cfg = model.cfg
    stepper = Stepper(model)
    state = stepper.initial_state()
    dt = cfg.integration.dt_s
    duration = cfg.run.duration_s if duration_s is None else duration_s
    n = int(round(duration / dt))
    every = cfg.run.output_every
    load = None
    if cfg.load.model == "mckyes":
        load = AnalyticCuttingLoad(model)
    elif cfg.load.model == "csv":
        load = CsvLoad(cfg.load.csv_path)
    teeth_local = cfg.bucket.teeth_local_m
    rows = []
    wrench = ZERO_WRENCH
    t0 = time.perf_counter()
    payload = 0.0
    for k in range(n + 1):
        pose = stepper.bucket_pose(state)
        if isinstance(load, AnalyticCuttingLoad):
            teeth = pose.to_world(teeth_local)
            tv = pose.velocity_of(teeth_local)
            u, w = cfg.bucket.com_local_m
            ou, ow = cfg.bucket.origin_local_m
            # COM in the bucket frame = (com_local - origin_local) in the R5 frame, rotated by -offset
            co, so = math.cos(-model.bucket_angle_offset_rad), math.sin(-model.bucket_angle_offset_rad)
            com = pose.to_world(rotate(u - ou, w - ow, co, so))
            wrench = load.wrench(teeth, tv[0], com, dt, tv[1])
            payload = load.payload_m3
        elif isinstance(load, CsvLoad):
            wrench = load.wrench(state.t_s, (pose.x_m, pose.y_m))
        if k == n:
            row = stepper.evaluate(state, wrench)
        else:
            state, row = stepper.step(state, wrench, dt)
        if k % every == 0 or k == n:
            row["payload_m3"] = payload
            rows.append(row)
        if not all(math.isfinite(row[c]) for c in ("hoist_tension_N", "drag_tension_N", "closure_error_m")):
            raise RuntimeError(f"non-finite front-end result at t = {row['t_s']:.3f} s")
    wall = time.perf_counter() - t0
    cols = {c: np.array([r[c] for r in rows]) for c in COLUMNS + ["payload_m3"]}
    info = {"steps": n, "wall_time_s": wall, "us_per_step": 1e6 * wall / max(n, 1)}
    return cols, info


def summarize(model, cols, info) -> dict:
    t = cols["t_s"]
    peaks = {}
    for c in FORCE_COLUMNS:
        a = cols[c]
        k = int(np.argmax(np.abs(a)))
        peaks[c] = {"value": float(a[k]), "t_s": float(t[k])}
    kmax = int(np.argmax(cols["closure_error_m"]))
    cfg = model.cfg
    return {
        "status": "ok",
        "mode": cfg.mode,
        "theta5_mode": cfg.rigging.theta5_mode,
        "integration_method": cfg.integration.method,
        "dt_s": cfg.integration.dt_s,
        "simulated_time_s": float(t[-1]),
        "steps": info["steps"],
        "wall_time_s": info["wall_time_s"],
        "us_per_step": info["us_per_step"],
        "max_closure_error_m": float(cols["closure_error_m"][kmax]),
        "max_closure_error_t_s": float(t[kmax]),
        "rigging_rotation_rad": float(cols["theta5_rad"][-1] - cols["theta5_rad"][0]),
        "final_payload_m3": float(cols["payload_m3"][-1]),
        # rigid-link ropes can carry compression; rows where a rope would have gone slack are counted
        "rows_hoist_rope_compressed": int(np.sum(cols["hoist_tension_N"] < 0)),
        "rows_drag_rope_compressed": int(np.sum(cols["drag_tension_N"] < 0)),
        "peaks": peaks,
        "geometry": model.resolved_geometry(),
        **{k: v for k, v in model.resolved_geometry().items()
           if k in ("fairlead_m", "boom_foot_m", "boom_point_m", "sheave_radius_m", "boom_weight_N")},
    }


def write_outputs(out_dir, cols, summary, plots=True):
    out = Path(out_dir)
    names = list(cols)
    with atomic_path(out / "timeseries.csv") as tmp, open(tmp, "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(names)
        data = np.column_stack([cols[n] for n in names])
        for r in data:
            wr.writerow([repr(float(v)) for v in r])
    pngs = [str(p.name) for p in plot_all(cols, out)] if plots else []
    summary = {**summary, "plots": pngs}
    with atomic_path(out / "summary.json") as tmp, open(tmp, "w") as fh:
        json.dump(summary, fh, indent=2)
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mechanism.run", description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--out", required=True)
    ap.add_argument("--duration", type=float, default=None, help="seconds (default: run.duration_s)")
    ap.add_argument("--mode", choices=["prescribed", "motors"], default=None)
    ap.add_argument("--theta5-mode", choices=["prescribed", "free"], default=None)
    ap.add_argument("--method", choices=["rk45", "projection"], default=None)
    ap.add_argument("--load", choices=["none", "mckyes", "csv"], default=None)
    ap.add_argument("--no-plots", action="store_true")
    a = ap.parse_args(argv)
    try:
        model = load_model(a.config)
        over = {}
        if a.mode:
            over["mode"] = a.mode
        if a.theta5_mode:
            over["rigging"] = {"theta5_mode": a.theta5_mode}
            if a.theta5_mode == "free":
                over["initial"] = {"rest_equilibrium": True}
        if a.method:
            over["integration"] = {"method": a.method}
        if a.load:
            over["load"] = {"model": a.load}
        if over:
            model = replace_cfg(model, **over)
    except (ConfigError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        cols, info = simulate(model, a.duration)
    except RuntimeError as exc:          # the run died: say why, write nothing
        print(f"error: {exc}", file=sys.stderr)
        return 1
    s = write_outputs(a.out, cols, summarize(model, cols, info), plots=not a.no_plots)
    print(f"{a.out}: {info['steps']} steps, {s['us_per_step']:.1f} us/step, max closure "
          f"{s['max_closure_error_m']:.2e} m, peak drag {s['peaks']['drag_tension_N']['value'] / 1e3:.1f} kN, "
          f"peak hoist {s['peaks']['hoist_tension_N']['value'] / 1e3:.1f} kN")
    return 0


if __name__ == "__main__":
    sys.exit(main())
