"""Fault injection: every kind of file the project reads back, truncated (the cached bed's
bed.sim, bed.npz and meta.json; a checkpoint's state.json and dem.sim; a run's summary.json), ends
in a clear message naming the file (exit 2) or in a clean regeneration, never in a traceback.
And a generation killed mid-way leaves no orphan in the cache after the next run."""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from coupling.studies import scaling
from coupling.run import main

REPO = Path(__file__).resolve().parents[1]
SMOKE = str(REPO / "configs" / "smoke.yaml")
SHORT = ("--set", "run.duration_s=0.1", "--set", "checkpoint.interval_s=0.02",
         "--set", "output.plots=false", "--set", "output.vtk_interval_s=null")


def _argv(out, cache, *extra):
    return [SMOKE, "--out", str(out), "--quiet", "--set", f"bed.cache_dir={cache}", *SHORT, *extra]


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


@pytest.fixture(scope="module")
def done(taichi_runtime, tmp_path_factory):
    """A finished short run (checkpoints every 2 rows; the newest two kept) and its bed cache."""
    root = tmp_path_factory.mktemp("faults")
    cache, out = root / "beds", root / "run"
    assert main(_argv(out, cache)) == 0
    return dict(cache=cache, out=out, csv=(out / "timeseries.csv").read_text())


def _entry(cache: Path) -> Path:
    (entry,) = [d for d in cache.iterdir() if d.is_dir() and not d.name.startswith(".")]
    return entry


@pytest.mark.parametrize("name", ["bed.sim", "bed.npz", "meta.json"])
def test_a_truncated_cached_bed_is_set_aside_and_generated_again(name, done, tmp_path, caplog):
    cache = tmp_path / "beds"
    shutil.copytree(done["cache"], cache)
    entry = _entry(cache)
    _truncate(entry / name)
    out = tmp_path / "run"
    assert main(_argv(out, cache)) == 0
    assert str(entry / name) in caplog.text and "moved aside" in caplog.text
    assert (cache / (entry.name + ".corrupt") / name).is_file()
    assert json.loads((out / "summary.json").read_text())["bed_generated"] is True
    assert (out / "timeseries.csv").read_text() == done["csv"]      # the same bed, made again


def test_orphans_of_killed_generations_are_removed(done, tmp_path):
    cache = tmp_path / "beds"
    shutil.copytree(done["cache"], cache)
    key = _entry(cache).name
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    orphan = cache / f".{key}-{dead}-deadbeef"
    live = cache / f".{key}-{1}-cafe0001"               # PID 1 runs: a generation in progress
    for d in (orphan, live):
        d.mkdir()
        (d / "bed.sim").write_bytes(b"half")
    assert main(_argv(tmp_path / "run", cache)) == 0
    assert not orphan.exists() and live.exists()


def _unfinished(done, tmp_path) -> Path:
    out = tmp_path / "run"
    shutil.copytree(done["out"], out)
    (out / "summary.json").unlink()                    # as if killed after its last checkpoint
    return out


@pytest.mark.parametrize("name", ["state.json", "dem.sim"])
def test_a_truncated_checkpoint_is_refused_naming_it_and_the_last_good_one(name, done, tmp_path, capsys):
    out = _unfinished(done, tmp_path)
    ckpts = sorted((out / "checkpoint").glob("ckpt-*"))
    assert len(ckpts) == 2                             # the newest two are kept
    _truncate(ckpts[-1] / name)
    before = (out / "timeseries.csv").read_text()
    assert main(_argv(out, done["cache"], "--resume")) == 2
    err = capsys.readouterr().err
    assert str(ckpts[-1] / name) in err and "Traceback" not in err
    assert f"--resume --checkpoint {ckpts[0].name}" in err
    assert (out / "timeseries.csv").read_text() == before          # refused: nothing touched
    assert main(_argv(out, done["cache"], "--resume", "--checkpoint", ckpts[0].name)) == 0
    assert (out / "timeseries.csv").read_text() == done["csv"]


def test_a_truncated_summary_counts_as_unfinished(done, tmp_path, caplog):
    out = tmp_path / "run"
    shutil.copytree(done["out"], out)
    _truncate(out / "summary.json")
    # a sweep or a scaling study sees no complete run there (and runs it again) ...
    assert scaling.read_summary(out) is None and not scaling.is_complete(scaling.read_summary(out))
    # ... and --resume says so, naming the file, and finishes the run from its checkpoint
    assert main(_argv(out, done["cache"], "--resume")) == 0
    assert f"{out / 'summary.json'} is unreadable" in caplog.text
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"
    assert (out / "timeseries.csv").read_text() == done["csv"]


def test_a_big_bed_is_announced_with_its_estimate_before_it_is_generated(done, tmp_path, monkeypatch, caplog):
    """~2M discs on a small box: a warning with the disc count and the estimated time, before the
    generation starts (stopped here by a stand-in generator)."""
    from coupling.core import bed as bedmod

    def stop(*a, **k):
        raise RuntimeError("stand-in: not generating")

    monkeypatch.setattr(bedmod, "generate", stop)
    out = tmp_path / "run"
    assert main([SMOKE, "--out", str(out), "--quiet", "--set", f"bed.cache_dir={tmp_path / 'beds'}",
                 "--set", "bed.disc_radius_m=0.001"]) == 1
    msg = [r.getMessage() for r in caplog.records if "discs (more than" in r.getMessage()]
    assert msg and "e+06 discs" in msg[0] and "on this machine" in msg[0]
    assert not any(p.name.startswith(".") for p in (tmp_path / "beds").iterdir())   # no orphan left
