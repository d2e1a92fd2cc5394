"""``bed.material: NAME`` (issues 15 and 18): a coupled bed takes its contact law, solid density and
radius spread from the materials library, scaled to the bed's disc radius and the bucket's width by
the material's coarse-graining rule; the config may not set them twice; the summary records the law
the DEM ran, and the DEM's own laws are the ones the material gives."""
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from coupling.core.bed_generation import make_simulation
from coupling.core.bed_spec import DEPTH_TOLERANCE, bed_contact, place_bed
from coupling.core.config import ConfigError, load_config, physics_digest, resolved_dict, validate
from coupling.core.material import load_material
from coupling.run import main

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
DEM_CONTACT = ("k_n_N_m", "restitution", "friction", "k_t_ratio", "rolling_friction")


def _material_config(tmp_path, material="common_earth", duration_s=0.3, **bed):
    """configs/smoke_physical.yaml with its contact keys replaced by ``bed.material``."""
    raw = yaml.safe_load((CONFIGS / "smoke_physical.yaml").read_text())
    raw["mechanism"]["config"] = str(CONFIGS / raw["mechanism"]["config"])
    for k in DEM_CONTACT:
        raw["dem"].pop(k, None)
    raw["bed"].pop("radius_spread", None)
    raw["bed"].pop("solid_density_kg_m3", None)
    raw["bed"].update(material=material, **bed)
    raw["run"]["duration_s"] = duration_s
    raw["checkpoint"]["interval_s"] = None
    raw["output"].update(plots=False, gif=False)
    p = tmp_path / "material_dig.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


def test_the_bed_law_is_the_material_scaled_by_its_rule(tmp_path):
    cfg, _ = load_config(_material_config(tmp_path))
    mat = load_material("common_earth")
    t, r = 3.4, cfg.bed.disc_radius_m                      # thickness (bucket width), disc radius (m)
    law = bed_contact(cfg, t)
    s = r / mat.coarse_graining.reference_radius_m
    # the 2-D rule: k_n per metre of depth does not scale with r, the cohesive pull scales as r
    assert law["k_n_N_m"] == pytest.approx(t * mat.contact.k_n_N_m)
    assert law["cohesion_N"] == pytest.approx(t * mat.contact.cohesion_N * s) and s == pytest.approx(8.0)
    assert law["friction"] == mat.contact.friction and law["wall_friction"] == mat.contact.wall_friction
    assert law["rolling_friction"] == mat.contact.rolling_friction
    assert law["solid_density_kg_m3"] == mat.contact.solid_density_kg_m3
    assert law["radius_spread"] == mat.bed.radius_spread
    spec = place_bed(cfg, -7.0, 52.0, -1.0, t, 9.81)
    assert spec.k_n_N_m == law["k_n_N_m"] and spec.cohesion_N == law["cohesion_N"]
    assert spec.density_kg_m3 == law["solid_density_kg_m3"] and spec.material == "common_earth"


def test_the_dem_runs_the_material_laws(tmp_path, taichi_runtime):
    import taichi_dem as td

    cfg, _ = load_config(_material_config(tmp_path))
    spec = place_bed(cfg, -7.0, 52.0, -1.0, 3.4, 9.81)
    sim = make_simulation(td, spec)
    assert sim.law.cohesion_N == pytest.approx(spec.cohesion_N) and spec.cohesion_N > 0
    assert sim.law.friction == spec.friction and sim.law.k_n == spec.k_n_N_m
    # disc-wall and disc-bucket contacts: the material's wall friction and no cohesion
    assert sim.wall_law.friction == spec.wall_friction != spec.friction
    assert sim.wall_law.cohesion_N == 0.0


