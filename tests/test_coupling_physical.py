"""The physical dig coupled to the DEM (issue 14): the bucket on elastic, tension-only ropes reeled
by winch drives, its pitch free, the winch commands from the operating schedule.

What is asserted: ropes never push and go slack when a winch pays out faster than the bucket
moves; the pitch changes by itself; the front end's energy ledger closes and the work it hands
to the bed matches the DEM's own count of the bucket's work on the discs; a drag stall pull
below the bank's resistance stalls the drag winch at its stall pull (and one well above never
does); the command ramps and triggers; bad rigging and triggers that can never fire exit 2 with
the key path and write nothing."""
import math
from pathlib import Path

import numpy as np
import pytest

import mechanism as mech
from coupling.core.adapters import PhysicalFrontEnd
from coupling.core.config import ConfigError, load_config, mechanism_dict
from coupling.core.loop import CoupledLoop
from coupling.core.ports import BucketWrench
from coupling.core.schedule import OperatingSchedule, Ramp, TriggerInputs, check_schedule
from coupling.core.world import front_end_model
from coupling.io.files import read_csv
from coupling.run import main
from coupling.studies.validation.data import read_json

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
SMOKE = CONFIGS / "smoke_physical.yaml"

NEW_COLUMNS = ["bucket_pitch_rad", "hoist_stretch_m", "drag_stretch_m", "hoist_slack", "drag_slack",
               "hoist_winch_speed_m_s", "drag_winch_speed_m_s", "hoist_motor_force_N",
               "drag_motor_force_N", "drag_distance_m", "bucket_lengths_dragged", "schedule_phase"]
NEW_KEYS = ["fill_factor_at_1_bucket_length", "fill_factor_at_2_bucket_lengths",
            "fill_factor_at_3_bucket_lengths", "carry_angle_deg", "stall_time_s", "dumped_fraction",
            "min_hoist_tension_N", "min_drag_tension_N"]


def _model(path=SMOKE, sets=()):
    cfg, d = load_config(path, list(sets))
    return cfg, front_end_model(cfg, mechanism_dict(cfg, d))


# ------------------------------------------------------------------ the coupled smoke dig (DEM)
@pytest.fixture(scope="module")
def dig_run(taichi_runtime, tmp_path_factory):
    out = tmp_path_factory.mktemp("physical") / "run"
    cache = tmp_path_factory.mktemp("beds_physical")
    assert main([str(SMOKE), "--out", str(out), "--quiet", "--set", f"bed.cache_dir={cache}"]) == 0
    return out, cache


@pytest.fixture(scope="module")
def dig(dig_run):
    out, _ = dig_run
    return read_csv(out / "timeseries.csv"), read_json(out / "summary.json")


def test_the_physical_dig_writes_its_columns_and_keys(dig):
    ts, s = dig
    assert s["status"] == "ok" and s["front_end"]["formulation"] == "physical"
    assert "free" in s["front_end"]["bucket_pitch"]
    for c in NEW_COLUMNS:
        assert c in ts and np.all(np.isfinite(ts[c])), c
    for k in NEW_KEYS:
        assert k in s, k
    assert [p["name"] for p in s["schedule"]] == ["lower", "dig"]
    assert set(np.unique(ts["schedule_phase"])) == {1.0, 2.0}
    # its own figure, none of the vector-loop model's (their columns do not exist here)
    from coupling.io.plots import PAPER_ONLY
    assert "physical_dig.png" in s["plots"] and not {f"{n}.png" for n in PAPER_ONLY} & set(s["plots"])


def test_ropes_never_push_and_a_slack_span_appears_when_the_hoist_pays_out_fast(dig):
    ts, s = dig
    assert s["min_hoist_tension_N"] >= 0.0 and s["min_drag_tension_N"] >= 0.0
    assert np.all(ts["hoist_tension_N"] >= 0.0) and np.all(ts["drag_tension_N"] >= 0.0)
    slack = ts["hoist_slack"] == 1
    assert slack.any()                                        # the hoist pays out faster than the bucket falls
    assert np.all(ts["hoist_tension_N"][slack] == 0.0)
    # a slack span: more rope paid out than the path from drum to hitch needs (stretch < 0); a
    # rope unloading faster than its damping allows also reads slack with a small stretch left
    assert (ts["hoist_stretch_m"][slack] < -0.05).any()
    assert np.all(ts["hoist_winch_speed_m_s"][slack] < 0.0)   # paying out while slack
    taut = ~slack
    assert np.all(ts["hoist_stretch_m"][taut] > 0.0) and np.all(ts["hoist_tension_N"][taut] > 0.0)


