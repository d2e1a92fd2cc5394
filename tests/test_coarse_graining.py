"""Coarse-graining rule of the material file (issue 18) and ``python -m coupling.studies.coarse_graining``:
the rule's closed forms, two cheap DEM checks that it reaches the engine (a cohesive pull between two
discs, a settled single-file column's floor overlap) and the CLI's tiny smoke run and bad input."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from coupling.core.material import MaterialSpec, load_material, replace_section, with_bed, with_contact

ROOT = Path(__file__).resolve().parents[1]
G = 9.81


def cohesive(**cg) -> MaterialSpec:
    m = with_contact(MaterialSpec(name="cg"), cohesion_N=100.0, k_n_N_m=1.0e6)
    return replace_section(m, "coarse_graining", **cg) if cg else m


# ------------------------------------------------------------------ the rule (no DEM)
def test_default_rule_keeps_k_n_and_halves_cohesion_at_half_radius():
    m = cohesive()
    r = m.bed.radius_m
    a, b = m.contact_at(r), m.contact_at(0.5 * r)
    assert b["k_n"] == a["k_n"] == pytest.approx(1.0e6)
    assert b["cohesion_N"] == pytest.approx(0.5 * a["cohesion_N"]) and a["cohesion_N"] == pytest.approx(100.0)
    # thickness multiplies both; dimensionless parameters never scale
    t = m.contact_at(0.25 * r, thickness_m=0.5)
    assert t["k_n"] == pytest.approx(0.5e6) and t["cohesion_N"] == pytest.approx(0.5 * 100.0 * 0.25)
    for k in ("friction", "restitution", "rolling_friction", "k_t_ratio"):
        assert a[k] == b[k] == t[k]


def test_bridge_range_is_a_length_and_stays_off_the_walls():
    # the bridges' rupture gap is a length: it scales as r, so a gap per radius is kept; walls have none
    m = with_contact(cohesive(), cohesion_range_m=0.001)
    r = m.bed.radius_m
    assert m.contact_at(0.5 * r)["cohesion_range_m"] == pytest.approx(0.0005)
    assert m.law().cohesion_range_m == pytest.approx(0.001)
    assert m.wall_law().cohesion_range_m == 0.0 and m.wall_law().cohesion_N == 0.0


def test_bond_strengths_scale_as_the_cohesion_and_stay_off_the_walls():
    # a bond's strength is a pull-off force: F ~ r keeps the tensile strength F / (2 r t) at every r
    m = with_contact(MaterialSpec(name="cg"), bond_strength_N=200.0, bond_shear_strength_N=80.0)
    r = m.bed.radius_m
    half = m.contact_at(0.5 * r, thickness_m=2.0)
    assert half["bond_strength_N"] == pytest.approx(200.0) and half["bond_shear_strength_N"] == pytest.approx(80.0)
    assert m.law().bond_strength_N == 200.0 and m.law().bond_shear_N == 80.0
    assert m.wall_law().bond_strength_N == 0.0 and not m.wall_law().bonds
    plain = with_contact(MaterialSpec(name="cg"), bond_strength_N=50.0)
    assert plain.contact_at(0.25 * r)["bond_shear_strength_N"] is None and plain.law().bond_shear_N == 50.0


def test_cohesion_exponent_zero_keeps_cohesion():
    m = cohesive(cohesion_exponent=0.0)
    assert m.contact_at(0.5 * m.bed.radius_m)["cohesion_N"] == pytest.approx(100.0)


def test_explicit_reference_radius():
    """Values stated at r_ref = 0.02 m, bed at 0.01 m: the file's own law is already scaled."""
    m = MaterialSpec.model_validate({"name": "x", "contact": {"cohesion_N": 80.0, "k_n_N_m": 2e6},
                                     "bed": {"radius_m": 0.01},
                                     "coarse_graining": {"reference_radius_m": 0.02, "k_n_exponent": 1.0}})
    assert m.coarse_graining.reference_radius_m == 0.02
    c = m.contact_at()
    assert c["cohesion_N"] == pytest.approx(40.0) and c["k_n"] == pytest.approx(1e6)
    assert m.contact_at(0.02)["cohesion_N"] == pytest.approx(80.0)
    assert m.law().cohesion_N == pytest.approx(40.0)