def test_a_config_without_material_keeps_its_bed_keys():
    raw = yaml.safe_load((CONFIGS / "bench.yaml").read_text())
    cfg = validate(raw)
    spec = place_bed(cfg, -7.0, 52.0, -1.0, 3.4, 9.81)
    assert spec.material is None and spec.cohesion_N == 0.0 and spec.wall_friction is None
    assert spec.k_n_N_m == float(raw["dem"]["k_n_N_m"]) and spec.friction == float(raw["dem"]["friction"])
    # the fields added for materials stay out of the cache key at their defaults (older beds keep
    # their keys: the key of the fields there were before), and a cohesion gets a bed of its own
    import hashlib
    from dataclasses import asdict, replace

    from coupling.core.bed_spec import BED_FORMAT
    old = {k: v for k, v in asdict(spec).items()
           if k not in ("cohesion_N", "wall_friction", "material", "cohesion_range_m",
                            "bond_strength_N", "bond_shear_strength_N", "clump_members", "aim_depth_m")}
    old["format"] = BED_FORMAT
    assert spec.key() == hashlib.sha256(json.dumps(old, sort_keys=True).encode()).hexdigest()[:20]
    assert spec.key() != replace(spec, cohesion_N=1.0).key()
    assert replace(spec, cohesion_N=1.0).key() != replace(spec, cohesion_N=1.0, cohesion_range_m=1e-3).key()


@pytest.mark.parametrize("key", [f"dem.{k}" for k in DEM_CONTACT] + ["bed.solid_density_kg_m3", "bed.radius_spread"])
def test_setting_a_material_key_twice_is_refused_naming_it(tmp_path, key):
    with pytest.raises(ConfigError) as e:
        value = {"dem.k_n_N_m": 1e6, "bed.solid_density_kg_m3": 2000.0}.get(key, 0.3)   # each valid alone
        load_config(_material_config(tmp_path), [f"{key}={value}"])
    assert any(line.startswith(f"{key}: also set by bed.material") for line in e.value.errors)


def test_bad_materials_are_refused_with_the_key(tmp_path):
    with pytest.raises(ConfigError) as e:
        load_config(_material_config(tmp_path, material="no_such_soil"))
    assert e.value.errors[0].startswith("bed.material: material file") and "common_earth" in e.value.errors[0]
    clump = yaml.safe_load((CONFIGS / "materials" / "gravel.yaml").read_text())
    clump["shape"] = {"kind": "clump", "members": [[-0.4, 0.0, 0.7], [0.4, 0.0, 0.7]]}
    (tmp_path / "clumpy.yaml").write_text(yaml.safe_dump(clump))
    import taichi_dem as td

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(td.Simulation, "add_clumps", None, raising=False)      # an engine without clumps
        with pytest.raises(ConfigError) as e:
            load_config(_material_config(tmp_path, material="clumpy.yaml"))    # relative to the config
    assert e.value.errors[0].startswith("bed.material: shape.kind: 'clump' needs taichi_dem.Simulation.add_clumps")
    load_config(_material_config(tmp_path, material="clumpy.yaml"))          # this engine builds clumps


def test_the_resolved_config_reruns_and_the_digest_follows_the_file(tmp_path):
    mine = yaml.safe_load((CONFIGS / "materials" / "dry_sand.yaml").read_text())
    (tmp_path / "dry_sand.yaml").write_text(yaml.safe_dump(mine))
    cfg, d = load_config(_material_config(tmp_path, material="dry_sand.yaml"))
    assert Path(cfg.bed.material) == (tmp_path / "dry_sand.yaml").resolve()
    res = resolved_dict(cfg, d)
    assert "friction" not in res["dem"] and "radius_spread" not in res["bed"]
    again = validate(res)                      # re-runnable as written, no key set twice
    from coupling.core.config import check_material
    check_material(again)
    before = physics_digest(cfg)
    mine["contact"]["friction"] = mine["contact"]["friction"] + 0.1
    (tmp_path / "dry_sand.yaml").write_text(yaml.safe_dump(mine))
    assert physics_digest(cfg) != before       # a changed material file is a changed run


