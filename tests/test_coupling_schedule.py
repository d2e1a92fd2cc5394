"""The operating schedule (config section ``schedule``, coupling.core.schedule): it parses with clear
errors, follows its rope-rate setpoints, and a carry brings the bucket to rest on the ropes with
its payload: the vertical rope support then equals bucket + payload weight (static equilibrium)."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from coupling.core.config import ConfigError, validate
from coupling.core.schedule import OperatingSchedule, check_schedule

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def _errors(raw):
    with pytest.raises(ConfigError) as exc:
        validate(raw)
    return exc.value.errors


def _phases(*phases):
    return {"schedule": {"phases": list(phases)}}


LIFT = dict(name="lift", start_time_s=1.0, ramp_s=0.4, hoist_speed_m_s=-1.2, drag_speed_m_s=0.0)


# ------------------------------------------------------------------ parsing
def test_schedule_parses_in_si_units():
    cfg = validate(_phases(LIFT, dict(name="carry", start_after_s=1.3, hoist_speed_m_s=0.0),
                           dict(name="tilt", start_fill_factor=0.5, rigging_rate_rad_s=-0.1)))
    lift, carry, tilt = cfg.schedule.phases
    assert (lift.start_time_s, lift.ramp_s, lift.hoist_speed_m_s, lift.drag_speed_m_s) == (1.0, 0.4, -1.2, 0.0)
    assert lift.rigging_rate_rad_s is None and carry.start_after_s == 1.3 and tilt.start_fill_factor == 0.5
    assert validate({}).schedule.phases == ()          # no schedule: the mechanism's own motion
    # every shipped config validates
    from coupling.core.config import load_config
    for name in ("bench_carry.yaml", "smoke_carry.yaml"):
        cfg, _ = load_config(CONFIGS / name)
        assert len(cfg.schedule.phases) >= 2, name


@pytest.mark.parametrize("phase, path, words", [
    (dict(LIFT, hoist_speed_m_s=-5.0), "schedule.phases.0.hoist_speed_m_s", "-3.0 <= value <= 3.0"),
    (dict(LIFT, ramp_s=0.0), "schedule.phases.0.ramp_s", "0.0 < value"),
    (dict(LIFT, start_fill_factor=0.3), "schedule.phases.0", "exactly one of start_time_s"),
    ({k: v for k, v in LIFT.items() if k != "start_time_s"}, "schedule.phases.0", "exactly one of"),
    (dict(name="x", start_time_s=1.0), "schedule.phases.0", "at least one target: hoist_speed_m_s"),
    (dict(LIFT, drag_command=0.5), "schedule.phases.0", "give one kind"),
    (dict(LIFT, hoist_speed=1.0), "schedule.phases.0.hoist_speed", "unknown key"),
    (dict(LIFT, start_time_s=-1.0), "schedule.phases.0.start_time_s", "0.0 <= value"),
])
def test_bad_phases_name_the_key(phase, path, words):
    (msg,) = _errors(_phases(phase))
    assert msg.startswith(path + ":"), msg
    assert words in msg, msg


def test_phase_order_and_names_are_checked():
    (msg,) = _errors(_phases(LIFT, dict(LIFT, name="early", start_time_s=0.5)))
    assert msg.startswith("schedule:") and "phases start in order" in msg
    (msg,) = _errors(_phases(LIFT, dict(LIFT, start_time_s=2.0)))
    assert "unique" in msg and "lift" in msg
    (msg,) = _errors({"schedule": {"phase": []}})
    assert msg.startswith("schedule.phase: unknown key") and "phases" in msg


def test_schedule_is_refused_where_the_mechanism_sets_the_rates():
    import mechanism as mech

    cfg = validate(_phases(dict(LIFT, rigging_rate_rad_s=-0.2)))
    model = mech.load_model(CONFIGS / "marion7620.yaml")
    check_schedule(cfg, model)                                          # prescribed, theta5 held: fine
    with pytest.raises(ConfigError, match="schedule.phases: .*'motors'"):
        check_schedule(cfg, mech.physical_variant(model))
    free = mech.replace_cfg(model, rigging={"theta5_mode": "free"})
    with pytest.raises(ConfigError, match=r"schedule.phases.0.rigging_rate_rad_s"):
        check_schedule(cfg, free)


def test_cli_refuses_a_bad_schedule_with_exit_2(tmp_path, capsys):
    from coupling.run import main

    out = tmp_path / "run"
    rc = main([str(CONFIGS / "smoke_carry.yaml"), "--out", str(out), "--quiet",
               "--set", "mechanism.overrides.mode=motors"])
    assert rc == 2 and not out.exists()
    assert "schedule.phases" in capsys.readouterr().err


# ------------------------------------------------------------------ the setpoints
def _drive(sched, t_end, h, rates=(0.6, -1.2, 0.0), fill=lambda t: 0.0):
    """Integrate (r4', r6', omega5) under the accelerations the schedule returns once per row
    (constant over the row, as the prescribed integrator does). Returns times and rates at rows."""
    v = np.array(rates, float)
    a = np.zeros(3)                       # the mechanism's own prescribed accelerations (none here)
    t, out = 0.0, []
    for _ in range(int(round(t_end / h))):
        acc = sched.update(t, fill(t), tuple(v))
        if acc is not None:
            a = np.array(acc)
        v = v + a * h
        t += h
        out.append((t, *v))
    return np.array(out)


def test_rates_follow_the_piecewise_linear_schedule():
    cfg = validate(_phases(dict(LIFT, rigging_rate_rad_s=-0.35),
                           dict(name="carry", start_after_s=1.3, ramp_s=0.5, hoist_speed_m_s=0.0,
                                rigging_rate_rad_s=0.0)))
    h = 0.02
    s = OperatingSchedule(cfg.schedule.phases, h)
    r = _drive(s, 4.0, h)
    t, r4d, r6d, om5 = r.T

    def want(tt, v0, v1, v2, t1=1.0, t2=2.3):                     # the schedule, written out
        up = v0 + np.clip((tt - t1) / 0.4, 0, 1) * (v1 - v0)
        return np.where(tt < t2, up, v1 + np.clip((tt - t2) / 0.5, 0, 1) * (v2 - v1))

    np.testing.assert_allclose(r4d, np.where(t <= 1.0, 0.6, want(t, 0.6, -1.2, 0.0)), atol=1e-9)
    np.testing.assert_allclose(r6d, np.where(t <= 1.0, -1.2, want(t, -1.2, 0.0, 0.0)), atol=1e-9)
    np.testing.assert_allclose(om5, np.where(t <= 1.0, 0.0, want(t, 0.0, -0.35, 0.0)), atol=1e-9)
    assert [p["start_s"] for p in s.summary()] == pytest.approx([1.0, 2.3])


def test_fill_trigger_and_resume_state():
    cfg = validate(_phases(dict(name="lift", start_fill_factor=0.2, ramp_s=0.1, hoist_speed_m_s=-1.0),
                           dict(name="stop", start_after_s=0.5, ramp_s=0.1, hoist_speed_m_s=0.0)))
    h = 0.02
    s = OperatingSchedule(cfg.schedule.phases, h)
    r = _drive(s, 2.0, h, fill=lambda t: 0.1 * t)                # fill factor 0.2 at t = 2.0: never
    assert s.active == 0 and np.allclose(r[:, 1], 0.6)
    s = OperatingSchedule(cfg.schedule.phases, h)
    r = _drive(s, 3.0, h, fill=lambda t: 0.25 * t)               # 0.2 reached at t = 0.8
    assert s.active == 2
    assert [p["start_s"] for p in s.summary()] == pytest.approx([0.8, 1.3])
    assert r[-1, 1] == pytest.approx(0.0, abs=1e-12)
    # the checkpointed state gives the same accelerations; update is idempotent
    s2 = OperatingSchedule(cfg.schedule.phases, h)
    s2.load_state_dict(json.loads(json.dumps(s.state_dict())))
    assert s2.update(1.0, 0.25, (-1.0, -1.2, 0.0)) == s.update(1.0, 0.25, (-1.0, -1.2, 0.0))
    assert s.update(1.0, 0.25, (-1.0, -1.2, 0.0)) == s.update(1.0, 0.25, (-1.0, -1.2, 0.0))


# ------------------------------------------------------------------ mechanism-only carry: analytic statics
def test_mechanism_carry_comes_to_rest_and_the_ropes_hold_bucket_plus_payload():
    """The bench's front end (prescribed, attitude held) lifted by the schedule and stopped, with a
    constant payload weight W_p hanging in the bucket: at rest the vertical rope support on link 5
    is m5 g + W_p exactly (statics), and the hoist span shortened by the area under the rate schedule."""
    import mechanism as mech
    from coupling.core.config import load_config, mechanism_dict

    cfg, d = load_config(CONFIGS / "bench_carry.yaml")
    model = mech.model_from_dict(mechanism_dict(cfg, d))
    stepper = mech.Stepper(model)
    state = stepper.initial_state()
    h, dt = 0.02, 0.005
    phases = validate(_phases(dict(name="lift", start_time_s=0.2, ramp_s=0.4, hoist_speed_m_s=-1.2,
                                   drag_speed_m_s=0.0, rigging_rate_rad_s=-0.3),
                              dict(name="carry", start_after_s=1.0, ramp_s=0.4, hoist_speed_m_s=0.0,
                                   drag_speed_m_s=0.0, rigging_rate_rad_s=0.0))).schedule.phases
    sched = OperatingSchedule(phases, h)
    w_p = 30e3                                          # N, payload weight, pressing down in the bucket
    pose = stepper.bucket_pose(state)
    r4_0, y0 = state.r4_m, pose.y_m
    acc = None                                          # the model's own until the first phase
    for _ in range(int(round(2.2 / h))):
        acc = sched.update(state.t_s, 0.0, (state.r4_dot_m_s, state.r6_dot_m_s, state.omega5_rad_s)) or acc
        for _ in range(int(round(h / dt))):
            p = stepper.bucket_pose(state)
            state, _ = stepper.step(state, mech.Wrench(0.0, -w_p, 0.0, about_m=(p.x_m, p.y_m)), dt,
                                    accelerations=acc)
    # at rest: every rate zero (to rounding), bucket risen
    assert abs(state.r4_dot_m_s) < 1e-9 and abs(state.r6_dot_m_s) < 1e-9 and abs(state.omega5_rad_s) < 1e-9
    p = stepper.bucket_pose(state)
    assert math.hypot(p.vx_m_s, p.vy_m_s) < 1e-8 and p.y_m > y0 + 1.0
    # r4 change = area under the rate schedule (trapezoids, m): until 0.2 s the drive's 0.6 m/s with
    # the mechanism's own prescribed r4'' (Table 1); then a ramp to -1.2 m/s over 0.4 s, held to
    # 1.2 s, a ramp to 0 over 0.4 s
    a0 = model.cfg.prescribed.hoist_accel_m_s2
    v1 = 0.6 + a0 * 0.2
    area = 0.6 * 0.2 + 0.5 * a0 * 0.2 ** 2 + 0.5 * (v1 - 1.2) * 0.4 - 1.2 * 0.6 + 0.5 * (-1.2) * 0.4
    assert state.r4_m - r4_0 == pytest.approx(area, abs=1e-6)
    row = stepper.evaluate(state, mech.Wrench(0.0, -w_p, 0.0, about_m=(p.x_m, p.y_m)), acc)
    support = -(row["F54y_N"] + row["F56y_N"])
    assert support == pytest.approx(model.cfg.bucket.mass_kg * model.gravity_m_s2 + w_p, rel=1e-9)
    assert row["hoist_tension_N"] > 0 and row["drag_tension_N"] > 0


def test_front_end_passes_the_schedule_accelerations_into_each_step_and_checkpoints_them():
    """coupling.core.adapters.FrontEnd.accelerations (what the run's schedule sets) reach Stepper.advance
    as an input: the front end follows the stepper driven with them, its step powers are its row's,
    the stepper's own accelerations stay the model's, and a checkpoint restores them."""
    import mechanism as mech
    from coupling.core.config import load_config, mechanism_dict
    from coupling.core.adapters import FrontEnd

    cfg, d = load_config(CONFIGS / "bench_carry.yaml")
    model = mech.model_from_dict(mechanism_dict(cfg, d))
    front = FrontEnd(mech, mech.Stepper(model))
    own = front.stepper.prescribed_accelerations
    acc = (0.4, -0.3, -0.05)                         # r4'', r6'' (m/s^2), alpha5 (rad/s^2)
    front.accelerations = list(acc)
    ref = mech.Stepper(model)
    s = ref.initial_state()
    dt = 0.005
    for _ in range(30):
        p = front.pose()
        assert p == ref.bucket_pose(s)
        w = mech.Wrench(2e4, -3e4, 1e3, about_m=(p.x_m, p.y_m))
        row = front.row(w)
        powers = front.step(w, dt)
        s, ref_row = ref.step(s, w, dt, accelerations=acc)
        assert row == ref_row and powers == (row["hoist_power_W"], row["drag_power_W"])
        assert front.state == s and front.t_s == s.t_s
    assert row["r4_ddot_m_s2"] == acc[0] and row["alpha5_rad_s2"] == acc[2]
    assert front.stepper.prescribed_accelerations == own != acc
    # the checkpoint carries them (through JSON, as checkpoint files do)
    again = FrontEnd(mech, mech.Stepper(model))
    again.load_state_dict(json.loads(json.dumps(front.state_dict())))
    assert again.accelerations == acc and again.state == front.state
    w = mech.Wrench(1e4, 0.0, 0.0, about_m=(0.0, 0.0))
    assert again.step(w, dt) == front.step(w, dt) and again.state == front.state
    front.accelerations = None                       # back to the model's own
    assert front.row(w)["r4_ddot_m_s2"] == own[0]
    with pytest.raises(ValueError, match="accelerations"):
        front.accelerations = (1.0, 2.0)


# ------------------------------------------------------------------ the coupled carry (DEM)
@pytest.fixture(scope="module")
def carry_run(taichi_runtime, tmp_path_factory):
    from coupling.run import main

    out = tmp_path_factory.mktemp("carry") / "run"
    cache = tmp_path_factory.mktemp("beds_carry")
    assert main([str(CONFIGS / "smoke_carry.yaml"), "--out", str(out), "--quiet",
                 "--set", f"bed.cache_dir={cache}"]) == 0
    return out


def test_coupled_carry_hangs_the_payload_on_the_ropes(carry_run):
    """Dig, lift, stop: the bucket leaves the bed with a payload that stays inside the domain
    (the run completes), and at rest the rope support equals bucket + carried disc weight."""
    import mechanism as mech
    from coupling.core.config import load_config, mechanism_dict
    from coupling.studies.validation.coupled import carry_rows
    from coupling.io.files import read_csv
    from coupling.studies.validation.data import read_json

    ts = read_csv(carry_run / "timeseries.csv")
    summary = read_json(carry_run / "summary.json")
    assert summary["status"] == "ok"
    assert [p["name"] for p in summary["schedule"]] == ["lift", "carry"]
    assert all(p["start_s"] is not None for p in summary["schedule"])
    assert set(np.unique(ts["schedule_phase"])) == {0.0, 1.0, 2.0}
    rows, why, window = carry_rows(carry_run, ts, summary)
    assert rows.sum() >= 10, why
    pk = ts["payload_kg"][rows]
    assert pk.mean() > 500.0                        # something was dug and stayed in the bucket
    assert np.ptp(pk) <= 0.1 * pk.mean()            # a constant payload while hanging
    m5 = 24000.0
    support = -(ts["F54y_N"] + ts["F56y_N"])[rows]
    cfg, d = load_config(CONFIGS / "smoke_carry.yaml")
    g = mech.model_from_dict(mechanism_dict(cfg, d)).gravity_m_s2     # the run's gravity (m/s^2)
    # at rest the ropes carry the bucket's weight plus the vertical force of the discs on it,
    # row by row: sum F_y = 0 on the bucket, -(F54y + F56y) = m5 g - bucket_fy (N)
    np.testing.assert_allclose(support, m5 * g - ts["bucket_fy_N"][rows], rtol=1e-9)
    # ... and that force is the weight of the discs it carries: the payload plus discs lodged on
    # its outside.  Counted by disc centres (inside the payload polygon, or touching a segment), the
    # count misses discs heaped above the strike line and includes discs wedged against the bed-side
    # plates: on three trajectories (dt 1.2e-4, 3.2e-4, 3.205e-4 s) the counted mass was +4 %, -4 %
    # and +11 % of the felt one, which a 1 % check of the total (mostly the bucket's 24 t) hid or
    # tripped by chance.  Here the disc side alone, to the counting's granularity.
    counted = pk + ts["outside_contact_kg"][rows]
    assert np.mean(-ts["bucket_fy_N"][rows]) == pytest.approx(np.mean(counted) * g, rel=0.15)
    # the bucket is at rest: rope rates zero
    assert np.max(np.abs(ts["r4_dot_m_s"][rows])) < 1e-9 and np.max(np.abs(ts["r6_dot_m_s"][rows])) < 1e-9
