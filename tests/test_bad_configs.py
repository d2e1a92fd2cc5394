"""The exit-2 contract of ``python -m coupling.run``: every bad configuration, whether caught when
the YAML is parsed or only at set-up (the bed against the bucket, dt against the stable bound,
the bed's size, exchange_every against the output rows), exits 2 naming its key and writes
nothing to ``--out``.  And the output rows honour the configured times (coupling.core.output_times.make_output_times)."""
from pathlib import Path

import numpy as np
import pytest

from coupling.core.config import ConfigError, interval_warnings, load_config
from coupling.core.output_times import make_output_times
from coupling.run import main

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
SMOKE = str(CONFIGS / "smoke.yaml")
SMOKE_DT_S = 1.6006766889790726e-4          # the smoke bed's substep (engine default, dt_fraction)

# (--set overrides, the key the message must name); parse-time first, then set-up time
BAD = [
    (["run.duration_s=-1"], "run.duration_s"),
    (["run.duration_s=0.015"], "run.duration_s"),              # not a whole number of rows
    (["run.output_interval_s=0"], "run.output_interval_s"),
    (["run.output_interval_s=1"], "run.output_interval_s"),    # longer than the run
    (["run.seed=-3"], "run.seed"),
    (["run.arch=tpu"], "run.arch"),
    (["run.precision=f16"], "run.precision"),
    (["run.cpu_threads=0"], "run.cpu_threads"),
    (["bed.disc_radius_m=0"], "bed.disc_radius_m"),
    (["bed.radius_spread=0.9"], "bed.radius_spread"),
    (["bed.length_m=1e9"], "bed.length_m"),
    (["bed.depth_m=-1"], "bed.depth_m"),
    (["bed.jitter=2"], "bed.jitter"),
    (["bed.surface_gap_m=-5"], "bed.surface_gap_m"),
    (["bed.radius=0.1"], "bed.radius"),                         # unknown key
    (["foo.bar=1"], "foo"),                                     # unknown section
    (["dem.k_n_N_m=1"], "dem.k_n_N_m"),
    (["dem.restitution=0"], "dem.restitution"),
    (["dem.friction=-0.1"], "dem.friction"),
    (["dem.dt_fraction=0.5"], "dem.dt_fraction"),
    (["coupling.exchange_every=0"], "coupling.exchange_every"),
    (["output.gif_fps=0"], "output.gif_fps"),
    (["output.gif_colour=pink"], "output.gif_colour"),
    (["output.vtk_interval_s=-1"], "output.vtk_interval_s"),
    (["checkpoint.interval_s=0"], "checkpoint.interval_s"),
    (["bucket.floor_length_m=100"], "bucket.floor_length_m"),
    (["drive.drag_speed_m_s=-1"], "drive.drag_speed_m_s"),
    (["mechanism.config=nope.yaml"], "mechanism.config"),
    (["schedule.phases=[{name: lift}]"], "schedule.phases.0"),
    (["run.duration_s"], "--set"),
    # found at set-up, before the bed is generated
    (["bed.disc_radius_m=0.5", "bed.depth_m=0.05"], "bed.depth_m"),          # a bed with no disc
    (["bed.disc_radius_m=0.001", "bed.length_m=500", "bed.depth_m=50"], "bed.disc_radius_m"),  # ~7e9 discs
    (["dem.dt_s=1e-2"], "dem.dt_s"),                                         # above the stable bound
    # found at set-up, with the bed loaded
    (["bed.surface_gap_m=-1"], "bed.surface_gap_m"),                         # discs inside the bucket
    (["coupling.exchange_every=100"], "coupling.exchange_every"),            # > substeps per row
]


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("beds")


@pytest.mark.parametrize("sets,key", BAD, ids=[" ".join(s) for s, _ in BAD])
def test_bad_config_exits_2_names_its_key_writes_nothing(sets, key, taichi_runtime, cache, tmp_path, capsys):
    out = tmp_path / "deep" / "run"
    argv = [SMOKE, "--out", str(out), "--quiet", "--set", f"bed.cache_dir={cache}"]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert key in err, err
    assert not out.exists() and not out.parent.exists()    # not even the folders --out names


def test_an_empty_file_is_refused(tmp_path, capsys):
    empty = tmp_path / "empty.yaml"
    empty.write_text("# nothing but a comment\n")
    out = tmp_path / "run"
    assert main([str(empty), "--out", str(out), "--quiet"]) == 2
    assert "empty.yaml: the file is empty" in capsys.readouterr().err
    assert not out.exists()


# ---------------------------------------------------------------------------- configured times

def _cfg(*sets):
    return load_config(SMOKE, list(sets))[0]


def test_rows_at_the_output_interval_and_the_end_at_the_duration():
    """Row n within half a substep of n x output_interval_s, the run within half a substep of
    duration_s (before: 30 rows of 62 substeps, ending at 0.2977 s of the 0.3 s)."""
    cfg = _cfg()
    s = make_output_times(cfg, SMOKE_DT_S)
    t = np.array([s.row_time_s(n) for n in range(1, s.n_rows + 1)])
    assert s.n_rows == 30
    assert np.max(np.abs(t - 0.01 * np.arange(1, 31))) <= 0.5 * SMOKE_DT_S
    assert abs(s.total_substeps * SMOKE_DT_S - 0.3) <= 0.5 * SMOKE_DT_S
    assert sum(s.row_substeps(i) for i in range(s.n_rows)) == s.total_substeps
    assert {s.row_substeps(i) for i in range(s.n_rows)} == {62, 63}    # 0.01 / dt = 62.47
    assert (s.rows_per_vtk, s.rows_per_ckpt) == (10, 10)               # every 0.1 s


def test_exchange_every_must_divide_the_rows():
    """exchange_every = 100 used to stretch smoke to 0.48 s with rows 0.016 s apart; refused now,
    and accepted where dt makes whole rows of it."""
    with pytest.raises(ConfigError, match="coupling.exchange_every: 100 does not divide"):
        make_output_times(_cfg("coupling.exchange_every=100"), SMOKE_DT_S)
    with pytest.raises(ConfigError, match="coupling.exchange_every: 2 does not divide"):
        make_output_times(_cfg("coupling.exchange_every=2"), SMOKE_DT_S)
    s = make_output_times(_cfg("coupling.exchange_every=4", "dem.dt_s=1e-4"), 1e-4)
    assert {s.row_substeps(i) for i in range(s.n_rows)} == {100} and s.total_substeps == 3000


def test_intervals_longer_than_the_run_are_warned_with_their_key():
    cfg = _cfg("run.duration_s=0.05")          # smoke: VTK and checkpoints every 0.1 s
    w = interval_warnings(cfg)
    assert any(x.startswith("output.vtk_interval_s: 0.1 s is longer than run.duration_s") for x in w)
    assert any(x.startswith("checkpoint.interval_s: 0.1 s is longer") for x in w)
    assert interval_warnings(_cfg()) == []
