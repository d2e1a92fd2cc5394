"""Figures of a finished run (coupling.io.plots, command coupling.plots), from a synthetic run folder built here."""
import csv
import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from coupling.io import plots
from coupling.io.figures import fig07_bucket_trajectory_bed
from coupling.io.files import read_csv
from coupling.io.panels import rate
from coupling.io.plots import FIGURES, MECHANISM_FIGURES, PHYSICAL_ONLY, plot_run

PAPER_FIGURES = [n for n in FIGURES if n not in PHYSICAL_ONLY]     # what a paper-model run draws
from coupling.io.run_data import load_run
from mechanism import plots as mech_plots
from mechanism.model import GRAVITY_M_S2

MECH_COLUMNS = (
    "t_s r4_m r5_m r6_m theta4_rad theta5_rad theta6_rad omega4_rad_s omega6_rad_s alpha4_rad_s2 "
    "alpha6_rad_s2 closure_error_m bucket_x_m bucket_y_m bucket_angle_rad load_fx_N load_fy_N "
    "hoist_tension_N drag_tension_N F12x_N F12y_N F32x_N F32y_N pendant_x_N pendant_y_N F34x_N F34y_N "
    "F54x_N F54y_N hoist_power_W drag_power_W r4_dot_m_s r6_dot_m_s F56x_N F56y_N F16x_N F16y_N"
).split()
COUPLING_COLUMNS = "cutting_fx_N cutting_fy_N bucket_fx_N bucket_fy_N bucket_moment_Nm payload_kg fill_m3".split()
DISC_RGB = np.array([0xC8, 0xA8, 0x78])


def synthetic_columns(n=120, t_end=3.0):
    """A smooth, dig-like history: bucket dragged toward the machine, payload growing."""
    t = np.linspace(0.0, t_end, n)
    c = {"t_s": t}
    for k, name in enumerate(MECH_COLUMNS[1:] + COUPLING_COLUMNS):
        c[name] = 1e4 * np.sin((1 + k % 4) * t) + 100.0 * k
    c["r4_m"] = 50.0 + 0.6 * t + 0.01 * t**2
    c["r6_m"] = 70.0 - 0.6 * t - 0.015 * t**2
    c["closure_error_m"] = 1e-9 * (1.0 + t)
    c["bucket_x_m"], c["bucket_y_m"], c["bucket_angle_rad"] = 60.0 - 2.0 * t, 2.0 - 0.3 * t, 0.1 * t
    c["payload_kg"], c["fill_m3"] = 4000.0 * t, 2.5 * t
    return c