def test_with_bed_keeps_the_reference_pinned():
    m = cohesive()
    h = with_bed(m, radius_m=0.5 * m.bed.radius_m)
    assert h.coarse_graining.reference_radius_m == m.coarse_graining.reference_radius_m == m.bed.radius_m
    a, b = m.contact_at(), h.contact_at()
    assert {k for k in a if a[k] != b[k]} == {"cohesion_N"}
    assert b["cohesion_N"] == pytest.approx(0.5 * a["cohesion_N"])


def test_study_variants_and_override():
    from coupling.studies.coarse_graining import variants

    m = cohesive()
    a, b = variants(m)
    assert b.bed.radius_m == pytest.approx(0.5 * a.bed.radius_m)
    assert b.contact_at()["cohesion_N"] == pytest.approx(50.0)
    a0, b0 = variants(m, cohesion_exponent=0.0)
    assert a0.coarse_graining.cohesion_exponent == 0.0 and b0.contact_at()["cohesion_N"] == pytest.approx(100.0)


def test_welch_and_compare_against_hand_values():
    from scipy import stats

    from coupling.studies.coarse_graining import compare, welch

    a, b = [30.0, 31.0, 29.5], [33.0, 34.5, 33.2]
    w = welch(a, b)
    assert w["diff"] == pytest.approx(np.mean(b) - np.mean(a))
    assert w["p"] == pytest.approx(stats.ttest_ind(b, a, equal_var=False).pvalue)
    assert w["diff_ci95"][0] > 0.0                      # resolved: the interval excludes 0
    m = MaterialSpec(name="x")
    assert compare("repose_deg", a, b, m)["pass"] is False       # 3.1 deg > 2 deg
    # equivalence: a 1 deg shift passes only when the interval of the difference lies within 2 deg
    assert compare("repose_deg", a, [x + 1.0 for x in a], m)["pass"] is False   # bound 1 + 1.73 deg
    tight = [30.0, 30.1, 29.9]
    q = compare("repose_deg", tight, [x + 1.0 for x in tight], m)
    half = stats.t.ppf(0.975, 4) * math.sqrt(2 * np.var(tight, ddof=1) / 3)   # Welch, equal variances: df 4
    assert q["bound"] == pytest.approx(1.0 + half) and q["pass"] is True
    q = compare("lateral_pressure_Pa", [100.0, 101.0, 99.0], [103.0, 104.0, 102.0], m)
    assert q["rel_diff"] == pytest.approx(0.03) and q["pass"] is False
    assert q["bound"] == pytest.approx((3.0 + stats.t.ppf(0.975, 4) * math.sqrt(2 / 3)) / 100.0)
    assert compare("K", a, b, m)["pass"] is None
    assert compare("repose_deg", [30.0, float("nan")], b, m)["pass"] is False   # n = 1 at r


def test_classify_walls_from_contact_points():
    from coupling.studies.coarse_graining import classify_walls

    pts = np.array([[0.0, 0.05], [0.0, 0.02], [0.3, 0.04], [0.1, 0.0], [0.2, 0.0]])
    seg = np.array([1, 1, 2, 0, 0])
    assert classify_walls(pts, seg, 0.3, 0.01) == {"left": 1, "right": 2, "floor": 0}


# ------------------------------------------------------------------ the rule in the engine (cheap DEM)
def _pull(td, mat, frac: float) -> float:
    """|F_n| [N] between two still discs of the material's radius overlapping by
    frac * cohesion / k_n, after one step without gravity: |k delta - c| = (1 - frac) c."""
    r = mat.bed.radius_m
    c = mat.contact_at()
    delta = frac * c["cohesion_N"] / c["k_n"]
    sim = td.Simulation(law=mat.law(), wall_law=mat.wall_law(), gravity=(0.0, 0.0), thickness_m=1.0, dt=None,
                        domain=((-10 * r, -10 * r), (10 * r, 10 * r)))
    sim.add_discs(x=np.array([[-r + 0.5 * delta, 0.0], [r - 0.5 * delta, 0.0]]), radius=np.full(2, r),
                  density=np.full(2, mat.contact.solid_density_kg_m3))
    sim.step(1)
    return float(sim.contact_force_magnitudes()[0])


