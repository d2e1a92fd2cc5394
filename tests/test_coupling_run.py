"""End to end through the CLI on configs/smoke.yaml: every column and file, no NaN; the bed is
cached and reused; a killed run resumed from its checkpoint ends as the uninterrupted run."""
import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from coupling.io.recorder import COUPLING_COLUMNS
from coupling.run import main

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
SMOKE = str(CONFIGS / "smoke.yaml")
ISSUE_COLUMNS = ["cutting_fx_N", "cutting_fy_N", "bucket_fx_N", "bucket_fy_N", "bucket_moment_Nm",
                 "payload_kg", "fill_m3"]
SUMMARY_KEYS = ["status", "n_discs", "disc_radius_m", "dt_s", "substeps", "simulated_time_s",
                "wall_time_s", "jit_compile_s", "dem_ms_per_substep", "coupled_ms_per_substep",
                "coupling_overhead_fraction", "particle_steps_per_s", "final_payload_kg",
                "fill_factor", "fill_time_s", "hoist_energy_J", "drag_energy_J",
                "specific_energy_kWh_per_bcm", "mean_cutting_resistance_N",
                "peak_cutting_resistance_N", "peaks"]


def _read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    a = np.array(body, dtype=float)
    return header, a


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("beds")


def _argv(out, cache, *extra):
    return [SMOKE, "--out", str(out), "--quiet", "--set", f"bed.cache_dir={cache}", *extra]


@pytest.fixture(scope="module")
def smoke_run(taichi_runtime, tmp_path_factory, cache):
    out = tmp_path_factory.mktemp("smoke") / "run"
    assert main(_argv(out, cache, "--gif")) == 0
    return out


def test_smoke_run_writes_every_column_and_file(smoke_run):
    import mechanism as mech

    out = smoke_run
    header, a = _read_csv(out / "timeseries.csv")
    for col in list(mech.COLUMNS) + ISSUE_COLUMNS + list(COUPLING_COLUMNS):
        assert col in header, col
    assert a.shape[0] >= 20 and np.all(np.isfinite(a))
    t = a[:, header.index("t_s")]
    assert np.all(np.diff(t) > 0)
    s = json.loads((out / "summary.json").read_text())
    for k in SUMMARY_KEYS:
        assert k in s, k
    assert s["status"] == "ok"
    assert 100 <= s["n_discs"] <= 1000
    assert s["substeps"] * s["dt_s"] == pytest.approx(s["simulated_time_s"], rel=1e-9)
    # duration 0.3 s as 30 output rows (0.01 s) of whole substeps: the run ends within half a
    # substep of 0.3 s and row n within half a substep of n x 0.01 s
    assert abs(s["simulated_time_s"] - 0.3) <= 0.5 * s["dt_s"]
    assert np.max(np.abs(t - 0.01 * np.arange(1, len(t) + 1))) <= 0.5 * s["dt_s"] and len(t) == 30
    for col in ("hoist_tension_N", "drag_tension_N", "cutting_fx_N", "bucket_moment_Nm"):
        assert col in s["peaks"] and math.isfinite(s["peaks"][col]["value"])
    # the peak is the recorded extreme, at its recorded time
    col = header.index("drag_tension_N")
    i = int(np.argmax(np.abs(a[:, col])))
    assert s["peaks"]["drag_tension_N"] == {"value": a[i, col], "t_s": t[i]}
    resolved = yaml.safe_load((out / "config.resolved.yaml").read_text())
    assert resolved["run"]["duration_s"] == 0.3 and resolved["bed"]["cache_dir"]
    with np.load(out / "bed_initial.npz") as z:
        assert z["x_m"].shape == (s["n_discs"], 2) and z["radius_m"].shape == (s["n_discs"],)
        assert z["bucket_vertices_m"].ndim == 2 and z["bucket_vertices_m"].shape[1] == 2
    snaps = sorted((out / "vtk").glob("discs_*.vtu"))
    assert [f.name for f in snaps] == ["discs_000010.vtu", "discs_000020.vtu", "discs_000030.vtu"]  # every 0.1 s
    pvd = (out / "vtk" / "discs.pvd").read_text()                    # the series lists them, in time
    assert [line.split('file="')[1].split('"')[0] for line in pvd.splitlines() if "<DataSet" in line] \
        == [f.name for f in snaps]
    from PIL import Image

    frames = sorted((out / "gif_frames").glob("frame_*.npz"))        # every 0.02 s from t = 0.01 s
    with Image.open(out / "cutting.gif") as g:
        assert g.n_frames == len(frames) == 15 and g.size[0] == resolved["output"]["gif_width_px"]
    assert s["output_wall_s"]["gif_frames"] == 15 and s["gif_render_s"] > 0
    assert not (out / "checkpoint").exists() or (out / "checkpoint" / "latest").is_file()


def test_smoke_run_physics_is_sane(smoke_run):
    """The teeth reach the bed: zero force before contact, then a cutting resistance; the
    wrench the mechanism received is the one recorded (load_fx_N = bucket_fx_N)."""
    header, a = _read_csv(smoke_run / "timeseries.csv")
    col = {c: a[:, i] for i, c in enumerate(header)}
    assert col["cutting_resistance_N"][0] == 0.0
    assert col["cutting_resistance_N"].max() > 1e3
    assert np.allclose(col["load_fx_N"], col["bucket_fx_N"]) and np.allclose(col["load_fy_N"], col["bucket_fy_N"])
    assert np.allclose(col["fill_m3"] * json.loads((smoke_run / "summary.json").read_text())
                       ["bed_bulk_density_kg_m3"], col["payload_kg"])


