"""The physical front end (`mechanism.physical`, issue 14 Build item 1): the bucket + rigging as one
rigid body hanging on elastic, tension-only ropes reeled by winch drums.

Statics and dynamics are checked against an independent computation written here (numpy, the
sheave tangent point by construction, gradients and rates by finite differences), not against the
model's own residual; the rope bounce against the closed form sqrt(k/m); the energy ledger over a
run with slack spans, a taut dump rope and an external wrench.
"""
from __future__ import annotations

import copy
import math
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import mechanism as mech
from mechanism import physical as phys
from mechanism import ropes

CFG = Path(__file__).resolve().parents[1] / "configs" / "marion7620_physical.yaml"
BASE = yaml.safe_load(CFG.read_text())


def variant(**physical):
    """The shipped config with `physical` sub-sections merged (None deletes a section)."""
    d = copy.deepcopy(BASE)
    for key, val in physical.items():
        if val is None:
            d["physical"].pop(key, None)
        elif isinstance(val, dict) and isinstance(d["physical"].get(key), dict):
            d["physical"][key] = {**d["physical"][key], **val}
        else:
            d["physical"][key] = val
    return d


def model_of(**physical):
    return phys.physical_model_from_dict(variant(**physical))


# ------------------------------------------------------------------ independent mechanics
def _rot(phi, p):
    c, s = math.cos(phi), math.sin(phi)
    return np.array([c * p[0] - s * p[1], s * p[0] + c * p[1]])


def _tangent_point(B, r3, H, side):
    """Tangent point on the circle (B, r3) of the line through H; side=-1: (T - B) x (H - T) < 0."""
    d = H - B
    D = np.linalg.norm(d)
    beta, alpha = math.atan2(d[1], d[0]), math.acos(r3 / D)
    for a in (beta + alpha, beta - alpha):
        T = B + r3 * np.array([math.cos(a), math.sin(a)])
        t, h = T - B, H - T
        if np.sign(t[0] * h[1] - t[1] * h[0]) == side:
            return T
    raise AssertionError("no tangent point")


def _hoist_geometric_length(cfg, H):
    """Drum to hitch: lead + arc on the sheave (from the lead's tangent point, clockwise) + tangent."""
    g = cfg["geometry"]
    B = np.array(g["boom_foot_m"]) + g["boom_length_m"] * np.array(
        [math.cos(math.radians(g["boom_angle_deg"])), math.sin(math.radians(g["boom_angle_deg"]))])
    r3 = g["sheave_radius_m"]
    T = _tangent_point(B, r3, H, -1)
    T1 = _tangent_point(B, r3, np.array(g["hoist_lead_m"]), +1)     # the lead wraps the other way
    a_T, a_1 = math.atan2(*(T - B)[::-1]), math.atan2(*(T1 - B)[::-1])
    arc = (a_1 - a_T) % (2 * math.pi)                               # clockwise from T1 to T
    return cfg["physical"]["hoist_rope"]["lead_length_m"] + r3 * arc + np.linalg.norm(H - T), B


def independent_loads(cfg, st, wrench):
    """Resultant force (N) and moment about the COM (N m) on the body, from the config mapping and
    the state alone: tensions T = max(0, EA/L (s + eta s')) with s, s' from finite differences of
    the geometric lengths, each rope's pull along minus the gradient of its length (central
    differences), the weight and the wrench."""
    p = cfg["physical"]
    b = p["body"]
    g = cfg.get("gravity_m_s2", 9.81)
    com = np.array([st.com_x_m, st.com_y_m])
    v, w, phi = np.array([st.com_vx_m_s, st.com_vy_m_s]), st.omega_rad_s, st.pitch_rad
    cl = np.array(b["com_local_m"])

    def world(local, dt=0.0):   # a body point after moving on at constant velocity for dt
        return com + v * dt + _rot(phi + w * dt, np.array(local) - cl)

    def law(EA, L, s, sd, eta):
        return max(0.0, EA / L * (s + eta * sd)) if s > 0 else 0.0

    h = 1e-6
    F = np.array([wrench.fx_N, wrench.fy_N - b["mass_kg"] * g])
    q = np.array(wrench.about_m) - com
    M = wrench.moment_Nm + q[0] * wrench.fy_N - q[1] * wrench.fx_N
    T = {}

    def pull(name, length_fn, points, L0, EA, eta, haul_in_speed):
        nonlocal F, M
        Lg = length_fn(*[world(pt) for pt in points])
        rate = (length_fn(*[world(pt, h) for pt in points])
                - length_fn(*[world(pt, -h) for pt in points])) / (2 * h)
        s, sd = Lg - L0, rate + haul_in_speed          # s' = dL_geo/dt - dL_free/dt, dL_free/dt = -v
        T[name] = law(EA, L0, s, sd, eta)
        for k, pt in enumerate(points):          # force on each point: -T dL/dx_k
            X = [world(p_) for p_ in points]
            grad = np.zeros(2)
            for j in range(2):
                e = np.zeros(2)
                e[j] = h
                Xp, Xm = list(X), list(X)
                Xp[k], Xm[k] = X[k] + e, X[k] - e
                grad[j] = (length_fn(*Xp) - length_fn(*Xm)) / (2 * h)
            f = -T[name] * grad
            r = X[k] - com
            F = F + f
            M += r[0] * f[1] - r[1] * f[0]

    hr, dr = p["hoist_rope"], p["drag_rope"]
    pull("hoist", lambda H: _hoist_geometric_length(cfg, H)[0], [b["hoist_hitch_local_m"]],
         st.hoist_free_m, hr["EA_N"], hr.get("damping_time_s", 0.0), st.hoist_speed_m_s)
    fair = np.array(cfg["geometry"]["fairlead_m"])
    pull("drag", lambda D: dr["lead_length_m"] + np.linalg.norm(D - fair), [b["drag_hitch_local_m"]],
         st.drag_free_m, dr["EA_N"], dr.get("damping_time_s", 0.0), st.drag_speed_m_s)
    dp = p.get("dump_rope")
    if dp:
        B = _hoist_geometric_length(cfg, world(b["hoist_hitch_local_m"]))[1]

        def dump_len(H, Lp):
            P = H + dp["hoist_offset_m"] * (B - H) / np.linalg.norm(B - H)
            return np.linalg.norm(P - Lp)
        pull("dump", dump_len, [b["hoist_hitch_local_m"], dp["lip_local_m"]],
             dp["length_m"], dp["EA_N"], dp.get("damping_time_s", 0.0), 0.0)
    return F, M, T


