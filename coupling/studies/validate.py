"""``python -m coupling.validate [--quick] [--out DIR]``: run every validation case and regenerate
the report.

Writes ``DIR/VALIDATION.md``, figures under ``DIR/validation/`` and ``DIR/validation/results.json``
(every case, machine-readable; figure paths relative to DIR).  The default DIR is ``docs`` for the full run (the committed report)
and ``runs/validation_quick`` for ``--quick`` (reduced sizes, for the test suite), so a quick run
never overwrites the committed report unless asked to; ``--cases`` without ``--update`` writes to
``runs/validation_cases``, since its report holds those cases alone.  Exit status: 0 when every case passes,
1 when any case fails, errors or lacks its reference (the report is still written, with every case),
2 on bad arguments.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

from coupling.studies.validation.data import REPO
from coupling.studies.validation.report import (PASS, CaseResult, atomic_write_text, load_references, markdown,
                                                write_json)
from coupling.studies.validation.runner import Context, all_case_ids, run_cases

DEFAULT_REFERENCES = REPO / "configs" / "validation" / "references.yaml"

FAMILIES = {
    "paper": "1. The paper reproduced: MARION 7620, Table 1, front end alone",
    "contact": "2. DEM contact physics",
    "granular": "3. Granular behaviour: angle of repose and packing",
    "cutting": "4. Cutting: a flat blade through a settled bed vs McKyes and Rankine",
    "convergence": "5. Convergence as the disc radius halves",
    "coupled": "6. The coupled bench",
    "physical": "7. The physical dig: bucket on elastic ropes, winch drives, free pitch",
    "calibration": "8. The library materials against their cited targets",
}

FAMILY_NOTES = {
    "paper": "Three 20 s runs of `python -m mechanism.run configs/marion7620.yaml`: (A) Table 1 exactly "
             "(prescribed rope motion and rigging spin alpha5 = 0.05 rad/s^2, RK45, no soil load) for the "
             "closure error and rope rates; (B) the same with the rigging attitude held (alpha5 = 0), for "
             "alpha4 and alpha6; (C) the physical dig (winch drives, rigging hanging free, McKyes load plus "
             "payload weight) for the force peaks. Figures 4 and 6-8 show run A, 9-13 run C. Why the "
             "paper's Table 1 is not run as-is for the forces: docs/MECHANISM.md.",
    "contact": "Closed-form contact mechanics on two discs, one disc on an incline and a settled box; forces "
               "are per metre of disc thickness (thickness_m = 1).",
    "granular": "Heaps: a column held by a gate is released by lifting the gate at 0.2 m/s onto a rough "
                "(sawtooth) floor; the free surface between 15% and 85% of the heap height is fitted. Heap "
                "angles scatter by a few degrees between runs (the parallel force sums are not bitwise "
                "reproducible), more at --quick sizes. `granular.repose_bench` is judged against the cited "
                "handbook range of the soil the bench stands for (dry common earth, 20-45 deg); the other "
                "heap cases check the engine's trends against bands we chose, so they are consistency "
                "checks. Each library material's repose against its own cited range is under 8.",
    "cutting": "A vertical blade moves at 0.2 m/s through a bed settled with the bench's disc parameters "
               "(density 2200 kg/m^3, restitution 0.3, friction 0.5, rolling friction 0.05) at a smaller "
               "disc radius; the blade force is averaged over a travel of 1.5 d to 3.5 d. "
               "`cutting.mckyes_material_depth*`: the same blade in the calibrated library dry sand "
               "(configs/materials/dry_sand.yaml at r = 5 mm by its coarse-graining rule), against McKyes "
               "with the phi and c of the material's own shear box (its `calibrated` section), not of this cut: "
               "its contacts carry no cohesion, so the box's peak line through the origin (c = 0; the free "
               "line's intercept over 5-20 kPa is the envelope's curvature, not a strength at the cut's 1-2 kPa).",
    "convergence": "The blade cut of case 4 in a smaller box as the disc radius halves, the bench cut "
                   "of `python -m coupling.scaling` from its scaling.csv, and the bench cut over replicate "
                   "ensembles at three or more radii from `python -m coupling.converge` (converge.json: "
                   "means with t intervals, Welch's test of the finest two, Richardson where monotone). "
                   "`convergence.coarse_graining_*`: one material at r and r/2 by its coarse-graining rule "
                   "(`python -m coupling.studies.coarse_graining`, docs/RESOLUTION.md section 6); its repose twice, of "
                   "heaps held in metres (4x the discs at r/2) and of heaps held in grains (`--heap diameters`).",
    "coupled": "The coupled run `python -m coupling.run` (configs/smoke_carry.yaml with --quick, "
               "configs/bench_carry.yaml otherwise, or --coupled-run DIR), checked from its timeseries.csv and "
               "summary.json: the bench cut, then the operating schedule (config section `schedule`) hauls the "
               "hoist in with the drag held and tilts the bucket back, and stops it, so that it hangs at rest "
               "on the ropes with its payload.",
    "physical": "The physical front end coupled to the DEM (`python -m coupling.run` on configs/bench.yaml, "
                "configs/smoke_physical.yaml with --quick, and configs/marion7620_cycle.yaml for the "
                "whole-cycle figures, full mode only): the bucket hangs on elastic, tension-only ropes "
                "reeled by Ward-Leonard drives, winch commands from the schedule, nothing holding its "
                "pitch. Real-machine figures are reported beside the references and not tuned to.",
    "calibration": "Each library material's calibration search (`python -m coupling.calibrate NAME --search`, "
                   "docs/CALIBRATION.md; its search.json kept as docs/img/calibration/NAME_search.json): the "
                   "means over the chosen parameters' verification beds, measured by the calibration command "
                   "itself, against the material file's target (the middle of the cited range), within issue "
                   "15's tolerances. Case 4's McKyes check in the calibrated dry sand (phi and c from its shear "
                   "box) is under 4, `cutting.mckyes_material_depth*`.",
}

def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m coupling.validate", description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="reduced sizes (about 2-3 minutes on 2 cores)")
    p.add_argument("--out", help="folder for VALIDATION.md and validation/*.png "
                                 "(default: docs; runs/validation_quick with --quick; runs/validation_cases with "
                                 "--cases but not --update)")
    p.add_argument("--references", default=str(DEFAULT_REFERENCES),
                   help="YAML of references, sources and tolerances keyed by case id")
    p.add_argument("--cases", nargs="+", metavar="PREFIX",
                   help="run only the case groups with a case id (or family) starting with PREFIX")
    p.add_argument("--scaling-csv", help="scaling.csv of `python -m coupling.scaling` for case 5 "
                                         "(default: runs/scaling/scaling.csv)")
    p.add_argument("--coupled-run", help="an existing coupling.run folder for case 6 (default: run "
                                         "configs/smoke_carry.yaml with --quick, configs/bench_carry.yaml otherwise)")
    p.add_argument("--coupled-config", help="coupled-run config to run for case 6")
    p.add_argument("--converge-json", help="converge.json of `python -m coupling.converge` for case 5's "
                                           "ensemble ladder (default: runs/converge/converge.json)")
    p.add_argument("--resolution-json", help="resolution.json of `python -m coupling.studies.resolution` for "
                                              "case 5's blade-rule cases (default: docs/img/resolution_blade_rule.json)")
    p.add_argument("--coarse-graining-json", help="coarse_graining.json of `python -m coupling.studies.coarse_graining` "
                                                  "for case 5's coarse-graining cases (default: "
                                                  "docs/img/coarse_graining_dry_sand.json)")
    p.add_argument("--paper-config", help="mechanism config for case 1 (default configs/marion7620.yaml)")
    p.add_argument("--arch", default="cpu", help="Taichi arch for the DEM cases (default cpu)")
    p.add_argument("--update", action="store_true",
                   help="with --cases: keep every other case from DIR/validation/results.json (an earlier "
                        "run's) and replace only the cases run now")
    p.add_argument("--list", action="store_true", help="print the case ids and exit")
    return p


def default_out(*, quick: bool, partial: bool) -> Path:
    """The report's folder when --out is not given: ``docs`` (the committed report) for a full run of
    every case or a ``--cases ... --update``; ``runs/validation_quick`` for ``--quick``; and
    ``runs/validation_cases`` for some cases without ``--update``, whose report would list those
    cases alone and must not replace the committed one."""
    if quick:
        return REPO / "runs" / "validation_quick"
    return REPO / "runs" / "validation_cases" if partial else REPO / "docs"


def main(argv: list[str] | None = None) -> int:
    p = _parser()
    try:
        a = p.parse_args(argv)
    except SystemExit as e:
        return int(e.code or 0)
    if a.list:
        print("\n".join(all_case_ids()))
        return 0
    try:
        refs = load_references(a.references)
    except (OSError, ValueError) as e:
        print(f"coupling.studies.validate: --references: {e}", file=sys.stderr)
        return 2
    out = Path(a.out) if a.out else default_out(quick=a.quick, partial=bool(a.cases) and not a.update)
    fig_dir = out / "validation"
    earlier = None
    if a.update:
        if not a.cases:
            print("coupling.studies.validate: --update keeps the cases not run now: give --cases", file=sys.stderr)
            return 2
        try:
            earlier = json.loads((fig_dir / "results.json").read_text())
        except (OSError, ValueError) as e:
            print(f"coupling.studies.validate: --update: no earlier results in {fig_dir} ({e})", file=sys.stderr)
            return 2
        if earlier["header"].get("mode") != ("quick" if a.quick else "full"):
            print(f"coupling.studies.validate: --update: the earlier results are a {earlier['header'].get('mode')} "
                  "run; rerun them in the same mode", file=sys.stderr)
            return 2
    fig_dir.mkdir(parents=True, exist_ok=True)
    import taichi_dem as td

    td.init(arch=a.arch, precision="f64")       # the one Taichi runtime of this process
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="validate_") as work:
        ctx = Context(quick=a.quick, fig_dir=fig_dir, work_dir=Path(work),
                      options={"scaling_csv": a.scaling_csv, "coupled_run": a.coupled_run,
                               "converge_json": a.converge_json, "resolution_json": a.resolution_json,
                               "coarse_graining_json": a.coarse_graining_json,
                               "coupled_config": a.coupled_config, "paper_config": a.paper_config},
                      log=lambda s: print(s, flush=True))
        results = run_cases(ctx, refs, a.cases)
    elapsed = time.perf_counter() - t0
    cmd = "python -m coupling.validate" + (" --quick" if a.quick else "") + \
        (f" --scaling-csv {a.scaling_csv}" if a.scaling_csv else "") + \
        (f" --coupled-run {a.coupled_run}" if a.coupled_run else "")
    header = {"command": cmd, "date_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
              "mode": "quick" if a.quick else "full", "elapsed_s": elapsed,
              "machine": f"{platform.machine()} {platform.system()}, Taichi arch {a.arch}, f64",
              "families": FAMILIES, "family_notes": FAMILY_NOTES, "references": str(a.references)}
    if earlier is not None:
        # the cases run now replace theirs; the others stay as the earlier run measured them
        now = {r.id for r in results}
        kept = [CaseResult(**{**c, "figures": [str(out / f) for f in c["figures"]]})
                for c in earlier["cases"] if c["id"] not in now]
        order = {cid: i for i, cid in enumerate(all_case_ids())}
        results = sorted(kept + results, key=lambda r: order.get(r.id, len(order)))
        update = {"cases": list(a.cases), "command": f"{cmd} --cases {' '.join(a.cases)} --update",
                  "date_utc": header["date_utc"], "elapsed_s": elapsed}
        # an update of the same cases supersedes the earlier ones' lines (their results are gone)
        latest = {}
        for u in [*earlier["header"].get("updates", []), update]:
            latest.pop(tuple(u["cases"]), None)
            latest[tuple(u["cases"])] = u
        header = {**earlier["header"], "updates": list(latest.values()),
                  "families": FAMILIES, "family_notes": FAMILY_NOTES}
    for r in results:               # a kept case takes its kind from the references as they are now
        if r.id in refs:
            r.kind = refs[r.id].kind
    write_json(fig_dir / "results.json", results, header, base=out)
    atomic_write_text(out / "VALIDATION.md", markdown(results, header, fig_dir, out))
    n_bad = sum(r.status != PASS for r in results)
    print(f"[validate] {len(results) - n_bad}/{len(results)} cases pass; report {out / 'VALIDATION.md'} "
          f"({elapsed:.0f} s)")
    return 1 if n_bad else 0


if __name__ == "__main__":
    sys.exit(main())