@pytest.mark.parametrize("exponent, ratio", [(1.0, 0.5), (0.0, 1.0)])
def test_cohesive_pull_scales_with_radius(taichi_runtime, exponent, ratio):
    """The cohesive pull of two touching discs at r / 2 is half that at r under the 2-D rule (so the
    tensile strength F_c / (2 r) of the bed is kept), the same with exponent 0."""
    m = cohesive(cohesion_exponent=exponent)
    h = with_bed(m, radius_m=0.5 * m.bed.radius_m)
    f_r, f_h = _pull(taichi_runtime, m, 0.25), _pull(taichi_runtime, h, 0.25)
    assert f_r == pytest.approx(75.0, rel=0.03)
    assert f_h / f_r == pytest.approx(ratio, rel=1e-3)


def _column_overlap(td, mat, height_m: float) -> tuple:
    """A single-file column of equal discs (the material's radius) to ``height_m`` on a floor, settled:
    the floor overlap / r and its closed form N m g / (k_n r)."""
    r = mat.bed.radius_m
    n = int(round(height_m / (2.0 * r)))
    rho = mat.contact.solid_density_kg_m3
    sim = td.Simulation(law=mat.law(), wall_law=mat.wall_law(), gravity=(0.0, -G), thickness_m=1.0, dt=None,
                        domain=((-5 * r, -r), (5 * r, 1.5 * height_m + 4 * r)))
    sim.add_segment((-3 * r, 0.0), (3 * r, 0.0))
    sim.add_discs(x=np.c_[np.zeros(n), r * (1.0 + 2.0 * np.arange(n)) * 1.0005], radius=np.full(n, r),
                  density=np.full(n, rho))
    m = rho * math.pi * r * r
    td.settle(sim, ke_per_disc_J=1e-8 * m * G * r, max_time_s=2.0, check_every_s=0.01, quench=True)
    y0 = float(np.min(np.asarray(sim.positions())[:, 1]))
    return (r - y0) / r, n * m * G / (mat.contact_at()["k_n"] * r)


def test_column_floor_overlap_per_radius_kept_by_the_rule(taichi_runtime):
    """A column of fixed height (the same floor stress) at r and r / 2: delta / r is the same with
    k_n exponent 0 (2-D similarity), twice as large at r / 2 with exponent 1; both match N m g / k_n."""
    m = load_material("dry_sand")
    h = with_bed(m, radius_m=0.5 * m.bed.radius_m)
    h1 = with_bed(replace_section(m, "coarse_graining", k_n_exponent=1.0), radius_m=0.5 * m.bed.radius_m)
    (o_r, c_r), (o_h, c_h), (o_1, c_1) = (_column_overlap(taichi_runtime, x, 0.08) for x in (m, h, h1))
    for o, c in ((o_r, c_r), (o_h, c_h), (o_1, c_1)):
        assert o == pytest.approx(c, rel=0.02)
    assert o_h / o_r == pytest.approx(1.0, rel=0.02)
    assert o_1 / o_r == pytest.approx(2.0, rel=0.04)


# ------------------------------------------------------------------ the CLI
def test_cli_tiny_writes_its_json(taichi_runtime, tmp_path):
    from coupling.studies.coarse_graining import TOLERANCES, main

    out = tmp_path / "cg"
    rc = main([str(ROOT / "configs" / "materials" / "dry_sand.yaml"), "--out", str(out), "--size", "tiny",
               "--replicates", "2"])
    assert rc in (0, 1)
    res = json.loads((out / "coarse_graining.json").read_text())
    assert (out / "coarse_graining.png").stat().st_size > 1000
    for k in ("material", "size", "replicates", "radius_m", "rule", "quantities", "pass", "all_pass", "runs",
              "run_wall_s", "wall_s", "failed_runs"):
        assert k in res
    assert res["failed_runs"] == []
    assert res["radius_m"]["r_half"] == pytest.approx(0.5 * res["radius_m"]["r"])
    assert set(res["quantities"]) == set(TOLERANCES)
    assert res["all_pass"] == all(res["pass"].values()) and (rc == 0) == res["all_pass"]
    for q, v in res["quantities"].items():
        for key in ("r", "r_half"):
            assert set(v[key]) >= {"mean", "std", "ci95", "n", "values"} and len(v[key]["values"]) == 2
        assert {"diff", "p", "tolerance", "pass"} <= set(v)
    # physical size fixed: 4x the heap and box discs at r/2, the same shear box in diameters
    r0, r1 = res["runs"]["r"][0], res["runs"]["r_half"][0]
    assert r1["heap"]["n_discs"] == 4 * r0["heap"]["n_discs"]
    assert 3.0 < r1["box"]["n_discs"] / r0["box"]["n_discs"] < 5.0
    assert r1["shear"]["n_discs"] == r0["shear"]["n_discs"]
    assert res["rule"]["contact_r_half"]["k_n"] == res["rule"]["contact_r"]["k_n"]