# ------------------------------------------------------------------ statics
LOAD = mech.Wrench(3.0e4, -2.0e4, 1.5e4, about_m=(43.0, -4.0))      # any load, about any point


@pytest.mark.parametrize("dump_length_m, wrench", [(None, LOAD), (7.85, mech.ZERO_WRENCH), (6.4, LOAD)])
def test_hanging_at_rest_satisfies_the_three_equilibrium_equations(dump_length_m, wrench):
    """No dump rope; a dump rope slack at rest; one taut at rest (it shares the load)."""
    cfg = variant(dump_rope=None) if dump_length_m is None else variant(dump_rope={"length_m": dump_length_m})
    m = phys.physical_model_from_dict(cfg)
    st = m.hanging_state(wrench=wrench)
    F, M, T = independent_loads(cfg, st, wrench)
    W = cfg["physical"]["body"]["mass_kg"] * 9.81
    R = cfg["physical"]["body"]["bounding_radius_m"]
    assert abs(F[0]) / W < 1e-6 and abs(F[1]) / W < 1e-6 and abs(M) / (W * R) < 1e-6, (F, M)
    row = m.row(st, wrench)
    assert T["hoist"] > 0.3 * W and T["drag"] > 0.05 * W
    assert row["hoist_tension_N"] == pytest.approx(T["hoist"], rel=1e-6)
    assert row["drag_tension_N"] == pytest.approx(T["drag"], rel=1e-6)
    if dump_length_m == 6.4:
        assert T["dump"] > 0.05 * W and row["dump_slack"] == 0
    elif dump_length_m == 7.85:
        assert T["dump"] == 0.0 and row["dump_slack"] == 1
    # and it stays there: one second of steps with the drives holding
    u = m.holding_commands(st)
    s = st
    for _ in range(2000):
        s, _ = m.step(s, wrench, 5e-4 if dump_length_m is None else 2e-4, u)
    assert math.hypot(s.com_x_m - st.com_x_m, s.com_y_m - st.com_y_m) < 1e-7
    assert abs(s.pitch_rad - st.pitch_rad) < 1e-8


def test_the_dynamic_balance_has_no_holding_torque():
    """Mid-run (ropes moving, damping acting), the body's accelerations are the independent
    resultant over m and I: nothing but the ropes, the weight and the load turns the bucket."""
    cfg = variant(dump_rope={"length_m": 6.4})
    m = phys.physical_model_from_dict(cfg)
    s = m.hanging_state()
    u = m.holding_commands(s)
    wrench = mech.Wrench(-5.0e4, 1.0e4, 2.0e4, about_m=(42.0, -5.0))
    for _ in range(1500):
        s, _ = m.step(s, wrench, 2e-4, (u[0] - 0.2, u[1] + 0.3))
    row = m.row(s, wrench, (u[0] - 0.2, u[1] + 0.3))
    F, M, T = independent_loads(cfg, s, wrench)
    b = cfg["physical"]["body"]
    assert abs(s.omega_rad_s) > 1e-3 and min(T.values()) > 0.0         # a dynamic, all-taut state
    assert row["com_ax_m_s2"] == pytest.approx(F[0] / b["mass_kg"], rel=1e-6, abs=1e-6)
    assert row["com_ay_m_s2"] == pytest.approx(F[1] / b["mass_kg"], rel=1e-6, abs=1e-6)
    # abs: the central differences of the independent check carry ~1e-7 rad/s^2 of round-off (0.02 N m)
    assert row["alpha_rad_s2"] == pytest.approx(M / b["inertia_kg_m2"], rel=1e-6, abs=1e-6)


# ------------------------------------------------------------------ ropes
def test_rope_law_is_tension_only_and_damping_never_pushes():
    EA, L, eta = 5e8, 150.0, 0.015
    assert ropes.tension(EA, L, 0.1, 0.0, eta) == pytest.approx(EA / L * 0.1)
    assert ropes.tension(EA, L, 0.1, 2.0, eta) == pytest.approx(EA / L * (0.1 + eta * 2.0))
    assert ropes.tension(EA, L, 0.1, -100.0, eta) == 0.0                # unloading fast: clipped
    assert ropes.tension(EA, L, -0.1, 100.0, eta) == 0.0                # slack: nothing, whatever the rate
    assert ropes.tension(EA, L, 0.0, 1.0, eta) == 0.0
    for s, sd in [(0.1, 1.0), (0.1, -100.0), (0.05, -1.0)]:
        T = ropes.tension(EA, L, s, sd, eta)
        assert ropes.dissipation_rate(EA, L, s, sd, T) >= 0.0


