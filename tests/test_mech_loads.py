"""McKyes fundamental earthmoving equation against Rankine and brute force; the analytic load."""
import math

import numpy as np
import pytest

import mechanism as mech
from mechanism.loads import AnalyticCuttingLoad, _mckyes_factors


@pytest.mark.parametrize("phi_deg", [25.0, 35.0, 42.0])
def test_smooth_vertical_wall_reduces_to_rankine_passive(phi_deg):
    phi = math.radians(phi_deg)
    r = mech.mckyes_cutting_force(3.4, 1.2, math.pi / 2, 17000.0, 0.0, 0.0, 0.0, phi, 0.0)
    assert r.force_N == pytest.approx(mech.rankine_passive_force(3.4, 1.2, 17000.0, phi), rel=1e-7)
    assert r.rho_rad == pytest.approx(math.pi / 4 - phi / 2, abs=1e-4)    # Rankine failure plane
    assert r.horizontal_N == pytest.approx(r.force_N, rel=1e-12)


def test_failure_plane_minimises_the_force_brute_force():
    beta, phi, delta = math.radians(45), math.radians(33), math.radians(18)
    r = mech.mckyes_cutting_force(2.0, 0.8, beta, 16000.0, 8000.0, 2000.0, 1000.0, phi, delta)
    best = math.inf
    for rho in np.linspace(1e-3, math.pi / 2 - 1e-3, 20001):
        D, ng, nc, nq, na = _mckyes_factors(beta, rho, phi, delta)
        if D > 0:
            f = 2.0 * (16000 * 0.64 * ng + 8000 * 0.8 * nc + 1000 * 0.8 * nq + 2000 * 0.8 * na)
            if f > 0:
                best = min(best, f)
    assert r.force_N == pytest.approx(best, rel=1e-6)
    assert r.vertical_N == pytest.approx(r.force_N * math.cos(beta + delta))


def test_gravity_term_scales_with_depth_squared_cohesion_with_depth():
    a = dict(width_m=1.0, rake_rad=math.radians(60), phi_rad=math.radians(30), delta_rad=math.radians(15),
             adhesion_Pa=0.0, surcharge_Pa=0.0)
    g1 = mech.mckyes_cutting_force(depth_m=0.5, unit_weight_N_m3=1.0e4, cohesion_Pa=0.0, **a).force_N
    g2 = mech.mckyes_cutting_force(depth_m=1.0, unit_weight_N_m3=1.0e4, cohesion_Pa=0.0, **a).force_N
    c1 = mech.mckyes_cutting_force(depth_m=0.5, unit_weight_N_m3=1e-9, cohesion_Pa=1e4, **a).force_N
    c2 = mech.mckyes_cutting_force(depth_m=1.0, unit_weight_N_m3=1e-9, cohesion_Pa=1e4, **a).force_N
    assert g2 / g1 == pytest.approx(4.0, rel=1e-6)
    assert c2 / c1 == pytest.approx(2.0, rel=1e-6)


def test_analytic_load_resists_drag_and_fills_to_capacity():
    m = mech.load_model("configs/marion7620.yaml")
    L = AnalyticCuttingLoad(m)
    w0 = L.wrench((60.0, 10.0), -1.0, (61.0, 10.0), 0.01)      # teeth above ground: no cutting
    assert w0.fx_N == 0.0 and w0.fy_N == 0.0
    for _ in range(400):
        w = L.wrench((60.0, m.cfg.load.ground_y_m - 0.5), -1.0, (61.0, -1.0), 0.05)
    assert w.fx_N > 0.0                                          # bucket moving toward -x: load toward +x
    assert L.payload_m3 == pytest.approx(m.cfg.bucket.rated_volume_m3 * m.cfg.load.fill_factor)
    c = m.cfg.load
    cut = mech.mckyes_cutting_force(m.cfg.bucket.inner_width_m, 0.5, math.radians(c.rake_angle_deg),
                                    c.soil_unit_weight_N_m3, c.cohesion_Pa, c.adhesion_Pa, c.surcharge_Pa,
                                    math.radians(c.friction_angle_deg), math.radians(c.soil_tool_friction_deg))
    payload_N = c.bank_density_kg_m3 * L.payload_m3 * m.gravity_m_s2
    assert w.fx_N == pytest.approx(cut.horizontal_N * math.tanh(1.0 / 0.05), rel=1e-12)
    assert w.fy_N == pytest.approx(-cut.vertical_N - payload_N, rel=1e-12)
    # the payload weight acts at the COM: its moment about the teeth is (x_com - x_teeth) * (-W)
    assert w.moment_Nm == pytest.approx((61.0 - 60.0) * (-payload_N), rel=1e-12)


def test_csv_load_is_interpolated_and_applied(tmp_path):
    from mechanism.run import simulate
    p = tmp_path / "load.csv"
    p.write_text("t_s,load_fx_N,load_fy_N,load_moment_Nm\n0,0,0,0\n1,1.0e5,-2.0e5,3.0e4\n")
    m = mech.replace_cfg(mech.load_model("configs/marion7620.yaml"),
                         load={"model": "csv", "csv_path": str(p)}, integration={"method": "projection"})
    cols, _ = simulate(m, 0.5)
    k = int(np.argmin(np.abs(cols["t_s"] - 0.3)))
    assert cols["load_fx_N"][k] == pytest.approx(1.0e5 * cols["t_s"][k], rel=1e-9)
    assert cols["load_fy_N"][k] == pytest.approx(-2.0e5 * cols["t_s"][k], rel=1e-9)
    assert cols["load_moment_Nm"][k] == pytest.approx(3.0e4 * cols["t_s"][k], rel=1e-9)
    # the load changes the rope tensions (it reaches the dynamics)
    base, _ = simulate(mech.replace_cfg(m, load={"model": "none"}), 0.5)
    assert abs(cols["drag_tension_N"][k] - base["drag_tension_N"][k]) > 1e4


def test_csv_load_needs_a_path():
    with pytest.raises(mech.ConfigError, match=r"load\.csv_path"):
        mech.replace_cfg(mech.load_model("configs/marion7620.yaml"), load={"model": "csv"})
