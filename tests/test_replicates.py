"""Replicates (issue 16, item 1): the t interval covers a known mean at its stated rate and matches
scipy's closed forms; the seeds are independent and stable; an ensemble of real smoke runs on a
2-worker LocalCluster gives different beds for different seeds and bit-identical results for the
same seed; --resume reruns only what is unfinished; a failed replicate is excluded by name; bad
input exits 2 naming the key, nothing written."""
from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.stats as st
import yaml

from coupling.io.files import read_csv
from coupling.io.run_folder import RunFolder
from coupling.run import main
from coupling.studies.ensemble_stats import (band_columns, ensemble_scalars, ensemble_timeseries,
                                             summary_scalars, t_interval, t_interval_rows)
from coupling.studies.replicates import replicate_seeds, write_ensemble

REPO = Path(__file__).resolve().parents[1]
SMOKE = str(REPO / "configs" / "smoke.yaml")


# ----------------------------------------------------------------------------------------------
# the statistics
# ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("n", [2, 5])
def test_t_interval_covers_the_true_mean_at_95_percent(n):
    """4000 ensembles of n normal samples with a known mean: the interval covers it in 95 % of
    them within a binomial tolerance (4 sigma), and a z interval (no t) at the same n does not."""
    rng = np.random.default_rng(16 + n)
    mu, sigma, m = 3.7, 2.1, 4000
    x = rng.normal(mu, sigma, size=(n, m))
    band = t_interval_rows(x)
    covered = np.mean((band["lo"] <= mu) & (mu <= band["hi"]))
    tol = 4.0 * math.sqrt(0.95 * 0.05 / m)
    assert abs(covered - 0.95) < tol, covered
    # the normal quantile in place of t's undercovers at small n: the test can tell them apart
    z_half = 1.959963984540054 * band["std"] / math.sqrt(n)
    z_cov = np.mean(np.abs(band["mean"] - mu) <= z_half)
    assert z_cov < 0.95 - tol, z_cov
    # the per-ensemble function agrees with the vectorised one
    for j in range(5):
        one = t_interval(x[:, j])
        assert one["ci95"] == pytest.approx([band["lo"][j], band["hi"][j]], rel=1e-12)


def test_t_interval_matches_scipy_and_numpy():
    x = [12.0, 15.5, 9.25, 14.0, 11.75, 13.5]
    s = t_interval(x)
    lo, hi = st.t.interval(0.95, df=len(x) - 1, loc=np.mean(x), scale=st.sem(x))
    assert s["n"] == 6
    assert s["mean"] == pytest.approx(np.mean(x), rel=1e-15)
    assert s["std"] == pytest.approx(np.std(x, ddof=1), rel=1e-14)
    assert s["sem"] == pytest.approx(st.sem(x), rel=1e-14)
    assert s["ci95"] == pytest.approx([lo, hi], rel=1e-13)
    # non-finite values are left out of n; one value has no spread; none has no mean
    assert t_interval([1.0, float("nan"), 3.0])["n"] == 2
    assert t_interval([4.0]) == {"mean": 4.0, "std": None, "sem": None, "ci95": None, "n": 1}
    assert t_interval([])["mean"] is None
    # cell by cell with NaNs, the same as the scalar function per column
    a = np.array([[1.0, 2.0, np.nan], [3.0, np.nan, np.nan], [8.0, 5.0, 7.0]])
    rows = t_interval_rows(a)
    for j in range(3):
        ref = t_interval(a[:, j])
        assert rows["n"][j] == ref["n"]
        if ref["ci95"] is None:
            assert math.isnan(rows["lo"][j]) and math.isnan(rows["hi"][j])
        else:
            assert [rows["lo"][j], rows["hi"][j]] == pytest.approx(ref["ci95"], rel=1e-14)


def test_summary_scalars_and_ensemble_names_what_is_missing():
    s1 = {"status": "ok", "n_discs": 273, "bed_generated": True, "fill_time_s": None,
          "final_payload_kg": 10.0, "peaks": {"drag_tension_N": {"value": 5.0e5, "t_s": 0.2}},
          "geometry": {"boom_foot_m": [0.0, 4.0]}, "initial_tip_m": [1.0, 2.0]}
    assert summary_scalars(s1) == {"n_discs": 273.0, "fill_time_s": None, "final_payload_kg": 10.0,
                                   "peaks.drag_tension_N.value": 5.0e5}
    s2 = dict(s1, fill_time_s=0.25, final_payload_kg=14.0,
              peaks={"drag_tension_N": {"value": 6.0e5, "t_s": 0.1}})
    s3 = dict(s1, fill_time_s=0.35, final_payload_kg=12.0,
              peaks={"drag_tension_N": {"value": 5.5e5, "t_s": 0.1}})
    e = ensemble_scalars({"replicate_000": s1, "replicate_001": s2, "replicate_002": s3})
    assert e["final_payload_kg"]["mean"] == pytest.approx(12.0) and e["final_payload_kg"]["n"] == 3
    assert e["peaks.drag_tension_N.value"]["mean"] == pytest.approx(5.5e5)
    assert e["fill_time_s"]["n"] == 2 and e["fill_time_s"]["missing"] == ["replicate_000"]
    assert "missing" not in e["final_payload_kg"]