@pytest.mark.parametrize("zeta", [0.0, 0.3])
def test_symplectic_euler_limit_is_the_stability_edge(zeta):
    W = ropes.symplectic_euler_limit(1.0, zeta)

    def grows(Wdt):           # the amplitude over the last 100 of 400 steps against the first 100
        x, v, amp = 1.0, 0.0, []
        for _ in range(400):
            v += Wdt * (-x - 2 * zeta * v)
            x += Wdt * v
            amp.append(abs(x))
        return max(amp[-100:]) > 2.0 * max(amp[:100])

    assert not grows(0.99 * W) and grows(1.01 * W)


def test_a_winch_paying_out_faster_than_the_bucket_falls_gives_a_slack_span_never_a_push():
    m = model_of()
    s = m.hanging_state()
    uh, ud = m.holding_commands(s)
    rows = []
    for i in range(15000):                    # 3 s: hoist pays out at full speed, then hauls in
        u = (-1.0, ud) if s.t_s < 1.5 else (0.6, ud)
        if i % 5 == 0:
            rows.append(m.row(s, mech.ZERO_WRENCH, u))
        s, _ = m.step(s, mech.ZERO_WRENCH, 2e-4, u)
    for name in ("hoist", "drag", "dump"):
        t = np.array([r[f"{name}_tension_N"] for r in rows])
        slack = np.array([r[f"{name}_slack"] for r in rows])
        stretch = np.array([r[f"{name}_stretch_m"] for r in rows])
        assert t.min() >= 0.0
        assert np.all(t[slack == 1] == 0.0) and np.all(t[slack == 0] > 0.0)
        if name != "dump":
            assert np.all(stretch[stretch <= 0.0] <= 0.0) and np.all(slack[stretch <= 0.0] == 1)
    hoist_slack = np.array([r["hoist_slack"] for r in rows])
    assert hoist_slack.sum() > 20 and hoist_slack[0] == 0                # a slack span appeared
    assert hoist_slack[-1] == 0                                          # and was taken up again
    assert max(r["hoist_winch_speed_m_s"] for r in rows) > 0.5           # hauled in
    assert min(r["hoist_winch_speed_m_s"] for r in rows) < -2.0          # paid out near -v0


# ------------------------------------------------------------------ drives
def _drag_against_bank(m, R_max_N, duration_s=4.0, dt=2e-4):
    """Drag hauls in at full command (ramped) against an elastic-perfectly plastic bank acting at the drag
    hitch (yield R_max_N, pushing back along the drag rope), the weight borne by the bank floor
    (an upward force at the COM), the hoist slack.  Returns rows every 10 steps."""
    s = m.hanging_state()
    s = s._replace(hoist_free_m=s.hoist_free_m + 10.0)
    b = m.cfg.body
    dl = b.drag_hitch_local_m
    D0 = np.array(m.world_point(s, dl))
    n = np.array(m.front.fairlead_m) - D0
    n /= np.linalg.norm(n)                       # toward the fairlead
    k_b, c_b, plastic = 2.0e7, 2.0e6, 0.0
    rows, prev = [], 0.0
    for i in range(int(round(duration_s / dt))):
        D = np.array(m.world_point(s, dl))
        delta = float((D - D0) @ n)
        rate = (delta - prev) / dt if i else 0.0
        prev = delta
        f = k_b * (delta - plastic) + c_b * rate
        if f > R_max_N:
            plastic = delta - R_max_N / k_b
            f = R_max_N
        f = max(f, 0.0)
        w = mech.Wrench(-f * n[0], -f * n[1] + b.mass_kg * m.gravity_m_s2, 0.0, about_m=(D[0], D[1]))
        # the floor's support acts at the COM: shift its moment in (it has none about the COM)
        w = mech.Wrench(w.fx_N, w.fy_N, (s.com_x_m - D[0]) * b.mass_kg * m.gravity_m_s2, about_m=w.about_m)
        u = (0.0, min(1.0, s.t_s / 0.5))         # the operator ramps the drag to full in 0.5 s
        if i % 10 == 0:
            rows.append({**m.row(s, w, u), "bank_N": f})
        s, _ = m.step(s, w, dt, u)
    return rows


def test_drag_stalls_at_the_stall_pull_against_a_stronger_bank():
    m = model_of(dump_rope=None)
    F_stall = m.cfg.drag_winch.stall_pull_N
    rows = _drag_against_bank(m, R_max_N=2.0 * F_stall)
    end = rows[-50:]                                                     # the last second
    assert max(abs(r["drag_winch_speed_m_s"]) for r in end) < 1e-3 * m.cfg.drag_winch.no_load_speed_m_s
    assert all(r["drag_tension_N"] == pytest.approx(F_stall, rel=2e-3) for r in end)
    assert all(r["hoist_slack"] == 1 for r in rows)
    stall_time = sum(0.002 for r in rows if r["drag_motor_force_N"] >= 0.995 * F_stall)
    assert stall_time > 1.0


def test_drag_never_stalls_when_the_stall_pull_is_well_above_the_resistance():
    m = model_of(dump_rope=None)
    F_stall, v0 = m.cfg.drag_winch.stall_pull_N, m.cfg.drag_winch.no_load_speed_m_s
    R = 0.3 * F_stall
    rows = _drag_against_bank(m, R_max_N=R)
    assert max(r["drag_tension_N"] for r in rows) < 0.9 * F_stall
    assert max(r["drag_motor_force_N"] for r in rows if r["t_s"] > 0.5) < 0.9 * F_stall
    end = rows[-50:]
    # steady drag speed where the drive's droop line meets the bank: F_stall (1 - v/v0) = R
    assert np.mean([r["drag_winch_speed_m_s"] for r in end]) == pytest.approx(v0 * (1 - R / F_stall), rel=0.02)


