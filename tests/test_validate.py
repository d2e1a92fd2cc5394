"""The validation report: the comparison rules, the registry, and `python -m coupling.validate --quick`
end to end (every case reported; a case whose reference is removed fails the run)."""
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from coupling.studies.validation.report import ERROR, FAIL, MISSING, PASS, Measured, Reference, evaluate, load_references, markdown

REFS = Path(__file__).resolve().parents[1] / "configs" / "validation" / "references.yaml"


def ref(**kw):
    d = dict(source="test source", compare="value", rel_tol=0.1)
    d.update(kw)
    return Reference.from_dict("x.case", d)


# ------------------------------------------------------------------ comparison rules
def test_value_compare_relative_and_absolute():
    assert evaluate("x", "t", "f", Measured(1.09, reference_value=1.0), ref()).status == PASS
    r = evaluate("x", "t", "f", Measured(1.11, reference_value=1.0), ref())
    assert r.status == FAIL
    assert r.abs_diff == pytest.approx(0.11) and r.rel_diff == pytest.approx(0.11)
    # abs_tol alone, and a fixed value from the file when the case computes none
    assert evaluate("x", "t", "f", Measured(0.004), ref(rel_tol=None, abs_tol=0.005, value=0.0)).status == PASS
    assert evaluate("x", "t", "f", Measured(0.006), ref(rel_tol=None, abs_tol=0.005, value=0.0)).status == FAIL


def test_range_bounds_and_factor():
    rr = ref(compare="range", range=[0.8, 0.9], rel_tol=None)
    assert evaluate("x", "t", "f", Measured(0.85), rr).status == PASS
    out = evaluate("x", "t", "f", Measured(0.95), rr)
    assert out.status == FAIL and out.abs_diff == pytest.approx(0.05)
    assert evaluate("x", "t", "f", Measured(0.95), ref(compare="range", range=[0.8, 0.9], margin=0.06)).status == PASS
    up = ref(compare="upper_bound", value=1e-6, rel_tol=None)
    assert evaluate("x", "t", "f", Measured(4e-8), up).status == PASS
    assert evaluate("x", "t", "f", Measured(2e-6), up).status == FAIL
    lo = ref(compare="lower_bound", rel_tol=None)
    assert evaluate("x", "t", "f", Measured(3.0, reference_value=2.0), lo).status == PASS
    assert evaluate("x", "t", "f", Measured(1.0, reference_value=2.0), lo).status == FAIL
    fac = ref(compare="factor", value=-1e-3, factor=3.0, rel_tol=None)
    assert evaluate("x", "t", "f", Measured(-2.9e-3), fac).status == PASS
    assert evaluate("x", "t", "f", Measured(-3.1e-3), fac).status == FAIL
    assert evaluate("x", "t", "f", Measured(1e-3), fac).status == FAIL          # wrong sign


def test_missing_reference_or_value_never_passes():
    assert evaluate("x", "t", "f", Measured(1.0, reference_value=1.0), None).status == MISSING
    # no value in the file and none computed: the reference cannot be formed
    assert evaluate("x", "t", "f", Measured(1.0), ref()).status == MISSING
    assert evaluate("x", "t", "f", Measured(None, reference_value=1.0), ref()).status == FAIL
    assert evaluate("x", "t", "f", Measured(float("nan"), reference_value=1.0), ref()).status == FAIL


@pytest.mark.parametrize("bad, key", [
    (dict(source=""), "source"),
    (dict(compare="roughly"), "compare"),
    (dict(rel_tol=-1), "rel_tol"),
    (dict(compare="range", rel_tol=None), "range"),
    (dict(compare="value", rel_tol=None), "rel_tol or abs_tol"),
    (dict(tolerance=0.1), "unknown key"),
])
def test_bad_reference_entries_name_the_key(bad, key):
    with pytest.raises(ValueError, match=key):
        ref(**bad)


def test_references_file_covers_every_case_and_nothing_else():
    from coupling.studies.validation import all_case_ids

    refs = load_references(REFS)
    ids = all_case_ids()
    assert len(ids) == len(set(ids))
    assert sorted(refs) == sorted(ids)
    assert all(r.source for r in refs.values())


