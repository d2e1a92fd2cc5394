"""The two ports of the co-simulation and what crosses them each substep.

The loop (:mod:`coupling.core.loop`) talks to the front end through :class:`MechanismPort` and to
the DEM through :class:`DemPort`; the real adapters are in :mod:`coupling.core.adapters`. What
crosses is a ``mechanism.Pose`` one way and a :class:`BucketWrench` (total and teeth
``mechanism.Wrench``) the other, never per-disc arrays.
"""
from __future__ import annotations

from typing import NamedTuple, Protocol

from mechanism import Pose, Wrench


class BucketWrench(NamedTuple):
    """What the discs exert on the bucket in one exchange, world frame, both about the same point:
    the total over all its segments and the teeth part (the cutting resistance)."""
    total: Wrench
    teeth: Wrench

    @staticmethod
    def zero(about=(0.0, 0.0)) -> "BucketWrench":
        z = Wrench(0.0, 0.0, 0.0, tuple(about))
        return BucketWrench(z, z)


class MechanismPort(Protocol):
    """The front end as the exchange sees it."""
    t_s: float

    def pose(self) -> Pose: ...
    def step(self, wrench: Wrench, dt_s: float) -> tuple[float, float]: ...   # (hoist_power_W, drag_power_W)
    def row(self, wrench: Wrench) -> dict: ...
    def state_dict(self) -> dict: ...
    def load_state_dict(self, d: dict) -> None: ...


class DemPort(Protocol):
    """The DEM bed with its kinematic bucket, as the exchange sees it."""
    dt_s: float

    def set_pose(self, pose: Pose) -> None: ...
    def step(self, n: int) -> None: ...
    def wrench(self, about: tuple[float, float]) -> BucketWrench: ...