# ------------------------------------------------------------------ energy
def test_energy_ledger_closes_over_a_run_with_slack_dump_and_load():
    cfg = variant(dump_rope={"length_m": 7.45})
    m = phys.physical_model_from_dict(cfg)
    s0 = m.hanging_state()
    uh, ud = m.holding_commands(s0)
    wrench = mech.Wrench(4.0e4, 1.0e4, -3.0e4, about_m=(42.0, -5.0))
    s, rows = s0, []
    for i in range(20000):                   # 4 s at 2e-4 s
        t = s.t_s
        u = (uh, min(1.0, ud + 0.5)) if t < 1.5 else ((-1.0, -0.3) if t < 2.5 else (0.8, ud))
        if i % 20 == 0:
            rows.append(m.row(s, wrench, u))
        s, _ = m.step(s, wrench, 2e-4, u)
    assert any(r["hoist_slack"] for r in rows) and any(not r["dump_slack"] for r in rows)
    p = cfg["physical"]
    b = p["body"]

    fair = np.array(cfg["geometry"]["fairlead_m"])
    dp = p["dump_rope"]

    def stored(st):           # computed here from the state alone
        pose = m.pose(st)
        H, D, Lp = (np.array(pose.to_world(pt)) for pt in
                    (b["hoist_hitch_local_m"], b["drag_hitch_local_m"], dp["lip_local_m"]))
        Lh, B = _hoist_geometric_length(cfg, H)
        P = H + dp["hoist_offset_m"] * (B - H) / np.linalg.norm(B - H)
        stretch = {"hoist": Lh - st.hoist_free_m,
                   "drag": p["drag_rope"]["lead_length_m"] + np.linalg.norm(D - fair) - st.drag_free_m,
                   "dump": np.linalg.norm(P - Lp) - dp["length_m"]}
        ke = 0.5 * b["mass_kg"] * (st.com_vx_m_s ** 2 + st.com_vy_m_s ** 2) + 0.5 * b["inertia_kg_m2"] * st.omega_rad_s ** 2
        pe = b["mass_kg"] * 9.81 * st.com_y_m
        el = sum(0.5 * EA * max(stretch[k], 0.0) ** 2 / L for k, EA, L in
                 [("hoist", p["hoist_rope"]["EA_N"], st.hoist_free_m), ("drag", p["drag_rope"]["EA_N"], st.drag_free_m),
                  ("dump", p["dump_rope"]["EA_N"], p["dump_rope"]["length_m"])])
        drum = 0.5 * (p["hoist_winch"]["equivalent_mass_kg"] * st.hoist_speed_m_s ** 2
                      + p["drag_winch"]["equivalent_mass_kg"] * st.drag_speed_m_s ** 2)
        return ke + pe + el + drum

    motor = s.hoist_motor_work_J + s.drag_motor_work_J
    accounted = stored(s) - stored(s0) + s.damping_J - s.external_work_J - s.reeling_J
    scale = abs(s.hoist_motor_work_J) + abs(s.drag_motor_work_J)
    err = abs(motor - accounted) / scale
    print(f"\nenergy ledger: motor work {motor:.6e} J, accounted {accounted:.6e} J, error {err:.2e} "
          f"of |W_hoist| + |W_drag| = {scale:.3e} J; damping {s.damping_J:.3e} J, reeling {s.reeling_J:.3e} J")
    assert s.damping_J > 0.0 and abs(s.external_work_J) > 1e3
    assert err < 1e-3                                   # the issue asks 1 %


# ------------------------------------------------------------------ pitch and bounce
def test_pitch_changes_by_itself_when_the_drag_pulls_and_the_bucket_tips_when_it_pays_out():
    """The drag ramps up against a bank pushing back at the teeth (spring-dashpot along the drag
    line), the hoist drive held at its hanging command: the drag pull and the bank's reaction turn
    the bucket (nothing holds its pitch), the dump rope tightens and keeps the lip up, and the pitch
    it settles at is the statics solution for that load.  Then the bank is gone and the drag pays
    out: the dump rope goes slack and the bucket tips the other way.  The rigging is one where the
    simplified dump link can act (a far hoist hitch: the link's hoist-side point then does not move
    with the lip), stated here rather than taken from the shipped config."""
    m = model_of(body={"com_local_m": [1.768, 0.354], "hoist_hitch_local_m": [2.828, 5.657],
                       "drag_hitch_local_m": [-1.414, 1.414]},
                 dump_rope={"length_m": 8.4, "lip_local_m": [-1.8, 1.6]}, initial={"com_m": [60.0, 4.0]})
    s = m.hanging_state()
    uh, ud = m.holding_commands(s)
    phi0, T0 = s.pitch_rad, m.row(s)["drag_tension_N"]
    teeth = m.front.cfg.bucket.teeth_local_m
    P0 = np.array(m.world_point(s, teeth))
    n = np.array(m.front.fairlead_m) - np.array(m.world_point(s, m.cfg.body.drag_hitch_local_m))
    n /= np.linalg.norm(n)                    # along the drag rope, toward the fairlead
    dt, prev = 2e-4, 0.0
    for i in range(int(5.0 / dt)):          # 5 s: the drum has stopped against the bank
        P = np.array(m.world_point(s, teeth))
        d = float((P - P0) @ n)
        f = max(0.0, 2.0e7 * d + 2.0e6 * ((d - prev) / dt if i else 0.0))
        prev = d
        w = mech.Wrench(-f * n[0], -f * n[1], 0.0, about_m=(P[0], P[1]))
        s, _ = m.step(s, w, dt, (uh, min(0.6, s.t_s / 0.5 * 0.6)))
    row = m.row(s, w, (uh, 0.6))
    assert s.pitch_rad - phi0 > 0.05                                   # lip down into the bank by itself
    assert row["drag_tension_N"] > 5 * T0 and row["dump_tension_N"] > 0.0
    assert abs(s.omega_rad_s) < 1e-3
    assert s.pitch_rad == pytest.approx(m.hanging_state((s.com_x_m, s.com_y_m), w).pitch_rad, abs=1e-4)
    dig_pitch = s.pitch_rad
    for _ in range(int(0.5 / dt)):
        s, _ = m.step(s, mech.ZERO_WRENCH, dt, (uh, -0.5))
    row = m.row(s, mech.ZERO_WRENCH, (uh, -0.5))
    assert row["dump_slack"] == 1 and row["drag_slack"] == 1
    assert dig_pitch - s.pitch_rad > 0.1                               # tipped