def test_a_raising_group_is_reported_as_error_and_the_run_goes_on(tmp_path):
    from coupling.studies.validation.runner import CaseGroup, Context, run_cases

    def boom(ctx):
        raise ValueError("broken on purpose")

    def fine(ctx):
        return {"b.ok": Measured(2.0, reference_value=2.0), "b.nan": Measured(float("nan"), reference_value=1.0)}

    groups = [CaseGroup("a", "boom", (("a.x", "raises"),), boom),
              CaseGroup("b", "fine", (("b.ok", "ok"), ("b.nan", "nan"), ("b.absent", "absent")), fine)]
    refs = {k: Reference.from_dict(k, dict(source="s", compare="value", rel_tol=0.01))
            for k in ("a.x", "b.ok", "b.nan", "b.absent")}
    ctx = Context(quick=True, fig_dir=tmp_path, work_dir=tmp_path, log=lambda s: None)
    res = {r.id: r for r in run_cases(ctx, refs, groups=groups)}
    assert res["a.x"].status == ERROR and "broken on purpose" in res["a.x"].message
    assert res["b.ok"].status == PASS
    assert res["b.nan"].status == FAIL
    assert res["b.absent"].status == ERROR
    text = markdown(list(res.values()), {"mode": "test"}, tmp_path, tmp_path)
    for cid in res:
        assert f"### {cid}" in text
    assert "**1 of 4 validation cases pass**" in text


def test_consistency_checks_are_counted_and_listed_apart_from_validation(tmp_path):
    """A reference of kind consistency: its case is not counted among the validation cases, it sits in
    its own table below the validation table, and its section says it is not validation."""
    from coupling.studies.validation.report import evaluate

    val = Reference.from_dict("v.a", dict(source="s", compare="value", rel_tol=0.01))
    con = Reference.from_dict("c.b", dict(source="s", compare="value", rel_tol=0.01, kind="consistency"))
    assert val.kind == "validation" and con.kind == "consistency"
    rs = [evaluate("v.a", "validated", "v", Measured(1.0, reference_value=2.0), val),
          evaluate("c.b", "repeats an input", "c", Measured(2.0, reference_value=2.0), con)]
    assert [r.kind for r in rs] == ["validation", "consistency"]
    text = markdown(rs, {"mode": "test"}, tmp_path, tmp_path)
    assert "**0 of 1 validation cases pass**" in text and "**1 of 1 consistency checks hold.**" in text
    i_val, i_con = text.index("## Validation"), text.index("## Consistency checks (not validation)")
    assert i_val < text.index("[v.a](#va)") < i_con < text.index("[c.b](#cb)")
    assert "consistency check, not validation" in text.split("### c.b")[1]
    assert "consistency check" not in text.split("### v.a")[1].split("### c.b")[0]
    with pytest.raises(ValueError, match="kind"):
        Reference.from_dict("x", dict(source="s", compare="value", rel_tol=0.01, kind="vibes"))


def test_the_prescribed_rope_rates_are_consistency_checks():
    """Issue 15: the paper cases that check the prescribed rope rates repeat an input."""
    refs = load_references(REFS)
    for cid in ("paper.hoist_rate_change", "paper.drag_rate_change", "physical.min_rope_tension"):
        assert refs[cid].kind == "consistency"
    assert refs["paper.closure_error"].kind == "validation"


def test_area_fraction_of_a_hexagonal_lattice():
    import taichi_dem as td
    from coupling.studies.validation.dem import area_fraction

    pos, rad = td.fill_region(0.0, 0.0, 1.0, 1.0, 0.01, jitter=1.0, gap=0.02, seed=0)
    # the cases' fill: equal discs spaced 2 r x 1.02 before jitter (jitter keeps every disc inside its cell)
    expected = math.pi / (2.0 * math.sqrt(3.0)) / 1.02 ** 2
    assert area_fraction(pos, rad, (0.1, 0.9, 0.1, 0.9), n_side=300) == pytest.approx(expected, rel=5e-3)