def test_the_pitch_changes_by_itself_and_the_teeth_reach_the_bed(dig):
    ts, s = dig
    pitch = ts["bucket_pitch_rad"]
    assert np.ptp(pitch) > 0.1                                 # nothing holds it: it turns by > 6 deg
    assert s["peak_cutting_resistance_N"] > 0.0 and s["teeth_engaged_time_s"] > 0.0
    # the drag distance is the tooth tip's path since first contact: it grows, never falls
    # the cut depth the summary records: the tip's lowest point below the settled surface
    depth = max(0.0, s["bed_surface_y_m"] - ts["tip_y_m"].min())
    assert s["max_cut_depth_m"] == pytest.approx(depth) and depth > 0.0
    assert s["cut_depth_in_diameters"] == pytest.approx(depth / (2 * s["disc_radius_m"]))
    assert s["bucket_length_in_diameters"] == pytest.approx(s["bucket_length_m"] / (2 * s["disc_radius_m"]))
    # the smoke's cut is a few diameters deep: the summary carries the blade study's band there
    from coupling.core.resolution_rule import error_band
    assert s["cut_force_excess_band"] == pytest.approx(list(error_band(s["cut_depth_in_diameters"])))
    d = ts["drag_distance_m"]
    assert d[-1] > 0.0 and np.all(np.diff(d) >= 0.0)
    np.testing.assert_allclose(ts["bucket_lengths_dragged"], d / s["bucket_length_m"], rtol=1e-12)


def test_the_energy_ledger_closes_and_the_bed_receives_the_work_the_dem_counts(dig):
    ts, s = dig
    e = s["energy_balance"]
    assert abs(e["residual_fraction"]) < 0.01                  # the 1 %
    # independent counts of the bucket's work on the bed: the front end integrates -(F v + M w)
    # over its steps, the DEM sums the contact forces times the body's surface velocity
    assert e["work_on_bed_J"] > 0.0
    assert e["dem_bucket_work_on_bed_J"] == pytest.approx(e["work_on_bed_J"], rel=0.05)


def test_a_killed_physical_run_resumes_to_the_same_end(dig_run, tmp_path, run_killed_after):
    """Killed after its checkpoint at 0.5 s (the rope state, drum speeds, command ramp, stall
    counters and schedule all in it), resumed: the same rows as the uninterrupted run."""
    full_out, cache = dig_run
    out = tmp_path / "killed"
    argv = [str(SMOKE), "--out", str(out), "--quiet", "--set", f"bed.cache_dir={cache}"]
    assert run_killed_after(0.7, argv) == 130     # after the checkpoint at 0.5 s, in the dig phase
    assert not (out / "summary.json").exists()
    assert main(argv + ["--resume"]) == 0
    full, res = read_csv(full_out / "timeseries.csv"), read_csv(out / "timeseries.csv")
    assert list(full) == list(res)
    for c in full:
        np.testing.assert_allclose(res[c], full[c], rtol=1e-9, atol=1e-6, err_msg=c)
    a, b = read_json(full_out / "summary.json"), read_json(out / "summary.json")
    assert a["energy_balance"]["motor_work_J"] == pytest.approx(b["energy_balance"]["motor_work_J"], rel=1e-9)


# ------------------------------------------------------------------ stall (constant bank, no DEM)
class BankDem:
    """A DEM stand-in: a bank at the teeth that resists their advance along the drag line as a stiff
    spring-dashpot capped at ``R_max_N`` (it yields there), never pulls."""

    def __init__(self, teeth_local, n, R_max_N, dt_s=2e-4, k=2.0e7, c=2.0e6):
        self.teeth_local, self.n, self.R, self.dt_s, self.k, self.c = teeth_local, n, R_max_N, dt_s, k, c
        self.p0 = self.pose = None
        self.yield_m = 0.0

    def set_pose(self, pose):
        self.pose = pose
        if self.p0 is None:
            self.p0 = np.array(pose.to_world(self.teeth_local))

    def step(self, n):
        pass

    def wrench(self, about):
        p = np.array(self.pose.to_world(self.teeth_local))
        v = np.array(self.pose.velocity_of(self.teeth_local))
        d = float((p - self.p0) @ self.n) - self.yield_m          # advance into the bank (m)
        f = self.k * d + self.c * float(v @ self.n)
        if f > self.R:                                           # the bank yields: plastic slip
            self.yield_m += (f - self.R) / self.k
            f = self.R
        f = max(f, 0.0)
        w = mech.Wrench(-f * self.n[0], -f * self.n[1], 0.0, (p[0], p[1])).shifted(*about)
        return BucketWrench(w, w)


