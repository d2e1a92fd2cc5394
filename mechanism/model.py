"""The front-end model: config schema (parsed once, frozen, validated) and the resolved geometry.

World frame (shared with the DEM in coupled runs): x horizontal toward the bucket, y up, origin on the
ground plane the machine stands on, directly below the boom-foot pin. Metres, kilograms, seconds,
radians inside; config keys ending in `_deg` are degrees and are converted once, here.

Link numbering follows the paper's vector loop (Demirel and Frimpong, Fig. 1, Eq. 2):
R1 fairlead -> boom foot, R2 boom, R3 point-sheave radius (perpendicular to the hoist rope),
R4 hoist rope (sheave tangent point T -> hoist hitch H), R5 rigging (drag hitch D -> hoist hitch H),
R6 drag rope (fairlead F -> drag hitch D).  Loop: R1 + R2 + R3 + R4 - R5 - R6 = 0.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

GRAVITY_M_S2 = 9.81   # g (m/s^2), the default of config `gravity_m_s2` (standard gravity 9.80665, rounded)


class ConfigError(ValueError):
    """A bad mechanism config value; the message starts with the key path."""


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


Vec2 = tuple[float, float]


class GeometryCfg(_Frozen):
    fairlead_m: Vec2
    boom_foot_m: Vec2
    boom_length_m: float = Field(gt=0)
    boom_angle_deg: float = Field(gt=0, lt=90)
    sheave_radius_m: float = Field(ge=0)
    hoist_lead_m: Vec2            # where the hoist rope runs back to from the point sheave
    rigging_length_m: float = Field(gt=0)


class BoomCfg(_Frozen):
    mass_kg: float = Field(gt=0)
    com_fraction: float = Field(gt=0, lt=1)          # boom COM along R2, fraction of its length
    pendant_boom_fraction: float = Field(gt=0, le=1)  # pendant attachment along R2
    pendant_anchor_m: Vec2                            # gantry / mast top


class RopesCfg(_Frozen):
    hoist_mass_per_m_kg_m: float = Field(ge=0)
    drag_mass_per_m_kg_m: float = Field(ge=0)


class BucketCfg(_Frozen):
    mass_kg: float = Field(gt=0)                 # bucket + rigging (link 5)
    inertia_kg_m2: float = Field(gt=0)           # about its own COM
    com_local_m: Vec2                            # in the R5 frame: origin D, u along R5, w normal (CCW)
    origin_local_m: Vec2                         # bucket-frame origin in the R5 frame
    angle_offset_deg: float                      # bucket-frame angle minus theta5
    rated_volume_m3: float = Field(gt=0)
    inner_width_m: float = Field(gt=0)
    teeth_local_m: Vec2                          # tooth tip in the bucket frame (analytic load only)


class InitialCfg(_Frozen):
    hoist_length_m: float = Field(gt=0)
    drag_length_m: float = Field(gt=0)
    theta5_deg: float
    hoist_speed_m_s: float = 0.0
    drag_speed_m_s: float = 0.0
    omega5_rad_s: float = 0.0
    rest_equilibrium: bool = False   # free theta5 only: start theta5 at the hanging equilibrium


class PrescribedCfg(_Frozen):
    hoist_accel_m_s2: float = 0.0
    drag_accel_m_s2: float = 0.0
    alpha5_rad_s2: float = 0.0


class RiggingCfg(_Frozen):
    theta5_mode: Literal["prescribed", "free"] = "free"
    damping_Nm_s_rad: float = Field(default=0.0, ge=0)   # free mode: torque -c*omega5 on link 5


class WinchCfg(_Frozen):
    model: str
    no_load_speed_m_s: float = Field(gt=0)
    stall_pull_N: float = Field(gt=0)
    equivalent_mass_kg: float = Field(gt=0)     # drum + motor inertia referred to the rope
    power_limit_W: float | None = Field(default=None, gt=0)


class SetpointsCfg(_Frozen):
    t_s: tuple[float, ...]
    hoist: tuple[float, ...]     # command in [-1, 1]; + hauls rope in
    drag: tuple[float, ...]

    @model_validator(mode="after")
    def _check(self):
        n = len(self.t_s)
        if n < 1 or len(self.hoist) != n or len(self.drag) != n:
            raise ValueError("t_s, hoist and drag must have the same non-zero length")
        if any(b <= a for a, b in zip(self.t_s, self.t_s[1:])):
            raise ValueError("t_s must be strictly increasing")
        for name in ("hoist", "drag"):
            if any(abs(u) > 1.0 for u in getattr(self, name)):
                raise ValueError(f"{name} commands must lie in [-1, 1]")
        return self


class MotorsCfg(_Frozen):
    hoist: WinchCfg
    drag: WinchCfg
    setpoints: SetpointsCfg


class IntegrationCfg(_Frozen):
    method: Literal["projection", "rk45"] = "projection"
    dt_s: float = Field(default=0.01, gt=0, le=1.0)
    rtol: float = Field(default=1e-10, gt=0)
    atol: float = Field(default=1e-12, gt=0)
    closure_tol_m: float = Field(default=1e-11, gt=0)
    # `block`: block elimination on the Newton-Euler system's fixed sparsity pattern (dynamics.py);
    # `dense`: numpy's dense LU of the same matrix (a cross-check).  `splu`, the former name of
    # `block` (it never ran SuperLU), is accepted as a deprecated alias.
    linear_solver: Literal["block", "dense"] = "block"

    @field_validator("linear_solver", mode="before")
    @classmethod
    def _splu_is_block(cls, v):
        if v == "splu":
            warnings.warn("integration.linear_solver: 'splu' is a deprecated alias of 'block' "
                          "(block elimination, not SuperLU)", DeprecationWarning, stacklevel=2)
            return "block"
        return v


class LoadCfg(_Frozen):
    model: Literal["none", "mckyes", "csv"] = "none"
    csv_path: str | None = None
    ground_y_m: float = 0.0
    soil_unit_weight_N_m3: float = Field(default=17000.0, gt=0)
    cohesion_Pa: float = Field(default=5000.0, ge=0)
    adhesion_Pa: float = Field(default=0.0, ge=0)
    surcharge_Pa: float = Field(default=0.0, ge=0)
    friction_angle_deg: float = Field(default=35.0, gt=0, lt=90)
    soil_tool_friction_deg: float = Field(default=20.0, ge=0, lt=90)
    rake_angle_deg: float = Field(default=45.0, gt=0, lt=180)
    bank_density_kg_m3: float = Field(default=1620.0, gt=0)
    fill_factor: float = Field(default=1.0, gt=0, le=1.5)
    payload_weight: bool = True
    max_cut_depth_m: float = Field(default=0.8, gt=0)          # below this the bank bears the bucket
    bearing_stiffness_N_m: float = Field(default=2.0e6, ge=0)
    bearing_damping_N_s_m: float = Field(default=4.0e5, ge=0)


class RunCfg(_Frozen):
    duration_s: float = Field(default=20.0, gt=0)
    output_every: int = Field(default=1, ge=1)


class MechanismCfg(_Frozen):
    geometry: GeometryCfg
    boom: BoomCfg
    ropes: RopesCfg
    bucket: BucketCfg
    initial: InitialCfg
    mode: Literal["prescribed", "motors"] = "prescribed"
    prescribed: PrescribedCfg = PrescribedCfg()
    rigging: RiggingCfg = RiggingCfg()
    motors: MotorsCfg | None = None
    integration: IntegrationCfg = IntegrationCfg()
    load: LoadCfg = LoadCfg()
    run: RunCfg = RunCfg()
    gravity_m_s2: float = Field(default=GRAVITY_M_S2, ge=0)

    @model_validator(mode="after")
    def _motors_present(self):
        if self.mode == "motors" and self.motors is None:
            raise ValueError("mode 'motors' needs a 'motors' section")
        return self


@dataclass(frozen=True)
class FrontEndModel:
    """Resolved, immutable model: the validated config plus derived geometry (SI, radians)."""

    cfg: MechanismCfg
    fairlead_m: tuple[float, float]
    boom_foot_m: tuple[float, float]
    boom_point_m: tuple[float, float]
    sheave_radius_m: float
    boom_weight_N: float
    boom_com_m: tuple[float, float]
    pendant_point_m: tuple[float, float]
    pendant_anchor_m: tuple[float, float]
    hoist_lead_m: tuple[float, float]
    r1_m: float
    theta1_rad: float
    r2_m: float
    theta2_rad: float
    r5_m: float
    bucket_angle_offset_rad: float

    @property
    def gravity_m_s2(self) -> float:
        """Gravitational acceleration g (m/s^2, acting along -y): config `gravity_m_s2`."""
        return self.cfg.gravity_m_s2

    def resolved_geometry(self) -> dict:
        """The figures summary.json records (world frame, SI)."""
        return {
            "fairlead_m": list(self.fairlead_m),
            "boom_foot_m": list(self.boom_foot_m),
            "boom_point_m": list(self.boom_point_m),
            "sheave_radius_m": self.sheave_radius_m,
            "boom_weight_N": self.boom_weight_N,
            "boom_com_m": list(self.boom_com_m),
            "pendant_point_m": list(self.pendant_point_m),
            "pendant_anchor_m": list(self.pendant_anchor_m),
            "hoist_lead_m": list(self.hoist_lead_m),
            "rigging_length_m": self.r5_m,
            "r1_m": self.r1_m, "theta1_rad": self.theta1_rad,
            "r2_m": self.r2_m, "theta2_rad": self.theta2_rad,
            "bucket_mass_kg": self.cfg.bucket.mass_kg,
            "bucket_rated_volume_m3": self.cfg.bucket.rated_volume_m3,
            "bucket_inner_width_m": self.cfg.bucket.inner_width_m,
        }


def _loc(loc) -> str:
    return ".".join(str(p) for p in loc)


def model_from_dict(d: dict) -> FrontEndModel:
    """Validate a config mapping and resolve it; raises ConfigError naming the key path."""
    from . import motors as _motors  # registry lives with the motor laws

    try:
        cfg = MechanismCfg.model_validate(d)
    except ValidationError as exc:
        msgs = [f"{_loc(e['loc'])}: {e['msg']} (got {e.get('input')!r})" for e in exc.errors()]
        raise ConfigError("invalid mechanism config: " + "; ".join(msgs)) from None
    if cfg.motors is not None:
        for name in ("hoist", "drag"):
            w = getattr(cfg.motors, name)
            if w.model not in _motors.REGISTRY:
                raise ConfigError(f"motors.{name}.model: unknown motor model {w.model!r}; "
                                  f"known: {sorted(_motors.REGISTRY)}")
            if w.model == "droop_power_limit" and w.power_limit_W is None:
                raise ConfigError(f"motors.{name}.power_limit_W: required by model 'droop_power_limit'")
    if cfg.load.model == "csv" and not cfg.load.csv_path:
        raise ConfigError("load.csv_path: required when load.model is 'csv'")
    g = cfg.geometry
    fx, fy = g.fairlead_m
    bx, by = g.boom_foot_m
    th2 = math.radians(g.boom_angle_deg)
    px, py = bx + g.boom_length_m * math.cos(th2), by + g.boom_length_m * math.sin(th2)
    r1 = math.hypot(bx - fx, by - fy)
    if r1 == 0.0:
        raise ConfigError("geometry.fairlead_m: must differ from geometry.boom_foot_m")
    th1 = math.atan2(by - fy, bx - fx)
    cfrac, pfrac = cfg.boom.com_fraction, cfg.boom.pendant_boom_fraction
    model = FrontEndModel(
        cfg=cfg,
        fairlead_m=(fx, fy), boom_foot_m=(bx, by), boom_point_m=(px, py),
        sheave_radius_m=g.sheave_radius_m,
        boom_weight_N=cfg.boom.mass_kg * cfg.gravity_m_s2,             # W = m g (N)
        boom_com_m=(bx + cfrac * (px - bx), by + cfrac * (py - by)),
        pendant_point_m=(bx + pfrac * (px - bx), by + pfrac * (py - by)),
        pendant_anchor_m=tuple(cfg.boom.pendant_anchor_m),
        hoist_lead_m=tuple(g.hoist_lead_m),
        r1_m=r1, theta1_rad=th1, r2_m=g.boom_length_m, theta2_rad=th2,
        r5_m=g.rigging_length_m,
        bucket_angle_offset_rad=math.radians(cfg.bucket.angle_offset_deg),
    )
    # the pendant must not pass through the boom foot (it could not hold a moment)
    ax, ay = model.pendant_anchor_m
    ppx, ppy = model.pendant_point_m
    lever = (ppx - bx) * (ay - ppy) - (ppy - by) * (ax - ppx)
    if abs(lever) < 1e-6 * g.boom_length_m * max(math.hypot(ax - ppx, ay - ppy), 1e-9):
        raise ConfigError("boom.pendant_anchor_m: the pendant line passes through the boom foot; "
                          "it cannot hold the boom")
    # the loop must close at the initial rope lengths (checked here so a bad file fails at load)
    from .kinematics import closure_reachable
    ok, msg = closure_reachable(model, cfg.initial.hoist_length_m, cfg.initial.drag_length_m,
                                math.radians(cfg.initial.theta5_deg))
    if not ok:
        raise ConfigError("initial.hoist_length_m / initial.drag_length_m: " + msg)
    return model


def read_config_mapping(path: str | Path) -> dict:
    """A mechanism config file as a mapping; a file with a top-level `mechanism:` key (a coupled-run
    config) gives that section."""
    with open(path) as fh:
        d = yaml.safe_load(fh)
    if not isinstance(d, dict):
        raise ConfigError(f"{path}: top level must be a mapping")
    if "mechanism" in d and "geometry" not in d:
        d = d["mechanism"]
    return d


def load_model(path: str | Path) -> FrontEndModel:
    """Read a YAML config (:func:`read_config_mapping`)."""
    return model_from_dict(read_config_mapping(path))


def replace_cfg(model: FrontEndModel, **sections) -> FrontEndModel:
    """A variant of a model: `replace_cfg(m, mode="motors", rigging={"theta5_mode": "free"})`.
    Nested dicts are merged into the existing section."""
    d = model.cfg.model_dump()
    for k, v in sections.items():
        if isinstance(v, dict) and isinstance(d.get(k), dict):
            d[k] = {**d[k], **v}
        else:
            d[k] = v
    return model_from_dict(d)


def physical_variant(model: FrontEndModel) -> FrontEndModel:
    """The physically meaningful mode used by coupled runs: winch drives (`motors`), theta5 free (the
    bucket hangs on the two ropes), projection integration, start at the hanging equilibrium."""
    return replace_cfg(model, mode="motors", rigging={"theta5_mode": "free"},
                       integration={"method": "projection"}, initial={"rest_equilibrium": True})