# ------------------------------------------------------------------ the command, end to end
@pytest.fixture(scope="module")
def quick_run(tmp_path_factory, taichi_runtime):
    """One `--quick` run with the reference of one case removed from a copy of the references."""
    from coupling.studies.validate import main

    tmp = tmp_path_factory.mktemp("validate")
    raw = yaml.safe_load(REFS.read_text())
    removed = "contact.bed_wall_force"
    del raw[removed]
    refs = tmp / "references.yaml"
    refs.write_text(yaml.safe_dump(raw, sort_keys=False))
    out = tmp / "out"
    rc = main(["--quick", "--out", str(out), "--references", str(refs)])
    return dict(rc=rc, out=out, removed=removed,
                results=json.loads((out / "validation" / "results.json").read_text()))


def test_quick_run_reports_every_case(quick_run):
    from coupling.studies.validation import all_case_ids

    cases = {c["id"]: c for c in quick_run["results"]["cases"]}
    assert sorted(cases) == sorted(all_case_ids())
    text = (quick_run["out"] / "VALIDATION.md").read_text()
    sections = {part.split("\n", 1)[0].strip(): part for part in text.split("\n### ")[1:]}
    for cid, c in cases.items():
        assert cid in sections, cid
        # the report shows the status the results file holds, for every case
        assert f"status: **{c['status']}**" in sections[cid], (cid, c["status"])
        if c["status"] != ERROR and cid != quick_run["removed"]:
            assert c["source"] and c["tolerance"], cid
        if c["status"] == ERROR:
            assert c["message"], cid
    for c in cases.values():
        for f in c["figures"]:                      # relative to the report's folder
            p = quick_run["out"] / f
            assert p.is_file() and p.stat().st_size > 0, f
            assert f"({f})" in text                 # drawn or linked in VALIDATION.md


def test_quick_run_fails_when_a_reference_is_removed(quick_run):
    cases = {c["id"]: c for c in quick_run["results"]["cases"]}
    removed = cases[quick_run["removed"]]
    assert removed["status"] == MISSING
    assert quick_run["rc"] == 1


def test_quick_run_physics_cases_that_must_hold_at_any_size(quick_run):
    """Closed-form contact cases pass even at quick sizes (their sizes do not change)."""
    cases = {c["id"]: c for c in quick_run["results"]["cases"]}
    for cid in ("contact.restitution_unclipped", "contact.duration_unclipped", "contact.restitution_clipped",
                "contact.duration_clipped", "contact.incline_rolling", "contact.incline_sliding",
                "paper.closure_error", "cutting.energy_balance"):
        assert cases[cid]["status"] == PASS, (cid, cases[cid]["measured"], cases[cid]["reference"],
                                              cases[cid]["message"])
    # the removed case still ran and measured the wall force against the weight
    assert np.isfinite(cases["contact.bed_wall_force"]["measured"])


def test_scaling_csv_is_read_from_a_relative_path_and_keeps_full_window_rungs(tmp_path, monkeypatch):
    # --scaling-csv runs/.../scaling.csv (relative to the working folder) must work, and a rung
    # that ran a shorter window (the 1M rung of configs/scaling.yaml) is left out of the comparison
    from coupling.studies.validation.convergence import from_scaling_csv

    (tmp_path / "s.csv").write_text(
        "rung,disc_radius_m,simulated_time_s,mean_cutting_resistance_N\n"
        "a,0.03,0.24,3000\nb,0.015,0.24,4600\nc,0.0075,0.24,6000\nd,0.00375,0.03,0\n")
    monkeypatch.chdir(tmp_path)
    radii, forces, run = from_scaling_csv(Path("s.csv"))
    assert radii == [0.03, 0.015, 0.0075] and forces == [3000.0, 4600.0, 6000.0]
    assert run["rungs_with_data"] == 3 and run["rungs_in_file"] == 4
    assert Path(run["source"]).is_absolute()            # outside the repository: the full path