@pytest.mark.parametrize("drum", ["fixed", "free"])
def test_axial_bounce_on_one_rope_matches_the_closed_form(drum):
    """Body hanging on the hoist rope alone, hitch straight above the COM, rope vertical: the axial
    mode is omega^2 = k / m with the drum held (a very heavy drum), k (1/m + 1/M) with a free drum
    of equivalent mass M pulling a constant force (no-load speed so high the droop is nil)."""
    winch = ({"equivalent_mass_kg": 1e12} if drum == "fixed"
             else {"equivalent_mass_kg": 20000.0, "no_load_speed_m_s": 1e7})
    cfg = variant(dump_rope=None, body={"com_local_m": [0.0, 0.0], "hoist_hitch_local_m": [0.0, 3.0],
                                        "drag_hitch_local_m": [-1.5, 0.5]},
                  hoist_rope={"damping_time_s": 0.0}, hoist_winch=winch)
    m = phys.physical_model_from_dict(cfg)
    bx, by = m.front.boom_point_m
    x = bx + m.front.sheave_radius_m                      # vertical rope below the tangent point
    s = phys.PhysicalState(0.0, x, 10.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0)
    r = m.row(s)
    EA, mass = m.cfg.hoist_rope.EA_N, m.cfg.body.mass_kg
    T = mass * m.gravity_m_s2
    Lg = r["hoist_stretch_m"] + 1.0
    L = Lg * EA / (EA + T)
    s = s._replace(hoist_free_m=L, drag_free_m=r["drag_stretch_m"] + 1.0 + 5.0)   # drag slack
    u = (T / m.cfg.hoist_winch.stall_pull_N, 0.0)
    s = s._replace(com_y_m=s.com_y_m - 0.05)              # stretch it 5 cm more and let go
    k = EA / L
    omega = math.sqrt(k / mass) if drum == "fixed" else math.sqrt(k * (1 / mass + 1 / 20000.0))
    ts, ys = [], []
    dt = 1e-4
    for _ in range(int(4 * 2 * math.pi / omega / dt)):
        s, _ = m.step(s, mech.ZERO_WRENCH, dt, u)
        ts.append(s.t_s)
        ys.append(s.com_y_m)
    ys = np.array(ys)
    mid = 0.5 * (ys.max() + ys.min())
    crossings = [ts[i] for i in range(1, len(ys)) if ys[i - 1] < mid <= ys[i]]     # upward
    period = np.mean(np.diff(crossings))
    assert len(crossings) >= 3
    assert abs(s.com_x_m - x) < 1e-9 and abs(s.pitch_rad) < 1e-9   # purely axial
    assert 2 * math.pi / period == pytest.approx(omega, rel=0.01)
    # undamped: the bucket swings through 2 x 5 cm, or its share M/(m + M) of it beside a free drum
    share = 1.0 if drum == "fixed" else 20000.0 / (mass + 20000.0)
    assert ys.max() - ys.min() == pytest.approx(0.1 * share, rel=0.02)


# ------------------------------------------------------------------ API and bad input
def test_state_round_trips_and_pose_is_the_bucket_frame():
    m = model_of()
    s = m.hanging_state()
    u = m.holding_commands(s)
    for _ in range(100):
        s, pw = m.step(s, mech.ZERO_WRENCH, 1e-4, (u[0] - 0.3, u[1] + 0.3))
    assert phys.PhysicalState.from_dict(s.to_dict()) == s
    a, _ = m.step(s, mech.ZERO_WRENCH, 1e-4, u)
    b, _ = m.step(phys.PhysicalState.from_dict(s.to_dict()), mech.ZERO_WRENCH, 1e-4, u)
    assert a == b
    pose = m.pose(s)
    assert pose.to_world(m.cfg.body.com_local_m) == pytest.approx((s.com_x_m, s.com_y_m), abs=1e-12)
    assert pose.velocity_of(m.cfg.body.com_local_m) == pytest.approx((s.com_vx_m_s, s.com_vy_m_s), abs=1e-12)
    row = m.row(s, mech.ZERO_WRENCH, u)
    assert list(row) == phys.PHYSICAL_COLUMNS
    assert isinstance(pw, phys.Powers) and pw.hoist_power_W != 0.0
    with pytest.raises(ValueError, match="unknown keys"):
        phys.PhysicalState.from_dict({**s.to_dict(), "foo": 1.0})
    with pytest.raises(ValueError, match="stable bound"):
        m.step(s, mech.ZERO_WRENCH, 2 * m.stable_dt_s(), u)
    with pytest.raises(ValueError, match="commands"):
        m.step(s, mech.ZERO_WRENCH, 1e-4, (1.5, 0.0))


