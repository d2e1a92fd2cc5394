"""Case 5: convergence of the cutting resistance as the disc radius halves.

Two ladders: the blade cut of case 4 in a smaller box at radius r, r/2 (and r/4 in the full run),
and the bench cut of ``python -m coupling.scaling`` read from its ``scaling.csv``
(``--scaling-csv``, default ``runs/scaling/scaling.csv``; ``mean_cutting_resistance_N`` per rung).  The check is a
self-convergence test in the sense of grid-convergence studies (Roache 1998, Verification and
Validation in Computational Science and Engineering): the change between the two finest rungs,
relative to the finest, must be within the tolerance; with three or more rungs the observed order
p = ln(|f2 - f1| / |f3 - f2|) / ln(2), f1 the coarsest, is reported (Richardson 1911, ratio 2).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from coupling.studies.validation import plotting
from coupling.studies.validation.cutting import blade_cut, settled_bed, steady_force
from coupling.io.files import read_csv
from coupling.studies.validation.data import REPO, repo_relative
from coupling.studies.validation.report import Measured
from coupling.studies.validation.runner import Context, case_group


def from_scaling_csv(path: Path) -> tuple[list[float], list[float], dict]:
    cols = read_csv(path)
    for c in ("disc_radius_m", "mean_cutting_resistance_N"):
        if c not in cols:
            raise KeyError(f"{path}: column {c!r} missing")
    r, f = cols["disc_radius_m"], cols["mean_cutting_resistance_N"]
    ok = np.isfinite(r) & np.isfinite(f)
    if "simulated_time_s" in cols:       # only the rungs that ran the full window (the same cut)
        t = cols["simulated_time_s"]
        ok &= np.isfinite(t) & (t >= 0.9 * np.nanmax(np.where(ok, t, np.nan)))
    order = np.argsort(-r[ok])
    return list(r[ok][order]), list(f[ok][order]), {"source": repo_relative(path), "rungs_with_data": int(ok.sum()),
                                                    "rungs_in_file": int(r.size)}


def _measure(radii, forces, run, ylabel, fig_path, title) -> Measured:
    """The change between the two finest rungs, the finest as the reference, plus a figure."""
    if len(radii) < 2:
        raise RuntimeError(f"need at least two rungs with a cutting resistance, got {len(radii)}")
    run["forces_N"] = [round(float(f), 3) for f in forces]
    note = ""
    if len(radii) >= 3:
        f1, f2, f3 = forces[-3:]
        if abs(f2 - f1) > 0 and abs(f3 - f2) > 0:
            # observed order of convergence for a refinement ratio of 2 (Richardson 1911; Roache 1998)
            p = math.log(abs(f2 - f1) / abs(f3 - f2)) / math.log(2.0)
            note = f"observed convergence order p = {p:.2f} over the three finest rungs"
    fig, ax = plotting.new()
    ax[0, 0].semilogx(radii, forces, "o-")
    ax[0, 0].set_xlabel("disc radius [m]")
    ax[0, 0].set_ylabel(ylabel)
    ax[0, 0].invert_xaxis()
    ax[0, 0].set_title(title, fontsize=10)
    path = plotting.save(fig, fig_path)
    return Measured(float(forces[-2]), run, reference_value=float(forces[-1]), figures=[path], note=note)


@case_group("convergence", [
    ("convergence.cutting_radius_halving", "Blade force change between the two finest disc radii (ladder of case 4's cut)"),
])
def radius_ladder(ctx: Context) -> dict[str, Measured]:
    # a smaller box than case 4's, so that the finest rung stays affordable
    L, H, d = (0.6, 0.12, 0.05) if ctx.quick else (0.7, 0.14, 0.06)
    speed = 0.2
    radii = [0.008 / 2 ** k for k in range(2 if ctx.quick else 3)]
    forces = []
    for r in radii:
        bed = settled_bed(ctx, radius_m=r, length_m=L, fill_height_m=H)
        res = blade_cut(bed, d, speed, 3.6 * d, zone_m=2.0 * d)
        forces.append(steady_force(res["travel"], res["force"], d))
    run = {"quantity": "steady blade force per metre (case 4 set-up, window 1.5 d to 3.5 d)",
           "depth_m": d, "bed_m": [L, H], "radii_m": radii, "speed_m_s": speed,
           "depth_in_diameters": [round(d / (2 * r), 2) for r in radii]}
    m = _measure(radii, forces, run, "steady blade force [N/m]", ctx.fig_dir / "convergence_radius.png",
                 "Blade force as the disc radius halves")
    return {"convergence.cutting_radius_halving": m}


@case_group("convergence", [
    ("convergence.scaling_single_pair",
     "Bench cutting resistance change between the two finest rungs of coupling.studies.scaling (one bed per rung)"),
])
def scaling_study(ctx: Context) -> dict[str, Measured]:
    csv = Path(ctx.options.get("scaling_csv") or REPO / "runs" / "scaling" / "scaling.csv")
    if not csv.is_file():
        raise FileNotFoundError(f"{csv} not found: run `python -m coupling.scaling configs/scaling.yaml` "
                                "or pass --scaling-csv")
    radii, forces, run = from_scaling_csv(csv)
    run["quantity"] = "mean_cutting_resistance_N of the bench cut over each rung's window (coupling.studies.scaling)"
    m = _measure(radii, forces, run, "mean cutting resistance [N]", ctx.fig_dir / "convergence_scaling.png",
                 "Bench cutting resistance per rung of the scaling study")
    return {"convergence.scaling_single_pair": m}


@case_group("convergence", [
    ("convergence.ensemble_change", "Bench cut over replicate ensembles: relative change between the two finest radii"),
    ("convergence.ensemble_agreement", "Bench cut over replicate ensembles: Welch p of the two finest radii"),
    ("convergence.bench_radius_halving",
     "Bench at its radius and half of it: headline figures agreeing (within 10 % or their intervals)"),
    ("convergence.scaling_study",
     "Bench mean cutting resistance, finest two radii of the ensemble ladder: agreeing on statistics"),
])
def ensemble_ladder(ctx: Context) -> dict[str, Measured]:
    """From ``python -m coupling.converge configs/converge.yaml`` (``--converge-json``, default
    ``runs/converge/converge.json``): the finest two radii's ensemble means of the mean cutting
    resistance, their relative change (against the tolerance) and Welch's p (the two agree within
    their intervals when the difference is not significant), with the Richardson estimate noted."""
    import json

    path = Path(ctx.options.get("converge_json") or REPO / "runs" / "converge" / "converge.json")
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: run `python -m coupling.converge configs/converge.yaml` "
                                "(hours on 2 cores) or pass --converge-json")
    res = json.loads(path.read_text())
    q = res["quantities"]["mean_cutting_resistance_N"]
    pair, rich = q["finest_pair"], q["richardson"]
    run = {"source": repo_relative(path),
           "radii_m": res["radii_m"], "replicates": res["replicates"], "duration_s": res["duration_s"],
           "per_radius": q["per_radius"], "verdict": pair.get("verdict")}
    note = ("Richardson: order p = {:.2f}, limit {:.4g} N".format(rich["order_p"], rich["extrapolated"])
            if "extrapolated" in rich else f"no Richardson estimate: {rich.get('reason')}")
    fig, ax = plotting.new()
    per = q["per_radius"]
    r = [p["disc_radius_m"] for p in per]
    m = np.array([p["mean"] if p["mean"] is not None else np.nan for p in per], float)
    lo = np.array([p["ci95_lo"] if p["ci95_lo"] is not None else np.nan for p in per], float)
    hi = np.array([p["ci95_hi"] if p["ci95_hi"] is not None else np.nan for p in per], float)
    ax[0, 0].errorbar(r, m, yerr=[m - lo, hi - m], fmt="o-", capsize=4)
    ax[0, 0].set_xscale("log"); ax[0, 0].invert_xaxis()
    ax[0, 0].set_xlabel("disc radius [m]"); ax[0, 0].set_ylabel("mean cutting resistance [N]")
    fig_path = plotting.save(fig, ctx.fig_dir / "convergence_ensemble.png")
    table = ensemble_table(res)
    # issue 18: the bench's headline figures agree between its radius and half of it, each within
    # 10 % or within their intervals (Welch's difference not significant at 5 %)
    agree, lines = 0, []
    for name in BENCH_HEADLINES:
        fp = res["quantities"].get(name, {}).get("finest_pair", {})
        ch, p = fp.get("relative_change"), fp.get("welch_p")
        ok = ch is not None and (abs(ch) <= res.get("rel_tol", 0.10) or (p is not None and p >= 0.05))
        agree += int(ok)
        lines.append(f"{name}: {'-' if ch is None else f'{100 * ch:+.1f} %'}, Welch p = "
                     f"{'-' if p is None else f'{p:.2g}'} -> {'agrees' if ok else 'differs'}")
    ch, p = pair.get("relative_change"), pair.get("welch_p")
    stat_ok = ch is not None and (abs(ch) <= res.get("rel_tol", 0.10) or (p is not None and p >= 0.05))
    halving = dict(run, quantities=list(BENCH_HEADLINES), per_quantity=lines)
    halving.pop("per_radius", None)
    return {
        "convergence.ensemble_change": Measured(pair.get("relative_change"), dict(run), figures=[fig_path], note=note,
                                                table=table),
        "convergence.ensemble_agreement": Measured(pair.get("welch_p"), dict(run), figures=[fig_path], note=note),
        "convergence.bench_radius_halving": Measured(float(agree), halving, figures=[fig_path],
                                                     note="; ".join(lines)),
        # issue 16, item 3: passes or fails on statistics (1: the finest two agree within 10 % or
        # within their intervals; 0: they differ by more, significantly), not on one pair of samples
        "convergence.scaling_study": Measured(float(stat_ok), dict(run), figures=[fig_path], note=lines[0]),
    }


BENCH_HEADLINES = ("mean_cutting_resistance_N", "final_payload_kg", "peaks.drag_tension_N.value")


@case_group("convergence", [
    ("convergence.blade_rule_resolved",
     "Blade at fixed depth: change as the radius halves from the rule's depth (>= 15 diameters)"),
    ("convergence.blade_rule_shallow",
     "Blade at fixed depth: change as the radius halves from below the rule's depth"),
])
def blade_rule(ctx: Context) -> dict[str, Measured]:
    """The resolution rule measured, not assumed (issue 18): from the blade studies of
    ``python -m coupling.studies.resolution`` (``--resolution-json`` for one file, default every
    docs/img/resolution_blade*.json), the relative change of the ensemble-mean blade force when the
    radius halves, over every pair of neighbouring radii at every depth: from the shallowest coarser cut
    at or above :data:`coupling.core.resolution_rule.RESOLVED_DEPTH_IN_DIAMETERS` (must be within 10 %),
    and from the deepest coarser cut below it (must exceed 10 %: the rule's check fails there)."""
    import json

    from coupling.core.resolution_rule import RESOLVED_DEPTH_IN_DIAMETERS as RULE

    given = ctx.options.get("resolution_json")
    paths = [Path(given)] if given else sorted((REPO / "docs" / "img").glob("resolution_blade*.json"))
    if not paths or not all(p.is_file() for p in paths):
        raise FileNotFoundError(f"{[str(p) for p in paths] or 'docs/img/resolution_blade*.json'} not found: run "
                                "`python -m coupling.studies.resolution` or pass --resolution-json")
    pairs = []                                    # (path, depth_m, coarser row, finer row)
    for path in paths:
        res = json.loads(path.read_text())
        for depth, block in res["depths"].items():
            rows = block["rows"]
            pairs += [(path, float(depth), a, b) for a, b in zip(rows, rows[1:])
                      if abs(a["disc_radius_m"] - 2.0 * b["disc_radius_m"]) < 1e-9 * a["disc_radius_m"]]
    above = sorted((p for p in pairs if p[2]["depth_in_diameters"] >= RULE - 1e-9),
                   key=lambda p: p[2]["depth_in_diameters"])
    below = sorted((p for p in pairs if p[2]["depth_in_diameters"] < RULE - 1e-9),
                   key=lambda p: p[2]["depth_in_diameters"])
    out = {}
    for cid, chosen, side in (("convergence.blade_rule_resolved", above[:1], "at or above"),
                              ("convergence.blade_rule_shallow", below[-1:], "below")):
        if not chosen:                            # reported as an error of this case alone
            out[cid] = RuntimeError(f"not measured: no radius halving in {', '.join(p.name for p in paths)} whose "
                                    f"coarser cut is {side} the rule's {RULE:g} diameters (run "
                                    "coupling.studies.resolution with such radii)")
            continue
        path, depth, a, b = chosen[0]
        ch = (a["mean"] - b["mean"]) / b["mean"]          # relative to the finer rung [-]
        run = {"source": repo_relative(path),
               "depth_m": depth, "radii_m": [a["disc_radius_m"], b["disc_radius_m"]],
               "depth_in_diameters": [a["depth_in_diameters"], b["depth_in_diameters"]],
               "means_N_per_m": [a["mean"], b["mean"]], "ci95": [a["ci95"], b["ci95"]], "n": [a["n"], b["n"]]}
        out[cid] = Measured(abs(ch), run, note=(
            f"{a['depth_in_diameters']:.3g} -> {b['depth_in_diameters']:.3g} diameters at {depth:g} m: "
            f"{a['mean']:.4g} -> {b['mean']:.4g} N/m ({100 * ch:+.1f} % of the finer); the rule: >= {RULE:g} diameters"))
    return out


def ensemble_table(res: dict) -> str:
    """converge.json as a markdown table: every quantity's ensemble mean with its interval and n at
    each radius, then the finest pair's relative change, Welch p and verdict."""
    def num(x):
        return "-" if x is None else f"{x:.4g}"

    radii = res["radii_m"]
    lvl = int(round(100 * res.get("level", 0.95)))
    head = ("| quantity | " + " | ".join(f"r = {1e3 * r:g} mm: mean [{lvl} % CI] (n)" for r in radii)
            + " | finest pair: change, Welch p | verdict |")
    rows = [head, "|" + "---|" * (len(radii) + 3)]
    for name, q in res["quantities"].items():
        per = {p["disc_radius_m"]: p for p in q["per_radius"]}
        cells = []
        for r in radii:
            p = per.get(r, {})
            cells.append(f"{num(p.get('mean'))} [{num(p.get('ci95_lo'))}, {num(p.get('ci95_hi'))}] ({p.get('n', 0)})")
        fp = q.get("finest_pair", {})
        ch = fp.get("relative_change")
        pair = f"{'-' if ch is None else f'{100 * ch:+.1f} %'}, p = {num(fp.get('welch_p'))}"
        rows.append(f"| `{name}` | " + " | ".join(cells) + f" | {pair} | {fp.get('verdict', '-')} |")
    return "\n".join(rows)


# (case, quantity, kind, heap): the repose cases read the studies whose heap was held in metres
# (sizes.heap "metres", or absent in the files written before the option) or in diameters
COARSE_GRAINING = (("convergence.coarse_graining_repose", "repose_deg", "deg", "metres"),
                   ("convergence.coarse_graining_repose_grains", "repose_deg", "deg", "diameters"),
                   ("convergence.coarse_graining_friction_angle", "friction_angle_deg", "deg", None),
                   ("convergence.coarse_graining_friction_angle_origin", "friction_angle_origin_deg", "deg", None),
                   ("convergence.coarse_graining_wall_pressure", "lateral_pressure_Pa", "rel", None),
                   ("convergence.coarse_graining_bulk_density", "bulk_density_kg_m3", "rel", None))


@case_group("convergence", [
    ("convergence.coarse_graining_repose", "One material at r and r/2 by its coarse-graining rule: angle of repose"),
    ("convergence.coarse_graining_repose_grains",
     "One material at r and r/2: angle of repose of heaps of the same size in grains"),
    ("convergence.coarse_graining_friction_angle", "One material at r and r/2: shear-box peak friction angle"),
    ("convergence.coarse_graining_friction_angle_origin",
     "One material at r and r/2: shear-box peak friction angle, line through the origin (c = 0)"),
    ("convergence.coarse_graining_wall_pressure", "One material at r and r/2: lateral pressure on a side wall"),
    ("convergence.coarse_graining_bulk_density", "One material at r and r/2: bulk density of the settled bed"),
])
def coarse_graining(ctx: Context) -> dict[str, Measured]:
    """Issue 18's coarse-graining check from ``python -m coupling.studies.coarse_graining`` (JSON files,
    ``--coarse-graining-json`` for one, default docs/img/coarse_graining_dry_sand*.json; a quantity is
    taken from the last file that measured it): the bound of the 95 % Welch interval of the difference
    between the two radii's ensemble means, max(|lo|, |hi|) (in degrees, or relative to the mean at r).
    A case passes when the whole interval lies within the tolerance, i.e. when the two radii are shown
    to agree, not merely not shown to differ."""
    import json

    given = ctx.options.get("coarse_graining_json")
    paths = [Path(given)] if given else sorted((REPO / "docs" / "img").glob("coarse_graining_dry_sand*.json"))
    if not paths or not all(p.is_file() for p in paths):
        raise FileNotFoundError(f"{[str(p) for p in paths] or 'docs/img/coarse_graining_dry_sand*.json'} not "
                                "found: run `python -m coupling.studies.coarse_graining configs/materials/"
                                "dry_sand.yaml` or pass --coarse-graining-json")
    docs = [(p, json.loads(p.read_text())) for p in paths]
    out = {}
    for cid, q, kind, heap in COARSE_GRAINING:
        found = [(p, d) for p, d in docs if d["quantities"].get(q, {}).get("pass") is not None
                 and (heap is None or d["sizes"].get("heap", "metres") == heap)]
        if not found:
            held = "" if heap is None else f" of a heap held in {heap}"
            out[cid] = RuntimeError(f"not measured: no {q}{held} in {', '.join(p.name for p in paths)}")
            continue
        p, d = found[-1]
        v = d["quantities"][q]
        if v.get("diff_ci95") is None:
            out[cid] = RuntimeError(f"{p.name}: {q} has no interval of the difference (fewer than 2 beds a side)")
            continue
        lo, hi = v["diff_ci95"]
        scale = 1.0 if kind == "deg" else abs(v["r"]["mean"])
        bound = max(abs(lo), abs(hi)) / scale
        run = {"source": repo_relative(p),
               "material": d["material"], "size": d["size"], "radii_m": [d["radius_m"]["r"], d["radius_m"]["r_half"]],
               "replicates": d["replicates"], "replicates_r": d.get("replicates_r", d["replicates"]), "sizes": {k: d["sizes"].get(k) for k in ("box_d", "box_m", "heap_discs", "heap", "pour")},
               "mean_r": v["r"]["mean"], "mean_r_half": v["r_half"]["mean"], "ci95_r": v["r"]["ci95"],
               "ci95_r_half": v["r_half"]["ci95"], "diff": v["diff"], "diff_ci95": [lo, hi], "welch_p": v["p"]}
        unit = "deg" if kind == "deg" else "fractions of the mean at r"
        out[cid] = Measured(bound, run, note=(
            f"r = {d['radius_m']['r']:g} m: {v['r']['mean']:.4g}, r/2: {v['r_half']['mean']:.4g}; difference "
            f"{v['diff']:+.3g} [{lo:+.3g}, {hi:+.3g}] (95 % Welch, n = {v['r']['n']} and {v['r_half']['n']}, "
            f"p = {v['p'] if v['p'] is None else round(v['p'], 3)}); the bound is in {unit}"))
    return out
