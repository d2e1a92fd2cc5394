"""Particle-count scaling study (issue 5): the ladder through the CLI, one rung forced to fail,
per-child peak memory, the cost-exponent fit, rung selection and config errors.

Most cases drive ``python -m coupling.scaling`` against a stand-in for ``coupling.run`` written
below (same CLI, a summary.json of the contract in docs/ARCHITECTURE.md, a cost per substep that
is an exact power law of the disc count and a memory ballast proportional to it), so that what is
measured can be checked against what was put in. ``test_real_coupled_run_ladder`` runs the real
``coupling.run`` on configs/smoke.yaml.
"""
from __future__ import annotations

import csv
import json
import math
import sys
import textwrap
import time
from pathlib import Path

import psutil
import pytest
import yaml

from coupling.studies import scaling, scaling_report, study_config
from coupling.studies.procs import run_child
from coupling.studies.scaling import CSV_COLUMNS, load_study, select_rungs
from coupling.studies.scaling_report import fit_power_law
from coupling.studies.study_config import ConfigError
from _proc import assert_process_ends

REPO = Path(__file__).resolve().parents[1]

FAKE_RUN = textwrap.dedent('''
    """Stand-in for `python -m coupling.run CONFIG --out DIR --quiet --set k=v ...`."""
    import argparse, json, math, os, sys, time
    import yaml

    ap = argparse.ArgumentParser()
    ap.add_argument("config"); ap.add_argument("--out", required=True)
    ap.add_argument("--set", action="append", default=[]); ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--overwrite", action="store_true")
    a = ap.parse_args()
    cfg = yaml.safe_load(open(a.config))
    for kv in a.set:
        key, text = kv.split("=", 1)
        node = cfg
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = yaml.safe_load(text)
    def refuse(key, value, allowed):
        print(f"error: {key}: {value!r} is out of range, allowed {allowed}", file=sys.stderr)
        sys.exit(2)
    r = cfg["bed"]["disc_radius_m"]
    T = cfg["run"]["duration_s"]
    if not r > 0: refuse("bed.disc_radius_m", r, "> 0")
    if not T > 0: refuse("run.duration_s", T, "> 0")
    n = int(cfg["bed"]["area_m2"] * 0.8 / (math.pi * r * r))
    if cfg["fake"].get("pid_file"):
        open(cfg["fake"]["pid_file"], "w").write(str(os.getpid()))
        time.sleep(cfg["fake"].get("sleep_s", 0.0))
    ballast = b"\\x01" * (n * cfg["fake"]["bytes_per_disc"])   # resident: every byte written
    time.sleep(0.5)                                                # "running": memory is polled
    dt = 0.05 * r
    substeps = int(round(T / dt))
    dem_ms = 1e-4 * n ** cfg["fake"]["cost_exponent"]
    coupled_ms = 1.02 * dem_ms
    s = dict(status="ok", n_discs=n, disc_radius_m=r, dt_s=dt, substeps=substeps,
             simulated_time_s=T, wall_time_s=0.1, jit_compile_s=0.5, dem_ms_per_substep=dem_ms,
             coupled_ms_per_substep=coupled_ms, coupling_overhead_fraction=0.02, loop_cpu_per_wall=1.9,
             particle_steps_per_s=n / (coupled_ms * 1e-3), final_payload_kg=1000.0 + 1e4 * r,
             fill_factor=0.5, fill_time_s=T, hoist_energy_J=1.0, drag_energy_J=2.0,
             specific_energy_kWh_per_bcm=0.1, mean_cutting_resistance_N=2e5 * (1 + r),
             peak_cutting_resistance_N=4e5 * (1 + r),
             peaks={"cutting_fx_N": {"value": 4e5, "t_s": T / 2}})
    os.makedirs(a.out, exist_ok=True)
    if cfg["fake"].get("diverge"):   # like coupling.run: a run that dies writes a failed summary, exit 1
        s = dict(status="failed", n_discs=n, error="FloatingPointError: non-finite disc speeds")
    with open(os.path.join(a.out, "summary.json.tmp"), "w") as fh:
        json.dump(s, fh)
    os.replace(os.path.join(a.out, "summary.json.tmp"), os.path.join(a.out, "summary.json"))
    sys.exit(1 if s["status"] != "ok" else 0)
''')


