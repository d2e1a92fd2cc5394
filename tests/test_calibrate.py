"""Soil calibration tests (coupling.studies.calibration) and ``python -m coupling.calibrate``: the fits
against closed forms, the shear box against itself, compression and density against lattices, the CLI
and the material schema.  DEM cases are small (100-400 discs, seconds each)."""
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from coupling.core.config import ConfigError
from coupling.core.material import LIBRARY, MaterialSpec, load_material, with_contact

ROOT = Path(__file__).resolve().parents[1]


def material(**contact) -> MaterialSpec:
    return with_contact(MaterialSpec(name="test"), **contact)


# ------------------------------------------------------------------ fits (no DEM)
def test_mohr_coulomb_exact_line():
    from coupling.studies.calibration.shear import mohr_coulomb

    s = np.array([5e3, 1e4, 2e4, 4e4])
    f = mohr_coulomb(s, 3000.0 + s * math.tan(math.radians(31.0)))
    assert f["cohesion_Pa"] == pytest.approx(3000.0, abs=1e-6)
    assert f["friction_angle_deg"] == pytest.approx(31.0, abs=1e-9)
    assert f["cohesion_se_Pa"] < 1e-6 and f["friction_angle_se_deg"] < 1e-9


def test_mohr_coulomb_line_through_the_origin():
    """c = 0 fit: exact on a cohesionless line; on a cohesive one it is the no-intercept least squares
    b0 = sum(s t) / sum(s^2), steeper than the free fit's slope, with s_b0 = sqrt(SSR0 / (n - 1) / sum(s^2))."""
    from coupling.studies.calibration.shear import mohr_coulomb

    s = np.array([5e3, 1e4, 2e4])
    f = mohr_coulomb(s, s * math.tan(math.radians(33.0)))
    assert f["friction_angle_origin_deg"] == pytest.approx(33.0, abs=1e-9)
    assert f["friction_angle_origin_se_deg"] < 1e-9
    t = 1500.0 + s * math.tan(math.radians(30.0))
    f = mohr_coulomb(s, t)
    b0 = np.sum(s * t) / np.sum(s * s)
    se = math.sqrt(np.sum((t - b0 * s) ** 2) / 2 / np.sum(s * s))
    assert f["friction_angle_origin_deg"] == pytest.approx(math.degrees(math.atan(b0)), rel=1e-12)
    assert f["friction_angle_origin_deg"] > f["friction_angle_deg"] == pytest.approx(30.0, abs=1e-9)
    assert f["friction_angle_origin_se_deg"] == pytest.approx(math.degrees(se / (1 + b0 * b0)), rel=1e-12)


def test_mohr_coulomb_standard_errors_closed_form():
    """Ordinary least squares: s^2 = SSR / (n - 2), se_b = s / sqrt(Sxx), se_c = s sqrt(1/n + mean^2 / Sxx)
    (e.g. Montgomery & Runger, Applied Statistics, Sec. 11-4); se_phi = se_b / (1 + b^2) rad."""
    from coupling.studies.calibration.shear import mohr_coulomb

    rng = np.random.default_rng(4)
    s = np.array([5e3, 1e4, 2e4, 3e4, 4e4])
    t = 2000.0 + 0.6 * s + rng.normal(0.0, 400.0, s.size)
    f = mohr_coulomb(s, t)
    n, sm = s.size, s.mean()
    sxx = np.sum((s - sm) ** 2)
    b = np.sum((s - sm) * (t - t.mean())) / sxx
    c = t.mean() - b * sm
    sd = math.sqrt(np.sum((t - c - b * s) ** 2) / (n - 2))
    assert f["slope"] == pytest.approx(b, rel=1e-12)
    assert f["cohesion_Pa"] == pytest.approx(c, rel=1e-9)
    assert f["slope_se"] == pytest.approx(sd / math.sqrt(sxx), rel=1e-9)
    assert f["cohesion_se_Pa"] == pytest.approx(sd * math.sqrt(1.0 / n + sm ** 2 / sxx), rel=1e-9)
    assert f["friction_angle_se_deg"] == pytest.approx(math.degrees(sd / math.sqrt(sxx) / (1 + b * b)), rel=1e-9)
    # the recovered values lie within a few standard errors of the truth (2000 Pa, atan 0.6)
    assert abs(f["cohesion_Pa"] - 2000.0) < 4 * f["cohesion_se_Pa"]
    assert abs(f["friction_angle_deg"] - math.degrees(math.atan(0.6))) < 4 * f["friction_angle_se_deg"]
    with pytest.raises(ValueError):
        mohr_coulomb(s[:2], t[:2])


