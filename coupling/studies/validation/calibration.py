"""Case 8: the library materials against their cited targets (issue 15, Must show).

Read from the calibration searches (``python -m coupling.calibrate NAME --search``; their
``search.json`` kept as ``docs/img/calibration/NAME_search.json``): the verified means of the chosen
parameters on independent beds, measured by the calibration command itself, against the material
file's target (the middle of the cited range).  Where the material has been re-verified as it stands
(``python -m coupling.calibrate NAME --verify``, kept as ``docs/img/calibration/NAME_verify.json``),
that file's means are read instead: the same material on more beds with the current engine.  A
verify file whose contact law, shape or bed no longer match the material file is refused as stale.
Measured: |mean - target| in degrees for the two
angles and relative to the target for the bulk density; the reference is issue 15's tolerance
(2 deg, 2 deg, 3 %).  The 95 % t interval over the verification beds is shown beside each.  A
material without a search file has not been calibrated yet, and its cases say so.
"""
from __future__ import annotations

import json

from coupling.core.material import LIBRARY as MATERIALS
from coupling.studies.validation.data import REPO, repo_relative
from coupling.studies.validation.report import Measured
from coupling.studies.validation.runner import Context, case_group

QUANTITIES = (("repose", "repose_deg", "deg", "angle of repose (poured heap)"),
              ("friction_angle", "friction_angle_deg", "deg", "shear-box peak friction angle"),
              ("bulk_density", "bulk_density_kg_m3", "rel", "bulk density"))
SEARCH_DIR = REPO / "docs" / "img" / "calibration"


def case_id(material: str, short: str) -> str:
    return f"calibration.{material}_{short}"


@case_group("calibration", [(case_id(m, s), f"{m}: calibrated {what} against its cited target")
                            for m in MATERIALS for s, _, _, what in QUANTITIES])
def calibrated_materials(ctx: Context) -> dict[str, Measured]:
    from coupling.core.material import load_material, stored_spec

    out = {}
    for m in MATERIALS:
        path = SEARCH_DIR / f"{m}_search.json"
        vpath = SEARCH_DIR / f"{m}_verify.json"
        if vpath.is_file():
            ver = json.loads(vpath.read_text())
            mat = load_material(m)
            spec = mat.model_dump(mode="json")
            rec = stored_spec(ver["material_spec"])     # a key added since at its default
            stale = [k for k in VERIFIED_SECTIONS if rec.get(k) != spec.get(k)]
            for s, key, kind, _ in QUANTITIES:
                out[case_id(m, s)] = (RuntimeError(f"{vpath.name}: stale, the material's {', '.join(stale)} changed "
                                                   f"since it was verified (rerun --verify)") if stale
                                      else _judged(mat.targets, vpath, ver, key, kind, origin="re-verified as shipped"))
            continue
        if not path.is_file():
            for s, *_ in QUANTITIES:
                out[case_id(m, s)] = RuntimeError(
                    f"not calibrated yet: no {repo_relative(path)} (run `python -m coupling.calibrate {m} "
                    f"--search` and keep its search.json there)")
            continue
        res = json.loads(path.read_text())
        targets = load_material(m).targets          # the library file, the targets' one home
        for s, key, kind, _ in QUANTITIES:
            out[case_id(m, s)] = _judged(targets, path, res, key, kind, origin="chosen by the search")
    return out


VERIFIED_SECTIONS = ("contact", "shape", "bed", "coarse_graining")   # what a verify file must still match


def _judged(targets, path, res: dict, key: str, kind: str, origin: str):
    """One target of a material (its ``targets`` section) judged on the means of ``res`` (a
    search.json or verify.json)."""
    v = res["measured"].get(key, {})
    t = getattr(targets, key)
    target = None if t is None else t.value
    if v.get("mean") is None or target is None:
        return RuntimeError(f"{path.name}: {key} was not measured on the verification beds")
    beds = len(v.get("values") or [])
    if v["n"] < beds:          # as the search judges it: a bed that could not measure fails it
        return RuntimeError(
            f"{path.name}: {key} was measured on {v['n']} of {beds} verification beds only (the "
            f"others could not: a jammed heap, see its status); mean of those {v['mean']:.4g}")
    diff = v["mean"] - target
    value = abs(diff) if kind == "deg" else abs(diff) / target
    ci = v.get("ci95")
    run = {"source": repo_relative(path), "size": res["size"], "chosen": res["chosen"],
           "verified_beds": v["n"], "mean": v["mean"], "ci95": ci, "values": v.get("values"), "target": target}
    if "rounds" in res:
        run.update(chosen_round=res["chosen_round"], rounds=len(res["rounds"]))
    ci_txt = f" [{ci[0]:.4g}, {ci[1]:.4g}] (95 % t)" if ci else ""
    return Measured(value, run, note=(
        f"verified mean {v['mean']:.4g}{ci_txt} over {v['n']} beds against the target {target:.4g} "
        f"(middle of the cited range); {origin} at size {res['size']}: "
        + ", ".join(f"{k} {x:.4g}" for k, x in res["chosen"].items())))