def _write(path: Path, data) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture
def fake_study(tmp_path):
    """A base config and a four-rung ladder for the stand-in run: large first, small second, a
    third with an impossible duration (the run refuses it with exit status 2), a fourth that
    starts and dies (exit status 1 with a summary of status "failed")."""
    fake = tmp_path / "fake_run.py"
    fake.write_text(FAKE_RUN)
    _write(tmp_path / "base.yaml", {"bed": {"area_m2": 4.0, "disc_radius_m": 0.01},
                                    "run": {"duration_s": 1.0},
                                    "fake": {"cost_exponent": 1.25, "bytes_per_disc": 2000}})
    study = {
        "base_config": "base.yaml",
        "run_command": ["{python}", str(fake)],
        "keys": {"disc_radius": "bed.disc_radius_m", "duration": "run.duration_s", "arch": None},
        "duration_s": 0.01,
        "timeout_s": 120,
        "ladder": {"rungs": [
            {"name": "fine", "disc_radius_m": 0.005},     # ~40k discs, ~80 MB ballast
            {"name": "coarse", "disc_radius_m": 0.01},    # ~10k discs, ~20 MB ballast
            {"name": "broken", "disc_radius_m": 0.02, "set": {"run.duration_s": -1.0}},
            {"name": "diverged", "disc_radius_m": 0.02, "set": {"fake.diverge": True}},
        ]},
    }
    return _write(tmp_path / "scaling_test.yaml", study)


def _read_csv(path: Path) -> tuple[list[str], list[dict]]:
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        return list(reader.fieldnames), list(reader)