@pytest.mark.parametrize("left_deg, right_deg", [(30.0, 20.0), (12.0, 38.0)])
def test_flank_fit_recovers_slopes_of_discs_on_lines(left_deg, right_deg):
    """Discs of radius r laid with their tops on two straight flanks meeting at a peak: both fitted
    angles equal the lines' (to the bin discretisation)."""
    from coupling.studies.calibration.scene import fit_flanks
    from coupling.studies.validation.dem import surface_height

    r, hpk = 0.005, 0.3
    xl, xr = -hpk / math.tan(math.radians(left_deg)), hpk / math.tan(math.radians(right_deg))
    xs = np.arange(xl, xr, 0.5 * r)
    top = np.where(xs < 0, hpk + xs * math.tan(math.radians(left_deg)), hpk - xs * math.tan(math.radians(right_deg)))
    pos = np.c_[xs, top - r]
    # a filled interior below the surface discs, which must not change the profile
    inner = np.c_[xs, 0.5 * (top - r)]
    f = fit_flanks(*surface_height(np.r_[pos, inner], np.full(2 * len(xs), r), xl, xr, 2 * r))
    assert f["left"]["angle_deg"] == pytest.approx(left_deg, abs=0.5)
    assert f["right"]["angle_deg"] == pytest.approx(right_deg, abs=0.5)
    assert f["mean_deg"] == pytest.approx(0.5 * (left_deg + right_deg), abs=0.5)


def test_inertial_number_formula():
    from coupling.studies.calibration.scene import inertial_number

    assert inertial_number(2.0, 0.01, 2500.0, 1e4) == pytest.approx(2.0 * 0.01 * math.sqrt(0.25))


# ------------------------------------------------------------------ shear box against itself
SHEAR = dict(length_m=0.48, height_m=0.16, travel_d=8.0, inertial=5e-3, seed=2)


@pytest.fixture(scope="module")
def shear_runs(taichi_runtime):
    from coupling.studies.calibration.shear import shear_box

    mat = material()
    runs = {mu: shear_box(mat, 1e4, law_over={"friction": mu}, **SHEAR) for mu in (0.0, 0.1, 0.2)}
    runs["long"] = shear_box(mat, 1e4, law_over={"friction": 0.2}, **dict(SHEAR, length_m=0.72))
    return runs


def test_shear_box_frictionless_discs_low_angle(shear_runs):
    """Frictionless discs shear at a small but positive macroscopic friction, mu* about 0.1
    (phi about 6 deg: Peyneau & Roux, PRE 78, 011307, 2008, for frictionless spheres; 2-D disc packings
    alike): the residual angle lies between 1 and 15 deg, far below frictional discs'."""
    r = shear_runs[0.0]
    phi = math.degrees(math.atan(r["residual_ratio"]))
    assert 1.0 < phi < 15.0, phi
    assert r["inertial_number"] <= 5e-3 * 1.001
    assert r["sigma_Pa"].mean() == pytest.approx(1e4, rel=0.05)     # the servo held the normal stress


def test_shear_box_doubling_friction_raises_angle(shear_runs):
    """mu 0.1 -> 0.2 raises the residual angle by more than 2 deg (measured: 14.2 -> 17.8 deg; 2-D disc
    packings' macroscopic friction rises steeply with mu below about 0.3 and then saturates: 0.4 read
    lower than 0.2 in this small box, within its scatter)."""
    lo, hi = shear_runs[0.1]["residual_ratio"], shear_runs[0.2]["residual_ratio"]
    assert shear_runs[0.0]["residual_ratio"] < lo < hi
    assert math.degrees(math.atan(hi)) - math.degrees(math.atan(lo)) > 2.0
    assert shear_runs[0.2]["peak_ratio"] >= hi


def test_shear_box_independent_of_box_length(shear_runs):
    """Boxes 24 and 36 diameters long (8 high, smooth walls) give the same residual tau/sigma within
    0.07 (about 4 deg)."""
    a, b = shear_runs[0.2], shear_runs["long"]
    assert b["n_discs"] > 1.3 * a["n_discs"]
    assert abs(a["residual_ratio"] - b["residual_ratio"]) < 0.07, (a["residual_ratio"], b["residual_ratio"])