def test_a_coupled_dig_on_a_material_file_records_its_law(tmp_path, taichi_runtime, run_killed_after):
    # common earth as the library states it, but with the bench's stiffness per metre of depth
    # (5e7 N/m over the 3.4 m bucket): the library's uncalibrated 1e6 N/m lets 0.16 m discs dropped
    # from the lattice sink into the floor
    # and contact bonds, which the settled bed gets before the bucket arrives
    raw = yaml.safe_load((CONFIGS / "materials" / "common_earth.yaml").read_text())
    raw["contact"]["k_n_N_m"] = 1.5e7
    raw["contact"]["bond_strength_N"] = 200.0
    (tmp_path / "stiff_earth.yaml").write_text(yaml.safe_dump(dict(raw, name="stiff_earth")))
    out = tmp_path / "run"
    cfg_path = _material_config(tmp_path, material="stiff_earth.yaml", duration_s=0.6)
    assert main([str(cfg_path), "--out", str(out), "--quiet", "--set", f"bed.cache_dir={tmp_path / 'beds'}"]) == 0
    s = json.loads((out / "summary.json").read_text())
    mat = load_material(tmp_path / "stiff_earth.yaml")
    bc = s["bed_contact"]
    assert bc["material"] == "stiff_earth" and s["status"] == "ok"
    assert bc["cohesion_N"] == pytest.approx(bc["thickness_m"] * mat.contact.cohesion_N
                                             * bc["disc_radius_m"] / mat.coarse_graining.reference_radius_m)
    assert bc["bond_strength_N"] == pytest.approx(bc["thickness_m"] * 200.0
                                                  * bc["disc_radius_m"] / mat.coarse_graining.reference_radius_m)
    # every touching pair of the settled bank was bonded (1.4 contacts per disc here: rattlers have none)
    # and the bonds left are the ones the bucket did not break
    assert s["dem_bonds_made"] > s["n_discs"] and 0 < s["dem_bonds_left"] <= s["dem_bonds_made"]
    # the bed settled at the material's density: bulk = area fraction x solid density (0.75-0.91)
    assert 0.75 < s["bed_bulk_density_kg_m3"] / mat.contact.solid_density_kg_m3 < 0.91
    from coupling.core.resolution_rule import RESOLVED_DEPTH_IN_DIAMETERS
    assert s["resolved_depth_in_diameters"] == RESOLVED_DEPTH_IN_DIAMETERS
    # killed after its checkpoint and resumed, the run ends with the same bank: the bonds made are
    # the settled bed's (not those intact at the checkpoint) and the same ones are left
    killed = tmp_path / "killed"
    argv = [str(cfg_path), "--out", str(killed), "--quiet", "--set", f"bed.cache_dir={tmp_path / 'beds'}",
            "--set", "checkpoint.interval_s=0.2"]
    assert run_killed_after(0.3, argv) == 130          # after the checkpoint at 0.2 s, before the next
    assert main(argv + ["--resume"]) == 0
    r = json.loads((killed / "summary.json").read_text())
    assert (r["dem_bonds_made"], r["dem_bonds_left"]) == (s["dem_bonds_made"], s["dem_bonds_left"])
    assert r["final_payload_kg"] == pytest.approx(s["final_payload_kg"], rel=1e-9, abs=1e-9)


def test_a_bridged_material_reaches_the_dem_scaled_as_a_length(tmp_path, taichi_runtime):
    import taichi_dem as td

    raw = yaml.safe_load((CONFIGS / "materials" / "common_earth.yaml").read_text())
    raw["contact"]["cohesion_range_m"] = 0.001              # at the file's 10 mm reference radius
    mat_path = tmp_path / "bridged_earth.yaml"
    mat_path.write_text(yaml.safe_dump(raw))
    cfg, _ = load_config(_material_config(tmp_path, material=str(mat_path)))
    spec = place_bed(cfg, -7.0, 52.0, -1.0, 3.4, 9.81)
    s = cfg.bed.disc_radius_m / load_material(mat_path).coarse_graining.reference_radius_m
    assert spec.cohesion_range_m == pytest.approx(0.001 * s)
    sim = make_simulation(td, spec)
    assert sim.law.cohesion_range_m == pytest.approx(0.001 * s) and sim.wall_law.cohesion_range_m == 0.0
    assert sim.skin > sim.law.cohesion_range_m