def _drag_against(resistance_N: float, stall_pull_N: float, seconds: float = 3.0):
    """The physical front end with the drag hauling (command 1) against a bank at the teeth that
    resists up to ``resistance_N``, through the coupled loop."""
    cfg, model = _model(sets=[f"mechanism.overrides.physical.drag_winch.stall_pull_N={stall_pull_N}"])
    front = PhysicalFrontEnd(model)
    s0 = front.state
    D = np.array(model.world_point(s0, model.cfg.body.drag_hitch_local_m))
    n = np.array(model.front.fairlead_m) - D
    n /= np.linalg.norm(n)                      # along the drag rope, toward the machine
    dem = BankDem(tuple(model.front.cfg.bucket.teeth_local_m), n, resistance_N)
    front.ramp = Ramp(0.0, 0.5, front.commands, (front.commands[0], 1.0))
    loop = CoupledLoop(front, dem)
    rows = []
    for _ in range(int(seconds / 0.05)):
        loop.advance(250)
        rows.append(front.row(loop.last_wrench.total))
    return model, front, rows


def test_a_drag_stall_pull_below_the_bank_resistance_stalls_the_winch_at_its_pull():
    """The drag winch (command 1) hauls in against a bank that holds up to 1 MN with a stall pull
    of 0.6 MN: it slows to a stop with its force at the stall pull and the rope pulling that much.
    (Afterwards the bucket, hanging on the hoist, swings back on its ~15 s pendulum, so the stop
    is followed by a slow pay-out at the stall pull.)"""
    F_stall = 6.0e5
    model, front, rows = _drag_against(resistance_N=1.0e6, stall_pull_N=F_stall)
    at = [r for r in rows if r["drag_motor_force_N"] >= 0.99 * F_stall]
    assert front.stall_s[1] > 0.1 and rows[-1]["stall_time_s"] == front.stall_s[2] >= front.stall_s[1]
    assert max(r["drag_winch_speed_m_s"] for r in rows) > 0.25                   # it was hauling in
    assert min(abs(r["drag_winch_speed_m_s"]) for r in at) < 0.02                # and stopped, at stall
    for r in at:
        assert r["drag_motor_force_N"] == pytest.approx(F_stall, rel=1e-2)      # the current limit
        assert r["drag_tension_N"] == pytest.approx(F_stall, rel=0.05)          # the rope pulls it
        assert r["drag_winch_speed_m_s"] < 0.3                                  # no haul-in at stall
    assert max(r["drag_tension_N"] for r in rows) < 1.1 * F_stall < 1.0e6      # the bank never yields


def test_a_stall_pull_well_above_the_resistance_never_stalls():
    model, front, rows = _drag_against(resistance_N=2.0e5, stall_pull_N=1.4e6)
    assert front.stall_s == [0.0, 0.0, 0.0]
    assert max(r["drag_motor_force_N"] for r in rows) < 0.5 * 1.4e6
    assert rows[-1]["drag_winch_speed_m_s"] > 0.5                           # still hauling in


# ------------------------------------------------------------------ commands and triggers
def test_command_ramps_are_linear_then_held():
    r = Ramp(1.0, 0.5, (0.2, -0.4), (0.6, 0.4))
    assert r.at(0.5) == (0.2, -0.4)
    assert r.at(1.25) == pytest.approx((0.4, 0.0))
    assert r.at(9.0) == (0.6, 0.4)