def write_run(folder, columns, bed=True, text_column=False):
    folder.mkdir(parents=True, exist_ok=True)
    names = list(columns)
    with open(folder / "timeseries.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names + (["phase"] if text_column else []))
        for i in range(len(next(iter(columns.values())))):
            w.writerow([repr(float(columns[k][i])) for k in names] + (["dig"] if text_column else []))
    (folder / "summary.json").write_text(json.dumps({"status": "ok", "final_payload_kg": 12000.0, "fill_factor": 0.8}))
    (folder / "config.resolved.yaml").write_text("run:\n  name: synthetic\n")
    if bed:
        xs, ys = np.meshgrid(48.0 + 0.5 * np.arange(40), 0.25 + 0.5 * np.arange(6))
        np.savez(
            folder / "bed_initial.npz",
            x_m=np.column_stack([xs.ravel(), ys.ravel()]),
            radius_m=np.full(xs.size, 0.25),
            bucket_vertices_m=np.array([[0.0, 0.0], [3.0, 0.0], [3.5, 0.3], [3.0, 2.0], [0.0, 2.0]]),
            teeth_vertices_m=np.array([[3.0, 0.0], [3.6, -0.2], [3.5, 0.3]]),
        )
    return folder


def is_drawn_png(path):
    im = np.asarray(Image.open(path).convert("RGB"), dtype=float)
    return im.shape[0] > 100 and im.shape[1] > 100 and im.std() > 1.0


def test_full_run_writes_every_figure(tmp_path, capsys):
    """Through the CLI, as a person redraws a finished run (mechanism.plots draws its figures)."""
    run = write_run(tmp_path / "run", synthetic_columns(), text_column=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert plots.main([str(run)]) == 0
    paths = [Path(p) for p in capsys.readouterr().out.split()]
    assert sorted(p.name for p in paths) == sorted(f"{n}.png" for n in PAPER_FIGURES)
    for p in paths:
        assert p.parent == run / "plots" and is_drawn_png(p), p
    assert sorted(p.name for p in (run / "plots").iterdir()) == sorted(p.name for p in paths)
    # every column a figure needs was present: nothing to warn about
    assert [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)] == []
    assert plots.main([str(tmp_path / "nothing_here")]) == 2


def test_mechanism_figures_are_the_mechanisms_own_and_fall_back(tmp_path, monkeypatch):
    run = write_run(tmp_path / "run", synthetic_columns())
    cols = read_csv(run / "timeseries.csv")
    own = mech_plots.plot_closure_error(cols, tmp_path / "mech")       # drawn by mechanism.plots itself

    def broken(c, out_dir):
        raise RuntimeError("broken on purpose")

    monkeypatch.setitem(MECHANISM_FIGURES, "fig11_boom_forces", broken)
    monkeypatch.setitem(mech_plots.FIGURES, broken, ["F12x_N"])
    with pytest.warns(RuntimeWarning, match="broken failed"):
        paths = plot_run(run)
    by_name = {p.stem: p for p in paths}
    assert set(by_name) == set(PAPER_FIGURES)
    # the delegated figure is pixel for pixel the mechanism's; the failed one is drawn here instead
    a, b = (np.asarray(Image.open(p).convert("RGB")) for p in (own, by_name["fig04_closure_error"]))
    assert a.shape == b.shape and np.array_equal(a, b)
    assert is_drawn_png(by_name["fig11_boom_forces"])
    # every delegated name is a figure of this module, drawn by a function mechanism.plots lists
    assert set(MECHANISM_FIGURES) <= set(FIGURES)
    monkeypatch.undo()
    assert all(fn in mech_plots.FIGURES for fn in MECHANISM_FIGURES.values())


def test_missing_columns_skip_figures_without_crashing(tmp_path):
    cols = synthetic_columns()
    for name in ("cutting_fx_N", "cutting_fy_N", "bucket_fx_N", "bucket_fy_N", "bucket_moment_Nm",
                 "payload_kg", "fill_m3", "closure_error_m", "F12x_N", "hoist_power_W", "drag_power_W"):
        del cols[name]
    run = write_run(tmp_path / "run", cols, bed=False)
    with pytest.warns(RuntimeWarning) as rec:
        paths = plot_run(run, use_mechanism=False)
    names = {p.stem for p in paths}
    skipped = {"fig09_cutting_resistance", "fig14_payload_fill", "fig04_closure_error",
               "fig07_bucket_trajectory_bed", "winch_power"}
    assert names == set(PAPER_FIGURES) - skipped
    msgs = " | ".join(str(w.message) for w in rec)
    for s in skipped:
        assert f"skipping {s}" in msgs
    assert "F12x_N" in msgs  # the boom figure is drawn without that one line, and says so
    assert not (run / "plots" / "fig09_cutting_resistance.png").exists()


def test_a_run_without_time_draws_only_the_path(tmp_path):
    cols = {k: v for k, v in synthetic_columns().items() if k != "t_s"}
    run = write_run(tmp_path / "run", cols)
    with pytest.warns(RuntimeWarning):
        paths = plot_run(run, use_mechanism=False)
    assert {p.stem for p in paths} == {"fig07_bucket_trajectory", "fig07_bucket_trajectory_bed"}


def test_bed_figure_draws_the_discs(tmp_path):
    run = write_run(tmp_path / "run", synthetic_columns())
    data = load_run(run)
    out = fig07_bucket_trajectory_bed(data, tmp_path / "bed.png")
    im = np.asarray(Image.open(out).convert("RGB"), dtype=float)
    disc_px = np.all(np.abs(im - DISC_RGB) < 3, axis=2).mean()
    assert disc_px > 0.05  # 240 touching discs fill a good part of the axes
    # and an inconsistent bed file is rejected with a warning, not drawn
    np.savez(run / "bed_initial.npz", x_m=np.zeros((3, 2)), radius_m=np.ones(2), bucket_vertices_m=np.zeros((3, 2)))
    with pytest.warns(RuntimeWarning, match="radius_m"):
        assert load_run(run).bed is None


def test_gravity_is_the_runs_mechanism_model_gravity(tmp_path):
    """The payload weight m g of Fig. 10 uses the g of the run's mechanism config, not a constant."""
    run = write_run(tmp_path / "run", synthetic_columns(n=20), bed=False)
    assert load_run(run).gravity_m_s2 == GRAVITY_M_S2            # no mechanism.resolved.yaml: the default
    (run / "mechanism.resolved.yaml").write_text("boom:\n  mass_kg: 1.0\n")
    assert load_run(run).gravity_m_s2 == GRAVITY_M_S2            # key absent: the model's default
    (run / "mechanism.resolved.yaml").write_text("gravity_m_s2: 1.62\n")
    assert load_run(run).gravity_m_s2 == 1.62                    # the Moon's, as the run was configured


def test_rope_rates_are_differentiated_exactly_for_quadratic_lengths():
    t = np.linspace(0.0, 2.0, 9) ** 1.3  # non-uniform samples
    c = {"t_s": t, "r4_m": 50.0 + 0.6 * t + 0.01 * t**2}
    np.testing.assert_allclose(rate(c, "r4_m"), 0.6 + 0.02 * t, rtol=1e-10)


def test_read_csv_drops_text_and_keeps_blanks_as_nan(tmp_path):
    p = tmp_path / "timeseries.csv"
    p.write_text("t_s,phase,drag_tension_N\n0.0,fill,1.5\n0.1,fill,\n")
    c = read_csv(p)
    assert set(c) == {"t_s", "drag_tension_N"}
    np.testing.assert_array_equal(c["t_s"], [0.0, 0.1])
    assert c["drag_tension_N"][0] == 1.5 and np.isnan(c["drag_tension_N"][1])


def test_partial_columns_draw_what_is_there_and_name_only_csv_columns(tmp_path):
    cols = synthetic_columns(n=40)
    del cols["cutting_fx_N"], cols["cutting_fy_N"], cols["payload_kg"]
    run = write_run(tmp_path / "run", cols, bed=False)
    with pytest.warns(RuntimeWarning) as rec:
        paths = plot_run(run, use_mechanism=False)
    names = {p.stem for p in paths}
    assert {"fig09_cutting_resistance", "fig14_payload_fill"} <= names  # bucket wrench, fill remain
    msgs = [str(w.message) for w in rec if "fig09" in str(w.message)]
    assert msgs and all("cutting_fx_N, cutting_fy_N" in m and "|" not in m for m in msgs)