def test_ladder_through_cli_reports_failed_rung(fake_study, tmp_path):
    out = tmp_path / "out"
    rc = scaling.main([str(fake_study), "--out", str(out), "--quiet"])
    assert rc == 1  # one rung failed, the study still finished
    header, rows = _read_csv(out / "scaling.csv")
    assert header == list(CSV_COLUMNS)
    assert [r["rung"] for r in rows] == ["fine", "coarse", "broken", "diverged"]
    by = {r["rung"]: r for r in rows}

    for name in ("fine", "coarse"):
        row = by[name]
        assert row["status"] == "ok" and row["error"] == ""
        assert all(row[c] != "" for c in CSV_COLUMNS if c != "error"), row
        summ = json.loads((out / "rungs" / name / "summary.json").read_text())
        for col in ("n_discs", "substeps", "dem_ms_per_substep", "coupled_ms_per_substep",
                    "mean_cutting_resistance_N", "final_payload_kg", "dt_s"):
            assert float(row[col]) == pytest.approx(float(summ[col]), rel=1e-12), col
        # the study's duration went through --set: substeps = duration / dt
        assert int(row["substeps"]) == round(0.01 / float(row["dt_s"]))

    bad = by["broken"]
    assert bad["status"] == "failed"
    assert "exit status 2" in bad["error"] and "run.duration_s" in bad["error"]
    assert bad["n_discs"] == "" and not (out / "rungs" / "broken" / "summary.json").exists()

    # a run that started and died: its failed summary gives the reason, and it is left out of the fit
    div = by["diverged"]
    assert div["status"] == "failed" and div["error"] == "exit status 1: FloatingPointError: non-finite disc speeds"

    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_ok"] == 2 and summary["n_failed"] == 2
    # the stand-in's cost is exactly 1e-4 N^1.25 ms: the fit must recover the exponent
    assert summary["cost_exponent"] == pytest.approx(1.25, abs=1e-9)
    assert summary["cost_exponent_all_rungs"] == pytest.approx(1.25, abs=1e-9)
    assert summary["dem_cost_exponent"] == pytest.approx(1.25, abs=1e-9)
    assert summary["fit_n_discs_min"] == int(by["coarse"]["n_discs"])
    assert summary["fit_n_discs_max"] == int(by["fine"]["n_discs"])
    assert sorted(summary["fit_rungs"]) == ["coarse", "fine"]
    # per-child peak RSS: the ballast is 2000 B per disc, the larger rung ran first, so a
    # cumulative maximum over children (RUSAGE_CHILDREN) would give a slope of zero
    assert summary["rss_slope_B_per_disc"] == pytest.approx(2000.0, rel=0.15)
    assert float(by["fine"]["peak_rss_MiB"]) > float(by["coarse"]["peak_rss_MiB"])

    png = (out / "scaling.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_rungs_option_selects_and_rejects(fake_study, tmp_path):
    study = load_study(fake_study)
    assert [r.name for r in select_rungs(study.rungs, "2,coarse")] == ["broken", "coarse"]
    assert [r.name for r in select_rungs(study.rungs, "0,fine")] == ["fine"]
    with pytest.raises(ConfigError, match="--rungs"):
        select_rungs(study.rungs, "fine,7")
    out = tmp_path / "sel"
    assert scaling.main([str(fake_study), "--out", str(out), "--quiet", "--rungs", "coarse"]) == 0
    _, rows = _read_csv(out / "scaling.csv")
    assert [r["rung"] for r in rows] == ["coarse"]
    # one successful rung: no exponent can be fitted, and the summary says why
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cost_exponent"] is None and "two distinct" in summary["cost_exponent_note"]
    assert scaling.main([str(fake_study), "--out", str(tmp_path / "x"), "--rungs", "nope"]) == 2
    assert not (tmp_path / "x").exists()


def test_default_ladder_halves_radius_and_passes_arch(tmp_path):
    _write(tmp_path / "bench.yaml", {"bed": {"disc_radius_m": 0.04}})
    cfg = _write(tmp_path / "s.yaml", {"base_config": "bench.yaml", "duration_s": 0.2,
                                       "ladder": {"halvings": 3}, "set": {"output.vtk": False}})
    study = load_study(cfg, arch="cuda")
    radii = [r.disc_radius_m for r in study.rungs]
    assert radii == pytest.approx([0.04, 0.02, 0.01, 0.005])
    # 2-D: a fixed bed holds ~1/r^2 discs, so three halvings are 4^3 = 64x the disc count
    assert (radii[0] / radii[-1]) ** 2 == pytest.approx(64.0)
    for rung in study.rungs:
        ov = dict(rung.overrides)
        assert ov["bed.disc_radius_m"] == rung.disc_radius_m
        assert ov["run.duration_s"] == 0.2 and ov["run.arch"] == "cuda" and ov["output.vtk"] is False
    args = study_config.set_args(study.rungs[1].overrides)
    assert "bed.disc_radius_m=0.02" in args and "output.vtk=false" in args


@pytest.mark.parametrize("name, n_rungs, window_s", [("scaling.yaml", 4, 0.24),
                                                    ("scaling_converge.yaml", 3, 1.2)])
def test_shipped_studies_halve_the_bench_radius_and_each_rung_is_a_valid_run(name, n_rungs, window_s):
    # the studies in configs/ load, halve the bench's radius rung by rung, and every rung's
    # overrides give a coupled-run configuration that validates (the timing study turns the
    # energy ledger off like the pictures; the cut itself is the bench's)
    from coupling.core.config import load_config

    root = Path(__file__).resolve().parents[1] / "configs"
    study = load_study(root / name)
    bench_r = yaml.safe_load((root / "bench_prescribed.yaml").read_text())["bed"]["disc_radius_m"]
    radii = [r.disc_radius_m for r in study.rungs]
    assert len(radii) == n_rungs
    assert radii == pytest.approx([bench_r / 2 ** k for k in range(n_rungs)])
    assert dict(study.rungs[0].overrides)["run.duration_s"] == window_s
    for rung in study.rungs:
        cfg, _ = load_config(root / "bench_prescribed.yaml", [f"{k}={study_config.format_value(v)}" for k, v in rung.overrides])
        assert cfg.bed.disc_radius_m == rung.disc_radius_m
        assert cfg.output.bed_energy is False and cfg.output.gif is False


@pytest.mark.parametrize("bad, key", [
    ({"duration_s": -1.0}, "duration_s"),
    ({"ladder": {"halvings": 2, "rungs": [{"name": "a", "disc_radius_m": 0.01}]}}, "ladder"),
    ({"ladder": {"rungs": [{"name": "a", "disc_radius_m": 0.0}]}}, "ladder.rungs.0.disc_radius_m"),
    ({"wibble": 1}, "wibble"),
])
def test_bad_config_exit_2_names_key(tmp_path, capsys, bad, key):
    _write(tmp_path / "bench.yaml", {"bed": {"disc_radius_m": 0.04}})
    cfg = {"base_config": "bench.yaml", "duration_s": 0.2, "ladder": {"halvings": 1}}
    cfg.update(bad)
    path = _write(tmp_path / "s.yaml", cfg)
    assert scaling.main([str(path), "--out", str(tmp_path / "o")]) == 2
    assert key in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_sigterm_to_the_study_ends_the_running_rung(fake_study, tmp_path):
    import signal
    import subprocess

    pid_file = tmp_path / "rung.pid"
    study = yaml.safe_load(fake_study.read_text())
    study["ladder"]["rungs"] = [{"name": "slow", "disc_radius_m": 0.02,
                                 "set": {"fake.pid_file": str(pid_file), "fake.sleep_s": 60}}]
    path = _write(tmp_path / "slow.yaml", study)
    proc = subprocess.Popen([sys.executable, "-m", "coupling.scaling", str(path), "--out",
                             str(tmp_path / "o"), "--quiet"], cwd=REPO)
    deadline = time.monotonic() + 60
    while not (pid_file.exists() and pid_file.read_text()):
        assert time.monotonic() < deadline and proc.poll() is None, "the rung never started"
        time.sleep(0.05)
    rung_pid = int(pid_file.read_text())
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) != 0
    _, rows = _read_csv(tmp_path / "o" / "scaling.csv")  # the stopped rung is on record
    assert [(r["rung"], r["status"]) for r in rows] == [("slow", "interrupted")]
    assert_process_ends(rung_pid, 10, "rung (outlived the study)")


