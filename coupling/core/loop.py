"""The exchange between the front end and the DEM, every substep.

One substep (``coupling.exchange_every = 1``)::

    pose = mechanism.pose()                 # mechanism.Pose: bucket frame origin, angle, rates
    dem.set_pose(pose)                      # the bucket is a kinematic body: moved, never integrated
    dem.step(1)
    w = dem.wrench(about=(pose.x_m, pose.y_m))  # BucketWrench: total and teeth mechanism.Wrench
    p_h, p_d = mechanism.step(w.total, dt)  # rope tensions, boom forces; the winch powers back

What crosses is a pose (6 floats) and a wrench (6 floats: total and teeth), never per-disc arrays.
With ``exchange_every = k > 1`` the mechanism steps once per k DEM substeps with dt_mech = k dt
and the mean wrench of those substeps (all taken about the block's starting origin); in between,
the bucket pose is extrapolated at constant velocity, x(t0 + j dt) = x(t0) + v j dt.

Both sides sit behind narrow protocols (:class:`MechanismPort`, :class:`DemPort`) so that tests
swap in a scripted pose (:class:`ScriptedMechanism`) or a constant wrench (:class:`ConstantWrenchDem`).
The pose and wrench types are the mechanism's (``mechanism.Pose``, ``mechanism.Wrench``); the DEM
side speaks plain floats (``taichi_dem`` knows no dragline).
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

from mechanism import Pose, Wrench

from coupling.core.ports import BucketWrench, DemPort, MechanismPort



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


def _wrench_dict(w: Wrench) -> dict:
    return dict(fx_N=w.fx_N, fy_N=w.fy_N, moment_Nm=w.moment_Nm, about_m=list(w.about_m))


def _wrench_from(d: dict) -> Wrench:
    return Wrench(float(d["fx_N"]), float(d["fy_N"]), float(d["moment_Nm"]), tuple(d["about_m"]))


class CoupledLoop:
    """Steps a :class:`MechanismPort` and a :class:`DemPort` together.

    ``last_wrench`` (:class:`BucketWrench`) and ``last_pose`` (``mechanism.Pose``) are what the last
    exchange handed over (the output row reads them)."""

    def __init__(self, mech: MechanismPort, dem: DemPort, exchange_every: int = 1):
        if int(exchange_every) < 1:
            raise ValueError(f"coupling.exchange_every must be >= 1, got {exchange_every}")
        self.mech = mech
        self.dem = dem
        self.k = int(exchange_every)
        self.dt_s = float(dem.dt_s)
        self.c = LoopCounters()
        self.last_wrench = BucketWrench.zero()
        self.last_pose: Pose | None = None

    def _rest_of_block(self, pose: Pose, about, w: BucketWrench):
        """Substeps 1..k-1 of an exchange block (substep 0 gave ``w``): the pose moved on at
        constant velocity, the wrench about the block's starting origin; returns the block's mean
        wrench (each component summed from 0 in substep order, / k) and the wall-clock seconds
        spent in the DEM and in the exchange."""
        clock = time.perf_counter
        k, dt, dem = self.k, self.dt_s, self.dem
        s = [0.0] * 6
        wall_dem = wall_exch = 0.0
        for j in range(k):
            if j:
                ta = clock()
                dem.set_pose(pose.advanced(j * dt))
                tb = clock()
                dem.step(1)
                tc = clock()
                w = dem.wrench(about)
                wall_dem += tc - tb
                wall_exch += (tb - ta) + (clock() - tc)
            tw, hw = w
            s[0] += tw.fx_N
            s[1] += tw.fy_N
            s[2] += tw.moment_Nm
            s[3] += hw.fx_N
            s[4] += hw.fy_N
            s[5] += hw.moment_Nm
        s = [v / k for v in s]
        return BucketWrench(Wrench(s[0], s[1], s[2], about), Wrench(s[3], s[4], s[5], about)), wall_dem, wall_exch

    def advance(self, n_substeps: int) -> None:
        """Run ``n_substeps`` DEM substeps (rounded up to whole exchange blocks of k)."""
        clock = time.perf_counter
        k, dt, c = self.k, self.dt_s, self.c
        h = k * dt                                    # the mechanism's step, s
        pose_of, mech_step = self.mech.pose, self.mech.step
        set_pose, dem_step, wrench_of = self.dem.set_pose, self.dem.step, self.dem.wrench
        hypot = math.hypot
        wall_dem = wall_exch = wall_mech = 0.0
        pose = w = None
        done = 0
        t_loop0 = clock()
        while done < n_substeps:
            t0 = clock()
            pose = pose_of()
            about = (pose[0], pose[1])                # the bucket origin (x_m, y_m)
            set_pose(pose)
            t1 = clock()
            dem_step(1)
            t2 = clock()
            w = wrench_of(about)
            t3 = clock()
            wall_dem += t2 - t1
            wall_exch += (t1 - t0) + (t3 - t2)
            if k > 1:
                w, d_dem, d_exch = self._rest_of_block(pose, about, w)
                wall_dem += d_dem
                wall_exch += d_exch
                t3 = clock()
            p_h, p_d = mech_step(w.total, h)
            t4 = clock()
            wall_mech += t4 - t3
            # the counters: integrals over the step of max(P, 0), P and |F_teeth| (J, J, N s)
            c.substeps += k
            c.mech_steps += 1
            c.t_s += h
            c.hoist_energy_J += max(p_h, 0.0) * h
            c.drag_energy_J += max(p_d, 0.0) * h
            c.hoist_net_energy_J += p_h * h
            c.drag_net_energy_J += p_d * h
            teeth = w.teeth
            f_cut = hypot(teeth.fx_N, teeth.fy_N)
            c.cutting_impulse_Ns += f_cut * h
            if f_cut > 0.0:
                c.engaged_time_s += h
                if f_cut > c.cutting_peak_N:
                    c.cutting_peak_N = f_cut
            done += k
        if pose is not None:
            self.last_pose, self.last_wrench = pose, w
        c.wall_dem_s += wall_dem
        c.wall_exchange_s += wall_exch
        c.wall_mech_s += wall_mech
        c.wall_loop_s += clock() - t_loop0

    # -- checkpoint support
    def state_dict(self) -> dict:
        w = self.last_wrench
        return dict(counters=asdict(self.c),
                    last_wrench=dict(total=_wrench_dict(w.total), teeth=_wrench_dict(w.teeth)),
                    last_pose=None if self.last_pose is None else self.last_pose._asdict(),
                    mechanism=self.mech.state_dict())

    def load_state_dict(self, d: dict) -> None:
        self.c = LoopCounters(**d["counters"])
        lw = d["last_wrench"]
        self.last_wrench = BucketWrench(_wrench_from(lw["total"]), _wrench_from(lw["teeth"]))
        self.last_pose = None if d["last_pose"] is None else Pose(**d["last_pose"])
        self.mech.load_state_dict(d["mechanism"])
