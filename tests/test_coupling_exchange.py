"""The exchange loop: what crosses each substep, the constant-wrench check against the mechanism
run on its own, checkpointing, and the rule that coupling reads no engine privates."""
import ast
import json
import math
from pathlib import Path

import mechanism
import pytest
from mechanism import Pose, Wrench

from coupling.core.config import mechanism_dict, validate
from coupling.core.ports import BucketWrench
from coupling.core.adapters import ConstantWrenchDem, FrontEnd, ScriptedMechanism
from coupling.core.loop import CoupledLoop

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
W = BucketWrench(Wrench(-8.0e4, 3.0e4, -2.5e4), Wrench(-5.0e4, 1.0e4, -1.0e4))


def _model():
    cfg = validate({"mechanism": {"overrides": {"integration.method": "projection",
                                                "prescribed.alpha5_rad_s2": 0.0}},
                    "drive": {"drag_speed_m_s": 1.0, "hoist_speed_m_s": 0.5}})
    return mechanism.model_from_dict(mechanism_dict(cfg, CONFIGS))


@pytest.mark.parametrize("k", [1, 3])
def test_constant_wrench_gives_the_mechanism_only_result(k):
    """DEM replaced by a constant wrench (about the bucket origin, wherever the bucket is): the
    coupled loop must reproduce a plain Stepper loop fed the same wrench with dt_mech = k dt, state
    for state, and its energy counters the integral of that loop's winch powers."""
    model = _model()
    dt, n_mech = 2.0e-4, 60
    front = FrontEnd(mechanism, mechanism.Stepper(model))
    loop = CoupledLoop(front, ConstantWrenchDem(W, dt), exchange_every=k)
    stepper = mechanism.Stepper(model)
    state = stepper.initial_state()
    rows_ref = []
    for _ in range(n_mech):
        loop.advance(k)
        p = stepper.bucket_pose(state)
        w = Wrench(W.total.fx_N, W.total.fy_N, W.total.moment_Nm, (p.x_m, p.y_m))
        state, row = stepper.step(state, w, k * dt)
        rows_ref.append(row)
        assert front.state.to_dict() == state.to_dict()
        assert loop.last_wrench.total == w and loop.last_pose == p

    assert loop.c.substeps == k * n_mech and loop.c.mech_steps == n_mech
    assert math.isclose(loop.c.t_s, n_mech * k * dt, rel_tol=1e-12)
    # the bucket moved and the load mattered: tensions differ from the unloaded front end
    unloaded = mechanism.Stepper(model).evaluate(state)
    assert abs(rows_ref[-1]["drag_tension_N"] - unloaded["drag_tension_N"]) > 1e3
    # energy bookkeeping integrates max(P, 0) of each winch over the mechanism steps
    e_drag = sum(max(r["drag_power_W"], 0.0) for r in rows_ref) * k * dt
    e_drag_net = sum(r["drag_power_W"] for r in rows_ref) * k * dt
    e_hoist_net = sum(r["hoist_power_W"] for r in rows_ref) * k * dt
    assert abs(e_drag_net) > 1.0 and abs(e_hoist_net) > 1.0       # the winches worked, J
    assert loop.c.drag_energy_J == pytest.approx(e_drag, rel=1e-12)
    assert loop.c.drag_net_energy_J == pytest.approx(e_drag_net, rel=1e-12)
    assert loop.c.hoist_net_energy_J == pytest.approx(e_hoist_net, rel=1e-12)
    # the cutting counters: |F_teeth| is constant, so impulse = |F| t, engaged all the time
    f_cut = math.hypot(W.teeth.fx_N, W.teeth.fy_N)
    assert loop.c.cutting_impulse_Ns == pytest.approx(f_cut * n_mech * k * dt, rel=1e-12)
    assert loop.c.engaged_time_s == pytest.approx(n_mech * k * dt, rel=1e-12)
    assert loop.c.cutting_peak_N == f_cut


