"""The adapters behind the ports: the real front ends (the paper's ``mechanism.Stepper``,
:class:`FrontEnd`, and the physical ``mechanism.PhysicalModel``, :class:`PhysicalFrontEnd`), the real
DEM (a ``taichi_dem`` simulation with its kinematic bucket body), and the fakes tests swap in (a
scripted pose, a constant wrench)."""
from __future__ import annotations

import math
from typing import Callable

from mechanism import Pose, Wrench

from coupling.core.bucket import TEETH
from coupling.core.observables import paper_rope_lines
from coupling.core.ports import BucketWrench
from coupling.core.schedule import Ramp

_new = tuple.__new__         # a NamedTuple from a tuple without its __new__'s Python frame (hot path)


class FrontEnd:
    """``mechanism.Stepper`` behind :class:`MechanismPort`: the (never mutated) model's stepper, the
    evolving ``FrontEndState`` and :attr:`accelerations`, the prescribed (r4'', r6'', alpha5) that
    the operating schedule sets (m/s^2, m/s^2, rad/s^2; None: the model's ``prescribed``), an input
    of every step and row."""

    def __init__(self, mech, stepper, state=None, accelerations=None):
        self._mech = mech
        self.stepper = stepper
        self.state = stepper.initial_state() if state is None else state
        self.accelerations = accelerations
        self._pose_of = stepper.bucket_pose          # bound once: called every DEM substep
        self._advance = stepper.advance

    @property
    def accelerations(self) -> tuple[float, float, float] | None:
        return self._acc

    @accelerations.setter
    def accelerations(self, acc) -> None:
        if acc is not None:
            acc = tuple(float(a) for a in acc)
            if len(acc) != 3:
                raise ValueError(f"accelerations: (hoist_m_s2, drag_m_s2, alpha5_rad_s2) or None, got {acc}")
        self._acc = acc

    @property
    def t_s(self) -> float:
        return self.state.t_s

    def pose(self) -> Pose:
        """The bucket frame now (``mechanism.Pose``, world frame, SI)."""
        return self._pose_of(self.state)

    def step(self, wrench: Wrench, dt_s: float) -> tuple[float, float]:
        """Advance by dt_s under ``wrench`` (a ``mechanism.Wrench`` held over the step); returns
        (hoist_power_W, drag_power_W) at the state the step started from, as in its row."""
        self.state, p_h, p_d = self._advance(self.state, wrench, dt_s, self._acc)
        return p_h, p_d

    def row(self, wrench: Wrench) -> dict:
        """Every mechanism column at the current state under ``wrench`` (no advance)."""
        return self.stepper.evaluate(self.state, wrench, self._acc)

    def rope_lines(self) -> list[tuple]:
        """(p0, p1, slack) world points (m) of the hoist rope, drag rope and rigging link; the
        paper's ropes are rigid links, never slack."""
        return [(a, b, False) for a, b in paper_rope_lines(self.stepper.model, self.pose())]

    def state_dict(self) -> dict:
        """The state's fields and ``accelerations`` (a list, or None)."""
        return {**self.state.to_dict(), "accelerations": None if self._acc is None else list(self._acc)}

    def load_state_dict(self, d: dict) -> None:
        d = dict(d)
        self.accelerations = d.pop("accelerations", None)
        self.state = self._mech.FrontEndState.from_dict(d)


STALL_FRACTION = 0.99    # a drive whose |force| reaches this fraction of its stall pull is at stall


def stalled(winch, u: float, v_in: float) -> bool:
    """Whether the drive is at its stall pull (its current limit, ``mechanism.motors``): |F(u, v)| >=
    ``STALL_FRACTION`` x the stall pull.  Holding or crawling below it is not a stall: at a command
    u < 1 a Ward-Leonard drive stops at u x the stall pull, still short of its limit."""
    return abs(winch.force(u, v_in)) >= STALL_FRACTION * winch.stall_pull_N


