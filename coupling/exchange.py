"""The exchange between the front end and the DEM, every substep.

One substep (``coupling.exchange_every = 1``)::

    pose = mechanism.pose()                 # bucket frame origin, angle and rates, world, SI
    dem.set_pose(pose)                      # the bucket is a kinematic body: moved, never integrated
    dem.step(1)
    w = dem.wrench(about=(pose.x_m, pose.y_m))  # force and moment of all contacts on the bucket
    row = mechanism.step(w, dt)             # rope tensions, boom forces (and rope speeds in motor mode)

What crosses is a pose (6 floats) and a wrench (6 floats: total and teeth), never per-disc arrays.
With ``exchange_every = k > 1`` the mechanism steps once per k DEM substeps with dt_mech = k dt
and the mean wrench of those substeps (all taken about the block's starting origin); in between,
the bucket pose is extrapolated at constant velocity, x(t0 + j dt) = x(t0) + v j dt.

Both sides sit behind narrow protocols (:class:`MechanismPort`, :class:`DemPort`) so that tests
swap in a scripted pose (:class:`ScriptedMechanism`) or a constant wrench (:class:`ConstantWrenchDem`).
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Callable, Protocol

import numpy as np

from .bucket import TEETH


@dataclass(frozen=True)
class Pose:
    """Bucket-frame origin and angle in the world frame, and their rates (m, rad, m/s, rad/s)."""
    x_m: float
    y_m: float
    angle_rad: float
    vx_m_s: float = 0.0
    vy_m_s: float = 0.0
    omega_rad_s: float = 0.0

    def advanced(self, tau_s: float) -> "Pose":
        """The pose moved on at constant velocity for tau_s seconds."""
        if tau_s == 0.0:
            return self
        return Pose(self.x_m + self.vx_m_s * tau_s, self.y_m + self.vy_m_s * tau_s,
                    self.angle_rad + self.omega_rad_s * tau_s, self.vx_m_s, self.vy_m_s,
                    self.omega_rad_s)


@dataclass(frozen=True)
class BucketWrench:
    """Force (N) and moment (N m, about ``about_m``) the discs exert on the bucket, world frame:
    the total over all segments and the teeth part (the cutting resistance)."""
    fx_N: float
    fy_N: float
    moment_Nm: float
    teeth_fx_N: float
    teeth_fy_N: float
    teeth_moment_Nm: float
    about_m: tuple[float, float]

    @staticmethod
    def zero(about=(0.0, 0.0)) -> "BucketWrench":
        return BucketWrench(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, tuple(about))


class MechanismPort(Protocol):
    """The front end as the exchange sees it."""
    t_s: float

    def pose(self) -> Pose: ...
    def step(self, wrench: BucketWrench, dt_s: float) -> dict: ...
    def row(self, wrench: BucketWrench) -> dict: ...
    def state_dict(self) -> dict: ...
    def load_state_dict(self, d: dict) -> None: ...


class DemPort(Protocol):
    """The DEM bed with its kinematic bucket, as the exchange sees it."""
    dt_s: float

    def set_pose(self, pose: Pose) -> None: ...
    def step(self, n: int) -> None: ...
    def wrench(self, about: tuple[float, float]) -> BucketWrench: ...


# --------------------------------------------------------------------------------------------
# adapters for the real packages


class FrontEnd:
    """``mechanism.Stepper`` behind :class:`MechanismPort`."""

    def __init__(self, mech, stepper, state=None):
        self._mech = mech
        self.stepper = stepper
        self.state = stepper.initial_state() if state is None else state

    @property
    def t_s(self) -> float:
        return float(self.state.t_s) if hasattr(self.state, "t_s") else float(self.state.t)

    def pose(self) -> Pose:
        p = self.stepper.bucket_pose(self.state)
        return Pose(float(p.x_m), float(p.y_m), float(p.angle_rad), float(p.vx_m_s),
                    float(p.vy_m_s), float(p.omega_rad_s))

    def step(self, wrench: BucketWrench, dt_s: float) -> dict:
        w = self._mech.Wrench(wrench.fx_N, wrench.fy_N, wrench.moment_Nm, about_m=wrench.about_m)
        self.state, row = self.stepper.step(self.state, w, dt_s)
        return row

    # -- the loop's per-substep fast path: plain tuples, no row (see CoupledLoop.advance)
    def pose_tuple(self) -> tuple:
        """:meth:`pose` as (x_m, y_m, angle_rad, vx_m_s, vy_m_s, omega_rad_s)."""
        return self.stepper.bucket_pose_tuple(self.state)

    def step_powers(self, fx_N: float, fy_N: float, moment_Nm: float, about_m: tuple,
                    dt_s: float) -> tuple:
        """:meth:`step` without building the row: returns (hoist_power_W, drag_power_W), the same
        values as the row's columns.  The state the step started from is kept (a reference), so
        the row can still be evaluated afterwards (:meth:`row_before_last_step`)."""
        w = self._mech.Wrench(fx_N, fy_N, moment_Nm, about_m=about_m)
        self._before = (self.state, w)
        self.state, p_h, p_d = self.stepper.advance(self.state, w, dt_s)
        return p_h, p_d

    def row_before_last_step(self) -> dict:
        """The row :meth:`step` would have returned for the last :meth:`step_powers` call."""
        state, w = self._before
        return self.stepper.evaluate(state, w)

    def row(self, wrench: BucketWrench) -> dict:
        """Every mechanism column at the current state under ``wrench`` (no advance)."""
        w = self._mech.Wrench(wrench.fx_N, wrench.fy_N, wrench.moment_Nm, about_m=wrench.about_m)
        return self.stepper.evaluate(self.state, w)

    def state_dict(self) -> dict:
        return self.state.to_dict()

    def load_state_dict(self, d: dict) -> None:
        self.state = self._mech.FrontEndState.from_dict(d)


class BucketBody:
    """A ``taichi_dem`` simulation and its kinematic bucket body behind :class:`DemPort`."""

    def __init__(self, sim, body):
        self.sim = sim
        self.body = body

    @property
    def dt_s(self) -> float:
        return float(self.sim.dt)

    def set_pose(self, pose: Pose) -> None:
        self.body.set_pose(pose.x_m, pose.y_m, pose.angle_rad, vx=pose.vx_m_s, vy=pose.vy_m_s,
                           omega=pose.omega_rad_s)

    def step(self, n: int) -> None:
        self.sim.step(n)

    def wrench(self, about: tuple[float, float]) -> BucketWrench:
        return wrench_from_td(self.body.wrench(about=about), about)

    # -- the loop's per-substep fast path.  Every numpy call after a DEM substep runs with cold
    # caches (the substep's arrays evict the interpreter's), so these touch as little as possible:
    # one ``tolist`` of the per-tag sums the substep kernel accumulated, then float arithmetic.
    def _fast_ready(self) -> bool:
        sim, body = self.sim, self.body
        rec = getattr(body, "_rec", None)
        if rec is None or not hasattr(sim, "_set_body_pose") or not hasattr(sim, "_reduce_wrench"):
            return False                     # another engine version: use the public API
        tags = tuple(rec.tag_names)
        if not 1 <= len(tags) <= 8:
            return False                     # the summation order below is numpy's for n <= 8
        self._rec = rec
        self._tag_ids = tuple(int(i) for i in rec.tag_ids)
        self._teeth = tags.index(TEETH) if TEETH in tags else None
        self._centre = None                  # known once the engine has built its grid
        return True

    def set_pose_tuple(self, p: tuple) -> None:
        """:meth:`set_pose` from (x, y, angle, vx, vy, omega) floats."""
        self.sim._set_body_pose(self._rec, p[0], p[1], p[2], p[3], p[4], p[5])

    def wrench_tuple(self, ax: float, ay: float) -> tuple:
        """:meth:`wrench` about (ax, ay) as (fx, fy, m, teeth fx, teeth fy, teeth m), bit for bit:
        per tag M_p = M_X - ((p - X) x F)_z, X the domain centre (N m); totals summed in numpy's
        order for a short reduction (first + (0 + second + ...))."""
        sim = self.sim
        if self._centre is None:
            sim._ensure()
            dom = sim._grid[0]
            # the kernel sums moments about the domain centre X (taichi_dem Simulation._reduce_wrench)
            self._centre = (float(0.5 * (dom[0, 0] + dom[1, 0])), float(0.5 * (dom[0, 1] + dom[1, 1])))
        acc = sim._tagacc.tolist()
        ox, oy = ax - self._centre[0], ay - self._centre[1]
        fx = fy = mz = 0.0
        first = True
        teeth = (0.0, 0.0, 0.0)
        for k, i in enumerate(self._tag_ids):
            f0, f1, m = acc[i]
            m = m - (ox * f1 - oy * f0)
            if first:
                fx0, fy0, m0 = f0, f1, m
                first = False
            else:
                fx += f0
                fy += f1
                mz += m
            if k == self._teeth:
                teeth = (f0, f1, m)
        return (fx0 + fx, fy0 + fy, m0 + mz, teeth[0], teeth[1], teeth[2])


def wrench_from_td(w, about) -> BucketWrench:
    """Convert a ``taichi_dem`` Wrench (``fx_N``, ``fy_N``, ``moment_Nm`` and ``w[tag]`` rows of
    (fx, fy, m)) into a :class:`BucketWrench`."""
    teeth = w[TEETH] if TEETH in tuple(w.tags) else (0.0, 0.0, 0.0)
    return BucketWrench(float(w.fx_N), float(w.fy_N), float(w.moment_Nm), float(teeth[0]),
                        float(teeth[1]), float(teeth[2]), (float(about[0]), float(about[1])))


# --------------------------------------------------------------------------------------------
# fakes, for tests and experiments


class ScriptedMechanism:
    """A bucket moved along ``pose_fn(t) -> Pose``; it ignores the wrench except to record it."""

    def __init__(self, pose_fn: Callable[[float], Pose]):
        self.pose_fn = pose_fn
        self.t_s = 0.0
        self.wrenches: list[BucketWrench] = []

    def pose(self) -> Pose:
        return self.pose_fn(self.t_s)

    def step(self, wrench: BucketWrench, dt_s: float) -> dict:
        self.wrenches.append(wrench)
        row = self.row(wrench)
        self.t_s += dt_s
        return row

    def row(self, wrench: BucketWrench) -> dict:
        p = self.pose_fn(self.t_s)
        return dict(t_s=self.t_s, bucket_x_m=p.x_m, bucket_y_m=p.y_m, bucket_angle_rad=p.angle_rad,
                    load_fx_N=wrench.fx_N, load_fy_N=wrench.fy_N)

    def state_dict(self) -> dict:
        return dict(t_s=self.t_s)

    def load_state_dict(self, d: dict) -> None:
        self.t_s = float(d["t_s"])


class ConstantWrenchDem:
    """A DEM stand-in that returns the same wrench (about the bucket origin) whatever the pose."""

    def __init__(self, wrench: BucketWrench, dt_s: float):
        self.constant = wrench
        self.dt_s = float(dt_s)
        self.poses: list[Pose] = []
        self.substeps = 0

    def set_pose(self, pose: Pose) -> None:
        self.poses.append(pose)

    def step(self, n: int) -> None:
        self.substeps += int(n)

    def wrench(self, about) -> BucketWrench:
        c = self.constant
        return BucketWrench(c.fx_N, c.fy_N, c.moment_Nm, c.teeth_fx_N, c.teeth_fy_N,
                            c.teeth_moment_Nm, tuple(about))

    # the fast-path port (so tests drive CoupledLoop's fast path with the real FrontEnd)
    def _fast_ready(self) -> bool:
        return True

    def set_pose_tuple(self, p: tuple) -> None:
        self.poses.append(Pose(*p))

    def wrench_tuple(self, ax: float, ay: float) -> tuple:
        c = self.constant
        return (c.fx_N, c.fy_N, c.moment_Nm, c.teeth_fx_N, c.teeth_fy_N, c.teeth_moment_Nm)


# --------------------------------------------------------------------------------------------
# the loop


@dataclass
class LoopCounters:
    """What the loop accumulates (all checkpointed)."""
    substeps: int = 0
    mech_steps: int = 0
    t_s: float = 0.0
    hoist_energy_J: float = 0.0     # integral of max(hoist_power_W, 0) dt: energy the winch spends
    drag_energy_J: float = 0.0
    hoist_net_energy_J: float = 0.0  # integral of hoist_power_W dt (paying out under load: negative)
    drag_net_energy_J: float = 0.0
    cutting_impulse_Ns: float = 0.0  # integral of |F_teeth| dt
    engaged_time_s: float = 0.0      # time with |F_teeth| > 0
    cutting_peak_N: float = 0.0      # largest |F_teeth| of any exchange (not only output rows)
    # wall-clock split (not part of the physics; kept across a resume)
    wall_dem_s: float = 0.0
    wall_exchange_s: float = 0.0
    wall_mech_s: float = 0.0
    wall_loop_s: float = 0.0


class CoupledLoop:
    """Steps a :class:`MechanismPort` and a :class:`DemPort` together."""

    def __init__(self, mech: MechanismPort, dem: DemPort, exchange_every: int = 1):
        if int(exchange_every) < 1:
            raise ValueError(f"coupling.exchange_every must be >= 1, got {exchange_every}")
        self.mech = mech
        self.dem = dem
        self.k = int(exchange_every)
        self.dt_s = float(dem.dt_s)
        self.c = LoopCounters()
        self._last_row: dict | None = {}
        self._last_wrench = BucketWrench.zero()
        self._last_pose: Pose | None = None
        self._last_fast = None          # (pose tuple, wrench tuple) of the last fast-path substep
        # the per-substep fast path: k = 1 and both ports speak plain tuples (FrontEnd, BucketBody)
        self._fast = (self.k == 1
                      and all(callable(getattr(mech, a, None))
                              for a in ("pose_tuple", "step_powers", "row_before_last_step"))
                      and callable(getattr(dem, "_fast_ready", None)) and bool(dem._fast_ready()))

    # what the last exchange handed over; the fast path keeps tuples, objects are built on demand
    @property
    def last_row(self) -> dict:
        if self._last_row is None:
            self._last_row = self.mech.row_before_last_step()
        return self._last_row

    @last_row.setter
    def last_row(self, row: dict) -> None:
        self._last_row = row

    def _materialise(self) -> None:
        if self._last_fast is not None:
            p, w = self._last_fast
            self._last_fast = None
            self._last_pose = Pose(*p)
            self._last_wrench = BucketWrench(w[0], w[1], w[2], w[3], w[4], w[5], (p[0], p[1]))

    @property
    def last_wrench(self) -> BucketWrench:
        self._materialise()
        return self._last_wrench

    @last_wrench.setter
    def last_wrench(self, w: BucketWrench) -> None:
        self._materialise()
        self._last_wrench = w

    @property
    def last_pose(self) -> Pose | None:
        self._materialise()
        return self._last_pose

    @last_pose.setter
    def last_pose(self, p: Pose | None) -> None:
        self._materialise()
        self._last_pose = p

    def _advance_fast(self, n_substeps: int) -> None:
        """k = 1 with tuple ports: the same exchange and counters as :meth:`advance`'s general path
        (same values, same order of operations), without per-substep objects or rows."""
        clock = time.perf_counter
        dt, c = self.dt_s, self.c
        pose_t, step_powers = self.mech.pose_tuple, self.mech.step_powers
        set_pose_t, dem_step, wrench_t = self.dem.set_pose_tuple, self.dem.step, self.dem.wrench_tuple
        hypot = math.hypot
        wall_dem = wall_exch = wall_mech = 0.0
        p = w = None
        done = 0
        t_loop0 = clock()
        while done < n_substeps:
            t0 = clock()
            p = pose_t()
            set_pose_t(p)
            t1 = clock()
            dem_step(1)
            t2 = clock()
            w = wrench_t(p[0], p[1])
            t3 = clock()
            p_h, p_d = step_powers(w[0], w[1], w[2], (p[0], p[1]), dt)
            t4 = clock()
            wall_dem += t2 - t1
            wall_exch += (t1 - t0) + (t3 - t2)
            wall_mech += t4 - t3
            # the counters: integrals over the step of max(P, 0), P and |F_teeth| (J, J, N s)
            c.substeps += 1
            c.mech_steps += 1
            c.t_s += dt
            c.hoist_energy_J += max(p_h, 0.0) * dt
            c.drag_energy_J += max(p_d, 0.0) * dt
            c.hoist_net_energy_J += p_h * dt
            c.drag_net_energy_J += p_d * dt
            f_cut = hypot(w[3], w[4])
            c.cutting_impulse_Ns += f_cut * dt
            if f_cut > 0.0:
                c.engaged_time_s += dt
                if f_cut > c.cutting_peak_N:
                    c.cutting_peak_N = f_cut
            done += 1
        if p is not None:
            self._last_fast = (p, w)
            self._last_row = None
        c.wall_dem_s += wall_dem
        c.wall_exchange_s += wall_exch
        c.wall_mech_s += wall_mech
        c.wall_loop_s += clock() - t_loop0

    def advance(self, n_substeps: int) -> None:
        """Run ``n_substeps`` DEM substeps (rounded up to whole exchange blocks)."""
        if self._fast:
            return self._advance_fast(n_substeps)
        clock = time.perf_counter
        k, dt, c = self.k, self.dt_s, self.c
        done = 0
        t_loop0 = clock()
        while done < n_substeps:
            t0 = clock()
            pose = self.mech.pose()
            about = (pose.x_m, pose.y_m)
            if k == 1:
                self.dem.set_pose(pose)
                t1 = clock()
                self.dem.step(1)
                t2 = clock()
                w = self.dem.wrench(about)
                t3 = clock()
                c.wall_dem_s += t2 - t1
                c.wall_exchange_s += (t1 - t0) + (t3 - t2)
            else:
                acc = np.zeros(6)
                for j in range(k):
                    ta = clock()
                    self.dem.set_pose(pose.advanced(j * dt))
                    tb = clock()
                    self.dem.step(1)
                    tc = clock()
                    wj = self.dem.wrench(about)
                    td_ = clock()
                    acc += (wj.fx_N, wj.fy_N, wj.moment_Nm, wj.teeth_fx_N, wj.teeth_fy_N,
                            wj.teeth_moment_Nm)
                    c.wall_dem_s += tc - tb
                    c.wall_exchange_s += (tb - ta) + (td_ - tc)
                acc /= k
                w = BucketWrench(*map(float, acc), about)
                t3 = clock()
            row = self.mech.step(w, k * dt)
            t4 = clock()
            c.wall_mech_s += t4 - t3
            c.substeps += k
            c.mech_steps += 1
            c.t_s += k * dt
            h = k * dt
            p_h, p_d = float(row.get("hoist_power_W", 0.0)), float(row.get("drag_power_W", 0.0))
            c.hoist_energy_J += max(p_h, 0.0) * h
            c.drag_energy_J += max(p_d, 0.0) * h
            c.hoist_net_energy_J += p_h * h
            c.drag_net_energy_J += p_d * h
            f_cut = math.hypot(w.teeth_fx_N, w.teeth_fy_N)
            c.cutting_impulse_Ns += f_cut * h
            if f_cut > 0.0:
                c.engaged_time_s += h
                c.cutting_peak_N = max(c.cutting_peak_N, f_cut)
            self.last_row, self.last_wrench, self.last_pose = row, w, pose
            done += k
        c.wall_loop_s += clock() - t_loop0

    # -- checkpoint support
    def state_dict(self) -> dict:
        return dict(counters=asdict(self.c), last_row=dict(self.last_row),
                    last_wrench=asdict(self.last_wrench),
                    last_pose=None if self.last_pose is None else asdict(self.last_pose),
                    mechanism=self.mech.state_dict())

    def load_state_dict(self, d: dict) -> None:
        self.c = LoopCounters(**d["counters"])
        self.last_row = dict(d["last_row"])
        lw = dict(d["last_wrench"])
        lw["about_m"] = tuple(lw["about_m"])
        self.last_wrench = BucketWrench(**lw)
        self.last_pose = None if d["last_pose"] is None else Pose(**d["last_pose"])
        self.mech.load_state_dict(d["mechanism"])