def test_each_trigger_fires_on_its_own_quantity():
    cfg, model = _model()
    phases = [dict(name="a", start_time_s=0.0, drag_command=0.5),
              dict(name="b", start_drag_tension_above_N=3e5, hoist_command=0.5),
              dict(name="c", start_bucket_y_above_m=-2.0, drag_command=0.2),
              dict(name="d", start_bucket_x_below_m=40.0, drag_command=-0.5, ramp_s=1.0)]
    from coupling.core.config import ScheduleSection
    sched = OperatingSchedule(ScheduleSection(phases=phases).phases, 0.02, "commands")
    inp = TriggerInputs(0.0, 0.0, 50.0, -6.0, 2e5, 1e5)
    sched.start_due(inp, (0.1, 0.1))
    assert sched.active == 1
    sched.start_due(inp._replace(t_s=1.0, drag_tension_N=2.9e5), (0.1, 0.5))
    assert sched.active == 1
    sched.start_due(inp._replace(t_s=1.1, drag_tension_N=3.1e5), (0.1, 0.5))
    assert sched.active == 2
    sched.start_due(inp._replace(t_s=1.2, bucket_y_m=-1.0, bucket_x_m=39.0), (0.1, 0.5))
    assert sched.active == 4                       # c, then d at the same row
    t0, ramp, start, target = sched.ramp()
    assert (t0, ramp) == (1.2, 1.0) and target == (start[0], -0.5)


@pytest.mark.parametrize("phase, key", [
    (dict(start_time_s=5.0), "schedule.phases.0.start_time_s"),                   # after the run
    (dict(start_drag_tension_above_N=5.0e6), "schedule.phases.0.start_drag_tension_above_N"),
    (dict(start_bucket_y_above_m=80.0), "schedule.phases.0.start_bucket_y_above_m"),  # above the boom point
    (dict(start_bucket_x_below_m=0.0), "schedule.phases.0.start_bucket_x_below_m"),   # behind the fairlead
])
def test_a_trigger_that_can_never_fire_is_refused(phase, key):
    cfg, model = _model()
    from coupling.core.config import CouplingConfig
    bad = CouplingConfig.model_validate({**cfg.model_dump(), "schedule": {"phases": [
        dict(name="x", drag_command=0.5, **phase)]}})
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        check_schedule(bad, model)


def test_rates_on_the_physical_front_end_are_refused_naming_the_key():
    cfg, model = _model()
    from coupling.core.config import CouplingConfig
    bad = CouplingConfig.model_validate({**cfg.model_dump(), "schedule": {"phases": [
        dict(name="x", start_time_s=0.0, drag_speed_m_s=0.5)]}})
    with pytest.raises(ConfigError, match=r"schedule\.phases\.0\.drag_speed_m_s"):
        check_schedule(bad, model)