def test_ensemble_timeseries_refuses_different_grids_and_columns():
    t = np.array([0.0, 0.01, 0.02])
    a = {"t_s": t, "payload_kg": np.array([0.0, 1.0, 2.0])}
    b = {"t_s": t, "payload_kg": np.array([0.0, 3.0, 4.0])}
    band = ensemble_timeseries({"replicate_000": a, "replicate_001": b})
    m, lo, hi = band_columns("payload_kg")
    assert list(band) == ["t_s", m, lo, hi]
    assert band[m].tolist() == [0.0, 2.0, 3.0]
    half = st.t.ppf(0.975, 1) * np.std([1.0, 3.0], ddof=1) / math.sqrt(2)
    assert band[hi][1] == pytest.approx(2.0 + half, rel=1e-14)
    with pytest.raises(ValueError, match="replicate_001: output times differ"):
        ensemble_timeseries({"replicate_000": a, "replicate_001": dict(b, t_s=t + 1e-9)})
    # within half a substep of each row time (each bed its own dt): one grid, t_s their mean
    near = ensemble_timeseries({"replicate_000": a, "replicate_001": dict(b, t_s=t + 1e-4)},
                               time_tol_s=1.5e-4)
    assert near["t_s"] == pytest.approx(t + 0.5e-4, rel=0, abs=1e-15)
    with pytest.raises(ValueError, match="replicate_001: output times differ"):
        ensemble_timeseries({"replicate_000": a, "replicate_001": dict(b, t_s=t[:2], payload_kg=t[:2])},
                            time_tol_s=1.0)
    with pytest.raises(ValueError, match="replicate_001: columns differ"):
        ensemble_timeseries({"replicate_000": a, "replicate_001": dict(b, fill_m3=t)})


def test_replicate_seeds_are_the_spawned_children_distinct_and_stable():
    seeds = replicate_seeds(1, 8)
    kids = np.random.SeedSequence(1).spawn(8)
    assert seeds == [int(c.generate_state(1, np.uint32)[0]) & 0x7FFFFFFF for c in kids]
    assert len(set(seeds)) == 8 and all(0 <= s <= 2**31 - 1 for s in seeds)
    assert replicate_seeds(1, 3) == seeds[:3]          # a larger N keeps the first replicates
    assert replicate_seeds(2, 3) != seeds[:3]


def _fake_replicate(folder: Path, t, payload, status="ok", **summary):
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text(json.dumps(dict(status=status, final_payload_kg=payload[-1],
                                                         **summary)))
    lines = ["t_s,payload_kg,drag_tension_N,schedule_phase"]
    lines += [f"{ti!r},{pi!r},{2.0 * pi!r},dig" for ti, pi in zip(t, payload)]
    (folder / "timeseries.csv").write_text("\n".join(lines) + "\n")


def test_write_ensemble_excludes_a_failed_replicate_by_name_and_refuses_another_grid(tmp_path):
    t = [0.0, 0.01, 0.02]
    _fake_replicate(tmp_path / "replicate_000", t, [0.0, 1.0, 2.0])
    _fake_replicate(tmp_path / "replicate_001", t, [0.0, 3.0, 6.0])
    _fake_replicate(tmp_path / "replicate_002", t, [0.0, 900.0, 900.0], status="failed",
                    error="RuntimeError: diverged")
    names = ["replicate_000", "replicate_001", "replicate_002"]
    seeds = dict(zip(names, replicate_seeds(7, 3)))
    assert write_ensemble(tmp_path, names, seeds, base_seed=7) == 1
    e = json.loads((tmp_path / "ensemble.json").read_text())
    assert e["replicates"] == names[:2]
    assert e["failed"] == {"replicate_002": "summary.json status 'failed': RuntimeError: diverged"}
    assert e["final_payload_kg"]["n"] == 2 and e["final_payload_kg"]["mean"] == 4.0
    band = read_csv(tmp_path / "ensemble_timeseries.csv")
    assert band["payload_kg_mean"].tolist() == [0.0, 2.0, 4.0]        # 900 kg never averaged in
    assert "schedule_phase_mean" not in band                          # a text column has no mean
    assert e["ensemble_plots"] == ["ensemble_plots/drag_tension_N.png", "ensemble_plots/payload_kg.png"]
    # a replicate on other output times: no time-series ensemble (none left from before), exit 1
    _fake_replicate(tmp_path / "replicate_003", [0.0, 0.02, 0.04], [0.0, 1.0, 2.0])
    assert write_ensemble(tmp_path, names[:2] + ["replicate_003"], seeds, base_seed=7, plots=False) == 1
    e = json.loads((tmp_path / "ensemble.json").read_text())
    assert e["failed"] == {} and "replicate_003: output times differ" in e["ensemble_timeseries"]
    assert not (tmp_path / "ensemble_timeseries.csv").exists()