def test_run_child_timeout_kills_process_group(tmp_path):
    # the child starts a grandchild; both must be gone after the timeout
    code = ("import subprocess, sys, time\n"
            "p = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'])\n"
            "print(p.pid, flush=True)\n"
            "time.sleep(60)\n")
    res = run_child([sys.executable, "-c", code], log_path=tmp_path / "t.log", timeout_s=1.0)
    assert res.timed_out and res.returncode is None
    assert "timed out" in res.error()
    grandchild = int((tmp_path / "t.log").read_text().split()[0])
    deadline = time.monotonic() + 5.0
    while True:  # gone, or a zombie waiting for whoever adopted it to reap it
        try:
            state = psutil.Process(grandchild).status()
        except psutil.NoSuchProcess:
            break
        if state == psutil.STATUS_ZOMBIE:
            break
        assert time.monotonic() < deadline, f"grandchild {grandchild} still {state}"
        time.sleep(0.05)


def test_run_child_peak_rss_is_per_child(tmp_path):
    # the parent first grows to 300 MiB, so a high-water mark inherited across fork/exec
    # (what ru_maxrss from wait4 reports on Linux) would make the small child look large
    parent_ballast = b"\x01" * (300 * 2**20)
    big = run_child([sys.executable, "-c", "import time; b = b'\\x01' * (200 * 2**20); time.sleep(0.5)"],
                    log_path=tmp_path / "a.log")
    small = run_child([sys.executable, "-c", "import time; time.sleep(0.5)"], log_path=tmp_path / "b.log")
    del parent_ballast
    assert big.returncode == 0 and small.returncode == 0
    assert big.peak_rss_B >= 200 * 2**20
    assert small.peak_rss_B < big.peak_rss_B - 150 * 2**20
    failed = run_child([sys.executable, "-c", "import sys; print('boom'); sys.exit(3)"],
                       log_path=tmp_path / "c.log")
    assert failed.returncode == 3 and failed.error() == "exit status 3: boom"