def test_a_coupled_dig_on_a_clump_material(tmp_path, taichi_runtime):
    # the coupled bed of a clump material is made of its clumps: every disc a member, the template's
    # members per clump, settled at the material's density, and the dig runs on it
    import taichi_dem as td

    raw = yaml.safe_load((CONFIGS / "materials" / "dry_sand_clumps.yaml").read_text())
    raw["contact"]["k_n_N_m"] = 1.5e7                  # the bench's stiffness per metre (see above)
    (tmp_path / "stiff_clumps.yaml").write_text(yaml.safe_dump(dict(raw, name="stiff_clumps")))
    out = tmp_path / "run"
    cfg_path = _material_config(tmp_path, material="stiff_clumps.yaml", duration_s=1.2)
    assert main([str(cfg_path), "--out", str(out), "--quiet", "--set", f"bed.cache_dir={tmp_path / 'beds'}"]) == 0
    s = json.loads((out / "summary.json").read_text())
    bc = s["bed_contact"]
    assert bc["shape"] == "clump" and bc["clump_members"] == raw["shape"]["members"]
    (bed_sim,) = (tmp_path / "beds").glob("*/bed.sim")
    sim = td.Simulation.load(bed_sim)
    k = len(raw["shape"]["members"])
    assert sim.n_clumps > 50 and sim.n_discs == k * sim.n_clumps == s["n_discs"]
    assert np.all(sim.clump_of_disc() >= 0)
    # mass: each clump is rho times its union's area (overlaps once) times the thickness
    area = td.clump_geometry(np.asarray(raw["shape"]["members"]) * bc["disc_radius_m"])["area_m2"]
    sizes = np.sqrt(sim.clump_masses() / (bc["solid_density_kg_m3"] * area * bc["thickness_m"]))
    spread = bc["radius_spread"]
    assert sizes.min() > 1 - spread - 1e-9 and sizes.max() < 1 + spread + 1e-9
    assert 0.6 < s["bed_bulk_density_kg_m3"] / bc["solid_density_kg_m3"] < 0.91
    # the looser lattice of clumps is filled higher, so the bed settles to about the depth asked for
    # (the discs' settled / filled ratio times the lattice's area fraction of clumps over discs)
    x0, floor, x1, surface = np.load(out / "bed_initial.npz")["bed_box_m"]
    assert surface - floor == pytest.approx(yaml.safe_load(cfg_path.read_text())["bed"]["depth_m"], rel=0.1)
    # the teeth reached the clumps, and the overlaps are contacts' (the members' own overlap is not one)
    assert s["teeth_engaged_time_s"] > 0.0 and s["peak_cutting_resistance_N"] > 0.0
    assert 0.0 < s["max_overlap_ratio"] < 0.3


def test_a_coupled_bed_builds_its_clumps_at_the_materials_spacing(tmp_path):
    # shape.spacing (the calibration search's shape parameter) reaches the coupled bed: its spec
    # carries the template's offsets times the spacing, the radii as written
    raw = yaml.safe_load((CONFIGS / "materials" / "dry_sand_clumps.yaml").read_text())
    raw["shape"]["spacing"] = 1.3
    (tmp_path / "spaced.yaml").write_text(yaml.safe_dump(dict(raw, name="spaced")))
    cfg, _ = load_config(_material_config(tmp_path, material="spaced.yaml"))
    spec = place_bed(cfg, -7.0, 52.0, -1.0, 3.4, 9.81)
    np.testing.assert_allclose(np.asarray(spec.clump_members),
                               [[1.3 * dx, 1.3 * dy, r] for dx, dy, r in raw["shape"]["members"]], rtol=1e-12)