# ----------------------------------------------------------------------------------------------
# bad input: exit 2 naming the key, nothing written
# ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("extra, key", [(["--replicates", "0"], "run.replicates"),
                                        (["--set", "run.replicates=-3"], "run.replicates"),
                                        (["--replicates", "2", "--workers", "0"], "--workers"),
                                        (["--workers", "2"], "--workers")])
def test_bad_replicates_input_exits_2_and_writes_nothing(tmp_path, capsys, extra, key):
    out = tmp_path / "parent" / "ens"
    assert main([SMOKE, "--out", str(out), "--quiet", *extra]) == 2
    assert key in capsys.readouterr().err
    assert not (tmp_path / "parent").exists()


# ----------------------------------------------------------------------------------------------
# real smoke runs on a 2-worker LocalCluster
# ----------------------------------------------------------------------------------------------

SHORT = ["--set", "run.duration_s=0.05", "--set", "output.vtk_interval_s=null",
         "--set", "checkpoint.interval_s=0.02", "--set", "coupling.overhead_probe_substeps=0"]


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("beds")


def _argv(out, cache, *extra):
    return [SMOKE, "--out", str(out), "--quiet", "--set", f"bed.cache_dir={cache}", *SHORT, *extra]


@pytest.fixture(scope="module")
def ensemble(tmp_path_factory, cache):
    """Two replicates of the shortened smoke case; what the tests compare, copied at once."""
    out = tmp_path_factory.mktemp("ens") / "parent"
    assert main(_argv(out, cache, "--replicates", "2", "--workers", "2")) == 0
    saved = {name: {"timeseries": (out / name / "timeseries.csv").read_bytes(),
                    "x_m": np.load(out / name / "bed_initial.npz")["x_m"],
                    "summary": json.loads((out / name / "summary.json").read_text())}
             for name in ("replicate_000", "replicate_001")}
    return out, saved


def test_replicates_differ_in_bed_and_the_ensemble_is_their_statistics(ensemble):
    out, saved = ensemble
    e = json.loads((out / "ensemble.json").read_text())
    seeds = replicate_seeds(1, 2)                       # smoke.yaml has run.seed 1
    assert e["seeds"] == {"replicate_000": seeds[0], "replicate_001": seeds[1]}
    assert e["replicates"] == ["replicate_000", "replicate_001"] and e["failed"] == {}
    assert "Student t" in e["method"] and e["level"] == 0.95
    for k, name in enumerate(("replicate_000", "replicate_001")):
        resolved = yaml.safe_load((out / name / "config.resolved.yaml").read_text())
        assert resolved["run"]["seed"] == seeds[k] and resolved["run"]["replicates"] == 1
    # different seeds, different beds: the same lattice, jittered differently
    x0, x1 = saved["replicate_000"]["x_m"], saved["replicate_001"]["x_m"]
    assert x0.shape == x1.shape and not np.array_equal(x0, x1)
    # every scalar's statistics are those of the two summaries
    # the same lattice in every bed: no spread, an interval of zero width
    assert e["n_discs"]["std"] == 0.0 and e["n_discs"]["ci95"] == [e["n_discs"]["mean"]] * 2
    # (in 0.05 s the teeth have not reached the bed: the bed's own numbers and the rope peaks differ)
    for key in ("bed_bulk_density_kg_m3", "bed_surface_y_m", "peaks.drag_tension_N.value",
                "peaks.hoist_tension_N.value"):
        vals = [summary_scalars(saved[n]["summary"])[key] for n in ("replicate_000", "replicate_001")]
        assert e[key]["n"] == 2
        assert e[key]["mean"] == pytest.approx(np.mean(vals), rel=1e-14)
        assert e[key]["ci95"] == pytest.approx(list(st.t.interval(0.95, 1, loc=np.mean(vals),
                                                                  scale=st.sem(vals))), rel=1e-12)
    assert e["bed_bulk_density_kg_m3"]["std"] > 0.0          # the beds differ, so do the results
    # the band file: the mean of the columns row by row on the common grid
    band = read_csv(out / "ensemble_timeseries.csv")
    ts = [read_csv(out / n / "timeseries.csv") for n in ("replicate_000", "replicate_001")]
    # each bed has its own dt, so row times agree to a substep; the ensemble's are their mean
    assert len(band["t_s"]) == len(ts[0]["t_s"]) == 5
    assert np.allclose(band["t_s"], 0.5 * (ts[0]["t_s"] + ts[1]["t_s"]), rtol=1e-14, atol=0.0)
    assert np.max(np.abs(ts[0]["t_s"] - ts[1]["t_s"])) <= max(saved[n]["summary"]["dt_s"] for n in saved)
    for col in ("cutting_resistance_N", "hoist_tension_N", "drag_tension_N", "payload_kg"):
        m, lo, hi = band_columns(col)
        assert np.allclose(band[m], 0.5 * (ts[0][col] + ts[1][col]), rtol=1e-14, atol=0.0)
        assert np.all(band[lo] <= band[m]) and np.all(band[m] <= band[hi])
        assert (out / "ensemble_plots" / f"{col}.png").stat().st_size > 1000
    assert (out / "replicates.json").is_file()
    assert (out / "replicate_logs" / "replicate_001.log").is_file()


