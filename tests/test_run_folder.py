"""Run folders that never mix (coupling.io.run_folder): the lock against a second run, the refusal
of a used folder without --resume / --overwrite, --overwrite leaving nothing of the old run,
--resume of a finished run touching nothing, unwritable folders refused before any work, and
SIGINT / SIGTERM stopping a run cleanly at a checkpoint it resumes from to the same end."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from coupling.run import main
from coupling.io.run_folder import LOCK_NAME, RUN_OUTPUTS, read_lock

REPO = Path(__file__).resolve().parents[1]
SMOKE = str(REPO / "configs" / "smoke.yaml")


def _argv(out, cache, *extra):
    return [SMOKE, "--out", str(out), "--quiet", "--set", f"bed.cache_dir={cache}", *extra]


def _cmd(out, cache, *extra):
    return [sys.executable, "-m", "coupling.run", *_argv(out, cache, *extra)]


def _wait_for(path: Path, proc, timeout_s=300.0, pattern: str | None = None):
    """Until ``path`` exists (with ``pattern``: until a file matching it is in the folder ``path``)."""
    t0 = time.monotonic()
    while not (any(path.glob(pattern)) if pattern else path.exists()):
        assert proc.poll() is None, f"the run ended (exit {proc.returncode}) before {path.name}/{pattern or ''} appeared"
        assert time.monotonic() - t0 < timeout_s, f"{path}/{pattern or ''} never appeared"
        time.sleep(0.005)


def _listing(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (p.stat().st_mtime_ns, p.stat().st_size)
            for p in sorted(folder.rglob("*"))}


def _rows(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("beds")


@pytest.fixture(scope="module")
def locked_pair(cache, tmp_path_factory):
    """Two real processes into one --out: the first runs the whole smoke; the second, started
    while the first holds the lock, must exit 2 naming the first's PID."""
    out = tmp_path_factory.mktemp("pair") / "run"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    first = subprocess.Popen(_cmd(out, cache), cwd=REPO, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    _wait_for(out / LOCK_NAME, first)
    holder = read_lock(out / LOCK_NAME)
    second = subprocess.run(_cmd(out, cache), cwd=REPO, env=env, capture_output=True, text=True,
                            timeout=300)
    _, err1 = first.communicate(timeout=600)
    return dict(out=out, first_pid=first.pid, holder=holder, first_rc=first.returncode,
                first_err=err1, second=second)


def test_a_second_run_into_a_locked_folder_exits_2_naming_the_holder(locked_pair):
    sec = locked_pair["second"]
    assert locked_pair["holder"]["pid"] == locked_pair["first_pid"]
    assert sec.returncode == 2, sec.stderr
    assert f"PID {locked_pair['first_pid']}" in sec.stderr and "Traceback" not in sec.stderr
    # the first run was not disturbed: it finished alone, released its lock, and its files are its own
    assert locked_pair["first_rc"] == 0, locked_pair["first_err"]
    out = locked_pair["out"]
    assert not (out / LOCK_NAME).exists() and (out / "summary.json").is_file()


def test_every_file_a_run_writes_is_a_known_output(locked_pair):
    """--overwrite removes RUN_OUTPUTS: a new kind of output must be listed there, or it would mix."""
    assert {p.name for p in locked_pair["out"].iterdir()} <= set(RUN_OUTPUTS)


def test_a_used_folder_is_refused_then_overwritten_cleanly(locked_pair, taichi_runtime, tmp_path, capsys):
    import shutil

    out = tmp_path / "used"
    shutil.copytree(locked_pair["out"], out)
    (out / "cutting.gif").write_bytes(b"GIF89a old run")           # outputs only the old run had
    (out / "vtk" / "discs_999999.vtu").write_text("old")
    (out / "notes.txt").write_text("mine")                          # not a run output: kept
    before = _listing(out)
    cache = Path(locked_pair["out"]).parents[2]                     # any cache; the bed is regenerated if new
    assert main(_argv(out, cache, "--set", "run.duration_s=0.02")) == 2
    err = capsys.readouterr().err
    assert "holds an earlier run" in err and "--overwrite" in err
    assert _listing(out) == before                                  # refused: nothing touched
    assert main(_argv(out, cache, "--set", "run.duration_s=0.02", "--set", "output.vtk_interval_s=0.01",
                      "--overwrite")) == 0
    assert not (out / "cutting.gif").exists() and not (out / "vtk" / "discs_999999.vtu").exists()
    assert (out / "notes.txt").read_text() == "mine"
    assert len(_rows(out / "timeseries.csv")) == 2                  # the new run's rows alone
    assert sorted(p.name for p in (out / "vtk").glob("*.vtu")) == ["discs_000001.vtu", "discs_000002.vtu"]


def test_resume_of_a_finished_run_touches_nothing(locked_pair, capsys):
    out = locked_pair["out"]
    before = _listing(out)
    assert main(_argv(out, "/nonexistent/cache", "--resume")) == 0
    assert "the run is complete" in capsys.readouterr().err
    assert _listing(out) == before


def test_a_stale_lock_is_taken_over(locked_pair, taichi_runtime, tmp_path, caplog):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    out = tmp_path / "stale"
    out.mkdir()
    (out / LOCK_NAME).write_text(f"{dead} somehost 2020-01-01T00:00:00\n")
    cache = Path(locked_pair["out"]).parents[2]
    assert main(_argv(out, cache, "--set", "run.duration_s=0.02")) == 0
    assert f"stale lock of PID {dead}" in caplog.text
    assert not (out / LOCK_NAME).exists()


@pytest.mark.parametrize("kind", ["missing parent in /proc", "an existing file", "a read-only folder"])
def test_an_unwritable_out_is_refused_before_any_work(kind, tmp_path, capsys):
    if kind == "missing parent in /proc":
        out = Path("/proc/coupling_no_such/run")
    elif kind == "an existing file":
        out = tmp_path / "file"
        out.write_text("x")
    else:
        if os.geteuid() == 0:       # root writes into a mode-0500 folder: /sys refuses even root
            out = Path("/sys")
        else:
            out = tmp_path / "ro"
            out.mkdir()
            out.chmod(0o500)
    cache = tmp_path / "cache"
    assert main(_argv(out, cache)) == 2
    err = capsys.readouterr().err
    assert f"--out {out}" in err and "Traceback" not in err
    assert not cache.exists()                    # refused before the bed: no work was done


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_run_at_a_checkpoint_and_it_resumes_to_the_same_end(sig, code, locked_pair, cache,
                                                                               tmp_path):
    out = tmp_path / "stopped"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(_cmd(out, cache, "--set", "checkpoint.interval_s=null"), cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for(out / "config.resolved.yaml", proc)        # written once set-up is done
    # the loop has begun once its first VTK snapshot (t = 0) is on disk; signalled then, the run is
    # stopped inside the loop however fast the machine (a fixed 1 s wait let an idle one finish first)
    _wait_for(out / "vtk", proc, pattern="discs_*")
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == code, err
    assert "Traceback" not in err and "continue with --resume" in err
    assert not (out / "summary.json").exists() and not (out / LOCK_NAME).exists()
    part = _rows(out / "timeseries.csv")
    assert 1 <= len(part) < 30                           # the rows up to the stop's checkpoint
    res = subprocess.run(_cmd(out, cache, "--resume", "--set", "checkpoint.interval_s=null"), cwd=REPO,
                         env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    full, resumed = _rows(locked_pair["out"] / "timeseries.csv"), _rows(out / "timeseries.csv")
    assert resumed.shape == full.shape
    np.testing.assert_allclose(resumed, full, rtol=1e-9, atol=1e-6)
