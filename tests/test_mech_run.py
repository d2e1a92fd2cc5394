"""`python -m mechanism.run`: files, columns, summary; plots redrawn from the CSV alone."""
import json

import numpy as np
import pytest

from mechanism import plots
from mechanism.run import main

ISSUE_COLUMNS = ("t_s, r4_m, r5_m, r6_m, theta4_rad, theta5_rad, theta6_rad, omega4_rad_s, omega6_rad_s, "
                 "alpha4_rad_s2, alpha6_rad_s2, closure_error_m, bucket_x_m, bucket_y_m, bucket_angle_rad, "
                 "load_fx_N, load_fy_N, hoist_tension_N, drag_tension_N, F12x_N, F12y_N, F32x_N, F32y_N, "
                 "pendant_x_N, pendant_y_N, F34x_N, F34y_N, F54x_N, F54y_N, hoist_power_W, drag_power_W").split(", ")


def test_run_writes_timeseries_summary_and_plots(tmp_path):
    out = tmp_path / "run"
    assert main(["configs/marion7620.yaml", "--out", str(out), "--duration", "0.5"]) == 0
    cols = plots.read_columns(out / "timeseries.csv")
    for c in ISSUE_COLUMNS:
        assert c in cols, c
    assert cols["t_s"][-1] == pytest.approx(0.5)
    s = json.loads((out / "summary.json").read_text())
    for k in ("fairlead_m", "boom_foot_m", "boom_point_m", "sheave_radius_m", "boom_weight_N"):
        assert k in s
    assert s["max_closure_error_m"] == pytest.approx(np.max(cols["closure_error_m"]))
    k = int(np.argmax(np.abs(cols["drag_tension_N"])))
    assert s["peaks"]["drag_tension_N"]["value"] == pytest.approx(cols["drag_tension_N"][k])
    assert s["peaks"]["drag_tension_N"]["t_s"] == pytest.approx(cols["t_s"][k])
    for name in ("fig04_closure_error.png", "fig07_bucket_trajectory.png", "fig13_drag_rope_forces.png"):
        assert (out / name).stat().st_size > 1000
    redrawn = plots.plot_all(cols, tmp_path / "again")
    assert len(redrawn) == 8


def test_bad_config_exits_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.yaml"
    text = open("configs/marion7620.yaml").read().replace("boom_length_m: 91.4", "boom_length_m: -1")
    bad.write_text(text)
    out = tmp_path / "never"
    assert main([str(bad), "--out", str(out)]) == 2
    assert not out.exists()


@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_outputs_are_written_atomically_with_the_umask_mode(tmp_path, umask):
    """mechanism.files.atomic_path: the written files get the mode an ordinary file gets under the
    umask (0644 under 022, 0640 under 027), no temporary file is left, and a writer that fails
    leaves the old file in place."""
    import os
    import stat

    from mechanism.files import atomic_path

    old = os.umask(umask)
    try:
        out = tmp_path / "run"
        assert main(["configs/marion7620.yaml", "--out", str(out), "--duration", "0.05"]) == 0
        path = out / "note.txt"
        with atomic_path(path) as tmp, open(tmp, "w") as fh:
            fh.write("first")
        with pytest.raises(RuntimeError):
            with atomic_path(path) as tmp, open(tmp, "w") as fh:
                fh.write("half")
                raise RuntimeError("writer died")
    finally:
        os.umask(old)
    assert path.read_text() == "first"
    for name in ("timeseries.csv", "summary.json", "fig04_closure_error.png", "note.txt"):
        assert stat.S_IMODE((out / name).stat().st_mode) == 0o666 & ~umask, name
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]