def test_fit_power_law_recovers_exponent_and_needs_two_points():
    n = [1e4, 6e4, 2.5e5, 1e6]
    p, c = fit_power_law(n, [3e-3 * x ** 1.07 for x in n])
    assert p == pytest.approx(1.07, abs=1e-12) and c == pytest.approx(3e-3, rel=1e-9)
    # least squares, not end points: a perturbed middle point moves the slope by the normal equations
    y = [math.log(3e-3 * x) for x in n]
    y[1] += 0.1
    x = [math.log(v) for v in n]
    xm, ym = sum(x) / 4, sum(y) / 4
    expected = sum((a - xm) * (b - ym) for a, b in zip(x, y)) / sum((a - xm) ** 2 for a in x)
    assert fit_power_law(n, [math.exp(v) for v in y])[0] == pytest.approx(expected, rel=1e-12)
    with pytest.raises(ValueError):
        fit_power_law([1e4, 1e4], [1.0, 2.0])


def test_fit_range_excludes_small_rungs_and_failures():
    def row(name, n, ms, status="ok"):
        return {"rung": name, "n_discs": n, "coupled_ms_per_substep": ms, "dem_ms_per_substep": ms,
                "peak_rss_MiB": None, "status": status}
    # fixed overhead dominates the smallest rung; the failed rung carries no cost
    rows = [row("a", 1e3, 5.0), row("b", 6e4, 6e4 * 1e-4), row("c", 2.5e5, 2.5e5 * 1e-4),
            row("d", 1e6, None, status="failed")]
    fit = scaling_report.analyse(rows, fit_min_n_discs=50_000)
    assert fit["cost_exponent"] == pytest.approx(1.0, abs=1e-12)
    assert (fit["fit_n_discs_min"], fit["fit_n_discs_max"], fit["fit_rungs"]) == (60000, 250000, ["b", "c"])
    assert fit["cost_exponent_all_rungs"] < 0.9  # the small rung's overhead flattens the curve


def test_real_coupled_run_ladder(tmp_path):
    """Two tiny rungs of configs/smoke.yaml through the real coupling.run; one is forced to fail."""
    smoke = REPO / "configs" / "smoke.yaml"
    base = yaml.safe_load(smoke.read_text())
    keys = yaml.safe_load((REPO / "configs" / "scaling.yaml").read_text()).get("keys", {})
    rkey = keys.get("disc_radius", "bed.disc_radius_m")
    r0 = study_config.lookup(base, rkey)
    assert r0, f"configs/smoke.yaml has no {rkey}"
    study = _write(tmp_path / "scaling_smoke.yaml", {
        "base_config": str(smoke),
        "keys": keys,
        "duration_s": 0.01,
        "timeout_s": 600,
        "ladder": {"rungs": [
            {"name": "smoke", "disc_radius_m": r0},
            {"name": "broken", "disc_radius_m": r0, "set": {keys.get("duration", "run.duration_s"): -1.0}},
        ]},
    })
    out = tmp_path / "out"
    rc = scaling.main([str(study), "--out", str(out), "--quiet"])
    header, rows = _read_csv(out / "scaling.csv")
    assert header == list(CSV_COLUMNS)
    ok, bad = rows
    assert ok["status"] == "ok", ok["error"]
    assert rc == 1  # the broken rung
    summ = json.loads((out / "rungs" / "smoke" / "summary.json").read_text())
    for col in ("n_discs", "dt_s", "substeps", "dem_ms_per_substep", "coupled_ms_per_substep",
                "particle_steps_per_s", "mean_cutting_resistance_N", "final_payload_kg"):
        assert ok[col] != "" and float(ok[col]) == pytest.approx(float(summ[col]), rel=1e-9), col
    assert int(ok["n_discs"]) > 0 and float(ok["peak_rss_MiB"]) > 0
    assert bad["status"] == "failed" and "exit status 2" in bad["error"] and "duration_s" in bad["error"]
    assert (out / "scaling.png").stat().st_size > 10_000