def test_cli_runs_one_test_with_its_size(taichi_runtime, tmp_path):
    """--tests picks the tests (the others' quantities are not run and not judged) and --heap-discs
    sets the heap at r (4x at r/2)."""
    from coupling.studies.coarse_graining import main

    out = tmp_path / "cg"
    rc = main([str(ROOT / "configs" / "materials" / "dry_sand.yaml"), "--out", str(out), "--size", "tiny",
               "--replicates", "2", "--tests", "repose", "--heap-discs", "16"])
    res = json.loads((out / "coarse_graining.json").read_text())
    assert res["tests"] == ["repose"] and set(res["pass"]) == {"repose_deg"} and rc in (0, 1)
    assert res["quantities"]["lateral_pressure_Pa"]["pass"] is None
    assert [x["heap"]["n_discs"] for x in res["runs"]["r"]] == [16, 16]
    assert [x["heap"]["n_discs"] for x in res["runs"]["r_half"]] == [64, 64]
    # the default pour is in diameters of each radius: the outlet and drop at r/2 are half r's in metres
    r0, r1 = res["runs"]["r"][0]["heap"], res["runs"]["r_half"][0]["heap"]
    assert res["sizes"]["pour"] == "diameters"
    assert r1["outlet_width_m"] == pytest.approx(0.5 * r0["outlet_width_m"])
    assert r1["drop_height_m"] == pytest.approx(0.5 * r0["drop_height_m"])


def test_reanalyse_rejudges_the_stored_runs(taichi_runtime, tmp_path):
    """--reanalyse recomputes every quantity from the stored runs: unchanged runs give the same numbers,
    and a changed stored value moves the mean and the verdict; a missing file exits 2."""
    from coupling.studies.coarse_graining import main

    out = tmp_path / "cg"
    main([str(ROOT / "configs" / "materials" / "dry_sand.yaml"), "--out", str(out), "--size", "tiny",
          "--replicates", "2", "--tests", "box"])
    path = out / "coarse_graining.json"
    before = json.loads(path.read_text())
    assert main(["--reanalyse", str(path)]) in (0, 1)
    again = json.loads(path.read_text())
    q0, q1 = before["quantities"]["bulk_density_kg_m3"], again["quantities"]["bulk_density_kg_m3"]
    assert q1["r"]["mean"] == pytest.approx(q0["r"]["mean"]) and q1["diff"] == pytest.approx(q0["diff"])
    runs = again["runs"]
    for x in runs["r_half"]:                          # make r/2 10 % denser: the density check must fail
        x["box"]["bulk_density_kg_m3"] *= 1.10
    path.write_text(json.dumps(again))
    assert main(["--reanalyse", str(path)]) == 1
    q2 = json.loads(path.read_text())["quantities"]["bulk_density_kg_m3"]
    assert q2["r_half"]["mean"] == pytest.approx(1.10 * q0["r_half"]["mean"]) and q2["pass"] is False
    assert q2["bound"] > 0.05
    assert main(["--reanalyse", str(tmp_path / "nope.json")]) == 2