def test_boom_forces_follow_from_the_rope_tension():
    m = model_of()
    s = m.hanging_state()
    r = m.row(s)
    Th = r["hoist_tension_N"]
    B, lead = np.array(m.front.boom_point_m), np.array(m.front.hoist_lead_m)
    ul = (lead - B) / np.linalg.norm(lead - B)
    e4 = np.array([math.cos(r["theta4_rad"]), math.sin(r["theta4_rad"])])
    # the sheave passes the rope: the boom point is pulled toward the bucket and the lead, T each
    assert (r["F32x_N"], r["F32y_N"]) == pytest.approx(tuple(Th * (e4 + ul)), rel=1e-12)
    assert r["pendant_tension_N"] > 0.0
    # the boom (weight + sheave + pendant + foot) is in equilibrium
    Fx = r["F12x_N"] + r["F32x_N"] + r["pendant_x_N"]
    Fy = r["F12y_N"] + r["F32y_N"] + r["pendant_y_N"] - m.front.boom_weight_N
    assert abs(Fx) < 1e-6 * Th and abs(Fy) < 1e-6 * Th


@pytest.mark.parametrize("change, key", [
    ({"body": {"drag_hitch_local_m": [1.0, 5.5]}}, "physical.body.drag_hitch_local_m"),         # coincident
    ({"body": {"hoist_hitch_local_m": [1.0, 9.0]}}, "physical.body.hoist_hitch_local_m"),       # outside
    ({"dump_rope": {"lip_local_m": [-9.0, 1.0]}}, "physical.dump_rope.lip_local_m"),            # outside
    ({"hoist_rope": {"EA_N": 0.0}}, "physical.hoist_rope.EA_N"),
    ({"drag_rope": {"EA_N": -5.8e8}}, "physical.drag_rope.EA_N"),
    ({"dt_s": 0.01}, "physical.dt_s"),                                                          # above the bound
    ({"hoist_rope": {"EA_N": 5.1e11}}, "physical.dt_s"),                                        # stiffer: bound falls
    ({"body": {"mass_kg": 0}}, "physical.body.mass_kg"),
    ({"hoist_rope": {"stiffness": 1.0}}, "physical.hoist_rope.stiffness"),                      # unknown key
    ({"drag_winch": {"model": "steam"}}, "physical.drag_winch.model"),
    ({"initial": {"com_m": [200.0, 4.0]}}, "physical.initial.com_m"),                           # cannot hang
])
def test_bad_input_names_the_key(change, key):
    with pytest.raises(mech.ConfigError, match=key.replace(".", r"\.")):
        m = model_of(**change)
        m.hanging_state()


def test_a_config_without_the_physical_section_is_refused():
    d = copy.deepcopy(BASE)
    d.pop("physical")
    with pytest.raises(mech.ConfigError, match="physical"):
        phys.physical_model_from_dict(d)


def test_the_stable_bound_is_below_the_shipped_step_and_above_the_dem_substep():
    m = phys.load_physical_model(CFG)
    assert m.cfg.dt_s <= m.stable_dt_s()
    assert m.stable_dt_s() > 2e-4                  # the DEM substeps of the shipped beds (~1e-4 s)


def test_step_cost_is_reported():
    """Warm cost of one step (CPU, this machine; issue 14 asks < 50 us).  Wall time on shared cores is
    noisy, so the bound here only catches a tenfold regression; the measured figure is printed."""
    m = phys.load_physical_model(CFG)
    s = m.hanging_state()
    u = m.holding_commands(s)
    w = mech.Wrench(1.0e4, 0.0, 0.0, about_m=(43.0, -4.0))
    for _ in range(2000):
        s, _ = m.step(s, w, 1e-4, u)
    n = 20000
    t0 = time.process_time()
    for _ in range(n):
        s, _ = m.step(s, w, 1e-4, u)
    us = (time.process_time() - t0) / n * 1e6
    print(f"\nphysical front-end step: {us:.1f} us CPU per call (warm, with the dump rope)")
    assert us < 500.0


# ------------------------------------------------------------------ rigging with chains and a dump rope
# A trunnion-hitched bucket (hoist chains from the spreader S to trunnions behind the centre of mass,
# drag chains from the junction J to hitches low on the cheeks) whose dump rope runs from J over a
# block at S to the arch: the rigging of configs/marion7620_cycle.yaml with a longer dump rope (13.94 m
# here, 13.4 m there), stated here.
RIGGING = dict(
    body={"hoist_hitch_local_m": [0.9, 0.3], "drag_hitch_local_m": [-1.9, -0.6]},
    drag_chain={"length_m": 4.0, "EA_N": 2.0e8, "damping_time_s": 0.005, "mass_kg": 1000.0},
    hoist_chain={"length_m": 4.5, "EA_N": 2.0e8, "damping_time_s": 0.005, "mass_kg": 1500.0},
    dump_rope={"EA_N": 2.0e8, "damping_time_s": 0.005, "length_m": 13.94, "lip_local_m": [-1.5, 0.6]},
    initial={"com_m": [55.0, -6.0]})