# ------------------------------------------------------------------ compression and density on lattices
def _hex(ncol: int, nrow: int, r: float):
    import taichi_dem as td

    x = td.hex_lattice(0.0, 0.0, 2 * r * ncol, 2 * r * (nrow + 2), 2 * r, margin=r)
    ys = np.unique(np.round(x[:, 1], 9))
    x = x[x[:, 1] < ys[nrow - 1] + 1e-9]
    return x, np.full(len(x), r)


@pytest.fixture(scope="module")
def hex_compression(taichi_runtime):
    from coupling.studies.calibration.compression import confined_compression

    r, ncol, nrow = 0.01, 12, 10
    x, rad = _hex(ncol, nrow, r)
    out = {}
    for k_n in (1e6, 2e6):
        out[k_n] = confined_compression(material(k_n_N_m=k_n), width_m=2 * r * ncol, height_m=0.2, positions=x,
                                        radii=rad, gravity_m_s2=0.0, law_over={"friction": 0.5},
                                        stresses_Pa=(1e3, 2e4), n_steps=3)
    return out, (r, ncol, nrow)


def test_compression_hex_lattice_closed_form(hex_compression):
    """Equal discs on a hexagonal lattice, tangential springs not sliding (mu = 0.5 > k_t / (sqrt 3 k_n)):
    the platen's sigma / strain matches the lattice modulus (sqrt 3 / 4)(3 k_n + k_t) in series with the
    wall contacts (compression.hex_column_modulus) within 6 % (the odd rows' free ends at the side walls)."""
    from coupling.studies.calibration.compression import hex_column_modulus

    res, (r, ncol, nrow) = hex_compression
    k_n = 1e6
    want = hex_column_modulus(k_n, 2.0 / 7.0 * k_n, nrow, r)
    assert res[k_n]["modulus_Pa"] == pytest.approx(want, rel=0.06)
    assert res[k_n]["r2"] > 0.999                 # linear springs: a straight line


def test_compression_modulus_scales_with_k_n(hex_compression):
    res, _ = hex_compression
    assert res[2e6]["modulus_Pa"] / res[1e6]["modulus_Pa"] == pytest.approx(2.0, rel=0.02)


def test_bulk_density_hex_lattice_and_settled_bed(taichi_runtime):
    """A hexagonal lattice of touching equal discs has area fraction pi / (2 sqrt 3) (Thue): the bulk
    density is that times rho_s within 1 %; a settled bed's phi rho_s agrees with the mass of the discs
    counted in the window over its area within 3 %, and lies between 0.7 and the hexagonal bound."""
    from coupling.studies.calibration.density import bulk_density, bulk_density_of, settled_box

    mat = material()
    r, ncol, nrow = 0.01, 20, 20
    x, rad = _hex(ncol, nrow, r)
    sim, _ = settled_box(mat, width_m=2 * r * ncol, height_m=0.4, positions=x, radii=rad, gravity_m_s2=0.0)
    d = bulk_density_of(sim, 2650.0, r, 2 * r * ncol)
    hexphi = math.pi / (2.0 * math.sqrt(3.0))
    assert d["bulk_density_kg_m3"] == pytest.approx(hexphi * 2650.0, rel=0.01)
    b = bulk_density(mat, width_m=0.5, height_m=0.35, seed=3)
    assert b["bulk_density_kg_m3"] == pytest.approx(b["bulk_density_counted_kg_m3"], rel=0.03)
    assert 0.7 < b["area_fraction"] < hexphi