def test_the_calibrated_soil_bench_is_the_bench_on_its_material():
    # configs/bench_common_earth.yaml: the bench's machine, drive, schedule and bed box, with the
    # bed's contact law, density, spread and shape from the calibrated common_earth_clumps, scaled
    # to its size by the material's coarse-graining rule
    cfg, _ = load_config(CONFIGS / "bench_common_earth.yaml")
    bench, _ = load_config(CONFIGS / "bench.yaml")
    assert cfg.bed.material == "common_earth_clumps"
    for sec in ("schedule", "mechanism", "run", "coupling"):
        mine, theirs = getattr(cfg, sec).model_dump(), getattr(bench, sec).model_dump()
        # the run digs on for longer: the cemented earth bites shallower, and the cut reaches the
        # resolution rule's depth (15 diameters, coupling.core.resolution_rule) after the bench's 2.5 s
        skip = ("name", "duration_s")
        assert {k: v for k, v in mine.items() if k not in skip} == {k: v for k, v in theirs.items() if k not in skip}, sec
    assert cfg.run.duration_s > bench.run.duration_s
    for k in ("disc_radius_m", "length_m", "depth_m", "behind_teeth_m", "surface_gap_m", "headroom_m"):
        assert getattr(cfg.bed, k) == getattr(bench.bed, k), k
    mat = load_material("common_earth_clumps")
    assert mat.calibrated.repose_deg is not None          # a calibrated soil, not a starting point
    t = 3.4
    spec = place_bed(cfg, -7.0, 52.0, -1.0, t, 9.81)
    s = cfg.bed.disc_radius_m / mat.coarse_graining.reference_radius_m
    assert spec.k_n_N_m == pytest.approx(t * mat.contact.k_n_N_m)
    assert spec.bond_strength_N == pytest.approx(t * mat.contact.bond_strength_N * s)
    assert spec.cohesion_N == pytest.approx(t * mat.contact.cohesion_N * s)
    assert spec.friction == mat.contact.friction and spec.rolling_friction == mat.contact.rolling_friction
    assert spec.density_kg_m3 == mat.contact.solid_density_kg_m3
    assert [list(m) for m in spec.clump_members] == [list(m) for m in mat.shape.members]


def test_a_settled_bed_off_its_depth_or_its_materials_density_is_named():
    # the settled bed against bed.depth_m (5 %) and against the material's bulk-density target
    # (its own tolerance): the numbers the sixteenth session's bench_common_earth bed settled to
    from coupling.core.bed_spec import settled_bed_warnings

    cfg, _ = load_config(CONFIGS / "bench_common_earth.yaml")
    spec = place_bed(cfg, -7.0, 52.0, -1.0, 3.4, 9.81)
    t = load_material("common_earth_clumps").targets.bulk_density_kg_m3
    asked = cfg.bed.depth_m
    assert settled_bed_warnings(cfg, spec, spec.floor_y_m + asked, t.value) == []
    assert settled_bed_warnings(cfg, spec, spec.floor_y_m + 0.96 * asked, t.value + 0.99 * t.tolerance) == []
    (w,) = settled_bed_warnings(cfg, spec, spec.floor_y_m + 1.28, t.value)
    assert w.startswith("bed.depth_m:") and "1.28 m deep" in w and "-15 %" in w
    (w,) = settled_bed_warnings(cfg, spec, spec.floor_y_m + asked, 1794.0)
    assert w.startswith("bed.material:") and "1794 kg/m^3" in w and "+5.2 %" in w
    # a bed without a material is judged on its depth alone
    bench, _ = load_config(CONFIGS / "bench.yaml")
    bspec = place_bed(bench, -7.0, 52.0, -1.0, 3.4, 9.81)
    assert settled_bed_warnings(bench, bspec, bspec.floor_y_m + bench.bed.depth_m, 1.0e4) == []
    (w,) = settled_bed_warnings(bench, bspec, bspec.floor_y_m + 0.5 * bench.bed.depth_m, 1.0e4)
    assert w.startswith("bed.depth_m:") and "-50 %" in w