def test_first_seed_and_merge_pool_disjoint_beds_and_refuse_the_rest(taichi_runtime, tmp_path, capsys):
    """--first-seed K runs seeds K.. (a seed's bed is the same bed in either study); --merge pools
    studies' runs and judges the pool as one ensemble; a seed run twice, or a differing setting,
    exits 2 naming it and writes nothing."""
    import numpy as np

    from coupling.studies.coarse_graining import main

    mat = str(ROOT / "configs" / "materials" / "dry_sand.yaml")
    a, b = tmp_path / "a", tmp_path / "b"
    for out, first in ((a, 1), (b, 2)):
        main([mat, "--out", str(out), "--size", "tiny", "--replicates", "2", "--tests", "box",
              "--first-seed", str(first)])
    pa, pb = a / "coarse_graining.json", b / "coarse_graining.json"
    ra, rb = json.loads(pa.read_text()), json.loads(pb.read_text())
    assert ra["seeds"] == [1, 2] and rb["seeds"] == rb["seeds_r"] == [2, 3]
    dens = lambda d, key: [x["box"]["bulk_density_kg_m3"] for x in d["runs"][key]]
    for key in ("r", "r_half"):
        assert dens(ra, key)[1] == dens(rb, key)[0]          # seed 2 is one bed, whichever study ran it
        assert dens(rb, key)[0] != dens(rb, key)[1]          # and seed 3 another
    # seed 2 in both: the beds are not independent draws, refused
    pooled = tmp_path / "pooled"
    assert main(["--merge", str(pa), str(pb), "--out", str(pooled)]) == 2
    assert "merge.runs.r" in capsys.readouterr().err and not pooled.exists()
    # b without its seed 2 pools with a: seeds 1, 2, 3, judged as one ensemble
    for key in ("r", "r_half"):
        rb["runs"][key], rb["run_wall_s"][key] = rb["runs"][key][1:], rb["run_wall_s"][key][1:]
    rb["material_spec"]["calibrated"]["repose_deg"] += 1.0   # a re-verified record: the runs do not read it
    del rb["sizes"]["heap"]                                  # written before --heap: a heap held in metres
    pc = tmp_path / "c.json"
    pc.write_text(json.dumps(rb))
    rc = main(["--merge", str(pc), str(pa), "--out", str(pooled)])
    res = json.loads((pooled / "coarse_graining.json").read_text())
    assert res["seeds"] == res["seeds_r"] == [1, 2, 3] and res["replicates"] == 3 and rc in (0, 1)
    assert res["merged_from"] == [str(pc), str(pa)] and res["sizes"]["heap"] == "metres"
    vals = dens(ra, "r_half") + dens(rb, "r_half")
    q = res["quantities"]["bulk_density_kg_m3"]
    assert q["r_half"]["values"] == vals and q["r_half"]["mean"] == pytest.approx(np.mean(vals))
    assert q["r_half"]["std"] == pytest.approx(np.std(vals, ddof=1))
    assert (pooled / "coarse_graining.png").stat().st_size > 1000
    # a study of another box does not pool, nor does a merge without --out
    rb["sizes"]["box_d"] = [12, 10]
    pd = tmp_path / "d.json"
    pd.write_text(json.dumps(rb))
    bad = tmp_path / "bad"
    assert main(["--merge", str(pa), str(pd), "--out", str(bad)]) == 2
    assert "merge.sizes" in capsys.readouterr().err and not bad.exists()
    assert main(["--merge", str(pa), str(pc)]) == 2
    assert "out: required" in capsys.readouterr().err


def test_cli_pour_in_metres_keeps_the_outlet(taichi_runtime, tmp_path):
    """--pour metres: the hopper's outlet width and drop height at r/2 are r's in metres."""
    from coupling.studies.coarse_graining import main

    out = tmp_path / "cg"
    main([str(ROOT / "configs" / "materials" / "dry_sand.yaml"), "--out", str(out), "--size", "tiny",
          "--replicates", "2", "--replicates-r", "3", "--tests", "repose", "--heap-discs", "12", "--pour", "metres"])
    res = json.loads((out / "coarse_graining.json").read_text())
    # --replicates-r: three beds at r, two at r/2, each counted in its own interval
    assert [x["seed"] for x in res["runs"]["r"]] == [1, 2, 3] and len(res["runs"]["r_half"]) == 2
    q = res["quantities"]["repose_deg"]
    assert len(q["r"]["values"]) == 3 and len(q["r_half"]["values"]) == 2
    assert res["replicates_r"] == 3 and res["replicates"] == 2
    r0, r1 = res["runs"]["r"][0]["heap"], res["runs"]["r_half"][0]["heap"]
    assert res["sizes"]["pour"] == "metres"
    assert r1["outlet_width_m"] == pytest.approx(r0["outlet_width_m"])
    assert r1["drop_height_m"] == pytest.approx(r0["drop_height_m"])


