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
        self.last_row: dict = {}
        self.last_wrench = BucketWrench.zero()
        self.last_pose: Pose | None = None

    def advance(self, n_substeps: int) -> None:
        """Run ``n_substeps`` DEM substeps (rounded up to whole exchange blocks)."""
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