@pytest.mark.parametrize("shape", ["disc", "clump"])
def test_strike_off_levels_a_settled_bed_that_stays_at_rest(taichi_runtime, shape):
    """The compression specimen struck off flush (compression.strike_off): nothing is left above the
    surface's lowest point, the rest is the settled bed's particles where they lay (same mass; for
    clumps the same members, so their centres, angles and sizes were carried over), and resettled in
    the new box they stay where they were: 95 % of the members move by under 0.1 r and none by more
    than 0.5 r (a few grains slide or turn by up to 0.4 r while the contacts' tangential
    springs, lost in the move, build up again; a wrong angle or size would put members up to 0.8 r
    off, overlapping), and the platen then loads the bed with a positive, linear modulus."""
    from coupling.studies.calibration.compression import confined_compression, strike_off
    from coupling.studies.calibration.density import settled_box
    from coupling.studies.validation.dem import surface_height

    extra = {} if shape == "disc" else {"shape": {"kind": "clump", "members": [[-0.4, 0.0, 0.75], [0.4, 0.0, 0.75]]}}
    k_n = 1e6 if shape == "disc" else 4e6        # as the library's clumps: the 20 kPa step needs it
    mat = MaterialSpec.model_validate({"name": "test", "contact": {"friction": 0.5, "rolling_friction": 0.1,
                                                                   "k_n_N_m": k_n}, **extra})
    r, W, H = mat.bed.radius_m, 0.32, 0.24
    sim, _ = settled_box(mat, width_m=W, height_m=H, seed=5)
    p, rr, m = np.asarray(sim.positions()), np.asarray(sim.radii()), np.asarray(sim.masses())
    level = float(np.nanmin(surface_height(p, rr, 0.0, W, 2 * r)[1]))
    if shape == "disc":
        kept = p[:, 1] + rr <= level
    else:
        owner = np.asarray(sim.clump_of_disc())
        kept = np.ones(int(sim.n_clumps), bool)
        kept[owner[p[:, 1] + rr > level]] = False      # clumps with a member above the level ...
        kept = kept[owner]                              # ... go with all their members
    new, cut = strike_off(sim, mat, width_m=W, height_m=H, seed=5)
    q, qr = np.asarray(new.positions()), np.asarray(new.radii())
    assert cut["level_m"] == pytest.approx(level) and 0 < kept.sum() < len(p)
    assert len(q) == kept.sum() and np.allclose(qr, rr[kept])
    assert float(np.asarray(new.masses()).sum()) == pytest.approx(float(m[kept].sum()), rel=1e-9)
    moved = np.hypot(*(q - p[kept]).T)
    assert np.percentile(moved, 95) < 0.1 * r and np.max(moved) < 0.5 * r, (np.percentile(moved, 95) / r,
                                                                            np.max(moved) / r)
    assert np.max(q[:, 1] + qr) <= level + 0.02 * r
    out = confined_compression(mat, width_m=W, height_m=H, sim=new, n_steps=2, flush=False)
    assert out["modulus_Pa"] > 0 and out["r2"] > 0.95


def test_a_hopper_that_arches_is_tapped_until_it_drains(taichi_runtime):
    """moist_sand with a stronger pull (100 N) arches over the 8 d outlet of a 200-disc hopper.
    Untapped, the pour jams with most discs in the hopper, and the hopper, stopped where it is,
    lets the few on the floor come to rest (a moving pose would drag them forever). Tapped (the
    funnel shaken sideways once the flow stalls, repose.TAP_*), the same hopper drains after the
    stall, every disc reaches the heap and it gets an angle on both flanks."""
    from coupling.studies.calibration.repose import TAP_AFTER_S, poured_heap

    mat = with_contact(load_material("moist_sand"), cohesion_N=100.0)
    stuck = poured_heap(mat, n_discs=200, seed=1, tap=False)
    assert stuck["status"].startswith("jammed") and "did not come to rest" not in stuck["status"]
    assert stuck["n_in_heap"] < 100 and math.isnan(stuck["mean_deg"]) and stuck["tapped_at_s"] is None
    tapped = poured_heap(mat, n_discs=200, seed=1)
    assert tapped["status"] == "drained" and tapped["n_in_heap"] == 200
    assert tapped["tapped_at_s"] > TAP_AFTER_S and 0.0 < tapped["mean_deg"] < 90.0


# ------------------------------------------------------------------ the material schema and the CLI
def test_library_names_every_material_file():
    """coupling.core.material.LIBRARY (what the library checks and validation case 8 iterate) is
    exactly the set of files in configs/materials/."""
    assert sorted(LIBRARY) == sorted(p.stem for p in (ROOT / "configs" / "materials").glob("*.yaml"))


# materials whose named parameters were moved off their search's choice and re-verified (--verify)
REFINED_AFTER_SEARCH = {"dry_sand_clumps": ("rolling_friction",)}