@pytest.mark.parametrize("sets, key", [
    (["mechanism.overrides.physical.body.drag_hitch_local_m=[1.0, 5.5]"], "physical.body.drag_hitch_local_m"),
    (["mechanism.overrides.physical.body.hoist_hitch_local_m=[1.0, 9.0]"], "physical.body.hoist_hitch_local_m"),
    (["mechanism.overrides.physical.hoist_rope.EA_N=0"], "physical.hoist_rope.EA_N"),
    (["mechanism.overrides.physical.drag_rope.EA_N=-5"], "physical.drag_rope.EA_N"),
    (["mechanism.overrides.physical.dt_s=0.01"], "physical.dt_s"),
    (["mechanism.overrides.physical.drag_winch.stall_pull_N=50000"], "physical.drag_winch.stall_pull_N"),  # cannot hold
    (["coupling.exchange_every=25"], "coupling.exchange_every x DEM substep"),  # 4e-3 s: above the ropes' bound
    (["schedule.phases=[{name: late, start_time_s: 9.0, drag_command: 0.5}]"], "schedule.phases.0.start_time_s"),
    (["drive.drag_speed_m_s=1.0"], "drive.drag_speed_m_s"),
])
def test_bad_rigging_exits_2_with_the_key_and_writes_nothing(sets, key, tmp_path, capsys):
    out = tmp_path / "run"
    args = [str(SMOKE), "--out", str(out), "--quiet", "--set", f"bed.cache_dir={tmp_path / 'beds'}"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert key in err, err
    assert not out.exists()


def test_on_the_dem_bed_a_weak_drag_drive_stalls_and_the_shipped_one_never_does(dig, tmp_path):
    """The smoke dig, the bucket hung nearer the boom (its drag rope holds 37 kN there), the drag at
    full command with a stall pull of 60 kN, below what the bed resists once the bucket rests on it
    and bites: the drag winch stops at its stall pull (stall_time_s > 0); the shipped drive (1.4 MN,
    well above the resistance) never reaches it."""
    ts0, s0 = dig
    assert s0["stall_time_s"] == 0.0 and ts0["drag_motor_force_N"].max() < 0.5 * 1.4e6
    out = tmp_path / "weak"
    full_drag = ("schedule.phases=[{name: lower, start_time_s: 0.0, ramp_s: 0.1, hoist_command: -0.5, "
                 "drag_command: 0.1}, {name: dig, start_time_s: 0.4, ramp_s: 0.3, drag_command: 1.0, "
                 "hoist_command: -0.7}]")          # the smoke schedule with the drag at full command
    assert main([str(SMOKE), "--out", str(out), "--quiet", "--set", "output.plots=false", "--set", full_drag,
                 "--set", "mechanism.overrides.physical.initial.com_m=[70.0, -6.0]",
                 "--set", "mechanism.overrides.physical.drag_winch.stall_pull_N=60000"]) == 0
    ts, s = read_csv(out / "timeseries.csv"), read_json(out / "summary.json")
    assert s["stall_time_s"] > 0.1 and s["drag_stall_time_s"] == s["stall_time_s"]
    at = ts["drag_motor_force_N"] >= 0.99 * 6.0e4                             # at the stall pull
    assert at.any() and np.all(ts["drag_winch_speed_m_s"][at] <= 0.01 * 2.2)  # and stopped (or pulled back)
    # while stalled the rope pulls what the drive does (a snatch when the bucket lands can exceed it
    # briefly: drum inertia and rope stretch)
    assert np.median(ts["drag_tension_N"][at]) == pytest.approx(6.0e4, rel=0.05)


# ------------------------------------------------------------------ the cycle's chained rigging
def test_the_cycle_config_hangs_its_chained_rigging_and_draws_every_span():
    """configs/marion7620_cycle.yaml builds the chained rigging (spreader and junction nodes, the dump
    rope over the spreader's block) through the coupled config's overrides; the front end hangs it
    lip up with every link taut; the drawing spans join where the links meet, and paying the drag out
    slackens the drag side first; the state (nodes included) round-trips through the checkpoint dict."""
    cfg, model = _model(CONFIGS / "marion7620_cycle.yaml")
    assert model.cfg.drag_chain is not None and model.cfg.hoist_chain is not None
    fe = PhysicalFrontEnd(model)
    r = fe.row(mech.ZERO_WRENCH)
    assert -math.degrees(r["bucket_pitch_rad"]) > 2.0                     # hung lip up
    for col in ("hoist_tension_N", "drag_tension_N", "dump_tension_N", "drag_chain_tension_N",
                "hoist_chain_tension_N"):
        assert r[col] > 1e4, col
    lines = {i: ln for i, ln in enumerate(fe.rope_lines())}
    pts = model.rope_points(fe.state)
    assert set(pts) == {"hoist", "drag", "hoist_chain", "drag_chain", "dump", "dump_lead"}
    S = np.array([fe.state.spreader_x_m, fe.state.spreader_y_m])
    J = np.array([fe.state.junction_x_m, fe.state.junction_y_m])
    assert np.allclose(pts["hoist"][1], S) and np.allclose(pts["hoist_chain"][0], S)
    assert np.allclose(pts["drag"][1], J) and np.allclose(pts["dump_lead"][0], J)
    assert np.allclose(pts["dump_lead"][1], pts["dump"][0])                # over the block at S
    assert len(lines) == 6 and not any(ln[2] for ln in lines.values())     # nothing slack at the hang
    d = fe.state_dict()
    fe2 = PhysicalFrontEnd(model)
    fe2.load_state_dict(d)
    assert fe2.state == fe.state
    fe.ramp = Ramp(fe.t_s, 0.1, fe.commands, (fe.commands[0], -1.0))
    seen = set()
    for _ in range(12000):                                                  # 1.2 s of drag paying out
        fe.step(mech.ZERO_WRENCH, 1e-4)
        if fe.state.n_steps % 100 == 0:
            row = fe.row(mech.ZERO_WRENCH)
            seen |= {k for k in ("drag_slack", "drag_chain_slack") if row[k]}
    assert "drag_slack" in seen