def test_bed_is_cached_and_reused(smoke_run, cache, tmp_path):
    s1 = json.loads((smoke_run / "summary.json").read_text())
    out = tmp_path / "again"
    assert main(_argv(out, cache, "--set", "run.duration_s=0.02")) == 0
    s2 = json.loads((out / "summary.json").read_text())
    assert s2["bed_generated"] is False and s2["n_discs"] == s1["n_discs"]
    with np.load(smoke_run / "bed_initial.npz") as a, np.load(out / "bed_initial.npz") as b:
        assert np.array_equal(a["x_m"], b["x_m"])
    # every bed parameter is part of the cache key; a run setting is not
    from coupling.core.bed_spec import place_bed
    from coupling.core.config import load_config

    def key(*sets):
        cfg, _ = load_config(SMOKE, list(sets))
        return place_bed(cfg, -0.6, 59.0, -1.0, 3.4, 9.81).key()

    base = key()
    for s in ("bed.radius_spread=0.05", "bed.disc_radius_m=0.07", "dem.friction=0.4", "run.seed=2",
              "bed.surface_gap_m=0.05", "dem.k_n_N_m=6e7"):
        assert key(s) != base, s
    assert key("run.duration_s=0.1", "output.gif=true") == base


def test_killed_run_resumes_to_the_same_end(smoke_run, cache, tmp_path, run_killed_after):
    out = tmp_path / "killed"
    # after the checkpoint at 0.1 s, before the next; stopped: no traceback, exit 128 + SIGINT
    assert run_killed_after(0.17, _argv(out, cache, "--gif")) == 130
    # the dead run left a complete CSV (up to its checkpoint) and no summary
    assert not (out / "summary.json").exists()
    header, part = _read_csv(out / "timeseries.csv")
    assert 5 <= part.shape[0] < 20 and np.all(np.isfinite(part))

    # a checkpoint written before the probe time's rename (dem_ms_per_substep) still resumes
    state_file = out / "checkpoint" / (out / "checkpoint" / "latest").read_text().strip() / "state.json"
    state = json.loads(state_file.read_text())
    state["dem_ms_per_substep"] = state.pop("dem_alone_probe_ms_per_substep")
    state_file.write_text(json.dumps(state))
    assert main(_argv(out, cache, "--gif", "--resume")) == 0
    h_full, full = _read_csv(smoke_run / "timeseries.csv")
    h_res, res = _read_csv(out / "timeseries.csv")
    assert h_full == h_res and full.shape == res.shape
    np.testing.assert_allclose(res, full, rtol=1e-9, atol=1e-6)
    assert np.array_equal(res[:, h_res.index("payload_discs")], full[:, h_full.index("payload_discs")])
    # the final DEM state (positions, velocities, contact forces of every disc) is the same too
    if (smoke_run / "vtk").is_dir():
        last = sorted((smoke_run / "vtk").glob("discs_*"))[-1]
        assert (out / "vtk" / last.name).read_bytes() == last.read_bytes()
    # the GIF of the resumed run holds the frames drawn before the kill too, and the same pixels
    from PIL import Image, ImageSequence

    with Image.open(smoke_run / "cutting.gif") as g_full, Image.open(out / "cutting.gif") as g_res:
        assert g_res.n_frames == g_full.n_frames > 5
        for a_im, b_im in zip(ImageSequence.Iterator(g_full), ImageSequence.Iterator(g_res)):
            assert np.array_equal(np.asarray(a_im.convert("RGB")), np.asarray(b_im.convert("RGB")))
        # the resumed run re-made the frames after its checkpoint and kept the ones before
        assert len(list((out / "gif_frames").glob("frame_*.npz"))) == g_res.n_frames
    s_full = json.loads((smoke_run / "summary.json").read_text())
    s_res = json.loads((out / "summary.json").read_text())
    for k in ("substeps", "simulated_time_s", "final_payload_kg", "peak_cutting_resistance_N",
              "drag_energy_J", "hoist_energy_J"):
        assert s_res[k] == pytest.approx(s_full[k], rel=1e-9, abs=1e-9), k


def test_a_bed_touching_the_bucket_is_refused(taichi_runtime, cache, tmp_path, capsys):
    """A bed placed into the bucket is a configuration error found at set-up: exit 2 naming the
    key, and nothing written (before: exit 1 after writing summary.json)."""
    out = tmp_path / "touching"
    assert main(_argv(out, cache, "--set", "bed.surface_gap_m=-0.5", "--set", "run.duration_s=0.02")) == 2
    assert "bed.surface_gap_m" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow
def test_sigkilled_process_resumes_to_the_same_end(smoke_run, cache, tmp_path):
    """The real thing: SIGKILL a child process after its first checkpoint, resume it in another."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "sigkill"
    cmd = [sys.executable, "-m", "coupling.run", *_argv(out, cache, "--set", "checkpoint.interval_s=0.05")]
    child = subprocess.Popen(cmd, cwd=str(CONFIGS.parent), stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    latest = out / "checkpoint" / "latest"
    t0 = time.monotonic()
    while not latest.exists() and child.poll() is None and time.monotonic() - t0 < 300:
        time.sleep(0.05)
    if child.poll() is not None:
        pytest.skip("the child finished before it could be killed")
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    assert not (out / "summary.json").exists()
    res = subprocess.run(cmd + ["--resume"], cwd=str(CONFIGS.parent), capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    h_full, full = _read_csv(smoke_run / "timeseries.csv")
    h_res, resumed = _read_csv(out / "timeseries.csv")
    assert h_full == h_res
    np.testing.assert_allclose(resumed, full, rtol=1e-9, atol=1e-6)
