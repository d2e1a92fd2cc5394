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
from coupling.studies.sweep_design import latin_hypercube, load_sweep, run_id
from coupling.studies.sweep_plot import main_effects
from _proc import assert_process_ends

REPO = Path(__file__).resolve().parents[1]

FAKE_RUN = textwrap.dedent('''
    """Stand-in for `python -m coupling.run CONFIG --out DIR --quiet --set k=v ...`."""
    import argparse, json, os, sys
    import yaml

    ap = argparse.ArgumentParser()
    ap.add_argument("config"); ap.add_argument("--out", required=True)
    ap.add_argument("--set", action="append", default=[]); ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--overwrite", action="store_true")
    ap.add_argument("--resume", action="store_true")
    a = ap.parse_args()
    with open(os.environ["FAKE_RUN_LOG"], "a") as fh:
        fh.write(os.path.basename(a.out) + " " + os.environ.get("TI_CPU_MAX_NUM_THREADS", "-") + "\\n")
    cfg = yaml.safe_load(open(a.config))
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
    x, y = float(cfg["a"]["x"]), float(cfg["b"]["y"])
    if y == 99:                        # a run still going when the sweep is stopped
        import time
        time.sleep(120)
    if y == 7:                         # a run that starts and dies (exit status 1, like a crash)
        print("RuntimeError: simulated crash", file=sys.stderr)
        sys.exit(1)
    s = dict(status="ok", n_discs=300, wall_time_s=0.2, final_payload_kg=1000.0 + 100.0 * x + y,
             fill_time_s=x * y, peaks={"drag_tension_N": {"value": 5e5 + x, "t_s": 0.1}})
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "summary.json.tmp"), "w") as fh:
        json.dump(s, fh)
    os.replace(os.path.join(a.out, "summary.json.tmp"), os.path.join(a.out, "summary.json"))
''')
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

    def make(y_levels, name="sweep_test.yaml"):
        return _write(tmp_path / name, {
            "base_config": "base.yaml",
            "run_command": ["{python}", str(fake)],
            "design": {"kind": "factorial", "factors": {"a.x": [1.0, 2.0], "b.y": y_levels}},
            "responses": RESPONSES,
            "timeout_s": 120,
        })

    make.log = log
    return make


def _invocations(log: Path) -> list[str]:
    return [line.split()[0] for line in log.read_text().splitlines()]


def test_factorial_on_local_cluster_then_resume(fake_sweep, tmp_path):
    cfg = fake_sweep([10, 20])
    out = tmp_path / "out"
    assert sw.main([str(cfg), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    header, rows = _read_csv(out / "sweep.csv")
    assert header == ["run_id", "a.x", "b.y", *RESPONSES, *sw.STATUS_COLUMNS]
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
        assert len(s.points) >= 4 and s.base_config.is_file()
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