def test_update_reruns_some_cases_and_keeps_the_others(tmp_path, taichi_runtime):
    """``--cases PREFIX --update`` replaces only the cases run now; every other case stays as the
    earlier run's results.json has it, and the report says which were rerun when."""
    from coupling.studies.validate import main
    from coupling.studies.validation import all_case_ids

    fig = tmp_path / "validation"
    fig.mkdir()
    kept = dict(id="paper.closure_error", title="kept from before", family="paper", status="pass",
                run={"run": "earlier"}, measured=1e-12, unit="m", reference="1e-06", reference_value=1e-6,
                source="s", abs_diff=None, rel_diff=None, tolerance="<= 1e-06 m", why_tolerance="w",
                figures=[], note="", message="", elapsed_s=1.0)
    stale = dict(kept, id="contact.restitution_unclipped", title="stale", status="fail")
    header = {"command": "python -m coupling.validate --quick", "date_utc": "2026-01-01 00:00 UTC",
              "mode": "quick", "elapsed_s": 5.0, "machine": "m"}
    (fig / "results.json").write_text(json.dumps({"header": header, "cases": [kept, stale]}))
    assert "contact.restitution_unclipped" in all_case_ids()
    rc = main(["--quick", "--out", str(tmp_path), "--cases", "contact.restitution", "--update"])
    doc = json.loads((fig / "results.json").read_text())
    cases = {c["id"]: c for c in doc["cases"]}
    assert cases["paper.closure_error"]["title"] == "kept from before"                 # untouched
    assert cases["contact.restitution_unclipped"]["title"] != "stale"                   # rerun
    assert doc["header"]["date_utc"] == "2026-01-01 00:00 UTC" and len(doc["header"]["updates"]) == 1
    text = (tmp_path / "VALIDATION.md").read_text()
    assert "--update" in text and "rerun by" in text
    assert rc in (0, 1)
    # the same cases updated again: one line for them, the latest (the earlier results are gone)
    first = doc["header"]["updates"][0]["date_utc"]
    doc["header"]["updates"][0]["date_utc"] = "2026-01-02 00:00 UTC"
    doc["header"]["updates"].insert(0, {"cases": ["paper"], "command": "c", "date_utc": "d", "elapsed_s": 1.0})
    (fig / "results.json").write_text(json.dumps(doc))
    main(["--quick", "--out", str(tmp_path), "--cases", "contact.restitution", "--update"])
    ups = json.loads((fig / "results.json").read_text())["header"]["updates"]
    assert [u["cases"] for u in ups] == [["paper"], ["contact.restitution"]] and ups[1]["date_utc"] >= first
    # --update without --cases, or against a report of the other mode, is refused
    assert main(["--quick", "--out", str(tmp_path), "--update"]) == 2
    assert main(["--out", str(tmp_path), "--cases", "contact", "--update"]) == 2


def test_some_cases_without_update_leave_the_committed_report(tmp_path, monkeypatch, taichi_runtime):
    """``--cases`` without ``--update`` or ``--out`` writes its report, which lists those cases
    alone, to runs/validation_cases: it never replaces the committed docs/VALIDATION.md."""
    import coupling.studies.validate as V

    monkeypatch.setattr(V, "REPO", tmp_path)
    (tmp_path / "docs").mkdir()
    committed = tmp_path / "docs" / "VALIDATION.md"
    committed.write_text("the committed report")
    rc = V.main(["--cases", "calibration."])
    assert committed.read_text() == "the committed report"
    assert not (tmp_path / "docs" / "validation").exists()
    doc = json.loads((tmp_path / "runs" / "validation_cases" / "validation" / "results.json").read_text())
    assert doc["cases"] and all(c["id"].startswith("calibration.") for c in doc["cases"])
    assert rc in (0, 1)
    # the other defaults: every case into docs, --quick into runs/validation_quick
    assert V.default_out(quick=False, partial=False) == tmp_path / "docs"
    assert V.default_out(quick=True, partial=True) == tmp_path / "runs" / "validation_quick"


