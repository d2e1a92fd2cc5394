"""The physical front end's configuration (the `physical` section of a mechanism config): parsed
once into frozen pydantic models and checked -- winch models, hitches inside the bucket and apart,
rope spans, and the stable step bound of `mechanism.physical` (its module docstring derives it) --
so that a bad value raises `ConfigError` naming its key path."""
from __future__ import annotations

import math

from pydantic import Field, ValidationError

from .model import ConfigError, FrontEndModel, Vec2, WinchCfg, _Frozen, model_from_dict
from .motors import REGISTRY as MOTOR_REGISTRY
from .ropes import symplectic_euler_limit


class BodyCfg(_Frozen):
    mass_kg: float = Field(gt=0)                 # bucket + rigging (+ payload, if carried)
    inertia_kg_m2: float = Field(gt=0)           # about the centre of mass
    com_local_m: Vec2                            # centre of mass in the bucket frame
    bounding_radius_m: float = Field(gt=0)       # every named point lies within this of the COM
    hoist_hitch_local_m: Vec2                    # bucket frame
    drag_hitch_local_m: Vec2                     # bucket frame


class RopeCfg(_Frozen):
    EA_N: float = Field(gt=0)                    # axial stiffness of the rope (all its falls), N
    damping_time_s: float = Field(default=0.0, ge=0)    # Kelvin-Voigt loss time eta: c = eta EA / L
    lead_length_m: float = Field(default=0.0, ge=0)     # unstretched rope from the drum to sheave/fairlead
    min_free_length_m: float = Field(gt=0)       # shortest free length (drum to hitch) allowed: the dt bound


class DumpRopeCfg(_Frozen):
    EA_N: float = Field(gt=0)
    damping_time_s: float = Field(default=0.0, ge=0)
    length_m: float = Field(gt=0)                # unstretched length, hoist-side point to lip
    hoist_offset_m: float | None = Field(default=None, gt=0)   # without hoist chains: the block rides the
                                                               # hoist line this far above the hoist hitch
    lip_local_m: Vec2                            # bucket frame


class ChainCfg(_Frozen):
    """Chains from a rope's end (a rigging node: the drag chains' junction J, the hoist chains'
    spreader S) to their hitch on the bucket: a tension-only elastic link; the node's mass (the
    hardware there and the share of the chains) is lumped at the node.  With a dump rope, the dump
    rope starts at J and runs over a block at S."""
    length_m: float = Field(gt=0)                # unstretched, node to hitch
    EA_N: float = Field(gt=0)
    damping_time_s: float = Field(default=0.0, ge=0)
    mass_kg: float = Field(gt=0)                 # lumped at the node


class PhysicalInitialCfg(_Frozen):
    com_m: Vec2                                  # the body hangs at rest here at t = 0 (solved)


class PhysicalCfg(_Frozen):
    dt_s: float = Field(gt=0)                    # the step the model is checked for (DEM substep)
    stability_fraction: float = Field(default=0.2, gt=0, le=1)
    body: BodyCfg
    hoist_rope: RopeCfg
    drag_rope: RopeCfg
    dump_rope: DumpRopeCfg | None = None      # with drag_chain: from J over the block to the lip (length_m in all)
    drag_chain: ChainCfg | None = None         # the drag rope ends at its junction J
    hoist_chain: ChainCfg | None = None        # the hoist rope ends at the spreader S, which carries the dump block
    hoist_winch: WinchCfg
    drag_winch: WinchCfg
    initial: PhysicalInitialCfg



def _prefixed(exc: ValidationError, prefix: str) -> ConfigError:
    msgs = [f"{prefix}{'.'.join(str(p) for p in e['loc'])}: {e['msg']} (got {e.get('input')!r})"
            for e in exc.errors()]
    return ConfigError("invalid physical config: " + "; ".join(msgs))


