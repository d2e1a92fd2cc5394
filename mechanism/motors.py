"""Winch drives: force-speed characteristics from a registry, operator setpoints, drum dynamics.

Sign convention (both winches): `v_in` is the haul-in rope speed at the winch side of the rope
(m/s, + = rope wound onto the drum, i.e. the free rope shortens), `pull` the rope tension there (N).
A drive with command u in [-1, 1] produces a haul-in force F(u, v_in) (N); the drum and motor inertia
referred to the rope is an equivalent mass M (kg):

    M dv_in/dt = F(u, v_in) - pull                                   (drum Newton's law)

so in steady state pull = F(u, v_in): the characteristic.  Models (by name, config key `model`):
- `ward_leonard`: Ward-Leonard DC drive, generator field set by the operator, armature current
  limited. Speed droops linearly with pull (armature-circuit IR drop):
      v_in = u * v0 - v0 * pull / F_stall   <=>   F = F_stall * (u - v_in / v0),
  clamped to |F| <= F_stall (current limit). This is the constant-field DC-motor speed-torque line,
  omega = (V - I R_a) / (k phi) with V set by the generator field (e.g. Fitzgerald, Kingsley and Umans,
  Electric Machinery, ch. on DC machines), with rope force = drum torque / drum radius. At u = 1: v_in = v0 (1 - pull / F_stall), so the rope
  stops at the stall pull and runs at the no-load speed v0 at zero pull.
- `droop_power_limit`: the same droop capped by a constant power P_max (field weakening above base
  speed): F = min(F_ward_leonard, P_max / |v_in|) for F > 0.
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass



def ward_leonard_force(u, v_in, no_load_speed, stall_pull, power_limit=None):
    """Ward-Leonard linear droop, F = F_stall (u - v/v0), clamped at +-F_stall (N)."""
    f = stall_pull * (u - v_in / no_load_speed)
    return max(-stall_pull, min(stall_pull, f))


def droop_power_limit_force(u, v_in, no_load_speed, stall_pull, power_limit=None):
    """Droop capped by constant power: F = min(F_droop, P_max / |v|) where F_droop > 0 (N)."""
    f = ward_leonard_force(u, v_in, no_load_speed, stall_pull)
    if f > 0.0 and v_in > 1e-12:
        f = min(f, power_limit / v_in)
    return f


REGISTRY = {
    "ward_leonard": ward_leonard_force,
    "droop_power_limit": droop_power_limit_force,
}


@dataclass(frozen=True)
class Winch:
    """One resolved winch drive."""

    name: str
    law: object
    no_load_speed_m_s: float
    stall_pull_N: float
    equivalent_mass_kg: float
    power_limit_W: float | None

    @classmethod
    def from_cfg(cls, name, cfg):
        return cls(name, REGISTRY[cfg.model], cfg.no_load_speed_m_s, cfg.stall_pull_N,
                   cfg.equivalent_mass_kg, cfg.power_limit_W)

    def force(self, u, v_in):
        """Haul-in force the drive exerts on the rope (N) at command u and haul-in speed v_in."""
        return self.law(u, v_in, self.no_load_speed_m_s, self.stall_pull_N, self.power_limit_W)

    def steady_speed(self, u, pull, v_hi=None):
        """Haul-in speed (m/s) at which the drive balances `pull` in steady state: the largest v with
        F(u, v) >= pull (bisection on the non-increasing F; at the stall pull this is v = 0)."""
        lo = -2.0 * self.no_load_speed_m_s
        hi = 2.0 * self.no_load_speed_m_s if v_hi is None else v_hi
        if self.force(u, lo) < pull or self.force(u, hi) > pull:
            raise ValueError(f"{self.name}: pull {pull} N is outside the drive's range at u={u}")
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if self.force(u, mid) >= pull:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def drum_acceleration(self, u, v_in, pull):
        """dv_in/dt = (F(u, v_in) - pull) / M  (m/s^2)."""
        return (self.force(u, v_in) - pull) / self.equivalent_mass_kg


class Setpoints:
    """Operator commands over time: piecewise-linear in t, held at the ends."""

    def __init__(self, cfg):
        self.t = [float(v) for v in cfg.t_s]
        self.hoist = [float(v) for v in cfg.hoist]
        self.drag = [float(v) for v in cfg.drag]

    def __call__(self, t):
        """(hoist, drag) commands at time t (s); plain Python: this runs on every substep."""
        ts = self.t
        if t <= ts[0]:
            return self.hoist[0], self.drag[0]
        if t >= ts[-1]:
            return self.hoist[-1], self.drag[-1]
        k = bisect.bisect_right(ts, t) - 1
        f = (t - ts[k]) / (ts[k + 1] - ts[k])
        return (self.hoist[k] + f * (self.hoist[k + 1] - self.hoist[k]),
                self.drag[k] + f * (self.drag[k + 1] - self.drag[k]))
