"""The adapters behind the ports: the real front end (``mechanism.Stepper``) and the real DEM
(a ``taichi_dem`` simulation with its kinematic bucket body), and the fakes tests swap in
(a scripted pose, a constant wrench)."""
from __future__ import annotations

from typing import Callable

from mechanism import Pose, Wrench

from coupling.core.bucket import TEETH
from coupling.core.ports import BucketWrench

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

    def state_dict(self) -> dict:
        """The state's fields and ``accelerations`` (a list, or None)."""
        return {**self.state.to_dict(), "accelerations": None if self._acc is None else list(self._acc)}

    def load_state_dict(self, d: dict) -> None:
        d = dict(d)
        self.accelerations = d.pop("accelerations", None)
        self.state = self._mech.FrontEndState.from_dict(d)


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