def test_pose_goes_in_every_substep_and_is_extrapolated_between_exchanges():
    """With exchange_every = k the DEM still gets a pose every substep: the block's pose moved on
    at constant velocity; the mechanism steps once per block with dt_mech = k dt and the mean
    wrench, taken about the block's starting origin."""
    v = (-1.0, -0.25, 0.02)

    def pose_fn(t):
        return Pose(10.0 + v[0] * t + 0.3 * t * t, 2.0 + v[1] * t, 0.1 + v[2] * t, v[0] + 0.6 * t,
                    v[1], v[2])

    class RampDem(ConstantWrenchDem):
        def wrench(self, about):         # a wrench growing by one unit per substep
            c = float(self.substeps)
            return BucketWrench(Wrench(c, -2.0 * c, 3.0 * c, tuple(about)), Wrench(c, 0.0, 0.0, tuple(about)))

    dt, k = 1.0e-3, 4
    mech = ScriptedMechanism(pose_fn)
    dem = RampDem(W, dt)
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
        mean = sum(range(b * k + 1, b * k + k + 1)) / k        # substeps counted after each step
        assert w.about_m == (p0.x_m, p0.y_m)
        assert (w.fx_N, w.fy_N, w.moment_Nm) == (mean, -2.0 * mean, 3.0 * mean)
    # the teeth part is averaged alike: |F_teeth| of each block's mean, times k dt
    impulse = sum(sum(range(b * k + 1, b * k + k + 1)) / k for b in range(3)) * k * dt
    assert loop.c.cutting_impulse_Ns == pytest.approx(impulse, rel=1e-12)


def test_every_substep_exchange_hands_over_the_latest_pose_and_wrench():
    """k = 1: pose n goes to the DEM before DEM step n, the wrench after it goes to mechanism step n;
    a loop restored from its (JSON) checkpoint state continues identically."""
    class CountingDem(ConstantWrenchDem):
        def wrench(self, about):
            c = self.substeps
            return BucketWrench(Wrench(float(c), 2.0 * c, 3.0 * c, tuple(about)),
                                Wrench(0.5 * c, 0.0, 0.0, tuple(about)))

    mech = ScriptedMechanism(lambda t: Pose(5.0 - t, 1.0, 0.0, -1.0, 0.0, 0.0))
    dem = CountingDem(W, 1e-3)
    loop = CoupledLoop(mech, dem, exchange_every=1)
    loop.advance(5)
    assert [w.fx_N for w in mech.wrenches] == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert [p.x_m for p in dem.poses] == pytest.approx([5.0 - n * 1e-3 for n in range(5)])
    assert loop.last_wrench.teeth.fx_N == 2.5 and loop.last_pose == dem.poses[-1]
    assert loop.c.cutting_peak_N == 2.5
    st = json.loads(json.dumps(loop.state_dict()))
    mech2 = ScriptedMechanism(mech.pose_fn)
    loop2 = CoupledLoop(mech2, CountingDem(W, 1e-3), 1)
    loop2.load_state_dict(st)
    assert loop2.c == loop.c and mech2.t_s == mech.t_s
    assert loop2.last_wrench == loop.last_wrench and loop2.last_pose == loop.last_pose


def test_exchange_every_must_be_positive():
    with pytest.raises(ValueError, match="exchange_every"):
        CoupledLoop(ScriptedMechanism(lambda t: Pose(0, 0, 0)), ConstantWrenchDem(W, 1e-3), 0)


# attributes a NamedTuple offers under an underscore name, part of its public API
_NAMEDTUPLE_API = {"_replace", "_asdict", "_make", "_fields", "_field_defaults"}


def _private_reads(tree):
    """(line, text) of every ``a.b._c`` (or call/subscript ``f()._c``): an attribute starting
    with one underscore read on anything but ``self`` or ``cls`` themselves."""
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Attribute):
            continue
        a = node.attr
        if not a.startswith("_") or a.startswith("__") or a in _NAMEDTUPLE_API:
            continue
        if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
            continue                      # the object's own attribute
        out.append((node.lineno, ast.unparse(node)))
    return out


def _imported_modules(tree):
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.asname or a.name for a in node.names}
    return names


def test_coupling_reads_no_private_attribute_of_the_engine_or_the_mechanism():
    """No coupling module touches an attribute starting with '_' of another object: the exchange
    goes through taichi_dem's and mechanism's public API only (a module's own names aside: a
    module imported by the file, e.g. ``os._exit``, is not an engine object)."""
    bad = []
    for path in sorted((ROOT / "coupling").rglob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        mods = _imported_modules(tree)
        for line, text in _private_reads(tree):
            head = text.split(".")[0]
            if head in mods and head not in ("taichi_dem", "mechanism"):
                continue
            bad.append(f"{path.relative_to(ROOT)}:{line}: {text}")
    assert not bad, "private attributes read across packages:\n" + "\n".join(bad)


def test_the_private_scan_finds_what_it_looks_for():
    """The scan above flags ``sim._grid`` and ``self.sim._tagacc``, not ``self._buf`` or NamedTuple API."""
    src = "x = sim._grid\ny = self.sim._tagacc\nz = self._buf\nw = p._replace(a=1)\nv = t.__new__\n"
    got = [t for _, t in _private_reads(ast.parse(src))]
    assert got == ["sim._grid", "self.sim._tagacc"]