def _stable_bound(cfg: PhysicalCfg):
    """(dt_max_s, omega_max_rad_s) of the module docstring."""
    b = cfg.body
    cx, cy = b.com_local_m
    m, I = b.mass_kg, b.inertia_kg_m2

    def r2(p):
        return (p[0] - cx) ** 2 + (p[1] - cy) ** 2

    w2 = (cfg.hoist_rope.EA_N / cfg.hoist_rope.min_free_length_m
          * (1.0 / cfg.hoist_winch.equivalent_mass_kg + 1.0 / m + r2(b.hoist_hitch_local_m) / I)
          + cfg.drag_rope.EA_N / cfg.drag_rope.min_free_length_m
          * (1.0 / cfg.drag_winch.equivalent_mass_kg + 1.0 / m + r2(b.drag_hitch_local_m) / I))
    etas = [cfg.hoist_rope.damping_time_s, cfg.drag_rope.damping_time_s]
    d = cfg.dump_rope
    if d is not None:
        # |w| <= 1 + a/|B - H| <= 2 while the hoist-side point lies below the sheave: the link's
        # gradient g has |g|^T M^-1 |g| <= 9/m + (2 |r_H| + |r_L|)^2 / I
        lever = 2.0 * math.sqrt(r2(b.hoist_hitch_local_m)) + math.sqrt(r2(d.lip_local_m))
        w2 += d.EA_N / d.length_m * (9.0 / m + lever * lever / I)
        etas.append(d.damping_time_s)
    for ch, rope, hitch in ((cfg.drag_chain, cfg.drag_rope, b.drag_hitch_local_m),
                            (cfg.hoist_chain, cfg.hoist_rope, b.hoist_hitch_local_m)):
        if ch is None:
            continue
        # a node (mass m_n) adds 1/m_n to its rope's lambda and |g_n|^2/m_n to the dump rope's
        # (bounded above by keeping the body's terms too): the dump rope's gradient at the junction
        # is a unit vector, at the spreader's block the sum of two (|g|^2 <= 4); the chains are a
        # link node-hitch: lambda = 1/m_n + 1/m + |r_hitch|^2 / I
        mn = 1.0 / ch.mass_kg
        w2 += rope.EA_N / rope.min_free_length_m * mn
        if d is not None:
            w2 += d.EA_N / d.length_m * mn * (4.0 if ch is cfg.hoist_chain else 1.0)
        w2 += ch.EA_N / ch.length_m * (mn + 1.0 / m + r2(hitch) / I)
        etas.append(ch.damping_time_s)
    omega = math.sqrt(w2)
    zeta = 0.5 * omega * max(etas)
    return cfg.stability_fraction * symplectic_euler_limit(omega, zeta) / omega, omega



def validate_physical(d: dict) -> tuple[FrontEndModel, PhysicalCfg, float, float]:
    """The paper model of the shared sections, the validated `physical` section, and the stable
    step bound (dt_max_s, omega_max_rad_s); ConfigError naming the key path otherwise."""
    if not isinstance(d, dict) or "physical" not in d:
        raise ConfigError("physical: a physical front end needs a `physical` section")
    d = dict(d)
    raw = d.pop("physical")
    front = model_from_dict(d)
    try:
        cfg = PhysicalCfg.model_validate(raw)
    except ValidationError as exc:
        raise _prefixed(exc, "physical.") from None
    for name in ("hoist_winch", "drag_winch"):
        wc = getattr(cfg, name)
        if wc.model not in MOTOR_REGISTRY:
            raise ConfigError(f"physical.{name}.model: unknown motor model {wc.model!r}; "
                              f"known: {sorted(MOTOR_REGISTRY)}")
        if wc.model == "droop_power_limit" and wc.power_limit_W is None:
            raise ConfigError(f"physical.{name}.power_limit_W: required by model 'droop_power_limit'")
    b = cfg.body
    R = b.bounding_radius_m
    points = {"physical.body.hoist_hitch_local_m": b.hoist_hitch_local_m,
              "physical.body.drag_hitch_local_m": b.drag_hitch_local_m}
    if cfg.dump_rope is not None:
        points["physical.dump_rope.lip_local_m"] = cfg.dump_rope.lip_local_m
    for key, p in points.items():
        dist = math.hypot(p[0] - b.com_local_m[0], p[1] - b.com_local_m[1])
        if dist > R:
            raise ConfigError(f"{key}: {tuple(p)} lies {dist:.4g} m from the centre of mass, outside "
                              f"the bucket (physical.body.bounding_radius_m = {R:g} m)")
    hh, dh = b.hoist_hitch_local_m, b.drag_hitch_local_m
    if math.hypot(hh[0] - dh[0], hh[1] - dh[1]) < 1e-3 * R:
        raise ConfigError("physical.body.drag_hitch_local_m: coincides with "
                          "physical.body.hoist_hitch_local_m; the ropes could not set the pitch")
    for key in ("hoist_rope", "drag_rope"):
        rc = getattr(cfg, key)
        if rc.min_free_length_m <= rc.lead_length_m:
            raise ConfigError(f"physical.{key}.min_free_length_m: must exceed "
                              f"physical.{key}.lead_length_m = {rc.lead_length_m:g} m (a span of rope)")
    if cfg.dump_rope is not None and cfg.hoist_chain is None and cfg.dump_rope.hoist_offset_m is None:
        raise ConfigError("physical.dump_rope.hoist_offset_m: required without physical.hoist_chain "
                          "(where the dump block rides the hoist line)")
    dt_max, omega = _stable_bound(cfg)
    if cfg.dt_s > dt_max:
        raise ConfigError(f"physical.dt_s: {cfg.dt_s:g} s is above the stable bound {dt_max:.4g} s "
                          f"(rope axial frequency {omega:.4g} rad/s from physical.hoist_rope.EA_N, "
                          "physical.drag_rope.EA_N and min_free_length_m, physical.dump_rope, physical.*_chain; fraction "
                          f"physical.stability_fraction = {cfg.stability_fraction:g})")
    return front, cfg, dt_max, omega
