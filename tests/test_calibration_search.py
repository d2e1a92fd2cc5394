"""The calibration search (issue 15, item 4): the design, the response surfaces, the optimiser, the
sensitivities and the whole search loop against a synthetic soil whose answers are known in closed
form, then one tiny real search through the CLI on Dask (and its resume)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from coupling.core.config import ConfigError
from coupling.core.material import LIBRARY, TARGET_KEYS, MaterialSpec, load_material
from coupling.studies.calibration import search as S

ROOT = Path(__file__).resolve().parents[1]


def test_latin_hypercube_stratifies_every_parameter_and_is_seeded():
    b = {"friction": (0.2, 1.0), "rolling_friction": (0.0, 0.4), "cohesion_N": (0.0, 300.0)}
    pts = S.latin_hypercube(b, 10, seed=3)
    assert pts == S.latin_hypercube(b, 10, seed=3) and pts != S.latin_hypercube(b, 10, seed=4)
    for k, (lo, hi) in b.items():
        x = np.array([p[k] for p in pts])
        assert np.all((x >= lo) & (x <= hi))
        # a Latin hypercube puts exactly one point in each of the n equal slices of every range
        assert sorted(np.floor((x - lo) / (hi - lo) * 10).astype(int).tolist()) == list(range(10)), k


def test_quadratic_surface_is_exact_on_a_quadratic_and_its_gradient_analytic():
    rng = np.random.default_rng(0)
    u = rng.random((12, 2))

    def f(v):
        return 3.0 + 2.0 * v[0] - 5.0 * v[1] + 4.0 * v[0] ** 2 - 1.5 * v[0] * v[1] + 0.5 * v[1] ** 2

    s = S.Surface.fit(u, np.array([f(v) for v in u]))
    assert s.quadratic and s.r2 == pytest.approx(1.0) and s.residual_std < 1e-10
    v = np.array([0.3, 0.7])
    assert s(v) == pytest.approx(f(v), abs=1e-10)
    h = 1e-6
    fd = [(f(v + h * e) - f(v - h * e)) / (2 * h) for e in np.eye(2)]
    assert s.gradient(v) == pytest.approx(fd, abs=1e-6)
    # too few points for the quadratic: a linear surface, exact on a plane
    s1 = S.Surface.fit(u[:4], 1.0 + 2.0 * u[:4, 0] - u[:4, 1])
    assert not s1.quadratic and s1(v) == pytest.approx(1.0 + 0.6 - 0.7)


def test_press_equals_brute_force_leave_one_out_refits():
    # PRESS from the hat matrix against n refits that each leave one trial out (independent)
    rng = np.random.default_rng(2)
    u = rng.random((18, 3))
    y = 1.0 + u @ np.array([2.0, -1.0, 0.5]) + 0.3 * rng.standard_normal(18)
    for quad in (False, True):
        X = S._features(u, quad)
        _, _, press = S._least_squares(X, y)
        brute = 0.0
        for i in range(len(y)):
            keep = np.arange(len(y)) != i
            c, *_ = np.linalg.lstsq(X[keep], y[keep], rcond=None)
            brute += (y[i] - X[i] @ c) ** 2
        assert press == pytest.approx(brute, rel=1e-9)


def test_the_surface_degree_follows_the_leave_one_out_error():
    rng = np.random.default_rng(5)
    # the search's case: 16 single-bed trials over 4 parameters, a plane under noise as large as its
    # slopes; the full quadratic (15 terms) would interpolate the noise
    u = rng.random((17, 4))
    plane = lambda v: 30.0 + v @ np.array([3.0, 6.0, -1.0, 9.0])
    y = plane(u) + 2.5 * rng.standard_normal(len(u))
    s = S.Surface.fit(u, y)
    forced = S.Surface.fit(u, y, quadratic=True)
    assert not s.quadratic and forced.quadratic and s.loo_rms < forced.loo_rms
    test = rng.random((200, 4))
    err = lambda surf: np.sqrt(np.mean([(surf(v) - plane(v)) ** 2 for v in test]))
    assert err(s) < err(forced)              # and it predicts new points better
    # a real curvature with little noise: the quadratic is chosen
    u2 = rng.random((30, 2))
    y2 = 1.0 + 4.0 * (u2[:, 0] - 0.5) ** 2 + 0.01 * rng.standard_normal(30)
    assert S.Surface.fit(u2, y2).quadratic


def test_choose_finds_the_known_solution_and_stops_at_the_bound():
    u = np.array([[i / 4, j / 4] for i in range(5) for j in range(5)])
    ya = 10.0 + 20.0 * u[:, 0]          # target 18 -> u0 = 0.4
    yb = 5.0 + 10.0 * u[:, 1]           # target 12 -> u1 = 0.7
    surf = {"a": S.Surface.fit(u, ya), "b": S.Surface.fit(u, yb)}
    best, f = S.choose(surf, {"a": (18.0, 1.0), "b": (12.0, 0.5)}, [np.array([0.9, 0.1]), np.full(2, 0.5)])
    assert best == pytest.approx([0.4, 0.7], abs=1e-5) and f < 1e-8
    best, f = S.choose(surf, {"a": (40.0, 1.0), "b": (12.0, 0.5)}, [np.full(2, 0.5)])
    assert best[0] == pytest.approx(1.0) and f == pytest.approx(100.0, rel=1e-6)   # 30 short of 40


def test_standardised_coefficients_name_the_parameter_that_matters():
    rng = np.random.default_rng(1)
    u = rng.random((40, 2))
    y = 3.0 * u[:, 0] + 0.01 * rng.standard_normal(40)
    beta = S.linear_standardised(u, y)
    assert beta[0] == pytest.approx(1.0, abs=0.02) and abs(beta[1]) < 0.02


# ---------------------------------------------------------------- the loop on a synthetic soil
def synthetic(params: dict, rho_s: float, seed: int) -> dict:
    """A made-up soil with known answers (not a DEM): angles linear in the parameters, a small
    bed-to-bed scatter, the area fraction falling with friction."""
    mu, mr = params["friction"], params["rolling_friction"]
    noise = 0.3 * math.sin(7.0 * seed)
    phi = 0.84 - 0.05 * mu
    return {"repose_deg": 12.0 + 8.0 * mu + 30.0 * mr + noise,
            "friction_angle_deg": 18.0 + 10.0 * mu + 20.0 * mr + noise,
            "residual_friction_angle_deg": 20.0 + 6.0 * mu + 15.0 * mr,
            "cohesion_Pa": 100.0 * noise, "area_fraction": phi, "bulk_density_kg_m3": phi * rho_s,
            "bulk_stiffness_Pa": 2.0e5}


class FakeRunner:
    """Stands in for :class:`search.Runner`: 'calibrates' with :func:`synthetic`, counts the runs."""

    def __init__(self):
        self.n_run = 0
        self.names: list[str] = []

    def soil(self, mat, seed: int) -> dict:
        c = mat.contact
        return synthetic({"friction": c.friction, "rolling_friction": c.rolling_friction},
                         c.solid_density_kg_m3, seed)

    def run(self, jobs):
        out = {}
        for name, mat, seeds in jobs:
            self.n_run += 1
            self.names.append(name)
            m = self.soil(mat, seeds[0])
            out[name] = {**m, "seeds": list(seeds), "material_spec": mat.model_dump(mode="json")}
        return out

    def close(self):
        pass


def synthetic_material(tmp_path, **search) -> MaterialSpec:
    raw = yaml.safe_load((ROOT / "configs" / "materials" / "dry_sand.yaml").read_text())
    raw["name"] = "synth"
    raw["targets"]["repose_deg"].update(value=25.0)
    raw["targets"]["friction_angle_deg"].update(value=30.0)
    raw["targets"]["residual_friction_angle_deg"].update(value=32.0, tolerance=20.0)
    raw["search"] = {"parameters": {"friction": [0.2, 1.0], "rolling_friction": [0.0, 0.5]},
                     "trials": 9, "rounds": 2, "verify_seeds": [1, 2, 3], **search}
    p = tmp_path / "synth.yaml"
    p.write_text(yaml.safe_dump(raw))
    return load_material(p)


def test_search_meets_known_targets_and_writes_a_calibrated_material(tmp_path):
    mat = synthetic_material(tmp_path)
    runner = FakeRunner()
    res = S.run_search(mat, tmp_path / "out", runner=runner, log=lambda *_: None)
    # the two angle targets pin (mu, mu_r) by 8 mu + 30 mr = 13, 10 mu + 20 mr = 12 less the design
    # bed's scatter; the exact choice is the misfit's minimum on the design bed (seed 1), found here by brute force
    mu, mr = np.meshgrid(np.linspace(0.2, 1.0, 801), np.linspace(0.0, 0.5, 501), indexing="ij")
    f = np.zeros_like(mu)
    for key, (value, tol) in {k: (getattr(mat.targets, k).value, getattr(mat.targets, k).tolerance)
                              for k in mat.search_fit_keys()}.items():
        y = synthetic({"friction": mu, "rolling_friction": mr}, 1.0, 1)[key]
        f += ((y - value) / tol) ** 2
    i = np.unravel_index(np.argmin(f), f.shape)
    assert res["chosen"]["friction"] == pytest.approx(mu[i], abs=2e-3)
    assert res["chosen"]["rolling_friction"] == pytest.approx(mr[i], abs=2e-3)
    # ... which is the two angle equations solved with seed 1's scatter 0.3 sin 7 on both sides
    e = 0.3 * math.sin(7.0)
    sol = np.linalg.solve([[8.0, 30.0], [10.0, 20.0]], [13.0 - e, 12.0 - e])
    assert [mu[i], mr[i]] == pytest.approx(sol, abs=0.01)
    # the density in closed form: rho_s = target / phi(mu) exactly (phi is linear in mu, fitted exactly)
    phi = 0.84 - 0.05 * res["chosen"]["friction"]
    assert res["chosen"]["solid_density_kg_m3"] == pytest.approx(1510.0 / phi, rel=1e-9)
    assert res["measured"]["bulk_density_kg_m3"]["mean"] == pytest.approx(1510.0, rel=1e-9)
    assert res["pass"]["repose_deg"] and res["pass"]["friction_angle_deg"] and res["pass"]["bulk_density_kg_m3"]
    assert res["pass"]["bulk_stiffness_Pa"] is False and res["all_pass"] is False
    # the stiffness in closed form, M ~ k_n: the k_n that would meet 2.4e7 Pa from 2e5 Pa at 1e6 N/m
    assert res["k_n_for_bulk_stiffness_target_N_m"] == pytest.approx(1.0e6 * 2.4e7 / 2.0e5)
    # sensitivities are the synthetic soil's slopes (dy/dp per unit, and over the searched range)
    sens = res["rounds"][-1]["sensitivity"]
    assert sens["repose_deg"]["friction"]["per_unit"] == pytest.approx(8.0, rel=0.05)
    assert sens["repose_deg"]["rolling_friction"]["over_range"] == pytest.approx(30.0 * 0.5, rel=0.05)
    assert sens["friction_angle_deg"]["rolling_friction"]["per_unit"] == pytest.approx(20.0, rel=0.05)
    assert sens["area_fraction"]["friction"]["per_unit"] == pytest.approx(-0.05, rel=1e-6)
    # one round sufficed (the targets pass), so 9 design trials + 3 verification beds ran
    assert len(res["rounds"]) == 1 and runner.n_run == 12
    # the calibrated material loads, holds the verified means and the chosen parameters
    cal = load_material(tmp_path / "out" / "synth.yaml")
    assert cal.contact.friction == pytest.approx(res["chosen"]["friction"])
    assert cal.calibrated.repose_deg == pytest.approx(res["measured"]["repose_deg"]["mean"])
    assert "--search" in cal.calibrated.measured_by and cal.search == mat.search
    # every calibrated value is this search's: the line through the origin that the starting file
    # (dry_sand's verify) recorded is not carried into a material that was never measured for it
    origin = res["measured"]["friction_angle_origin_deg"]["mean"]
    assert mat.calibrated.friction_angle_origin_deg is not None
    assert cal.calibrated.friction_angle_origin_deg == origin != mat.calibrated.friction_angle_origin_deg
    js = json.loads((tmp_path / "out" / "search.json").read_text())
    assert js["measured"]["repose_deg"]["n"] == 3 and len(js["trials"]) == 12
    assert (tmp_path / "out" / "search.png").stat().st_size > 0


class ShapeRunner(FakeRunner):
    """The synthetic soil with the clump's spacing s in the rolling friction's place (mr = 0.5 (s - 0.6)):
    a shape that interlocks more raises every angle.  Records the clumps each trial would build."""

    def __init__(self):
        super().__init__()
        self.rows: list[tuple] = []

    def soil(self, mat, seed: int) -> dict:
        self.rows.append(mat.shape.member_rows)
        c = mat.contact
        return synthetic({"friction": c.friction, "rolling_friction": 0.5 * (mat.shape.spacing - 0.6)},
                         c.solid_density_kg_m3, seed)


def test_search_varies_the_clump_shape_by_its_spacing_and_writes_template_and_factor(tmp_path):
    raw = yaml.safe_load((ROOT / "configs" / "materials" / "dry_sand_clumps.yaml").read_text())
    tmpl = raw["shape"]["members"]
    raw.update(name="synth_clumps", calibrated={})
    raw["targets"]["repose_deg"].update(value=25.0)
    raw["targets"]["friction_angle_deg"].update(value=30.0)
    raw["targets"]["residual_friction_angle_deg"].update(value=32.0, tolerance=20.0)
    raw["targets"]["cohesion_Pa"].update(value=0.0, tolerance=1000.0)
    raw["search"] = {"parameters": {"friction": [0.2, 1.0], "shape.spacing": [0.6, 1.4]},
                     "trials": 9, "rounds": 2, "verify_seeds": [1, 2, 3]}
    p = tmp_path / "synth_clumps.yaml"
    p.write_text(yaml.safe_dump(raw))
    mat = load_material(p)
    runner = ShapeRunner()
    res = S.run_search(mat, tmp_path / "out", runner=runner, log=lambda *_: None)
    # the same two equations as the disc search, in (mu, mr) with mr = 0.5 (s - 0.6)
    e = 0.3 * math.sin(7.0)
    mu, mr = np.linalg.solve([[8.0, 30.0], [10.0, 20.0]], [13.0 - e, 12.0 - e])
    s = 0.6 + mr / 0.5
    assert res["chosen"]["friction"] == pytest.approx(mu, abs=0.01)
    assert res["chosen"]["shape.spacing"] == pytest.approx(s, abs=0.02)
    assert res["clump_aspect_ratio"] == pytest.approx((0.8 * res["chosen"]["shape.spacing"] + 1.5) / 1.5, rel=1e-12)
    # every trial built its clumps from the template's offsets times a spacing inside the searched box
    for rows in runner.rows:
        f = rows[1][0] / tmpl[1][0]
        assert 0.6 - 1e-12 <= f <= 1.4 + 1e-12
        np.testing.assert_allclose(np.asarray(rows), [[f * a, f * b, c] for a, b, c in tmpl], rtol=1e-12)
    # the calibrated file keeps the template and states the factor
    cal = load_material(tmp_path / "out" / "synth_clumps.yaml")
    assert [list(m) for m in cal.shape.members] == tmpl
    assert cal.shape.spacing == pytest.approx(res["chosen"]["shape.spacing"])
    assert cal.searched_value("shape.spacing") == cal.shape.spacing
    assert res["rounds"][-1]["sensitivity"]["repose_deg"]["shape.spacing"]["per_unit"] == pytest.approx(15.0, rel=0.05)


def test_design_on_several_beds_fits_their_mean_scatter(tmp_path):
    # search.design_seeds [1, 2, 3]: every design point on the three beds, the surfaces through all
    # 27 trials; the synthetic soil's bed scatter (0.3 sin 7k on both angles) then enters the choice
    # as its mean over the three beds
    mat = synthetic_material(tmp_path, design_seeds=[1, 2, 3])
    runner = FakeRunner()
    res = S.run_search(mat, tmp_path / "out", runner=runner, log=lambda *_: None)
    e = 0.3 * np.mean([math.sin(7.0 * k) for k in (1, 2, 3)])
    sol = np.linalg.solve([[8.0, 30.0], [10.0, 20.0]], [13.0 - e, 12.0 - e])
    assert [res["chosen"]["friction"], res["chosen"]["rolling_friction"]] == pytest.approx(sol, abs=0.01)
    # the repose surface is the synthetic plane plus that mean scatter, fitted through all 27 trials
    sens = res["rounds"][-1]["sensitivity"]["repose_deg"]
    assert sens["friction"]["per_unit"] == pytest.approx(8.0, rel=0.02)
    design = [n for n in runner.names if "_design" in n]
    assert len(design) == 27 and "004_design_seed2" in design and runner.n_run == 27 + 3
    assert res["design"]["bed_seeds"] == [1, 2, 3]
    assert sorted({tuple(t["seeds"]) for t in res["trials"] if t["role"] == "design"}) == [(1,), (2,), (3,)]


def test_search_refits_when_a_verification_fails(tmp_path):
    """A target of 2 x 0.3 deg tolerance that the bed scatter (+-0.3 deg) can miss: the loop refits
    with the verification runs added, and stops after search.rounds."""
    mat = synthetic_material(tmp_path, rounds=2, verify_seeds=[5])   # sin(35) = -0.43: 0.13 deg off
    raw = mat.model_dump(mode="json", exclude_none=True)
    raw["targets"]["repose_deg"]["tolerance"] = 0.05
    mat = MaterialSpec.model_validate(raw)
    runner = FakeRunner()
    res = S.run_search(mat, tmp_path / "out", runner=runner, log=lambda *_: None)
    assert len(res["rounds"]) == 2 and res["pass"]["repose_deg"] is False
    assert res["rounds"][1]["trials_fitted"] == 10 and runner.n_run == 11
    # the answer is the round whose verified means miss least, not merely the last one
    scores = [r["verified_misfit"] for r in res["rounds"]]
    assert res["chosen_round"] == 1 + int(np.argmin(scores))
    best = res["rounds"][res["chosen_round"] - 1]
    assert res["chosen"]["friction"] == pytest.approx(best["params"]["friction"])
    assert res["measured"]["repose_deg"]["mean"] == pytest.approx(best["verified"]["repose_deg"]["mean"])



class JammingRunner(FakeRunner):
    """The synthetic soil whose heap jams (no repose, NaN) where rolling friction exceeds ``above``."""

    def __init__(self, above: float = 0.3):
        super().__init__()
        self.above = above

    def run(self, jobs):
        out = super().run(jobs)
        for name, mat, _ in jobs:
            if mat.contact.rolling_friction > self.above:
                out[name]["repose_deg"] = float("nan")
        return out


def test_jammed_heaps_still_fit_the_other_surfaces_and_fail_their_verification(tmp_path):
    # design trials whose heap jammed keep their shear and density numbers for those surfaces, so
    # each target's surface has its own trial count; a verification bed that could not measure a
    # target fails it, and a round with such a bed is never the answer (misfit inf)
    mat = synthetic_material(tmp_path, trials=12, rounds=2)
    runner = JammingRunner()
    res = S.run_search(mat, tmp_path / "out", runner=runner, log=lambda *_: None)
    design = [r for r in res["trials"] if r["role"] == "design"]
    jammed = sum(1 for r in design if r["params"]["rolling_friction"] > 0.3)
    assert 0 < jammed < len(design)
    per = res["rounds"][0]["trials_fitted_per_target"]
    assert per["repose_deg"] == len(design) - jammed and per["friction_angle_deg"] == len(design)
    assert res["rounds"][0]["trials_fitted"] == len(design) - jammed
    for rnd in res["rounds"]:
        if rnd["params"]["rolling_friction"] > 0.3:          # its heaps jammed: unmeasured, failed
            assert rnd["pass"]["repose_deg"] is False and rnd["verified_misfit"] == math.inf
    # the choice is a round whose heaps drained (the synthetic targets lie at rolling friction 0.25)
    assert res["chosen"]["rolling_friction"] <= 0.3 and res["pass"]["repose_deg"]
    # where the targets lie in the jamming region every verification jams: nothing passes the repose
    runner = JammingRunner(above=0.15)
    res = S.run_search(mat, tmp_path / "out2", runner=runner, log=lambda *_: None)
    assert all(r["verified_misfit"] == math.inf for r in res["rounds"]) and len(res["rounds"]) == 2
    assert res["pass"]["repose_deg"] is False and res["all_pass"] is False
    assert res["measured"]["repose_deg"]["n"] == 0 and res["pass"]["friction_angle_deg"] is not None


BAD_SEARCH = [
    ({"parameters": {"stiffness": [1, 2]}}, "search: parameters.stiffness: not a searchable"),
    ({"parameters": {"friction": [0.8, 0.2]}}, "search: parameters.friction: need low < high"),
    ({"parameters": {"friction": [0.1, 3.0]}}, "search: parameters.friction: bound 3.0 is outside contact.friction's range"),
    ({"parameters": {"friction": [0.1, 0.9]}, "fit": ["bulk_density_kg_m3"]}, "search: fit: 'bulk_density_kg_m3' cannot be fitted"),
    ({"parameters": {"friction": [0.1, 0.9]}, "trials": 1}, "search.trials"),
    ({"parameters": {"friction": [0.1, 0.9]}, "verify_seeds": []}, "search.verify_seeds"),
    ({"parameters": {"friction": [0.1, 0.9]}, "design_seeds": [1, 1]}, "search: design_seeds: need distinct"),
    ({"parameters": {"friction": [0.1, 0.9]}, "design_seeds": []}, "search.design_seeds"),
]


@pytest.mark.parametrize("section, key", BAD_SEARCH)
def test_bad_search_section_exits_2_naming_key_and_writes_nothing(tmp_path, section, key, capsys):
    from coupling.calibrate import main

    raw = yaml.safe_load((ROOT / "configs" / "materials" / "dry_sand.yaml").read_text())
    raw["search"] = section
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    assert main([str(p), "--search", "--out", str(out)]) == 2
    assert key in capsys.readouterr().err
    assert not out.exists()


def test_search_fit_needs_a_target_and_cli_needs_parameters(tmp_path, capsys):
    from coupling.calibrate import main

    raw = yaml.safe_load((ROOT / "configs" / "materials" / "dry_sand.yaml").read_text())
    del raw["targets"]["repose_deg"]
    raw["search"] = {"parameters": {"friction": [0.1, 0.9]}, "fit": ["repose_deg"]}
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match="search.fit: 'repose_deg' has no target"):
        load_material(p)
    raw["search"] = {}
    raw["targets"]["repose_deg"] = {"value": 25.0, "tolerance": 2.0, "source": "test"}
    p.write_text(yaml.safe_dump(raw))
    assert main([str(p), "--search", "--out", str(tmp_path / "o")]) == 2
    assert "search.parameters" in capsys.readouterr().err and not (tmp_path / "o").exists()
    assert main([str(p), "--seeds", "-1", "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("name", LIBRARY)
def test_library_materials_have_a_runnable_search(name):
    m = load_material(name)
    assert m.search.parameters and set(m.search_fit_keys()) <= set(TARGET_KEYS)
    assert len(m.search.verify_seeds) >= 2 and m.search.trials >= S.n_quadratic_terms(len(m.search.parameters)) + 1


def test_search_cli_tiny_on_dask_and_resume(tmp_path, capsys):
    """A real (tiny) search: 4 design trials and one verification bed as child calibrations on a
    local Dask cluster of 2 workers; rerun with the same --out it reruns nothing."""
    from coupling.calibrate import main

    raw = yaml.safe_load((ROOT / "configs" / "materials" / "dry_sand.yaml").read_text())
    raw["name"] = "tiny_sand"
    raw["contact"]["rolling_friction"] = 0.1     # the tiny shear box (16 x 8 d) is fragile at high friction
    raw["search"] = {"parameters": {"friction": [0.3, 0.9]}, "fit": ["repose_deg"], "trials": 4, "rounds": 1,
                     "verify_seeds": [1]}
    p = tmp_path / "tiny_sand.yaml"
    p.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    assert main([str(p), "--search", "--size", "tiny", "--workers", "2", "--out", str(out)]) == 0
    res = json.loads((out / "search.json").read_text())
    assert res["n_calibrations_run"] == 5 and len(res["trials"]) == 5
    for t in res["trials"]:
        assert (out / "trials" / t["name"] / "calibration.json").is_file()
        assert math.isfinite(t["measured"]["repose_deg"])
    cal = load_material(out / "tiny_sand.yaml")
    assert 0.3 <= cal.contact.friction <= 0.9
    # the design trials used the design's friction values (the trial files hold them)
    design = S.latin_hypercube({"friction": (0.3, 0.9)}, 4, 0)
    got = [load_material(out / "trials" / f"{i:03d}_design" / "material.yaml").contact.friction for i in range(4)]
    assert got == pytest.approx([d["friction"] for d in design])
    capsys.readouterr()
    assert main([str(p), "--search", "--size", "tiny", "--workers", "2", "--out", str(out)]) == 0
    assert json.loads((out / "search.json").read_text())["n_calibrations_run"] == 0
    assert "0 calibrations run" in capsys.readouterr().out


def test_validation_cases_read_the_search_against_the_library_targets(tmp_path, monkeypatch):
    """Case 8 (docs/VALIDATION.md, calibration.*): |verified mean - library target| from a search.json;
    a material without one is reported as not calibrated."""
    from coupling.studies.validation import calibration as case

    res = S.run_search(synthetic_material(tmp_path), tmp_path / "out", runner=FakeRunner(), log=lambda *_: None)
    d = tmp_path / "docs"
    d.mkdir()
    (d / "dry_sand_search.json").write_text((tmp_path / "out" / "search.json").read_text())
    monkeypatch.setattr(case, "SEARCH_DIR", d)
    out = case.calibrated_materials(None)
    lib = load_material("dry_sand").targets
    assert out["calibration.dry_sand_repose"].value == pytest.approx(
        abs(res["measured"]["repose_deg"]["mean"] - lib.repose_deg.value))
    assert out["calibration.dry_sand_bulk_density"].value == pytest.approx(
        abs(res["measured"]["bulk_density_kg_m3"]["mean"] - lib.bulk_density_kg_m3.value) / lib.bulk_density_kg_m3.value)
    assert out["calibration.dry_sand_friction_angle"].run["verified_beds"] == 3
    assert isinstance(out["calibration.gravel_repose"], RuntimeError)
    assert "not calibrated yet" in str(out["calibration.gravel_repose"])


def test_verify_judges_the_material_as_it_stands_on_every_bed(tmp_path):
    # --verify: one calibration per seed of the unchanged material, the means judged on its targets
    from coupling.studies.calibration.verify import run_verify

    mat = synthetic_material(tmp_path)
    runner = FakeRunner()
    res = run_verify(mat, tmp_path / "v", (1, 2, 3, 4), runner=runner, log=lambda *_: None)
    assert runner.names == [f"verify_seed{k}" for k in (1, 2, 3, 4)]
    mu, mr = mat.contact.friction, mat.contact.rolling_friction
    beds = [synthetic({"friction": mu, "rolling_friction": mr}, mat.contact.solid_density_kg_m3, k)["repose_deg"]
            for k in (1, 2, 3, 4)]
    rep = res["measured"]["repose_deg"]
    assert rep["values"] == pytest.approx(beds) and rep["mean"] == pytest.approx(np.mean(beds)) and rep["n"] == 4
    t = mat.targets.repose_deg
    assert res["pass"]["repose_deg"] == (abs(np.mean(beds) - t.value) <= t.tolerance)
    assert res["chosen"]["friction"] == mu and res["seeds_failed"] == []
    assert "--verify --seeds 1 2 3 4" in res["measured_by"]
    js = json.loads((tmp_path / "v" / "verify.json").read_text())
    assert js["material_spec"] == mat.model_dump(mode="json") and js["measured"]["repose_deg"]["n"] == 4
    with pytest.raises(ValueError, match="2 or more distinct"):
        run_verify(mat, tmp_path / "v2", (3, 3), runner=FakeRunner(), log=lambda *_: None)


def test_validation_reads_a_verify_file_first_and_refuses_a_stale_one(tmp_path, monkeypatch):
    from coupling.studies.calibration.verify import run_verify
    from coupling.studies.validation import calibration as case

    lib = load_material("dry_sand")
    d = tmp_path / "docs"
    d.mkdir()
    S.run_search(synthetic_material(tmp_path), tmp_path / "out", runner=FakeRunner(), log=lambda *_: None)
    (d / "dry_sand_search.json").write_text((tmp_path / "out" / "search.json").read_text())
    res = run_verify(lib, tmp_path / "v", (1, 2, 3, 4, 5), runner=FakeRunner(), log=lambda *_: None)
    (d / "dry_sand_verify.json").write_text((tmp_path / "v" / "verify.json").read_text())
    monkeypatch.setattr(case, "SEARCH_DIR", d)
    out = case.calibrated_materials(None)
    got = out["calibration.dry_sand_repose"]
    assert got.run["verified_beds"] == 5 and got.run["source"].endswith("dry_sand_verify.json")
    assert got.value == pytest.approx(abs(res["measured"]["repose_deg"]["mean"] - lib.targets.repose_deg.value))
    # the library file's contact law changed since: the verify file no longer measures it
    js = json.loads((d / "dry_sand_verify.json").read_text())
    js["material_spec"]["contact"]["friction"] += 0.01
    (d / "dry_sand_verify.json").write_text(json.dumps(js))
    out = case.calibrated_materials(None)
    assert isinstance(out["calibration.dry_sand_repose"], RuntimeError) and "stale" in str(out["calibration.dry_sand_repose"])


@pytest.mark.parametrize("argv, msg", [(["--verify", "--seeds", "2", "2"], "2 or more distinct"),
                                       (["--verify", "--seeds", "4"], "2 or more distinct"),
                                       (["--verify", "--search"], "one at a time"),
                                       (["--verify", "--workers", "0"], "--workers")])
def test_bad_verify_command_lines_exit_2_and_write_nothing(tmp_path, argv, msg, capsys):
    from coupling.calibrate import main

    assert main(["dry_sand", "--out", str(tmp_path / "v"), *argv]) == 2
    assert msg in capsys.readouterr().err and not (tmp_path / "v").exists()