@pytest.mark.parametrize("name", LIBRARY)
def test_library_materials_load_with_cited_targets(name):
    m = load_material(name)
    assert m.name == name and m.shape.kind == ("clump" if name.endswith("_clumps") else "disc")
    for k in ("repose_deg", "friction_angle_deg", "residual_friction_angle_deg", "cohesion_Pa",
              "bulk_density_kg_m3", "bulk_stiffness_Pa"):
        t = getattr(m.targets, k)
        assert t is not None and len(t.source) > 20, k
    cal = m.calibrated.model_dump()
    rec = ROOT / "docs" / "img" / "calibration" / f"{name}_search.json"
    if not rec.is_file():
        assert all(v is None for v in cal.values())     # nothing faked: uncalibrated until a search ran
    else:
        # calibrated values come from the record: the search's verified means at its chosen parameters,
        # or, where the material was re-verified as it stands (--verify), that file's means
        search = res = json.loads(rec.read_text())
        ver = rec.with_name(f"{name}_verify.json")
        if ver.is_file():
            v = json.loads(ver.read_text())
            rec_m = MaterialSpec.model_validate(v["material_spec"])   # as validated now (new keys at defaults)
            for sec in ("contact", "shape", "bed", "coarse_graining"):
                assert getattr(rec_m, sec) == getattr(m, sec), sec           # of this very material
            for k, x in v["chosen"].items():
                assert m.searched_value(k) == x, k
            assert "--verify" in cal["measured_by"]
            res = v
        else:
            assert "--search" in cal["measured_by"]
        for k in ("repose_deg", "friction_angle_deg", "residual_friction_angle_deg", "cohesion_Pa",
                  "bulk_density_kg_m3", "bulk_stiffness_Pa"):
            assert cal[k] == pytest.approx(res["measured"][k]["mean"], rel=1e-5), k
        chosen = search["chosen"]
        reset = ("solid_density_kg_m3", "cohesion_N") if ver.is_file() else ()
        # a parameter moved off the search's choice along its response surface, then re-verified as
        # it stands (docs/CALIBRATION.md, "Twenty-first session"): it must be the verified value
        refined = REFINED_AFTER_SEARCH.get(name, ()) if ver.is_file() else ()
        for k, x in chosen.items():
            if k in refined:
                assert m.searched_value(k) != x and m.searched_value(k) == v["chosen"][k], k
            elif k not in reset:
                assert m.searched_value(k) == x, k      # exactly the parameters the search chose
        if reset:
            # re-verified after the density box's reset (docs/CALIBRATION.md, "Bulk density"): rho_s
            # = target / phi_2D of the new box, and cohesion_N scaled with it (the heap's Bond number)
            assert m.contact.cohesion_N * chosen["solid_density_kg_m3"] == pytest.approx(
                chosen["cohesion_N"] * m.contact.solid_density_kg_m3, rel=1e-12)
        if cal["friction_angle_origin_deg"] is not None:     # measured by a re-verification that records it
            assert cal["friction_angle_origin_deg"] == pytest.approx(
                res["measured"]["friction_angle_origin_deg"]["mean"], rel=1e-5)
    assert load_material(ROOT / "configs" / "materials" / f"{name}.yaml") == m
    assert m.targets.cohesion_Pa.value > 0 or m.contact.cohesion_N == 0 or name == "dry_sand"


def test_the_mckyes_reference_takes_the_line_through_the_origin_only_without_cohesive_contacts():
    """cutting_material.strength_of: c = 0 and the peak line through the origin for a material whose
    contacts pull on nothing; the free line's phi and c (a negative intercept as 0) where they do, or
    where the origin's angle was not measured."""
    from coupling.core.material import replace_section, with_contact
    from coupling.studies.validation.cutting_material import strength_of

    m = replace_section(load_material("dry_sand"), "calibrated", friction_angle_deg=26.0, cohesion_Pa=700.0,
                        friction_angle_origin_deg=29.0)
    assert m.contact.cohesion_N == 0.0 and m.contact.bond_strength_N == 0.0
    assert strength_of(m)[:2] == (29.0, 0.0)
    assert strength_of(with_contact(m, cohesion_N=5.0))[:2] == (26.0, 700.0)
    assert strength_of(with_contact(m, bond_strength_N=50.0))[:2] == (26.0, 700.0)
    assert strength_of(replace_section(m, "calibrated", friction_angle_origin_deg=None))[:2] == (26.0, 700.0)
    neg = replace_section(with_contact(m, cohesion_N=5.0), "calibrated", cohesion_Pa=-300.0)
    assert strength_of(neg)[:2] == (26.0, 0.0)


def _bad(tmp_path, change):
    raw = yaml.safe_load((ROOT / "configs" / "materials" / "dry_sand.yaml").read_text())
    change(raw)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


