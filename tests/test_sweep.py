"""Parameter sweeps on Dask (issue 6): a 2x2 factorial on a real 2-worker LocalCluster, resume,
a failing run retried once and recorded while the others complete, stable run ids, the
Latin-hypercube design, main effects and config errors.

The cluster cases drive ``python -m coupling.sweep`` against a stand-in for ``coupling.run``
(same CLI; refuses a negative value with exit status 2 naming the key, as the real run refuses an
out-of-range one; writes a summary.json of the contract whose responses are a known function of
the factor levels; logs every invocation). ``test_real_sweep_smoke`` runs configs/sweep_smoke.yaml
with the real ``coupling.run``.
"""
from __future__ import annotations

import csv
import itertools
import json
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from coupling.studies import sweep as sw
from coupling.studies.study_config import ConfigError, lookup
from coupling.studies.sweep_design import Point, latin_hypercube, load_sweep, run_id
from coupling.studies.sweep_plot import main_effects, point_intervals
from coupling.studies.sweep_replicates import (SIGNIFICANCE_COLUMNS, neighbour_pairs, significance_table,
                                               sweep_seeds)
from _proc import assert_process_ends

REPO = Path(__file__).resolve().parents[1]

NOISE_KG = 3.0   # sd of the stand-in run's noisy_kg over seeds (its "bed")
FAKE_RUN = textwrap.dedent('''
    """Stand-in for `python -m coupling.run CONFIG --out DIR --quiet --set k=v ...`."""
    import argparse, json, os, random, sys
    import yaml

    ap = argparse.ArgumentParser()
    ap.add_argument("config"); ap.add_argument("--out", required=True)
    ap.add_argument("--set", action="append", default=[]); ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--overwrite", action="store_true")
    ap.add_argument("--resume", action="store_true")
    a = ap.parse_args()
    name = os.path.basename(a.out)
    tail = os.path.basename(os.path.dirname(a.out)) + "/" + name
    cfg = yaml.safe_load(open(a.config))
    seed = int(dict(kv.split("=", 1) for kv in a.set).get("run.seed", cfg.get("run", {}).get("seed", 0)))
    with open(os.environ["FAKE_RUN_LOG"], "a") as fh:   # every invocation, refused ones too
        fh.write(f"{name} {os.environ.get('TI_CPU_MAX_NUM_THREADS', '-')} {tail} {seed}\\n")
    for kv in a.set:
        key, text = kv.split("=", 1)
        value = yaml.safe_load(text)
        if isinstance(value, (int, float)) and value < 0:
            print(f"error: {key}: {value!r} is out of range, allowed >= 0", file=sys.stderr)
            sys.exit(2)
        node = cfg
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    run = cfg.get("run", {})
    os.makedirs(a.out, exist_ok=True)
    if int(run.get("replicates", 1)) > 1:   # like coupling.run: an ensemble, no summary.json
        with open(os.path.join(a.out, "ensemble.json"), "w") as fh:
            json.dump({"replicates": []}, fh)
        sys.exit(0)
    with open(os.path.join(a.out, "config.resolved.yaml"), "w") as fh:
        yaml.safe_dump(cfg, fh)
    x, y = float(cfg["a"]["x"]), float(cfg["b"]["y"])
    if y == 99:                        # a run still going when the sweep is stopped
        import time
        time.sleep(120)
    if y == 98 and name == "replicate_001" and not os.path.exists(os.environ.get("FAKE_RELEASE", "")):
        import time                    # a replicate still going when the sweep is stopped
        time.sleep(120)
    if y == 7 or (y == 8 and name == "replicate_001"):   # dies (exit status 1, like a crash)
        print("RuntimeError: simulated crash", file=sys.stderr)
        sys.exit(1)
    # noisy_kg: the bed's randomness, a normal draw of sd NOISE_KG from the run's seed
    noisy = 1000.0 + 100.0 * x + y + NOISE_KG * random.Random(seed).gauss(0.0, 1.0)
    s = dict(status="ok", n_discs=300, wall_time_s=0.2, final_payload_kg=1000.0 + 100.0 * x + y,
             fill_time_s=x * y, noisy_kg=noisy,
             peaks={"drag_tension_N": {"value": 5e5 + x, "t_s": 0.1}})
    with open(os.path.join(a.out, "summary.json.tmp"), "w") as fh:
        json.dump(s, fh)
    os.replace(os.path.join(a.out, "summary.json.tmp"), os.path.join(a.out, "summary.json"))
''').replace("NOISE_KG", repr(NOISE_KG))
RESPONSES = ["final_payload_kg", "fill_time_s", "peaks.drag_tension_N.value"]


def _write(path: Path, data) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _read_csv(path: Path) -> tuple[list[str], list[dict]]:
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        return list(reader.fieldnames), list(reader)


@pytest.fixture
def fake_sweep(tmp_path, monkeypatch):
    """Writes the stand-in run and returns make(y_levels) -> path of a 2x2 factorial sweep YAML."""
    fake = tmp_path / "fake_run.py"
    fake.write_text(FAKE_RUN)
    log = tmp_path / "invocations.log"
    log.touch()
    monkeypatch.setenv("FAKE_RUN_LOG", str(log))  # inherited by the cluster's worker processes
    _write(tmp_path / "base.yaml", {"a": {"x": 0.0}, "b": {"y": 0.0}})

    def make(y_levels, name="sweep_test.yaml", responses=RESPONSES, **extra):
        return _write(tmp_path / name, {
            "base_config": "base.yaml",
            "run_command": ["{python}", str(fake)],
            "design": {"kind": "factorial", "factors": {"a.x": [1.0, 2.0], "b.y": y_levels}},
            "responses": list(responses),
            "timeout_s": 120,
            **extra,
        })

    make.log = log
    return make