def rigging_links(cfg, st):
    """Every link of the chained rigging as (name, length function of the named points, unstretched
    length, EA) and the points (world, m) from the config mapping and the state alone."""
    p = cfg["physical"]
    b = p["body"]
    com = np.array([st.com_x_m, st.com_y_m])
    cl = np.array(b["com_local_m"])
    pts = {"H": com + _rot(st.pitch_rad, np.array(b["hoist_hitch_local_m"]) - cl),
           "D": com + _rot(st.pitch_rad, np.array(b["drag_hitch_local_m"]) - cl),
           "L": com + _rot(st.pitch_rad, np.array(p["dump_rope"]["lip_local_m"]) - cl),
           "J": np.array([st.junction_x_m, st.junction_y_m]),
           "S": np.array([st.spreader_x_m, st.spreader_y_m])}
    fair = np.array(cfg["geometry"]["fairlead_m"])
    dc, hc, dp = p["drag_chain"], p["hoist_chain"], p["dump_rope"]
    links = [
        ("hoist", lambda P: _hoist_geometric_length(cfg, P["S"])[0], st.hoist_free_m, p["hoist_rope"]["EA_N"]),
        ("drag", lambda P: p["drag_rope"]["lead_length_m"] + np.linalg.norm(P["J"] - fair), st.drag_free_m,
         p["drag_rope"]["EA_N"]),
        ("drag_chain", lambda P: np.linalg.norm(P["J"] - P["D"]), dc["length_m"], dc["EA_N"]),
        ("hoist_chain", lambda P: np.linalg.norm(P["S"] - P["H"]), hc["length_m"], hc["EA_N"]),
        ("dump", lambda P: np.linalg.norm(P["S"] - P["L"]) + np.linalg.norm(P["S"] - P["J"]), dp["length_m"],
         dp["EA_N"]),
    ]
    return links, pts, com


def rigging_static_loads(cfg, st, wrench):
    """At rest: the resultant on the body (force N, moment about the COM N m) and on each node (N),
    each link pulling its points along minus the gradient of its length (central differences)."""
    links, pts, com = rigging_links(cfg, st)
    g = 9.81
    f = {k: np.zeros(2) for k in pts}
    T = {}
    h = 1e-6
    for name, length, L0, EA in links:
        s = length(pts) - L0
        T[name] = EA / L0 * s if s > 0 else 0.0
        for k in pts:
            for j in range(2):
                e = np.zeros(2)
                e[j] = h
                Pp, Pm = dict(pts), dict(pts)
                Pp[k], Pm[k] = pts[k] + e, pts[k] - e
                f[k][j] -= T[name] * (length(Pp) - length(Pm)) / (2 * h)
    p = cfg["physical"]
    F = f["H"] + f["D"] + f["L"] + np.array([wrench.fx_N, wrench.fy_N - p["body"]["mass_kg"] * g])
    q = np.array(wrench.about_m) - com
    M = wrench.moment_Nm + q[0] * wrench.fy_N - q[1] * wrench.fx_N
    for k in "HDL":
        r = pts[k] - com
        M += r[0] * f[k][1] - r[1] * f[k][0]
    FJ = f["J"] - np.array([0.0, p["drag_chain"]["mass_kg"] * g])
    FS = f["S"] - np.array([0.0, p["hoist_chain"]["mass_kg"] * g])
    return F, M, FJ, FS, T


@pytest.mark.parametrize("wrench", [mech.ZERO_WRENCH, mech.Wrench(2.0e4, -3.0e4, 1.0e4, about_m=(54.0, -7.0))])
def test_chained_rigging_hangs_in_equilibrium_body_and_nodes(wrench):
    """The body's three equations and each node's two, from the independent link geometry, to 1e-6
    of the weight; the row's tensions are the same; every link is taut and it stays put."""
    cfg = variant(**RIGGING)
    m = phys.physical_model_from_dict(cfg)
    st = m.hanging_state(wrench=wrench)
    F, M, FJ, FS, T = rigging_static_loads(cfg, st, wrench)
    W = cfg["physical"]["body"]["mass_kg"] * 9.81
    R = cfg["physical"]["body"]["bounding_radius_m"]
    assert max(abs(F[0]), abs(F[1]), abs(M) / R, *np.abs(FJ), *np.abs(FS)) / W < 1e-6, (F, M, FJ, FS)
    row = m.row(st, wrench)
    for name, col in (("hoist", "hoist_tension_N"), ("drag", "drag_tension_N"), ("dump", "dump_tension_N"),
                      ("drag_chain", "drag_chain_tension_N"), ("hoist_chain", "hoist_chain_tension_N")):
        assert T[name] > 0.02 * W and row[col] == pytest.approx(T[name], rel=1e-6), name
    u = m.holding_commands(st)
    s = st
    for _ in range(5000):                           # 0.5 s held by the drives
        s, _ = m.step(s, wrench, 1e-4, u)
    assert math.hypot(s.com_x_m - st.com_x_m, s.com_y_m - st.com_y_m) < 1e-6
    assert abs(s.pitch_rad - st.pitch_rad) < 1e-6


def _carry_angle_deg(st):
    return -math.degrees(st.pitch_rad)          # lip up > 0 (the bucket floor runs -x from the heel)