def test_a_clump_bed_that_settles_off_its_depth_is_filled_once_more():
    # bed_generation.clump_refill: the fill height scaled by aimed / settled depth when the clumps
    # settle more than 5 % off it; never for discs, nor past the domain's top
    from dataclasses import replace

    from coupling.core.bed_generation import clump_refill
    from coupling.core.bed_spec import aimed_depth_m

    cfg, _ = load_config(CONFIGS / "bench_common_earth.yaml")
    spec = place_bed(cfg, -7.0, 52.0, -1.0, 3.4, 9.81)
    aim = aimed_depth_m(spec)
    assert aim == pytest.approx(cfg.bed.depth_m)
    assert clump_refill(spec, spec.floor_y_m + 0.97 * aim) is None
    again, off = clump_refill(spec, spec.floor_y_m + 0.85 * aim)
    assert off == pytest.approx(-0.15)
    assert again.fill_height_m == pytest.approx(spec.fill_height_m / 0.85)
    assert again.wall_height_m == pytest.approx(again.fill_height_m + 0.5)
    assert aimed_depth_m(again) == pytest.approx(cfg.bed.depth_m)     # still aims to land on depth_m
    assert again.key() != spec.key() and replace(again, fill_height_m=spec.fill_height_m,
                                                 wall_height_m=spec.wall_height_m) == spec
    low = replace(spec, domain_m=(spec.domain_m[0], (spec.domain_m[1][0], spec.floor_y_m + spec.fill_height_m + 0.6)))
    assert clump_refill(low, spec.floor_y_m + 0.85 * aim) is None             # no room above
    bench, _ = load_config(CONFIGS / "bench.yaml")
    discs = place_bed(bench, -7.0, 52.0, -1.0, 3.4, 9.81)
    assert clump_refill(discs, discs.floor_y_m + 0.5 * aimed_depth_m(discs)) is None


def test_the_calibration_box_packs_as_the_coupled_bed(tmp_path, taichi_runtime):
    # docs/CALIBRATION.md, "Bulk density": the calibration's density box settles as the coupled bed
    # does (a free fall from the lattice), so a material's calibrated bulk density is the density
    # its coupled bed packs at. The low-friction two-disc clumps of common_earth_clumps are where the
    # old quench-settled box parted most from the bed (area fraction 0.763 against 0.832)
    import taichi_dem as td

    from coupling.core.bed import get_bed
    from coupling.studies.calibration.density import bulk_density, interior_window
    from coupling.studies.validation.dem import area_fraction

    mat = load_material("common_earth_clumps")
    r = mat.bed.radius_m
    cfg_path = _material_config(tmp_path, material="common_earth_clumps", disc_radius_m=r,
                                length_m=0.6, depth_m=0.25, behind_teeth_m=0.3, headroom_m=0.8)
    cfg, _ = load_config(cfg_path)
    spec = place_bed(cfg, 0.0, 0.0, 1.0, 1.0, 9.81)
    bed = get_bed(td, spec, tmp_path / "beds")
    a = bed.arrays()
    x, rad = a["x_m"], a["radius_m"]
    # bed_generation.fill_by_mass: the fill holds the mass of a 0.25 m bed at the calibrated bulk
    # density, so the clumps settle within the depth tolerance at once (the disc ratio's aim settled
    # this material 13-15 % short and filled it twice)
    assert spec.aim_depth_m == pytest.approx(0.25)
    assert bed.surface_y_m - spec.floor_y_m == pytest.approx(0.25, rel=DEPTH_TOLERANCE)
    assert json.loads((bed.folder / "meta.json").read_text())["refill_height_m"] is None
    # measured as the box is: 4 r inside the walls, the floor and the median surface
    window, _ = interior_window(x, rad, r, spec.x_min_m, spec.x_max_m, spec.floor_y_m)
    phi_bed = area_fraction(x, rad, window, n_side=400)
    # the calibration's quick box (20 x 15 diameters) on two beds; they scatter by about 0.5 %
    phi_box = [bulk_density(mat, width_m=0.4, height_m=0.3, seed=k)["area_fraction"] for k in (1, 2)]
    # within the bulk-density tolerance of issue 15 (3 %); this bed packs 2 % looser than the box
    # (0.816 against 0.831); the quench-settled box (0.763) lay 6.5 % below it
    assert phi_bed == pytest.approx(np.mean(phi_box), rel=0.03)