def test_the_cycle_fill_case_finds_its_commands_in_the_envelope_record(tmp_path):
    # physical.fill_at_3_bucket_lengths is one bed; the envelope cell with the cycle's own dig
    # commands is an ensemble of other beds, found by matching the commands (not by position)
    from coupling.studies.validation.physical import envelope_cell_fill

    dig = next(p for p in yaml.safe_load((Path(__file__).resolve().parents[1] / "configs" / "marion7620_cycle.yaml")
                                         .read_text())["schedule"]["phases"] if p["name"] == "dig")
    def cell(drag, hoist, mean):
        return {"settings": {"schedule.phases.1.drag_command": drag, "schedule.phases.1.hoist_command": hoist},
                "quantities": {"fill_factor_at_3_bucket_lengths": {"mean": mean, "ci_lo": mean - 0.1,
                                                                   "ci_hi": mean + 0.1, "n": 3}}}
    rec = tmp_path / "envelope.json"
    rec.write_text(json.dumps({"cells": [cell(dig["drag_command"] - 0.15, dig["hoist_command"], 0.3),
                                         cell(dig["drag_command"], dig["hoist_command"], 0.6),
                                         cell(dig["drag_command"], dig["hoist_command"] + 0.1, 0.9)]}))
    got = envelope_cell_fill(rec)
    assert got["envelope_fill_factor_at_3_mean"] == 0.6 and got["envelope_fill_factor_at_3_n"] == 3
    assert got["envelope_fill_factor_at_3_ci95"] == [0.5, 0.7]
    rec.write_text(json.dumps({"cells": [cell(dig["drag_command"] - 0.15, dig["hoist_command"], 0.3)]}))
    assert envelope_cell_fill(rec) == {}
    assert envelope_cell_fill(tmp_path / "none.json") == {}


def test_the_cycle_fill_is_pooled_over_its_bed_and_the_envelope_beds():
    from scipy import stats as st

    from coupling.studies.validation.physical import pooled_fill

    vals = [0.82, 0.55, 0.59, 0.63]
    mean, pool = pooled_fill(vals[0], {"envelope_fill_factor_at_3_values": vals[1:]})
    assert mean == pytest.approx(np.mean(vals)) and pool["beds"] == 4 and pool["per_bed"] == vals
    half = st.t.ppf(0.975, 3) * np.std(vals, ddof=1) / 2.0          # t interval, n = 4
    assert pool["pooled_ci95"] == pytest.approx([np.mean(vals) - half, np.mean(vals) + half])
    assert pooled_fill(0.7, {}) == (0.7, {"beds": 1, "pooled_ci95": None, "per_bed": [0.7]})   # one bed: no interval
    assert pooled_fill(None, {}) == (None, {})


def test_a_library_case_measured_on_some_beds_only_is_not_a_measurement(tmp_path, monkeypatch):
    # the calibration cases read the searches' records; a target a verification bed could not measure
    # (a jammed heap) is not judged on the other beds' mean, as the search itself does not
    from coupling.studies.validation import calibration as C

    def record(values):
        x = [v for v in values if v is not None]
        stat = {"mean": sum(x) / len(x), "n": len(x), "ci95": None, "values": values}
        return {"size": "full", "chosen": {"friction": 0.5}, "chosen_round": 1, "rounds": [{}],
                "measured": {"repose_deg": stat, "friction_angle_deg": dict(stat),
                             "bulk_density_kg_m3": {**stat, "mean": 1795.0}}}

    monkeypatch.setattr(C, "SEARCH_DIR", tmp_path)
    monkeypatch.setattr(C, "MATERIALS", ("moist_sand",))
    (tmp_path / "moist_sand_search.json").write_text(json.dumps(record([None, 37.0, None, 38.0])))
    out = C.calibrated_materials(None)
    assert isinstance(out["calibration.moist_sand_repose"], RuntimeError)
    assert "2 of 4" in str(out["calibration.moist_sand_repose"])
    (tmp_path / "moist_sand_search.json").write_text(json.dumps(record([36.0, 37.0, 38.0, 39.0])))
    out = C.calibrated_materials(None)
    assert out["calibration.moist_sand_repose"].value == pytest.approx(0.0)     # |37.5 - 37.5|