def test_cli_heap_in_diameters_keeps_the_discs_and_the_repose_cases_read_their_own_heap(taichi_runtime, tmp_path):
    """--heap diameters: the same discs at both radii, so the heap at r/2 stands about half as high in
    metres; the validation's two repose cases each read only a study of their own heap."""
    from coupling.studies.coarse_graining import main
    from coupling.studies.validation.convergence import coarse_graining
    from coupling.studies.validation.runner import Context

    out = tmp_path / "cg"
    main([str(ROOT / "configs" / "materials" / "dry_sand.yaml"), "--out", str(out), "--size", "tiny",
          "--replicates", "2", "--tests", "repose", "--heap-discs", "16", "--heap", "diameters"])
    path = out / "coarse_graining.json"
    res = json.loads(path.read_text())
    assert res["sizes"]["heap"] == "diameters" and res["sizes"]["heap_discs_r_half"] == 16
    assert [x["heap"]["n_discs"] for k in ("r", "r_half") for x in res["runs"][k]] == [16] * 4
    h0 = np.mean([x["heap"]["height_m"] for x in res["runs"]["r"]])
    h1 = np.mean([x["heap"]["height_m"] for x in res["runs"]["r_half"]])
    assert 0.3 < h1 / h0 < 0.7
    # heaps this small do not measure an angle: give the stored runs angles and judge them again
    for k, vals in (("r", (20.0, 21.0)), ("r_half", (20.5, 21.5))):
        for x, v in zip(res["runs"][k], vals):
            x["heap"]["mean_deg"] = v
    path.write_text(json.dumps(res))
    assert main(["--reanalyse", str(path)]) in (0, 1)
    res = json.loads(path.read_text())
    ctx = Context(quick=True, fig_dir=tmp_path, work_dir=tmp_path, options={"coarse_graining_json": str(path)},
                  log=lambda s: None)
    got = coarse_graining(ctx)
    grains, metres = got["convergence.coarse_graining_repose_grains"], got["convergence.coarse_graining_repose"]
    lo, hi = res["quantities"]["repose_deg"]["diff_ci95"]
    assert grains.value == pytest.approx(max(abs(lo), abs(hi))) and grains.run["sizes"]["heap"] == "diameters"
    assert isinstance(metres, RuntimeError) and "held in metres" in str(metres)
    # a study written before --heap existed (no sizes.heap) was a heap held in metres
    del res["sizes"]["heap"]
    path.write_text(json.dumps(res))
    got = coarse_graining(ctx)
    assert got["convergence.coarse_graining_repose"].value == pytest.approx(grains.value)
    assert isinstance(got["convergence.coarse_graining_repose_grains"], RuntimeError)


@pytest.mark.parametrize("args, key", [
    (["--replicates", "1"], "replicates"),
    (["--size", "huge"], "size"),
    (["--cohesion-exponent", "9"], "cohesion_exponent"),
    (["--tests", "repose,sieve"], "tests"),
    (["--heap-discs", "5"], "heap_discs"),
    (["--box-diameters", "2", "30"], "box_diameters"),
    (["--pour", "furlongs"], "pour"),
    (["--heap", "acres"], "heap"),
    (["--replicates-r", "1"], "replicates_r"),
    (["--first-seed", "0"], "first_seed"),
])
def test_cli_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, args, key):
    from coupling.studies.coarse_graining import main

    out = tmp_path / "cg"
    assert main([str(ROOT / "configs" / "materials" / "dry_sand.yaml"), "--out", str(out), *args]) == 2
    assert key in capsys.readouterr().err
    assert not out.exists()


def test_cli_missing_material_exits_2(tmp_path, capsys):
    from coupling.studies.coarse_graining import main

    out = tmp_path / "cg"
    assert main([str(tmp_path / "nope.yaml"), "--out", str(out)]) == 2
    assert "does not exist" in capsys.readouterr().err and not out.exists()