def _invocations(log: Path) -> list[str]:
    return [line.split()[0] for line in log.read_text().splitlines()]


def _run_tails(log: Path) -> list[str]:
    """``<run_id>/<replicate>`` (or ``runs/<run_id>``) of every invocation of the stand-in run."""
    return [line.split()[2] for line in log.read_text().splitlines()]


def _stat_columns(responses) -> list[str]:
    return [f"{r}{s}" for r in responses for s in ("_std", "_ci95_lo", "_ci95_hi", "_n")]


def test_factorial_on_local_cluster_then_resume(fake_sweep, tmp_path):
    cfg = fake_sweep([10, 20])
    out = tmp_path / "out"
    assert sw.main([str(cfg), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    header, rows = _read_csv(out / "sweep.csv")
    assert header == ["run_id", "a.x", "b.y", *RESPONSES, *_stat_columns(RESPONSES),
                      "replicates", "failed_replicates", *sw.STATUS_COLUMNS]
    assert len(rows) == 4
    # every combination of the levels exactly once
    assert sorted((float(r["a.x"]), int(r["b.y"])) for r in rows) == \
        sorted(itertools.product([1.0, 2.0], [10, 20]))
    for r in rows:
        assert r["status"] == "ok" and r["error"] == "" and r["attempts"] == "1"
        summ = json.loads((out / "runs" / r["run_id"] / "summary.json").read_text())
        x, y = float(r["a.x"]), float(r["b.y"])
        assert float(r["final_payload_kg"]) == summ["final_payload_kg"] == 1000.0 + 100.0 * x + y
        assert float(r["fill_time_s"]) == pytest.approx(x * y)
        assert float(r["peaks.drag_tension_N.value"]) == summ["peaks"]["drag_tension_N"]["value"]
        # one run per point: n = 1, no spread and no interval; no replicate folders, no seed set
        assert r["replicates"] == "1" and r["failed_replicates"] == ""
        for resp in RESPONSES:
            assert r[f"{resp}_n"] == "1"
            assert r[f"{resp}_std"] == r[f"{resp}_ci95_lo"] == r[f"{resp}_ci95_hi"] == ""
    assert not (out / "sweep_significance.csv").exists() and not (out / "sweep_replicates.json").exists()
    assert {line.split()[3] for line in fake_sweep.log.read_text().splitlines()} == {"0"}
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(r["run_id"] for r in rows)
    calls = (fake_sweep.log.read_text().split("\n"))
    assert len(_invocations(fake_sweep.log)) == 4
    # 2 local workers on this machine's cores: each run's Taichi CPU threads = max(1, cores // 2)
    assert {c.split()[1] for c in calls if c} == {str(max(1, sw.available_cores() // 2))}
    png = (out / "sweep.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"

    mtimes = {r["run_id"]: (out / "runs" / r["run_id"] / "summary.json").stat().st_mtime_ns for r in rows}
    assert sw.main([str(cfg), "--out", str(out), "--quiet"]) == 0  # rerun: nothing new to run
    assert len(_invocations(fake_sweep.log)) == 4
    _, again = _read_csv(out / "sweep.csv")
    assert [r["run_id"] for r in again] == [r["run_id"] for r in rows]  # stable ids
    assert all(r["status"] == "ok" and r["attempts"] == "0" for r in again)
    assert [r["final_payload_kg"] for r in again] == [r["final_payload_kg"] for r in rows]
    assert mtimes == {r["run_id"]: (out / "runs" / r["run_id"] / "summary.json").stat().st_mtime_ns
                      for r in again}


def test_sweep_on_an_existing_scheduler(fake_sweep, tmp_path):
    """--scheduler ADDRESS: the runs go to a cluster started elsewhere (here a LocalCluster of two
    single-thread workers standing in for `dask scheduler` + `dask worker --nthreads 1`); each
    worker caps its run's threads at the cores of its machine over the cluster's slots there."""
    from distributed import LocalCluster

    cfg = fake_sweep([10, 20])
    out = tmp_path / "out"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert sw.main([str(cfg), "--out", str(out), "--scheduler", cluster.scheduler_address,
                        "--quiet"]) == 0
    _, rows = _read_csv(out / "sweep.csv")
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows)
    threads = {line.split()[1] for line in fake_sweep.log.read_text().splitlines()}
    assert threads == {str(max(1, sw.available_cores() // 2))}


def test_crashed_runs_retried_once_config_errors_not(fake_sweep, tmp_path):
    """A run that crashes (exit 1) is run once more; a run refused for its configuration (exit 2)
    is recorded at once: running it again cannot help."""
    cfg = fake_sweep([10, -5, 7])  # b.y = -5 is out of range (exit 2); b.y = 7 crashes (exit 1)
    out = tmp_path / "out"
    assert sw.main([str(cfg), "--out", str(out), "--workers", "2", "--quiet"]) == 1
    _, rows = _read_csv(out / "sweep.csv")
    calls = _invocations(fake_sweep.log)
    by_y = {y: [r for r in rows if r["b.y"] == y] for y in ("10", "-5", "7")}
    assert all(len(v) == 2 for v in by_y.values())
    for r in by_y["10"]:
        assert r["status"] == "ok" and r["attempts"] == "1" and calls.count(r["run_id"]) == 1
        assert (out / "runs" / r["run_id"] / "summary.json").exists()
    for r in by_y["-5"]:
        assert r["status"] == "failed" and r["attempts"] == "1" and calls.count(r["run_id"]) == 1
        assert "exit status 2" in r["error"] and "b.y" in r["error"]
        assert r["final_payload_kg"] == "" and not (out / "runs" / r["run_id"] / "summary.json").exists()
    for r in by_y["7"]:
        assert r["status"] == "failed" and r["attempts"] == "2" and calls.count(r["run_id"]) == 2
        assert "exit status 1" in r["error"] and "simulated crash" in r["error"]


def test_sigint_stops_the_sweep_cleanly_and_its_csv_is_true(fake_sweep, tmp_path):
    """SIGINT to a sweep: exit 130, no traceback, sweep.csv shows the runs that finished as ok and
    the ones stopped as pending (before: a KeyboardInterrupt traceback, finished runs pending)."""
    import os
    import signal
    import subprocess
    import time

    cfg = fake_sweep([10, 99])      # y = 99 runs for two minutes
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "coupling.sweep", str(cfg), "--out", str(out),
                             "--workers", "2", "--quiet"], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    t0 = time.monotonic()
    while len(list((out / "runs").glob("*/summary.json"))) < 2:
        assert proc.poll() is None and time.monotonic() - t0 < 120, proc.stderr.read() if proc.poll() else ""
        time.sleep(0.1)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    _, rows = _read_csv(out / "sweep.csv")
    for r in rows:
        finished = (out / "runs" / r["run_id"] / "summary.json").exists()
        assert r["status"] == ("ok" if finished else "pending"), r
    assert sorted(r["status"] for r in rows) == ["ok", "ok", "pending", "pending"]


def test_closing_the_cluster_ends_runs_in_flight(tmp_path):
    """A sweep stopped mid-run (Ctrl-C closes its local cluster) leaves no coupled run behind."""
    import time

    import psutil
    from distributed import Client, LocalCluster

    pidfile = tmp_path / "pid"
    sleeper = tmp_path / "sleeper.py"
    sleeper.write_text("import os, sys, time\n"
                       f"open({str(pidfile)!r}, 'w').write(str(os.getpid()))\n"
                       "time.sleep(120)\n")
    task = dict(command=["{python}", str(sleeper)], base_config="unused.yaml", timeout_s=300,
                threads_key=None, threads=1, slots_by_host={}, cwd=str(tmp_path), overrides=[],
                run_dir=str(tmp_path / "run"), log_path=str(tmp_path / "run.log"))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            client.register_plugin(sw.KillRunsOnClose())
            fut = client.submit(sw.run_one, task, pure=False)
            deadline = time.monotonic() + 60
            while not pidfile.exists() or not pidfile.read_text():
                assert time.monotonic() < deadline, "the run never started"
                time.sleep(0.1)
            pid = int(pidfile.read_text())
            assert psutil.pid_exists(pid)
            del fut
    assert_process_ends(pid, 10, "run (outlived its cluster)", poll_s=0.1)


# ----------------------------------------------------------------------------------------------
# Replicates (issue 16)
# ----------------------------------------------------------------------------------------------

def _rule_seeds(base_seed: int, rid: str, n: int) -> list[int]:
    """The seed rule of docs/SWEEPS.md, written out here: replicate_seeds of the point's seed."""
    import numpy as np

    from coupling.studies.replicates import replicate_seeds

    word = np.random.SeedSequence(base_seed, spawn_key=(int(rid[4:], 16),)).generate_state(1, np.uint32)[0]
    return replicate_seeds(int(word) & 0x7FFFFFFF, n)


def _replicate_values(out: Path, rid: str, key: str) -> dict[str, float]:
    """``{replicate: value of key}`` from the ok summaries on disk of design point ``rid``."""
    vals = {}
    for d in sorted((out / "runs" / rid).glob("replicate_*")):
        f = d / "summary.json"
        if f.exists():
            vals[d.name] = float(lookup(json.loads(f.read_text()), key))
    return vals


def test_replicates_csv_columns_seeds_and_significance(fake_sweep, tmp_path):
    """replicates: 3 on the stand-in: 4 points x 3 replicates = 12 runs (plus retries); sweep.csv's
    mean, std, t-interval and n per response are those of the replicate summaries on disk; a
    replicate that crashes twice is named in failed_replicates and left out of n; every run has
    its own seed by the documented rule; sweep_significance.csv holds Welch's test of each of the
    4 neighbouring pairs and flags the real 100 kg step of a.x."""
    import numpy as np
    from scipy import stats

    resp = RESPONSES + ["noisy_kg"]
    cfg = fake_sweep([8, 20], responses=resp, replicates=3)   # b.y = 8: replicate_001 crashes
    out = tmp_path / "out"
    assert sw.main([str(cfg), "--out", str(out), "--workers", "2", "--quiet"]) == 1
    header, rows = _read_csv(out / "sweep.csv")
    assert header == ["run_id", "a.x", "b.y", *resp, *_stat_columns(resp), "replicates",
                      "failed_replicates", *sw.STATUS_COLUMNS]
    tails = _run_tails(fake_sweep.log)
    assert len(tails) == 12 + 2                      # the two crashing replicates were retried once
    manifest = json.loads((out / "sweep_replicates.json").read_text())
    all_seeds = []
    for r in rows:
        rid, y = r["run_id"], int(r["b.y"])
        names = [f"replicate_{k:03d}" for k in range(3)]
        assert sorted(p.name for p in (out / "runs" / rid).iterdir()) == names
        seeds = [yaml.safe_load((out / "runs" / rid / n / "config.resolved.yaml").read_text())["run"]["seed"]
                 for n in names]
        assert seeds == _rule_seeds(0, rid, 3) == list(manifest["points"][rid]["seeds"].values())
        all_seeds += seeds
        for n in names:   # each replicate is one run, not an ensemble of its own
            resolved = yaml.safe_load((out / "runs" / rid / n / "config.resolved.yaml").read_text())
            assert resolved["run"]["replicates"] == 1
        assert r["replicates"] == "3"
        if y == 8:
            assert r["status"] == "partial" and r["failed_replicates"] == "replicate_001"
            assert "replicate_001: failed" in r["error"] and "simulated crash" in r["error"]
            assert tails.count(f"{rid}/replicate_001") == 2
        else:
            assert r["status"] == "ok" and r["failed_replicates"] == "" and r["error"] == ""
        for key in resp:
            vals = _replicate_values(out, rid, key)
            assert sorted(vals) == [n for n in names if not (y == 8 and n == "replicate_001")]
            x = np.array(list(vals.values()))
            n = x.size
            half = stats.t.ppf(0.975, n - 1) * x.std(ddof=1) / np.sqrt(n)
            assert int(r[f"{key}_n"]) == n
            assert float(r[key]) == pytest.approx(x.mean(), rel=1e-12)
            assert float(r[f"{key}_std"]) == pytest.approx(x.std(ddof=1), rel=1e-9, abs=1e-9)
            assert float(r[f"{key}_ci95_lo"]) == pytest.approx(x.mean() - half, rel=1e-12, abs=1e-9)
            assert float(r[f"{key}_ci95_hi"]) == pytest.approx(x.mean() + half, rel=1e-12, abs=1e-9)
        # the seed is the only thing that differs between replicates: noisy_kg spreads, the rest not
        assert float(r["noisy_kg_std"]) > 0.0 and float(r["final_payload_kg_std"]) == 0.0
    assert len(set(all_seeds)) == 12                  # no two runs of the sweep share a seed

    header, sig = _read_csv(out / "sweep_significance.csv")
    assert header == list(SIGNIFICANCE_COLUMNS)
    assert len(sig) == 4 * len(resp)                  # (2-1)*2 + 2*(2-1) neighbouring pairs
    by_id = {r["run_id"]: r for r in rows}
    for t in sig:
        a, b = by_id[t["run_id_a"]], by_id[t["run_id_b"]]
        moved = [k for k in ("a.x", "b.y") if a[k] != b[k]]
        assert moved == [t["factor"]] and float(a[t["factor"]]) < float(b[t["factor"]])
        va = list(_replicate_values(out, a["run_id"], t["response"]).values())
        vb = list(_replicate_values(out, b["run_id"], t["response"]).values())
        assert (int(t["n_a"]), int(t["n_b"])) == (len(va), len(vb))
        assert float(t["mean_difference"]) == pytest.approx(np.mean(vb) - np.mean(va), rel=1e-9, abs=1e-9)
        if t["response"] == "noisy_kg":
            p = stats.ttest_ind(vb, va, equal_var=False).pvalue
            assert float(t["p_value"]) == pytest.approx(p, rel=1e-9)
            if t["factor"] == "a.x":   # a 100 kg step against a spread of 3 kg: always found
                assert t["significant"] == "True" and float(t["mean_difference"]) > 90.0
    assert (out / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    # the same folder for one run per point would overwrite the replicates: refused, nothing changed
    single = fake_sweep([8, 20], name="single.yaml", responses=resp)
    before = (out / "sweep.csv").read_bytes()
    assert sw.main([str(single), "--out", str(out), "--quiet"]) == 2
    assert (out / "sweep.csv").read_bytes() == before and len(_run_tails(fake_sweep.log)) == 14


def test_base_config_replicates_are_run_as_replicates(fake_sweep, tmp_path):
    """A base config with run.replicates: 2 (before: each point's child ran an ensemble of its own,
    which writes no summary.json, so every point was recorded failed): the sweep runs 2 replicates
    per point, each a single run (--set run.replicates=1), and all are ok."""
    _write(tmp_path / "base.yaml", {"a": {"x": 0.0}, "b": {"y": 0.0}, "run": {"replicates": 2, "seed": 5}})
    cfg = fake_sweep([10, 20], responses=["noisy_kg"])
    out = tmp_path / "out"
    assert sw.main([str(cfg), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    _, rows = _read_csv(out / "sweep.csv")
    assert all(r["status"] == "ok" and r["replicates"] == "2" and r["noisy_kg_n"] == "2" for r in rows)
    tails = _run_tails(fake_sweep.log)
    assert sorted(tails) == sorted(f"{r['run_id']}/replicate_{k:03d}" for r in rows for k in range(2))
    for r in rows:   # seeds from the base config's run.seed
        logged = [int(line.split()[3]) for line in fake_sweep.log.read_text().splitlines()
                  if line.split()[2].startswith(r["run_id"] + "/")]
        assert sorted(logged) == sorted(_rule_seeds(5, r["run_id"], 2))
        assert not (out / "runs" / r["run_id"] / "replicate_000" / "ensemble.json").exists()


def test_replicates_stopped_midway_rerun_only_the_unfinished(fake_sweep, tmp_path, monkeypatch):
    """SIGINT while the second replicate of each point runs: exit 130, sweep.csv shows each point
    pending with the finished replicate's value (n = 1); the same command runs only those two
    replicates; a changed base seed then reruns every replicate with its new seed."""
    import os
    import signal
    import subprocess
    import time

    release = tmp_path / "release"
    monkeypatch.setenv("FAKE_RELEASE", str(release))   # inherited by the runs
    cfg = fake_sweep([98], responses=["noisy_kg"], replicates=2)   # b.y = 98: replicate_001 hangs
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "coupling.sweep", str(cfg), "--out", str(out),
                             "--workers", "2", "--quiet"], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    t0 = time.monotonic()
    while len(_run_tails(fake_sweep.log)) < 4 or len(list((out / "runs").glob("*/*/summary.json"))) < 2:
        assert proc.poll() is None and time.monotonic() - t0 < 120, proc.stderr.read() if proc.poll() else ""
        time.sleep(0.1)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    # no traceback of the sweep's own (a Dask worker may log a heartbeat cut off by the shutdown)
    assert "KeyboardInterrupt" not in err and "coupling/studies" not in err, err
    _, rows = _read_csv(out / "sweep.csv")
    assert len(rows) == 2
    for r in rows:
        assert r["status"] == "pending" and "1 of 2 replicates" in r["error"]
        assert r["noisy_kg_n"] == "1" and r["noisy_kg_std"] == ""
        assert (out / "runs" / r["run_id"] / "replicate_000" / "summary.json").exists()
        assert not (out / "runs" / r["run_id"] / "replicate_001" / "summary.json").exists()
    first = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/replicate_000/summary.json")}

    release.touch()
    n_before = len(_run_tails(fake_sweep.log))
    assert sw.main([str(cfg), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    again = _run_tails(fake_sweep.log)[n_before:]
    assert sorted(again) == sorted(f"{r['run_id']}/replicate_001" for r in rows)
    assert first == {p: p.stat().st_mtime_ns for p in first}      # the finished ones untouched
    _, rows = _read_csv(out / "sweep.csv")
    assert all(r["status"] == "ok" and r["noisy_kg_n"] == "2" for r in rows)
    assert len(_read_csv(out / "sweep_significance.csv")[1]) == 1  # one pair (a.x), one response

    assert sw.main([str(cfg), "--out", str(out), "--quiet"]) == 0  # complete: nothing runs
    assert len(_run_tails(fake_sweep.log)) == n_before + 2

    _write(tmp_path / "base.yaml", {"a": {"x": 0.0}, "b": {"y": 0.0}, "run": {"seed": 11}})
    assert sw.main([str(cfg), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    assert len(_run_tails(fake_sweep.log)) == n_before + 2 + 4     # another seed: all four again
    for r in rows:
        got = [yaml.safe_load((out / "runs" / r["run_id"] / f"replicate_{k:03d}" / "config.resolved.yaml")
                              .read_text())["run"]["seed"] for k in range(2)]
        assert got == _rule_seeds(11, r["run_id"], 2) != _rule_seeds(0, r["run_id"], 2)


def _points(factors: dict) -> list:
    keys = list(factors)
    return [Point(run_id(tuple(zip(keys, c))), tuple(zip(keys, c)))
            for c in itertools.product(*factors.values())]


def test_significance_table_finds_real_differences_and_keeps_its_level():
    """Neighbours of a 2 x 3 factorial are the 7 pairs one level step apart in one factor (no
    diagonals, no two-step pairs); a 10-sd shift in a is flagged in every a pair; over many
    draws of two points from one distribution the fraction flagged is the level (0.05), and the
    p-values are about uniform (a fifth below 0.2); a 1-sd shift at n = 20 is found most of the
    time (power); one value per point is no test, two constant equal points not significant."""
    import numpy as np
    from scipy import stats

    pts = _points({"a": [2.0, 1.0], "b": ["soft", "hard", "wet"]})  # a listed high-low: ordered up
    pairs = neighbour_pairs(pts, ["a", "b"])
    assert len(pairs) == 7
    for f, p, q in pairs:
        lp, lq = dict(p.levels), dict(q.levels)
        other = "b" if f == "a" else "a"
        assert lp[other] == lq[other]
        if f == "a":
            assert (lp["a"], lq["a"]) == (1.0, 2.0)
        else:
            order = ["soft", "hard", "wet"]
            assert order.index(lq["b"]) == order.index(lp["b"]) + 1

    rng = np.random.default_rng(1)
    samples = {p.run_id: {"y": list(10.0 * dict(p.levels)["a"] + rng.normal(0.0, 1.0, 5)),
                          "z": list(rng.normal(0.0, 1.0, 5)), "one": [1.0], "flat": [2.0, 2.0]}
               for p in pts}
    table = significance_table(pts, ["a", "b"], ["y", "z", "one", "flat"], samples, level=0.05)
    assert len(table) == 7 * 4
    for t in table:
        a, b = samples[t["run_id_a"]][t["response"]], samples[t["run_id_b"]][t["response"]]
        assert t["mean_difference"] == pytest.approx(np.mean(b) - np.mean(a))
        if t["response"] == "y" and t["factor"] == "a":
            assert t["significant"] is True and t["p_value"] < 1e-3 and t["mean_difference"] > 5.0
        if t["response"] in ("y", "z"):
            assert t["p_value"] == pytest.approx(stats.ttest_ind(b, a, equal_var=False).pvalue)
        if t["response"] == "one":    # one value per point: nothing to test
            assert t["significant"] is None and t["p_value"] is None and t["n_a"] == 1
        if t["response"] == "flat":   # no spread and no difference
            assert t["significant"] is False and t["mean_difference"] == 0.0

    two = _points({"a": [0, 1]})
    draws = 2000
    flagged = below_02 = power = 0
    for _ in range(draws):
        same = {p.run_id: {"y": list(rng.normal(5.0, 2.0, 6))} for p in two}
        t = significance_table(two, ["a"], ["y"], same, level=0.05)[0]
        flagged += t["significant"]
        below_02 += t["p_value"] < 0.2
    for _ in range(300):
        shifted = {p.run_id: {"y": list(rng.normal(dict(p.levels)["a"], 1.0, 20))} for p in two}
        power += significance_table(two, ["a"], ["y"], shifted, level=0.05)[0]["significant"]
    # under no difference the p-values are about uniform: the false-positive rate is the level
    assert abs(flagged / draws - 0.05) < 4.0 * np.sqrt(0.05 * 0.95 / draws) + 0.005
    assert abs(below_02 / draws - 0.2) < 4.0 * np.sqrt(0.2 * 0.8 / draws) + 0.01
    assert power / 300 > 0.75           # Welch at n = 20, d = 1: power about 0.87


def test_point_intervals_place_each_point_at_its_level():
    rows = [{"a": a, "y": 3.0 * a + i, "y_ci95_lo": 3.0 * a + i - 0.5, "y_ci95_hi": 3.0 * a + i + 0.5,
             "status": "ok" if i < 2 else "partial"} for a in (1.0, 2.0) for i in range(3)]
    rows.append({"a": 2.0, "y": 9.0, "y_ci95_lo": None, "y_ci95_hi": None, "status": "ok"})  # n = 1
    rows.append({"a": 1.0, "y": None, "y_ci95_lo": None, "y_ci95_hi": None, "status": "failed"})
    bars = point_intervals(rows, "a", "y")
    assert len(bars) == 6
    for x, m, lo, hi in bars:
        level = round(x)
        assert abs(x - level) <= 0.15 + 1e-12          # within 0.3 of the level spacing
        assert lo == pytest.approx(m - 0.5) and hi == pytest.approx(m + 0.5)
        assert round(m - 3.0 * level) in (0, 1, 2)
    assert len({x for x, *_ in bars}) == 6             # no two bars on top of each other


@pytest.mark.parametrize("extra, base_run, key", [
    ({"replicates": 0}, None, "replicates"),
    ({"replicates": 2.5}, None, "replicates"),
    ({"replicates": 2.0}, None, "replicates"),
    ({"replicates": "two"}, None, "replicates"),
    ({"replicates": True}, None, "replicates"),
    ({"replicates": 1001}, None, "replicates"),
    ({"significance_level": 0.0}, None, "significance_level"),
    ({"significance_level": 1.0}, None, "significance_level"),
    ({"significance_level": 1.5}, None, "significance_level"),
    ({"significance_level": "0.05"}, None, "significance_level"),
    ({"replicates": 3}, {"replicates": 2}, "run.replicates is 2"),   # two counts that disagree
    ({}, {"replicates": 0}, "run.replicates"),
    ({}, {"replicates": "four"}, "run.replicates"),
    ({"replicates": 2}, {"seed": -1}, "run.seed"),
    ({"replicates": 2, "set": {"run.seed": 1.5}}, None, "set.run.seed"),
])
def test_bad_replicates_exit_2_names_key_writes_nothing(tmp_path, capsys, extra, base_run, key):
    _write(tmp_path / "base.yaml", {"a": {"x": 0.0}, **({"run": base_run} if base_run else {})})
    path = _write(tmp_path / "s.yaml", {"base_config": "base.yaml",
                                        "design": {"kind": "factorial", "factors": {"a.x": [1.0, 2.0]}},
                                        **extra})
    assert sw.main([str(path), "--out", str(tmp_path / "o")]) == 2
    assert key in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_replicates_is_not_a_factor_and_columns_do_not_collide(tmp_path):
    _write(tmp_path / "base.yaml", {})
    good = {"base_config": "base.yaml", "design": {"kind": "factorial", "factors": {"a.x": [1, 2]}}}
    with pytest.raises(ConfigError, match="run.replicates cannot be a factor"):
        load_sweep(_write(tmp_path / "s1.yaml", dict(good, design={
            "kind": "factorial", "factors": {"run.replicates": [1, 2]}})))
    with pytest.raises(ConfigError, match="two columns"):
        load_sweep(_write(tmp_path / "s2.yaml", dict(good, responses=["y", "y_n"])))
    # replicates with the same count in both places, or 1 in the base config, are fine
    _write(tmp_path / "base.yaml", {"run": {"replicates": 1}})
    assert load_sweep(_write(tmp_path / "s3.yaml", dict(good, replicates=4))).replicates == 4


def test_seeds_depend_on_the_point_not_its_position():
    """Adding a level keeps every other point's seeds; a larger N keeps the first replicates."""
    small = _points({"a.x": [1, 2]})
    big = _points({"a.x": [0, 1, 2]})
    s2 = sweep_seeds([(p.run_id, 0) for p in small], 3)
    s3 = sweep_seeds([(p.run_id, 0) for p in big], 3)
    for rid, seeds in s2.items():
        assert s3[rid] == seeds
    s5 = sweep_seeds([(p.run_id, 0) for p in small], 5)
    assert all(s5[rid][:3] == s2[rid] for rid in s2)
    assert len({s for v in s3.values() for s in v}) == 9
    assert sweep_seeds([(p.run_id, 1) for p in small], 3) != s2   # the base seed matters


def test_run_ids_are_stable_and_distinct():
    a = run_id([("a.x", 1.0), ("b.y", 10)])
    assert a == run_id([("b.y", 10), ("a.x", 1.0)])  # key order does not matter
    assert a != run_id([("a.x", 1.0), ("b.y", 20)])
    assert a != run_id([("a.x", 1), ("b.y", 10)])    # 1 and 1.0 are different levels in YAML
    assert a == "run-" + __import__("hashlib").sha1(b'[["a.x",1.0],["b.y",10]]').hexdigest()[:10]


def test_latin_hypercube_stratifies_every_range():
    ranges = {"rope.drag_speed_m_s": (1.0, 3.0), "bucket.depth_m": (0.1, 0.5)}
    pts = latin_hypercube(ranges, count=10, seed=3)
    assert len(pts) == 10 and pts == latin_hypercube(ranges, count=10, seed=3)
    for key, (lo, hi) in ranges.items():
        vals = [p[key] for p in pts]
        assert all(lo <= v <= hi for v in vals)
        # Latin hypercube: each of the count equal strata of the range holds exactly one sample
        strata = sorted(min(9, int((v - lo) / (hi - lo) * 10)) for v in vals)
        assert strata == list(range(10))
    assert latin_hypercube(ranges, count=10, seed=4) != pts


def test_main_effects_of_an_additive_response():
    # y = 3 a + b^2: the mean over b at each level of a differs by 3 per unit of a
    rows = [{"a": a, "b": b, "y": 3 * a + b * b, "status": "ok"} for a in (1, 2, 3) for b in (0, 1, 2)]
    rows.append({"a": 3, "b": 2, "y": None, "status": "failed"})
    levels, means, counts = main_effects(rows, "a", "y")
    assert levels == [1, 2, 3] and counts == [3, 3, 3]
    assert [m2 - m1 for m1, m2 in zip(means, means[1:])] == pytest.approx([3.0, 3.0])
    levels_b, means_b, _ = main_effects(rows, "b", "y")
    assert means_b == pytest.approx([6.0 + b * b for b in levels_b])


def test_main_effects_bins_a_continuous_factor():
    pts = latin_hypercube({"a": (0.0, 1.0)}, count=20, seed=1)
    rows = [{"a": p["a"], "y": 2.0 * p["a"] + 1.0, "status": "ok"} for p in pts]
    levels, means, counts = main_effects(rows, "a", "y")
    assert counts == [4] * 5 and levels == sorted(levels)  # five equal-count bins
    # a linear response: each bin's mean response is the response at the bin's mean level
    assert means == pytest.approx([2.0 * x + 1.0 for x in levels], rel=1e-12)


@pytest.mark.parametrize("design, key", [
    ({"kind": "factorial", "factors": {}}, "design.factors"),
    ({"kind": "factorial", "factors": {"a.x": [1, 1]}}, "distinct"),
    ({"kind": "latin_hypercube", "ranges": {"a.x": [2.0, 1.0]}, "count": 4, "seed": 0}, "design.ranges.a.x"),
    ({"kind": "latin_hypercube", "ranges": {"a.x": [0.0, 1.0]}}, "count"),
    ({"kind": "grid", "factors": {"a.x": [1]}}, "design.kind"),
])
def test_bad_sweep_config_exit_2_names_key(tmp_path, capsys, design, key):
    _write(tmp_path / "base.yaml", {"a": {"x": 0.0}})
    path = _write(tmp_path / "s.yaml", {"base_config": "base.yaml", "design": design})
    assert sw.main([str(path), "--out", str(tmp_path / "o")]) == 2
    assert key in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_unknown_key_and_missing_base_are_errors(tmp_path):
    _write(tmp_path / "base.yaml", {})
    good = {"base_config": "base.yaml", "design": {"kind": "factorial", "factors": {"a.x": [1]}}}
    with pytest.raises(ConfigError, match="respones: unknown key"):
        load_sweep(_write(tmp_path / "s1.yaml", dict(good, respones=["x"])))
    with pytest.raises(ConfigError, match="base_config"):
        load_sweep(_write(tmp_path / "s2.yaml", dict(good, base_config="nope.yaml")))
    with pytest.raises(ConfigError, match="also design factors"):
        load_sweep(_write(tmp_path / "s3.yaml", dict(good, set={"a.x": 2})))


def test_shipped_sweep_configs_parse():
    for name in ("sweep.yaml", "sweep_smoke.yaml"):
        s = load_sweep(REPO / "configs" / name)
        assert len(s.points) >= 4 and s.base_config.is_file() and s.replicates == 1
    rep = load_sweep(REPO / "configs" / "sweep_smoke_replicates.yaml")
    assert rep.replicates == 2 and len(rep.points) == 2 and rep.base_config.is_file()
    assert all(len(set(p.seeds)) == 2 for p in rep.points)
    smoke = load_sweep(REPO / "configs" / "sweep_smoke.yaml")
    assert smoke.config.design.kind == "factorial" and len(smoke.points) == 4
    assert [len(v) for v in smoke.config.design.factors.values()] == [2, 2]


def test_real_sweep_smoke(tmp_path):
    """configs/sweep_smoke.yaml with the real coupling.run on a 2-worker local cluster; then a
    third drag-speed level out of range (coupling.run exits 2) added to the same sweep."""
    cfg = REPO / "configs" / "sweep_smoke.yaml"
    out = tmp_path / "out"
    rc = sw.main([str(cfg), "--out", str(out), "--workers", "2", "--quiet"])
    sweep = load_sweep(cfg)
    _, rows = _read_csv(out / "sweep.csv")
    assert rc == 0 and len(rows) == 4, [r["error"] for r in rows]
    assert all(r["status"] == "ok" for r in rows)
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(r["run_id"] for r in rows)
    for r in rows:
        summ = json.loads((out / "runs" / r["run_id"] / "summary.json").read_text())
        for resp in sweep.config.responses:
            assert r[resp] != "", resp
            assert float(r[resp]) == pytest.approx(float(lookup(summ, resp)), rel=1e-12)
        resolved = yaml.safe_load((out / "runs" / r["run_id"] / "config.resolved.yaml").read_text())
        for key in sweep.factor_keys:  # the levels reached the run
            assert float(lookup(resolved, key)) == float(r[key])
    # the drag speed is a real factor: more haul-in speed, more drag energy in the same window
    levels, means, _ = main_effects([dict(r, status="ok") for r in rows],
                                       "drive.drag_speed_m_s", "drag_energy_J")
    assert [float(v) for v in levels] == [0.6, 1.0] and means[1] > means[0]

    assert sw.main([str(cfg), "--out", str(out), "--quiet"]) == 0
    _, again = _read_csv(out / "sweep.csv")
    assert all(r["attempts"] == "0" for r in again)  # nothing new was run
    assert [r["run_id"] for r in again] == [r["run_id"] for r in rows]

    raw = yaml.safe_load(cfg.read_text())
    raw["base_config"] = str(REPO / "configs" / raw["base_config"])
    raw["design"]["factors"]["drive.drag_speed_m_s"].append(-1.0)  # allowed: 0 <= value <= 3
    bad_cfg = _write(tmp_path / "sweep_smoke_bad.yaml", raw)
    assert sw.main([str(bad_cfg), "--out", str(out), "--workers", "2", "--quiet"]) == 1
    _, mixed = _read_csv(out / "sweep.csv")
    assert len(mixed) == 6
    ok = [r for r in mixed if r["drive.drag_speed_m_s"] != "-1.0"]
    bad = [r for r in mixed if r["drive.drag_speed_m_s"] == "-1.0"]
    assert sorted(r["run_id"] for r in ok) == sorted(r["run_id"] for r in rows)  # stable ids
    assert all(r["status"] == "ok" and r["attempts"] == "0" for r in ok)
    for r in bad:   # refused for its configuration: recorded at once, not run again
        assert r["status"] == "failed" and r["attempts"] == "1"
        assert "exit status 2" in r["error"] and "drive.drag_speed_m_s" in r["error"]
        assert not (out / "runs" / r["run_id"]).exists()       # the refused run wrote nothing


def test_real_sweep_smoke_replicates(tmp_path):
    """configs/sweep_smoke_replicates.yaml with the real coupling.run: 2 drag speeds x 2 replicates,
    four runs on four beds of their own seeds; sweep.csv's statistics are those of the replicates'
    summaries, the bed (the seed) spreads its bulk density, the drag speed moves the drag energy on
    every bed, the significance table is Welch's test of the two points; a rerun runs nothing."""
    import numpy as np
    from scipy import stats

    cfg = REPO / "configs" / "sweep_smoke_replicates.yaml"
    out = tmp_path / "out"
    rc = sw.main([str(cfg), "--out", str(out), "--workers", "2", "--quiet"])
    sweep = load_sweep(cfg)
    _, rows = _read_csv(out / "sweep.csv")
    assert rc == 0 and len(rows) == 2, [r["error"] for r in rows]
    beds, values = [], {}
    for r, p in zip(rows, sweep.points):
        assert r["run_id"] == p.run_id and r["status"] == "ok"
        assert r["replicates"] == "2" and r["failed_replicates"] == ""
        summaries = []
        for k, seed in enumerate(p.seeds):
            d = out / "runs" / p.run_id / f"replicate_{k:03d}"
            resolved = yaml.safe_load((d / "config.resolved.yaml").read_text())
            assert resolved["run"]["seed"] == seed and resolved["run"]["replicates"] == 1
            assert float(lookup(resolved, "drive.drag_speed_m_s")) == float(r["drive.drag_speed_m_s"])
            beds.append(np.load(d / "bed_initial.npz")["x_m"])
            summaries.append(json.loads((d / "summary.json").read_text()))
        for resp in sweep.config.responses:
            x = np.array([float(lookup(s, resp)) for s in summaries])
            values[(p.run_id, resp)] = x
            half = stats.t.ppf(0.975, 1) * x.std(ddof=1) / np.sqrt(2)
            assert r[f"{resp}_n"] == "2"
            assert float(r[resp]) == pytest.approx(x.mean(), rel=1e-12)
            assert float(r[f"{resp}_ci95_lo"]) == pytest.approx(x.mean() - half, rel=1e-9, abs=1e-9)
            assert float(r[f"{resp}_ci95_hi"]) == pytest.approx(x.mean() + half, rel=1e-9, abs=1e-9)
        # another seed is another bed (the same lattice, jittered and sized afresh): its packing differs
        assert float(r["bed_bulk_density_kg_m3_std"]) > 0.0
    for i in range(len(beds)):          # four beds, no two alike
        for j in range(i):
            assert beds[i].shape != beds[j].shape or not np.allclose(beds[i], beds[j])
    slow, fast = sorted(rows, key=lambda r: float(r["drive.drag_speed_m_s"]))
    # more haul-in speed, more drag energy in the same window, on every bed
    assert values[(fast["run_id"], "drag_energy_J")].min() > values[(slow["run_id"], "drag_energy_J")].max()

    _, sig = _read_csv(out / "sweep_significance.csv")
    assert len(sig) == len(sweep.config.responses)      # one pair of neighbours
    for t in sig:
        assert (t["run_id_a"], t["run_id_b"]) == (slow["run_id"], fast["run_id"])
        assert t["n_a"] == t["n_b"] == "2"
        a, b = values[(slow["run_id"], t["response"])], values[(fast["run_id"], t["response"])]
        if np.std(a) > 0 or np.std(b) > 0:
            p = stats.ttest_ind(b, a, equal_var=False).pvalue
            assert float(t["p_value"]) == pytest.approx(p, rel=1e-9)
            assert t["significant"] == str(bool(p < 0.05))

    assert sw.main([str(cfg), "--out", str(out), "--quiet"]) == 0
    _, again = _read_csv(out / "sweep.csv")
    assert all(r["attempts"] == "0" and r["status"] == "ok" for r in again)  # nothing new was run
