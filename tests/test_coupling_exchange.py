"""The exchange loop: what crosses each substep, and the constant-wrench check against the
mechanism run on its own."""
import math
from pathlib import Path

import pytest

from coupling.config import mechanism_dict, validate
from coupling.exchange import (BucketWrench, ConstantWrenchDem, CoupledLoop, FrontEnd, Pose,
                               ScriptedMechanism)

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
W = BucketWrench(fx_N=-8.0e4, fy_N=3.0e4, moment_Nm=-2.5e4, teeth_fx_N=-5.0e4, teeth_fy_N=1.0e4,
                 teeth_moment_Nm=-1.0e4, about_m=(0.0, 0.0))


def _model():
    mech = pytest.importorskip("mechanism")
    cfg = validate({"mechanism": {"overrides": {"integration.method": "projection",
                                                "prescribed.alpha5_rad_s2": 0.0}},
                    "drive": {"drag_speed_m_s": 1.0, "hoist_speed_m_s": 0.5}})
    return mech, mech.model_from_dict(mechanism_dict(cfg, CONFIGS))


@pytest.mark.parametrize("k", [1, 3])
def test_constant_wrench_gives_the_mechanism_only_result(k):
    """DEM replaced by a constant wrench (about the bucket origin, wherever the bucket is): the
    coupled loop must reproduce a plain Stepper loop fed the same wrench with dt_mech = k dt."""
    mech, model = _model()
    dt, n_mech = 2.0e-4, 60
    front = FrontEnd(mech, mech.Stepper(model))
    loop = CoupledLoop(front, ConstantWrenchDem(W, dt), exchange_every=k)
    assert loop._fast == (k == 1)            # k = 1 takes the tuple fast path (no row per step)
    rows_loop = []
    for _ in range(n_mech):
        loop.advance(k)
        rows_loop.append(loop.last_row)

    stepper = mech.Stepper(model)
    state = stepper.initial_state()
    rows_ref = []
    for _ in range(n_mech):
        p = stepper.bucket_pose(state)
        w = mech.Wrench(W.fx_N, W.fy_N, W.moment_Nm, about_m=(p.x_m, p.y_m))
        state, row = stepper.step(state, w, k * dt)
        rows_ref.append(row)

    assert loop.c.substeps == k * n_mech and loop.c.mech_steps == n_mech
    assert math.isclose(loop.c.t_s, n_mech * k * dt, rel_tol=1e-12)
    assert front.state.to_dict() == state.to_dict()
    for a, b in zip(rows_loop, rows_ref):
        assert a == b
    # the bucket moved and the load mattered: tensions differ from the unloaded front end
    s0 = mech.Stepper(model)
    unloaded = s0.evaluate(state)
    assert abs(rows_ref[-1]["drag_tension_N"] - unloaded["drag_tension_N"]) > 1e3
    # energy bookkeeping integrates max(P, 0) of each winch over the mechanism steps
    e_drag = sum(max(r["drag_power_W"], 0.0) for r in rows_ref) * k * dt
    assert loop.c.drag_energy_J == pytest.approx(e_drag, rel=1e-12)


def test_pose_goes_in_every_substep_and_is_extrapolated_between_exchanges():
    """With exchange_every = k the DEM still gets a pose every substep: the block's pose moved on
    at constant velocity; the mechanism steps once per block with dt_mech = k dt and the mean
    wrench, taken about the block's starting origin."""
    v = (-1.0, -0.25, 0.02)

    def pose_fn(t):
        return Pose(10.0 + v[0] * t + 0.3 * t * t, 2.0 + v[1] * t, 0.1 + v[2] * t, v[0] + 0.6 * t,
                    v[1], v[2])

    dt, k = 1.0e-3, 4
    mech = ScriptedMechanism(pose_fn)
    dem = ConstantWrenchDem(W, dt)
    loop = CoupledLoop(mech, dem, exchange_every=k)
    loop.advance(3 * k)
    assert dem.substeps == 3 * k and len(dem.poses) == 3 * k and len(mech.wrenches) == 3
    for b in range(3):
        p0 = pose_fn(b * k * dt)
        for j in range(k):
            got = dem.poses[b * k + j]
            assert got.x_m == pytest.approx(p0.x_m + p0.vx_m_s * j * dt, abs=1e-15)
            assert got.y_m == pytest.approx(p0.y_m + p0.vy_m_s * j * dt, abs=1e-15)
            assert got.angle_rad == pytest.approx(p0.angle_rad + p0.omega_rad_s * j * dt, abs=1e-15)
        w = mech.wrenches[b]
        assert w.about_m == (p0.x_m, p0.y_m)
        assert (w.fx_N, w.fy_N, w.moment_Nm) == pytest.approx((W.fx_N, W.fy_N, W.moment_Nm))


def test_every_substep_exchange_hands_over_the_latest_pose_and_wrench():
    """k = 1: pose n goes to the DEM before DEM step n, the wrench after it goes to mechanism step n."""
    class CountingDem(ConstantWrenchDem):
        def wrench(self, about):
            c = self.substeps
            return BucketWrench(float(c), 2.0 * c, 3.0 * c, 0.5 * c, 0.0, 0.0, tuple(about))

    mech = ScriptedMechanism(lambda t: Pose(5.0 - t, 1.0, 0.0, -1.0, 0.0, 0.0))
    dem = CountingDem(W, 1e-3)
    loop = CoupledLoop(mech, dem, exchange_every=1)
    loop.advance(5)
    assert [w.fx_N for w in mech.wrenches] == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert [p.x_m for p in dem.poses] == pytest.approx([5.0 - n * 1e-3 for n in range(5)])
    assert loop.last_wrench.teeth_fx_N == 2.5
    # checkpoint support: a loop restored from its state continues identically
    st = loop.state_dict()
    mech2 = ScriptedMechanism(mech.pose_fn)
    loop2 = CoupledLoop(mech2, CountingDem(W, 1e-3), 1)
    loop2.load_state_dict(st)
    assert loop2.c == loop.c and mech2.t_s == mech.t_s and loop2.last_wrench == loop.last_wrench


def test_exchange_every_must_be_positive():
    with pytest.raises(ValueError, match="exchange_every"):
        CoupledLoop(ScriptedMechanism(lambda t: Pose(0, 0, 0)), ConstantWrenchDem(W, 1e-3), 0)