def test_dump_rope_holds_the_lip_up_while_the_drag_pulls_and_lets_the_bucket_tip_when_it_pays_out():
    """Carried lip up, the dump rope holding the overturning moment of the weight about the
    trunnions, here and hung further out; the drag pays out: the dump rope's tension falls and the
    bucket tips lip down on its trunnions, far past horizontal; the drag hauls in again and the lip
    comes back up.  Nothing in the model holds the pitch."""
    m = model_of(**RIGGING)
    near = m.hanging_state()                            # (55, -6), 22 m inside the boom point
    st = m.hanging_state((65.0, -4.0))                  # 12 m inside it: less drag to hold it there
    assert _carry_angle_deg(near) > 5.0 and m.row(near)["dump_tension_N"] > 0.05 * m.cfg.body.mass_kg * 9.81
    carry0, Tp0 = _carry_angle_deg(st), m.row(st)["dump_tension_N"]
    uh, ud = m.holding_commands(st)
    dt, tip, Tp_min = 1e-4, carry0, Tp0
    for _ in range(int(2.0 / dt)):
        st, _ = m.step(st, mech.ZERO_WRENCH, dt, (uh, -1.0))
        tip = min(tip, _carry_angle_deg(st))
        if st.n_steps % 50 == 0:
            Tp_min = min(Tp_min, m.row(st)["dump_tension_N"])
    assert tip < -30.0 and tip < carry0 - 30.0          # lip down: the payload would leave
    assert Tp_min < 0.5 * Tp0
    for _ in range(int(3.0 / dt)):
        st, _ = m.step(st, mech.ZERO_WRENCH, dt, (uh, 0.5))
    assert _carry_angle_deg(st) > tip + 15.0


def test_energy_ledger_closes_with_chains_nodes_and_the_dump_rope():
    """Motor work = change of body and node kinetic and potential energy + strain energy of every
    link + damping - work of the load, the stored energies computed here from the state alone."""
    cfg = variant(**RIGGING)
    m = phys.physical_model_from_dict(cfg)
    s0 = m.hanging_state()
    uh, ud = m.holding_commands(s0)
    wrench = mech.Wrench(4.0e4, 1.0e4, -3.0e4, about_m=(54.0, -7.0))
    p = cfg["physical"]

    def stored(st):
        links, pts, _ = rigging_links(cfg, st)
        el = 0.0
        for _, length, L0, EA in links:
            s = length(pts) - L0
            el += 0.5 * EA * s * s / L0 if s > 0 else 0.0
        b, dc, hc = p["body"], p["drag_chain"], p["hoist_chain"]
        ke = (0.5 * b["mass_kg"] * (st.com_vx_m_s ** 2 + st.com_vy_m_s ** 2) + 0.5 * b["inertia_kg_m2"] * st.omega_rad_s ** 2
              + 0.5 * dc["mass_kg"] * (st.junction_vx_m_s ** 2 + st.junction_vy_m_s ** 2)
              + 0.5 * hc["mass_kg"] * (st.spreader_vx_m_s ** 2 + st.spreader_vy_m_s ** 2))
        pe = 9.81 * (b["mass_kg"] * st.com_y_m + dc["mass_kg"] * st.junction_y_m + hc["mass_kg"] * st.spreader_y_m)
        drum = 0.5 * (p["hoist_winch"]["equivalent_mass_kg"] * st.hoist_speed_m_s ** 2
                      + p["drag_winch"]["equivalent_mass_kg"] * st.drag_speed_m_s ** 2)
        return ke + pe + el + drum

    s, slack = s0, set()
    for i in range(30000):                   # 3 s at 1e-4 s: drag pays out, hoist hauls, drag again
        t = s.t_s
        u = (uh, -1.0) if t < 1.2 else ((0.8, ud) if t < 2.0 else (uh, 0.6))
        s, _ = m.step(s, wrench, 1e-4, u)
        if i % 50 == 0:
            r = m.row(s, wrench, u)
            slack |= {k for k in ("drag_slack", "dump_slack", "drag_chain_slack", "hoist_chain_slack") if r[k]}
    assert slack >= {"drag_slack", "drag_chain_slack"}
    motor = s.hoist_motor_work_J + s.drag_motor_work_J
    accounted = stored(s) - stored(s0) + s.damping_J - s.external_work_J - s.reeling_J
    scale = abs(s.hoist_motor_work_J) + abs(s.drag_motor_work_J)
    err = abs(motor - accounted) / scale
    print(f"\nchained rigging ledger: motor {motor:.6e} J, accounted {accounted:.6e} J, error {err:.2e}")
    assert s.damping_J > 0.0 and err < 1e-3


@pytest.mark.parametrize("change, key", [
    ({"dump_rope": {"hoist_offset_m": None}, "hoist_chain": None}, "physical.dump_rope.hoist_offset_m"),
    ({"hoist_chain": {"mass_kg": 5.0}}, "physical.dt_s"),                  # a light node: the bound falls
    ({"drag_chain": {"length_m": -1.0}}, "physical.drag_chain.length_m"),
    ({"hoist_chain": {"EA_N": 0.0}}, "physical.hoist_chain.EA_N"),
    ({"drag_chain": {"mass": 5.0}}, "physical.drag_chain.mass"),            # unknown key
])
def test_bad_chained_rigging_names_the_key(change, key):
    rig = {k: (dict(v) if isinstance(v, dict) else v) for k, v in RIGGING.items()}
    for k, v in change.items():
        if v is None:
            rig[k] = None
        else:
            rig[k] = {**rig[k], **v}
    d = variant(**{k: v for k, v in rig.items() if v is not None})
    for k, v in rig.items():
        if v is None:
            d["physical"].pop(k, None)
    if change.get("dump_rope", {}).get("hoist_offset_m", 1) is None:
        d["physical"]["dump_rope"].pop("hoist_offset_m")
    with pytest.raises(mech.ConfigError, match=key.replace(".", r"\.")):
        phys.physical_model_from_dict(d)