class PhysicalFrontEnd:
    """``mechanism.PhysicalModel`` behind :class:`MechanismPort`: the bucket and rigging as one rigid
    body on elastic, tension-only ropes reeled by winch drums (issue 14).  ``ramp`` (a
    :class:`coupling.core.schedule.Ramp` of (u_hoist, u_drag)) gives the operator commands at every step; before the schedule sets one
    they are the holding commands of the hanging state (the drives hold the bucket where it hangs).

    Also counted here, per winch and for either: the time with the drive stalled (:func:`stalled`), s."""

    def __init__(self, model, state=None):
        self.model = model
        self.state = model.initial_state() if state is None else state
        self.ramp = Ramp.held(model.holding_commands(self.state), self.state.t_s)
        self.stall_s = [0.0, 0.0, 0.0]          # hoist, drag, either (s)
        self._step = model.step
        self._pose_of = model.pose
        self._winches = (model.hoist_winch, model.drag_winch)

    @property
    def t_s(self) -> float:
        return self.state.t_s

    @property
    def commands(self) -> tuple[float, float]:
        """The operator commands now (u_hoist, u_drag)."""
        return self.ramp.at(self.state.t_s)

    def pose(self) -> Pose:
        return self._pose_of(self.state)

    def step(self, wrench: Wrench, dt_s: float) -> tuple[float, float]:
        """Advance by dt_s under ``wrench`` (held over the step) at the commands of the step's start;
        returns (hoist_power_W, drag_power_W): motor force x mean haul-in speed over the step."""
        s = self.state
        u = self.ramp.at(s.t_s)
        wh, wd = self._winches
        st_h = stalled(wh, u[0], s.hoist_speed_m_s)
        st_d = stalled(wd, u[1], s.drag_speed_m_s)
        if st_h or st_d:
            c = self.stall_s
            c[0] += dt_s if st_h else 0.0
            c[1] += dt_s if st_d else 0.0
            c[2] += dt_s
        self.state, p = self._step(s, wrench, dt_s, u)
        return p

    def row(self, wrench: Wrench) -> dict:
        """Every ``mechanism.PHYSICAL_COLUMNS`` column at the current state under ``wrench`` and the
        commands now, with ``bucket_angle_rad`` (the bucket frame's angle, = the pitch) and the
        stall counters."""
        r = self.model.row(self.state, wrench, self.commands)
        r["bucket_angle_rad"] = r["bucket_pitch_rad"]
        r["hoist_stall_time_s"], r["drag_stall_time_s"], r["stall_time_s"] = self.stall_s
        return r

    def rope_lines(self) -> list[tuple]:
        """(p0, p1, slack) of the hoist and drag spans, the drag chains and the dump rope (world, m)."""
        pts = self.model.rope_points(self.state)
        r = self.model.row(self.state, Wrench(), self.commands)
        rope = {"dump_lead": "dump"}                    # both spans of the dump rope share its tension
        return [(*pts[name], bool(r[f"{rope.get(name, name)}_slack"])) for name in pts]

    def state_dict(self) -> dict:
        r = self.ramp
        return {"state": self.state.to_dict(), "stall_s": list(self.stall_s),
                "ramp": dict(t0_s=r.t0_s, ramp_s=r.ramp_s, start=list(r.start), target=list(r.target))}

    def load_state_dict(self, d: dict) -> None:
        from mechanism import PhysicalState

        self.state = PhysicalState.from_dict(d["state"])
        self.stall_s = [float(v) for v in d["stall_s"]]
        r = d["ramp"]
        self.ramp = Ramp(float(r["t0_s"]), float(r["ramp_s"]), tuple(map(float, r["start"])),
                                tuple(map(float, r["target"])))


class BucketBody:
    """A ``taichi_dem`` simulation and its kinematic bucket body behind :class:`DemPort`, through
    the engine's public per-substep exchange (``Body.set_pose``, ``Body.wrench_into``)."""

    def __init__(self, sim, body):
        self.sim = sim
        self.body = body
        tags = tuple(body.tags)
        self._buf = [0.0] * (3 + 3 * len(tags))         # total, then each tag (Body.wrench_into)
        self._teeth = 3 + 3 * tags.index(TEETH) if TEETH in tags else None
        self._set_pose = body.set_pose                  # bound once: called every substep
        self._wrench_into = body.wrench_into

    @property
    def dt_s(self) -> float:
        return float(self.sim.dt)

    def set_pose(self, pose: Pose) -> None:
        self._set_pose(*pose)                           # x, y, angle, vx, vy, omega

    def step(self, n: int) -> None:
        self.sim.step(n)

    def wrench(self, about: tuple[float, float]) -> BucketWrench:
        b = self._wrench_into(self._buf, about)
        t = self._teeth
        if t is None:
            return _new(BucketWrench, (_new(Wrench, (b[0], b[1], b[2], about)),
                                       _new(Wrench, (0.0, 0.0, 0.0, about))))
        return _new(BucketWrench, (_new(Wrench, (b[0], b[1], b[2], about)),
                                   _new(Wrench, (b[t], b[t + 1], b[t + 2], about))))


# --------------------------------------------------------------------------------------------
# fakes, for tests and experiments


class ScriptedMechanism:
    """A bucket moved along ``pose_fn(t) -> Pose``; it ignores the wrench except to record it."""

    def __init__(self, pose_fn: Callable[[float], Pose]):
        self.pose_fn = pose_fn
        self.t_s = 0.0
        self.wrenches: list[Wrench] = []

    def pose(self) -> Pose:
        return self.pose_fn(self.t_s)

    def step(self, wrench: Wrench, dt_s: float) -> tuple[float, float]:
        self.wrenches.append(wrench)
        self.t_s += dt_s
        return 0.0, 0.0                  # no winch: no power

    def row(self, wrench: Wrench) -> dict:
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
        c, about = self.constant, tuple(about)
        return BucketWrench(c.total._replace(about_m=about), c.teeth._replace(about_m=about))