def test_the_same_seed_gives_bit_identical_results(ensemble, cache, tmp_path):
    """replicate_000 is exactly the single run with its seed (and its one CPU thread)."""
    out, saved = ensemble
    seed = replicate_seeds(1, 1)[0]
    single = tmp_path / "single"
    cmd = [sys.executable, "-m", "coupling.run", *_argv(single, cache, "--set", f"run.seed={seed}",
                                                        "--set", "run.cpu_threads=1",
                                                        "--set", "output.plots=false")]
    subprocess.run(cmd, cwd=REPO, check=True, timeout=600)
    assert (single / "timeseries.csv").read_bytes() == saved["replicate_000"]["timeseries"]
    assert np.array_equal(np.load(single / "bed_initial.npz")["x_m"], saved["replicate_000"]["x_m"])


def _mtimes(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in sorted(folder.rglob("*"))}


def test_resume_reruns_only_the_unfinished_and_a_failed_replicate_is_excluded_by_name(ensemble, cache, capsys):
    out, saved = ensemble
    # (figures off from here: they change nothing the test compares, and cost seconds a run)
    base = _argv(out, cache, "--replicates", "2", "--workers", "2", "--set", "output.plots=false")
    # a used parent is refused without --resume / --overwrite, and a changed case on --resume
    before = _mtimes(out)
    assert main(base) == 2
    assert main(base + ["--resume", "--set", "run.seed=5"]) == 2
    assert "another case" in capsys.readouterr().err
    assert _mtimes(out) == before
    # replicate_001 missing (never run): --resume runs it alone
    shutil.rmtree(out / "replicate_001")
    (out / "ensemble.json").unlink()
    kept = _mtimes(out / "replicate_000")
    kept_log = (out / "replicate_logs" / "replicate_000.log").stat().st_mtime_ns
    assert main(base + ["--resume"]) == 0
    assert _mtimes(out / "replicate_000") == kept
    assert (out / "replicate_logs" / "replicate_000.log").stat().st_mtime_ns == kept_log
    assert (out / "replicate_001" / "timeseries.csv").read_bytes() == saved["replicate_001"]["timeseries"]
    e = json.loads((out / "ensemble.json").read_text())
    assert e["reused"] == ["replicate_000"] and e["mean_cutting_resistance_N"]["n"] == 2
    # all complete: --resume changes nothing
    before = _mtimes(out)
    assert main(base + ["--resume"]) == 0
    assert _mtimes(out) == before
    # replicate_001 killed after its checkpoint at t = 0.04 s (no summary.json yet): --resume
    # continues it from that checkpoint (a rerun would start its checkpoint folder anew)
    ck = out / "replicate_001" / "checkpoint"
    ck_before = _mtimes(ck)
    assert any(name.startswith("ckpt-") for name in ck_before), ck_before
    (out / "replicate_001" / "summary.json").unlink()
    assert main(base + ["--resume"]) == 0
    assert _mtimes(ck) == ck_before
    assert (out / "replicate_001" / "timeseries.csv").read_bytes() == saved["replicate_001"]["timeseries"]
    assert json.loads((out / "ensemble.json").read_text())["reused"] == ["replicate_000"]
    # a third replicate that fails (its folder held by another process): reported, excluded by name
    holder = RunFolder.open(out / "replicate_002")
    try:
        assert main(_argv(out, cache, "--replicates", "3", "--workers", "2", "--resume",
                          "--set", "output.plots=false")) == 1
    finally:
        holder.discard()
    e = json.loads((out / "ensemble.json").read_text())
    assert e["replicates"] == ["replicate_000", "replicate_001"]
    assert list(e["failed"]) == ["replicate_002"] and "in use" in e["failed"]["replicate_002"]
    assert e["mean_cutting_resistance_N"]["n"] == 2
    assert "replicate_002" in e["seeds"] and "replicate_002" in capsys.readouterr().err