BAD = [
    (lambda d: d["contact"].update(stiffness=1.0), "contact.stiffness: unknown key"),
    (lambda d: d["targets"]["repose_deg"].update(value=95.0), "targets.repose_deg.value"),
    (lambda d: d["targets"]["cohesion_Pa"].update(value=-5.0), "targets.cohesion_Pa.value"),
    (lambda d: d["targets"]["bulk_density_kg_m3"].update(value=0.0), "targets.bulk_density_kg_m3.value"),
    (lambda d: d.update(shape={"kind": "clump", "members": [[0, 0, 1.0], [3.0, 0, 1.0]]}), "shape: members.1"),
    (lambda d: d.update(shape={"kind": "clump", "members": [[0, 0, 1.0]] * 5}), "shape.members"),
    (lambda d: d.update(shape={"kind": "disc", "members": [[0, 0, 1.0], [0.5, 0, 1.0]]}), "shape: members: only for kind: clump"),
    # shape.spacing: the members' offsets times the factor must still overlap; a disc has none to space
    (lambda d: d.update(shape={"kind": "clump", "members": [[-0.4, 0, 0.75], [0.4, 0, 0.75]], "spacing": 2.0}),
     "shape: members.1: does not overlap the clump of member 0 at spacing 2"),
    (lambda d: d.update(shape={"kind": "clump", "members": [[-0.4, 0, 0.75], [0.4, 0, 0.75]], "spacing": 0.0}),
     "shape.spacing"),
    (lambda d: d.update(shape={"kind": "disc", "spacing": 1.2}), "shape: spacing: 1.2 is only for kind: clump"),
    (lambda d: d["search"].update(parameters={"shape.spacing": [0.8, 1.2]}),
     "search.parameters.shape.spacing: only for shape.kind: clump"),
    (lambda d: d.update(shape={"kind": "clump", "members": [[-0.4, 0, 0.75], [0.4, 0, 0.75]]},
                        search=dict(d["search"], parameters={"shape.spacing": [0.8, 2.0]})),
     "search.parameters.shape.spacing: bound 2.0 gives no clump (shape: members.1: does not overlap"),
    (lambda d: d["contact"].update(bond_strength_N=-1.0), "contact.bond_strength_N"),
    (lambda d: d["contact"].update(bond_shear_strength_N=10.0), "bond_shear_strength_N needs bond_strength_N"),
    (lambda d: d["contact"].update(bond_strength_N=10.0, cohesion_range_m=1e-3),
     "contact: bond_strength_N and cohesion_range_m are exclusive"),
]


