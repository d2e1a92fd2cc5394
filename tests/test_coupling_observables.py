"""The coupled run's pieces that need no DEM run: the rope lines drawn in the GIF, a row's
segment geometry, the output times and the summary of a RunResult."""
import math
from pathlib import Path

import numpy as np
import pytest

from coupling.core.config import load_config, mechanism_dict
from coupling.core.loop import LoopCounters
from coupling.core.observables import paper_rope_lines, segment_distances
from coupling.core.result import RunResult, Timings

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def _model():
    import mechanism as mech

    cfg, d = load_config(CONFIGS / "smoke.yaml")
    return mech.model_from_dict(mechanism_dict(cfg, d))


def test_rope_lines_end_at_the_hitches_of_the_rigging_link():
    """D (drag hitch) and H (hoist hitch) are R5 apart, R5 at theta5 = angle - offset, and the
    bucket frame origin sits at bucket.origin_local_m in the R5 frame (origin D)."""
    import mechanism as mech

    model = _model()
    pose = mech.Stepper(model).bucket_pose(mech.Stepper(model).initial_state())
    (b, h), (f, d), (d2, h2) = paper_rope_lines(model, pose)
    assert np.array_equal(d, d2) and np.array_equal(h, h2)
    assert np.allclose(b, model.boom_point_m) and np.allclose(f, model.fairlead_m)
    th5 = pose.angle_rad - model.bucket_angle_offset_rad
    assert np.hypot(*(h - d)) == pytest.approx(model.r5_m, rel=1e-12)
    assert math.atan2(*(h - d)[::-1]) == pytest.approx(th5, abs=1e-12)
    # the bucket origin seen from D, turned back into the R5 frame, is origin_local_m
    c, s = math.cos(th5), math.sin(th5)
    rel = np.array([pose.x_m, pose.y_m]) - d
    assert np.allclose([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]],
                       model.cfg.bucket.origin_local_m, atol=1e-12)


def test_segment_distances_against_brute_force():
    rng = np.random.default_rng(0)
    segs = rng.uniform(-1, 1, (5, 2, 2))
    pts = rng.uniform(-2, 2, (50, 2))
    u = np.linspace(0.0, 1.0, 20001)
    brute = np.array([min(np.hypot(*(a + u[:, None] * (b - a) - p).T).min() for a, b in segs) for p in pts])
    assert np.allclose(segment_distances(pts, segs), brute, atol=1e-4)


def _result(status="ok"):
    c = LoopCounters(substeps=100, mech_steps=100, t_s=0.01, hoist_energy_J=2e6, drag_energy_J=1.6e6,
                     wall_dem_s=0.5, wall_loop_s=1.0)
    cols = dict(t_s=np.array([0.005, 0.01]), payload_kg=np.array([100.0, 2000.0]),
                cutting_resistance_N=np.array([0.0, 5e3]), hoist_tension_N=np.array([-1.0, 3e5]))
    return RunResult(status=status, columns=cols, counters=c,
                     timings=Timings(jit_compile_s=0.3, dem_build_s=0.1, bed_wall_s=2.0),
                     wall_time_s=4.0, n_discs=500, disc_radius_m=0.08, dt_s=1e-4, exchange_every=1,
                     bed_generated=False, bed_bulk_density_kg_m3=2000.0, bed_surface_y_m=-1.0,
                     bucket_capacity_m3=4.0, initial_tip_m=[1.0, 2.0], gravity_m_s2=9.81,
                     dem_threads_pinned=0, dem_rebuilds=3, dem_wall_rebuilds=4, schedule=[], geometry={})


def test_run_result_summary():
    s = _result().summary()
    assert s["final_fill_m3"] == 1.0 and s["fill_factor"] == 0.25          # 2000 kg / 2000 kg/m^3 / 4 m^3
    # 3.6 MJ = 1 kWh over 1 bank m^3
    assert s["specific_energy_kWh_per_bcm"] == pytest.approx(1.0, rel=1e-12)
    assert s["coupling_overhead_fraction"] == pytest.approx(1.0)           # 10 ms coupled / 5 ms DEM
    assert s["jit_compile_s"] == 0.3 and s["dem_build_s"] == 0.1
    assert s["dem_alone_probe_ms_per_substep"] is None                      # not measured: NaN -> null
    assert s["final_payload_weight_N"] == pytest.approx(2000.0 * 9.81)
    assert s["min_hoist_tension_N"] == -1.0
    assert s["peaks"]["cutting_resistance_N"] == {"value": 5e3, "t_s": 0.01}
    assert "final_payload_weight_N" not in _result("failed").summary()
