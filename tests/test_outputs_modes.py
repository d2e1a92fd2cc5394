"""A group can read what a run writes: under umask 027 every file in the run folder and in the bed
cache entry is 0640 and every folder 0750 (the mode an ordinary ``open``/``mkdir`` gets), written
atomically or not, by the coupling or by the engine (``bed.sim``, checkpoints, VTK, GIF frames)."""
import os
import stat
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_every_output_and_the_bed_cache_get_the_umask_mode(tmp_path):
    out, cache = tmp_path / "run", tmp_path / "beds"
    cmd = [sys.executable, "-m", "coupling.run", str(REPO / "configs" / "smoke.yaml"), "--out", str(out),
           "--quiet", "--gif", "--set", "run.duration_s=0.12", "--set", f"bed.cache_dir={cache}",
           "--set", "checkpoint.interval_s=0.05"]
    res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600,
                         preexec_fn=lambda: os.umask(0o027))
    assert res.returncode == 0, res.stderr[-3000:]
    seen = {"file": 0, "dir": 0}
    wrong = []
    for root in (out, cache):
        for p in [root, *root.rglob("*")]:
            m = stat.S_IMODE(os.lstat(p).st_mode)
            kind = "dir" if p.is_dir() else "file"
            seen[kind] += 1
            if m != (0o750 if kind == "dir" else 0o640):
                wrong.append(f"{oct(m)} {p.relative_to(tmp_path)}")
    assert wrong == []
    # the files the issue named, among others, were there to be checked
    for name in ("timeseries.csv", "summary.json", "config.resolved.yaml", "mechanism.resolved.yaml",
                 "bed_initial.npz", "cutting.gif", "gif_frames", "vtk", "checkpoint", "plots"):
        assert (out / name).exists(), name
    assert list(cache.rglob("bed.sim")) and seen["file"] > 20