@pytest.mark.parametrize("change, key", BAD)
def test_bad_material_exits_2_naming_key_and_writes_nothing(tmp_path, change, key, capsys):
    from coupling.calibrate import main

    p = _bad(tmp_path, change)
    out = tmp_path / "out"
    assert main([str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert key in err, err
    assert not out.exists()
    with pytest.raises(ConfigError):
        load_material(p)


def test_clumps_refused_on_an_engine_without_add_clumps(tmp_path, monkeypatch, capsys):
    import taichi_dem as td
    from coupling.calibrate import main

    p = _bad(tmp_path, lambda d: d.update(shape={"kind": "clump", "members": [[0, 0, 1.0], [0.8, 0, 0.8]]}))
    monkeypatch.setattr(td.Simulation, "add_clumps", None, raising=False)     # an engine without clumps
    assert main([str(p), "--out", str(tmp_path / "out")]) == 2
    assert "shape.kind: 'clump' needs taichi_dem.Simulation.add_clumps" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_calibrate_cli_tiny_material_writes_all_keys(taichi_runtime, tmp_path):
    """The CLI end to end at the tiny size, on dry sand with its pre-calibration friction (0.5, rolling
    0.1): at the calibrated 0.85 the tiny box (16 x 8 diameters, I = 1e-2) trips the engine's 0.4 r
    overlap guard at its floor teeth, which the quick and full boxes of the search did not."""
    from coupling.calibrate import main

    out = tmp_path / "cal"
    p = _bad(tmp_path, lambda d: d["contact"].update(friction=0.5, rolling_friction=0.1))
    assert main([str(p), "--out", str(out), "--size", "tiny"]) == 0
    res = json.loads((out / "calibration.json").read_text())
    keys = ("repose_deg", "friction_angle_deg", "residual_friction_angle_deg", "cohesion_Pa",
            "bulk_density_kg_m3", "bulk_stiffness_Pa")
    for k in keys:
        assert isinstance(res[k], float) and math.isfinite(res[k]), k
        assert res["targets"][k]["source"] and isinstance(res["pass"][k], bool), k
    assert 0.0 < res["repose_deg"] < 90.0 and res["bulk_stiffness_Pa"] > 0 and res["bulk_density_kg_m3"] > 0
    assert res["pass"]["bulk_density_kg_m3"] == (abs(res["bulk_density_kg_m3"] - 1510.0) <= 90.0)
    rep = res["tests"]["repose"]
    for method in ("poured_heap", "lifted_cylinder"):
        run = rep[method]["runs"][0]
        assert run["n_discs"] > 20 and run["seed"] == 1 and run["wall_s"] > 0, method
        assert set(run["fit"]) >= {"left", "right", "mean_deg"}
    assert res["repose_status"] and res["tests"]["compression"]["n_discs"] > 50
    sh = res["tests"]["shear"]
    assert len(sh["runs"]) == 3 and all(r["inertial_number"] > 0 and r["n_discs"] > 50 for r in sh["runs"])
    assert "friction_angle_se_deg" in sh["peak"] and "cohesion_se_Pa" in sh["residual"]
    # the peaks' line through the origin: tan(phi_0) = sum(sigma tau) / sum(sigma^2), least squares
    sig, tau = np.asarray(sh["peak"]["sigma_Pa"]), np.asarray(sh["peak"]["tau_Pa"])
    assert res["friction_angle_origin_deg"] == pytest.approx(
        math.degrees(math.atan((sig @ tau) / (sig @ sig))), rel=1e-12)
    assert sh["quasi_static"] is False and sh["inertial_number_max"] > 5e-3      # tiny shears at I = 1e-2
    for f in ("repose.png", "shear.png", "compression.png", "density.png", "repose.json", "shear.json",
              "compression.json"):
        assert (out / f).stat().st_size > 0, f


def test_clump_material_builds_and_settles(taichi_runtime):
    """kind: clump goes through Simulation.add_clumps: two overlapping discs per particle (template in
    units of the radius), a settled bed whose area fraction (of the union of members) is that of a
    loose packing, the mass of the clumps equals rho x union area (the counted density agrees), and
    the bed settles to about the height it was aimed at."""
    import taichi_dem as td

    if not hasattr(td.Simulation, "add_clumps"):
        pytest.skip("this taichi_dem has no add_clumps")
    from coupling.core.material import replace_section
    from coupling.studies.calibration.density import bulk_density

    mat = replace_section(MaterialSpec(name="clumpy"), "shape", kind="clump",
                          members=[[-0.5, 0.0, 0.8], [0.5, 0.0, 0.8]])
    b = bulk_density(mat, width_m=0.3, height_m=0.2, seed=2)
    assert b["n_discs"] % 2 == 0 and b["n_discs"] > 60
    assert 0.6 < b["area_fraction"] < math.pi / (2 * math.sqrt(3))
    assert b["bulk_density_kg_m3"] == pytest.approx(b["bulk_density_counted_kg_m3"], rel=0.05)
    # the loose lattice is spaced by the clumps' bounding circles (fill fraction 0.66 here), and its
    # height is raised by that factor, so the bed settles near the aimed 0.2 m (not at 0.66 of it)
    assert b["surface_m"] == pytest.approx(0.2, rel=0.15)


def test_a_clumps_spacing_reaches_the_engine_and_its_aspect_ratio_is_the_closed_form(taichi_runtime):
    """shape.spacing s multiplies the template's offsets: each clump a calibration scene builds has
    its two members s x 0.8 r apart at its own size, and the clump's aspect ratio is
    (L + 2 r_m) / (2 r_m), the closed form of two equal discs L apart."""
    import taichi_dem as td
    from coupling.core.material import clump_aspect_ratio, replace_section
    from coupling.studies.calibration.scene import add_particles, fill_bed, particle_extent

    tmpl = [[-0.4, 0.0, 0.75], [0.4, 0.0, 0.75]]
    for s in (0.7, 1.0, 1.6):
        mat = replace_section(load_material("dry_sand"), "shape", kind="clump", members=tmpl, spacing=s)
        assert mat.shape.members == tuple(map(tuple, tmpl))               # the template is kept as written
        assert clump_aspect_ratio(mat.shape.member_rows) == pytest.approx((0.8 * s + 1.5) / 1.5, rel=1e-12)
        r0 = mat.bed.radius_m
        sim = td.Simulation(law=mat.law(), wall_law=mat.wall_law(), gravity=(0.0, 0.0), thickness_m=1.0,
                            dt=None, domain=((-0.1, -0.1), (0.4, 0.4)))
        x, rad = fill_bed(mat, 0.0, 0.0, 0.3, 0.3, seed=3)
        add_particles(sim, mat, x[:20], rad[:20], seed=3)
        p, rr = np.asarray(sim.positions()), np.asarray(sim.radii())
        owner = np.asarray(sim.clump_of_disc())
        for c in range(20):
            a, b = np.flatnonzero(owner == c)
            size = rr[a] / (0.75 * r0)                                    # the clump's scale from its member
            assert np.hypot(*(p[a] - p[b])) == pytest.approx(0.8 * s * size * r0, rel=1e-9)
            assert size * particle_extent(mat) * r0 == pytest.approx(rad[c], rel=1e-9)   # fits its cell
    # a disc's aspect ratio is 1; a collinear trimer 2 L + 2 r over 2 r
    assert clump_aspect_ratio([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]) == pytest.approx(1.0)
    assert clump_aspect_ratio([[-0.5, 0.0, 0.6], [0.0, 0.0, 0.6], [0.5, 0.0, 0.6]]) == pytest.approx(2.2 / 1.2)


def test_clump_shear_box_consolidates_to_its_aimed_height(taichi_runtime):
    """The shear box of a clump material (two discs of 0.75 r, 0.8 r apart: fill fraction 0.63 of the
    bounding circle) consolidates near the height it aims at, so its upper half is the box's upper
    half, not one clump above the split (the ninth session's overlap-guard stop), and it shears to
    the end of its travel with tau / sigma in the granular range."""
    from coupling.core.material import replace_section
    from coupling.studies.calibration.shear import shear_box

    mat = replace_section(with_contact(load_material("dry_sand"), friction=0.6, rolling_friction=0.1),
                          "shape", kind="clump", members=[[-0.4, 0.0, 0.75], [0.4, 0.0, 0.75]])
    d = 2.0 * mat.bed.radius_m
    res = shear_box(mat, 5000.0, length_m=16 * d, height_m=8 * d, inertial=1e-2, seed=1)
    assert res["height_m"] == pytest.approx(8 * d, rel=0.15)
    assert res["x_m"][-1] == pytest.approx(res["travel_m"], rel=0.01)
    assert 0.2 < res["peak_ratio"] < 1.5



def test_cohesive_clump_box_consolidates(taichi_runtime):
    """moist_sand_clumps' fill (cohesive bridges) draws together away from the platen before the
    platen reaches it: the servo closes that gap at its top speed and consolidates (at the gain's own
    pace it arrived only after the 5 s limit, the thirteenth session's failure)."""
    from coupling.studies.calibration.shear import shear_box

    mat = load_material("moist_sand_clumps")
    d = 2.0 * mat.bed.radius_m
    res = shear_box(mat, 5000.0, length_m=16 * d, height_m=8 * d, inertial=1e-2, seed=1)
    assert res["height_m"] == pytest.approx(8 * d, rel=0.2)
    assert res["x_m"][-1] == pytest.approx(res["travel_m"], rel=0.01)

def test_a_failing_test_keeps_the_others_numbers_and_exits_1(taichi_runtime, tmp_path, monkeypatch, capsys):
    """A test the DEM's guard stops (here the shear box, made to raise) is recorded under ``errors``
    with its quantities null; the repose, density and compression numbers are still written, and the
    command exits 1."""
    from coupling.calibrate import main
    from coupling.studies.calibration import shear

    def broken(*a, **k):
        raise RuntimeError("servo did not hold (test)")

    monkeypatch.setattr(shear, "shear_series", broken)
    out = tmp_path / "cal"
    assert main([str(ROOT / "configs" / "materials" / "dry_sand.yaml"), "--out", str(out), "--size", "tiny",
                 "--seeds", "3"]) == 1
    assert "shear" in capsys.readouterr().err
    res = json.loads((out / "calibration.json").read_text())
    assert set(res["errors"]) == {"shear"} and "servo did not hold" in res["errors"]["shear"]
    assert res["friction_angle_deg"] is None and res["pass"]["friction_angle_deg"] is False
    assert res["seeds"] == [3] and res["tests"]["repose"]["poured_heap"]["runs"][0]["seed"] == 3
    assert math.isfinite(res["bulk_density_kg_m3"]) and math.isfinite(res["bulk_stiffness_Pa"])
    assert "shear" not in res["tests"]
