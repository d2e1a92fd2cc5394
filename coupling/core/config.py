"""The coupled run's configuration: one YAML file parsed once into typed, frozen objects.

Validation is pydantic 2 (``extra="forbid"``, ``frozen=True``).  Every error is reported as
``key.path: what is wrong (allowed: range)``; :class:`ConfigError` carries all of them.  The
front-end model is not copied here: ``mechanism.config`` names the mechanism's own YAML file
(relative to this file's folder) and ``mechanism.overrides`` changes some of its keys.

Command-line overrides ``--set key.path=value`` are applied to the raw mapping before
validation, so an override is checked exactly like a key in the file.  Values are parsed as YAML
scalars (``--set run.duration_s=0.5``, ``--set output.gif=true``).
"""
from __future__ import annotations

import copy
from pathlib import Path
from typing import Any, Literal, Optional

import annotated_types as at
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator


class ConfigError(ValueError):
    """A configuration that cannot be run (the coupled run's, a scaling study's or a sweep's);
    ``errors`` lists one line per bad key, each ``key.path: what is wrong``.  The one config error
    of the coupling package (the mechanism, which cannot import coupling, keeps its own)."""

    def __init__(self, errors: list[str] | str):
        self.errors = [errors] if isinstance(errors, str) else list(errors)
        super().__init__("invalid configuration:\n  " + "\n  ".join(self.errors))


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RunSection(_Section):
    name: Optional[str] = Field(None, description="run name; default: the config file's stem")
    duration_s: float = Field(1.0, gt=0.0, le=600.0, description="simulated time of the coupled run")
    output_interval_s: float = Field(0.01, gt=0.0, le=10.0, description="time between recorded rows")
    seed: int = Field(0, ge=0, le=2**31 - 1, description="seed of every random draw (bed jitter)")
    replicates: int = Field(1, ge=1, le=1000,
                            description="runs of the case on beds from independent seeds "
                                        "(coupling.studies.replicates); 1: one run")
    arch: Literal["cpu", "cuda", "vulkan", "metal", "opengl", "gpu"] = "cpu"
    precision: Literal["f64", "f32"] = "f64"
    cpu_threads: Optional[int] = Field(None, ge=1, le=1024, description="Taichi CPU threads; default all")


class MechanismSection(_Section):
    config: str = Field("marion7620.yaml", min_length=1,
                        description="mechanism YAML, relative to this config's folder")
    overrides: dict[str, Any] = Field(default_factory=dict,
                                      description="keys of the mechanism config to replace "
                                                  "(dotted paths or nested mappings)")


class DriveSection(_Section):
    """Shorthands for the rope speeds at t = 0 (they set the mechanism's ``initial`` keys; in
    prescribed mode the ropes then follow the mechanism's constant accelerations)."""
    hoist_speed_m_s: Optional[float] = Field(
        None, ge=-3.0, le=3.0,
        description="hoist rope pay-out speed, + lengthens (mechanism initial.hoist_speed_m_s)")
    drag_speed_m_s: Optional[float] = Field(
        None, ge=0.0, le=3.0,
        description="drag haul-in speed, + shortens the drag rope (mechanism initial.drag_speed_m_s = -value)")


class BucketSection(_Section):
    """Default 7620-class bucket, drawn in section (see coupling.core.bucket for the frame)."""
    inner_width_m: Optional[float] = Field(
        None, ge=0.5, le=8.0,
        description="inside width = DEM disc thickness; default: the mechanism's bucket.inner_width_m")
    floor_length_m: float = Field(3.4, ge=0.5, le=10.0, description="inside floor, heel to lip")
    back_height_m: float = Field(2.0, ge=0.3, le=6.0, description="inside height of the back wall")
    back_rake_m: float = Field(0.4, ge=0.0, le=3.0, description="how far the back wall leans back at its top")
    lip_rise_m: float = Field(0.05, ge=0.0, le=2.0, description="height of the lip edge above the floor")
    lip_reach_m: float = Field(0.4, ge=0.0, le=2.0, description="forward reach of the lip plate")
    shell_thickness_m: float = Field(0.15, ge=0.02, le=0.5, description="plate thickness of floor, back, lip")
    tooth_length_m: float = Field(0.55, ge=0.0, le=2.0, description="tooth reach beyond the lip")
    tooth_depth_m: float = Field(0.18, ge=0.02, le=1.0, description="tooth thickness at its base")
    tooth_pitch_deg: float = Field(-12.0, ge=-60.0, le=30.0,
                                   description="tooth axis angle to the floor (negative: points down)")
    heel_in_frame_m: Optional[tuple[float, float]] = Field(
        None, description="inside heel corner (floor meets back) in the mechanism's bucket frame; "
                          "default: placed so the tooth tip lands on the mechanism's bucket.teeth_local_m")
    forward_sign: Literal[-1, 1] = Field(
        -1, description="+1 if the teeth point along the bucket frame's +x, -1 along -x")
    angle_offset_deg: float = Field(15.0, ge=-180.0, le=180.0,
                                    description="rotation of the drawn section within the bucket frame "
                                                "(+ pitches the lip down)")


class BedSection(_Section):
    material: Optional[str] = Field(
        None, min_length=1,
        description="a materials-library name (configs/materials/NAME.yaml) or a material file (relative "
                    "to this config): the bed's contact law, solid density and radius spread come from it, "
                    "scaled to disc_radius_m by its coarse-graining rule; it replaces dem.k_n_N_m, "
                    "dem.restitution, dem.friction, dem.k_t_ratio, dem.rolling_friction, "
                    "bed.solid_density_kg_m3 and bed.radius_spread")
    disc_radius_m: float = Field(0.05, ge=0.001, le=0.5, description="mean disc radius")
    radius_spread: float = Field(0.1, ge=0.0, le=0.5, description="radii uniform in r(1 +- spread)")
    solid_density_kg_m3: float = Field(2200.0, ge=500.0, le=8000.0, description="disc material density")
    length_m: float = Field(14.0, ge=0.2, le=500.0, description="bed length along x")
    depth_m: float = Field(2.0, ge=0.05, le=50.0, description="settled bed depth (aimed at)")
    behind_teeth_m: float = Field(5.0, ge=0.0, le=100.0,
                                  description="bed length beyond the initial tooth tip, away from the machine")
    surface_gap_m: float = Field(0.05, ge=-1.0, le=5.0,
                                 description="initial gap from the bucket's lowest point down to the highest disc "
                                             "(aimed at: surface = lowest - gap - r_max)")
    headroom_m: float = Field(8.0, ge=0.5, le=200.0,
                              description="DEM domain height above the bed surface (bucket and payload)")
    jitter: float = Field(0.1, ge=0.0, le=0.45, description="lattice jitter, fraction of the radius")
    settle_rms_speed_m_s: float = Field(0.05, gt=0.0, le=10.0,
                                        description="settled once the rms disc speed is below this")
    settle_min_s: float = Field(0.4, ge=0.0, le=100.0, description="settle for at least this simulated time")
    settle_max_s: float = Field(3.0, gt=0.0, le=100.0, description="stop settling after this simulated time")
    cache_dir: str = Field(".cache/beds", min_length=1, description="bed cache, relative to the working folder")


class DemSection(_Section):
    k_n_N_m: float = Field(5e7, ge=1e2, le=1e12, description="normal contact stiffness (whole thickness)")
    restitution: float = Field(0.3, ge=0.01, le=1.0, description="normal coefficient of restitution")
    friction: float = Field(0.5, ge=0.0, le=2.0, description="Coulomb friction coefficient, disc-disc")
    k_t_ratio: float = Field(2.0 / 7.0, gt=0.0, le=1.0, description="tangential / normal stiffness")
    rolling_friction: float = Field(0.05, ge=0.0, le=1.0, description="rolling resistance coefficient")
    dt_s: Optional[float] = Field(None, gt=0.0, le=1e-2,
                                  description="DEM substep; default: dt_fraction x contact time")
    dt_fraction: float = Field(0.04, gt=0.0, le=0.25,
                               description="substep as a fraction of the stiffest contact's duration")


class CouplingSection(_Section):
    exchange_every: int = Field(1, ge=1, le=1000, description="DEM substeps per mechanism step")
    overhead_probe_substeps: int = Field(100, ge=0, le=100000,
                                         description="DEM-alone substeps timed before the run")


class OutputSection(_Section):
    plots: bool = True
    vtk_interval_s: Optional[float] = Field(None, gt=0.0, le=600.0, description="VTK snapshot interval; none: off")
    gif: bool = False
    gif_fps: int = Field(12, ge=1, le=60)
    gif_every_s: float = Field(0.05, gt=0.0, le=10.0, description="simulated time between GIF frames")
    gif_width_px: int = Field(640, ge=64, le=4096)
    gif_colour: Literal["speed", "contact_force"] = "speed"
    bed_energy: bool = Field(True, description="record the DEM's energy accounting (bed_kinetic_J, "
                             "bed_potential_J, bed_elastic_J, bed_dissipated_J, bucket_work_on_bed_J)")


class CheckpointSection(_Section):
    interval_s: Optional[float] = Field(None, gt=0.0, le=600.0,
                                        description="simulated time between checkpoints; none: off")


TRIGGERS = ("start_time_s", "start_fill_factor", "start_after_s", "start_bucket_x_below_m",
            "start_bucket_y_above_m", "start_hoist_tension_above_N", "start_drag_tension_above_N")
RATE_TARGETS = ("hoist_speed_m_s", "drag_speed_m_s", "rigging_rate_rad_s")      # paper front end
COMMAND_TARGETS = ("hoist_command", "drag_command")                             # physical front end


class SchedulePhase(_Section):
    """One phase of the operating cycle (coupling.core.schedule): from its trigger on, rope-rate
    targets (the paper's prescribed front end) or winch commands (the physical front end)."""
    name: str = Field(min_length=1, max_length=40, description="phase name (e.g. dig, hoist, carry, dump)")
    start_time_s: Optional[float] = Field(
        None, ge=0.0, le=600.0,
        description="start at the first output row at or after this simulated time")
    start_fill_factor: Optional[float] = Field(
        None, gt=0.0, le=2.0,
        description="start at the first output row whose fill factor (payload bank volume / struck "
                    "capacity) reaches this")
    start_after_s: Optional[float] = Field(
        None, ge=0.0, le=600.0,
        description="start at the first output row this long after the previous phase started "
                    "(the first phase: after t = 0)")
    start_bucket_x_below_m: Optional[float] = Field(
        None, ge=-1000.0, le=1000.0,
        description="start at the first output row with the bucket frame's origin at or below this x "
                    "(world, m: hauled in toward the machine)")
    start_bucket_y_above_m: Optional[float] = Field(
        None, ge=-1000.0, le=1000.0,
        description="start at the first output row with the bucket frame's origin at or above this y "
                    "(world, m: hoisted clear)")
    start_hoist_tension_above_N: Optional[float] = Field(
        None, gt=0.0, le=1e9, description="start at the first output row with the hoist tension at or above this")
    start_drag_tension_above_N: Optional[float] = Field(
        None, gt=0.0, le=1e9, description="start at the first output row with the drag tension at or above this")
    ramp_s: float = Field(0.2, gt=0.0, le=60.0,
                          description="the rates or commands change linearly to their targets over this time")
    hoist_speed_m_s: Optional[float] = Field(
        None, ge=-3.0, le=3.0,
        description="paper front end: target rate of the hoist span r4, + pays out, - hauls in (as "
                    "drive.hoist_speed_m_s); none: held at its value when the phase starts")
    drag_speed_m_s: Optional[float] = Field(
        None, ge=-3.0, le=3.0,
        description="paper front end: target drag rope speed, + hauls in, - pays out (as "
                    "drive.drag_speed_m_s); none: held")
    rigging_rate_rad_s: Optional[float] = Field(
        None, ge=-1.0, le=1.0,
        description="paper front end: target rate of the rigging angle theta5, counter-clockwise + "
                    "(rigging.theta5_mode prescribed only; with the lip toward the machine a negative "
                    "rate tilts it up); none: held")
    hoist_command: Optional[float] = Field(
        None, ge=-1.0, le=1.0,
        description="physical front end: hoist winch command (+ hauls in; its drive's force-speed "
                    "line, mechanism/motors.py); none: held at its value when the phase starts")
    drag_command: Optional[float] = Field(
        None, ge=-1.0, le=1.0,
        description="physical front end: drag winch command (+ hauls in, - pays out); none: held")

    @property
    def trigger(self) -> tuple[str, float]:
        """(key, value) of the phase's one trigger."""
        return next((k, float(getattr(self, k))) for k in TRIGGERS if getattr(self, k) is not None)

    @model_validator(mode="after")
    def _one_trigger(self):
        given = [k for k in TRIGGERS if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"phase {self.name!r}: give exactly one of {', '.join(TRIGGERS)} "
                             f"(got {', '.join(given) or 'none'})")
        if all(getattr(self, k) is None for k in RATE_TARGETS + COMMAND_TARGETS):
            raise ValueError(f"phase {self.name!r}: give at least one target: hoist_speed_m_s, "
                             "drag_speed_m_s, rigging_rate_rad_s (paper front end) or hoist_command, "
                             "drag_command (physical front end)")
        rates = [k for k in RATE_TARGETS if getattr(self, k) is not None]
        cmds = [k for k in COMMAND_TARGETS if getattr(self, k) is not None]
        if rates and cmds:
            raise ValueError(f"phase {self.name!r}: rope-rate targets ({', '.join(rates)}) act on the "
                             f"paper's prescribed front end, winch commands ({', '.join(cmds)}) on the "
                             "physical one: give one kind")
        return self


class ScheduleSection(_Section):
    """The operating cycle: rope-rate setpoints over the paper's prescribed motion, or winch
    commands of the physical front end; empty: the mechanism's constant prescribed accelerations
    (paper), or the drives holding the bucket where it hangs (physical), for the whole run."""
    phases: tuple[SchedulePhase, ...] = Field(
        (), max_length=32, description="phases, started in order (each after the previous one)")

    @model_validator(mode="after")
    def _ordered(self):
        names = [p.name for p in self.phases]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"phase names must be unique (repeated: {', '.join(dup)})")
        last = None
        for p in self.phases:
            if p.start_time_s is None:
                continue
            if last is not None and p.start_time_s < last.start_time_s:
                raise ValueError(f"phase {p.name!r}: start_time_s {p.start_time_s} s is before phase "
                                 f"{last.name!r} ({last.start_time_s} s); phases start in order")
            last = p
        return self


class CouplingConfig(_Section):
    run: RunSection = RunSection()
    mechanism: MechanismSection = MechanismSection()
    drive: DriveSection = DriveSection()
    bucket: BucketSection = BucketSection()
    bed: BedSection = BedSection()
    dem: DemSection = DemSection()
    coupling: CouplingSection = CouplingSection()
    output: OutputSection = OutputSection()
    checkpoint: CheckpointSection = CheckpointSection()
    schedule: ScheduleSection = ScheduleSection()

    @model_validator(mode="after")
    def _consistent(self):
        d, i = self.run.duration_s, self.run.output_interval_s
        if i > d:
            raise ValueError(f"run.output_interval_s: must not exceed run.duration_s ({d} s)")
        # rows are written every output interval and the run ends on its last row
        n = d / i
        if abs(n - round(n)) > 1e-6:
            raise ValueError(f"run.duration_s: {d} s is not a whole number of run.output_interval_s "
                             f"({i} s): {n:.6g} intervals; the run ends on an output row")
        return self


def interval_warnings(cfg: CouplingConfig) -> list[str]:
    """``key.path: ...`` lines for output intervals longer than the run (they produce nothing)."""
    d = cfg.run.duration_s
    out = []
    for key, v, what in (("output.vtk_interval_s", cfg.output.vtk_interval_s, "no VTK snapshot"),
                         ("checkpoint.interval_s", cfg.checkpoint.interval_s, "no checkpoint"),
                         ("output.gif_every_s", cfg.output.gif_every_s if cfg.output.gif else None,
                          "a GIF of its first frame only")):
        if v is not None and v > d * (1.0 + 1e-9):
            out.append(f"{key}: {v} s is longer than run.duration_s ({d} s); the run writes {what}")
    return out


# --------------------------------------------------------------------------------------------
# parsing


def _allowed(model: type[BaseModel], loc: tuple) -> str:
    """'allowed: ...' text for the field at ``loc`` (range from its Field constraints)."""
    cls: Any = model
    field = None
    for part in loc:
        if isinstance(part, int):           # an item of a list/tuple field (schedule.phases.0....)
            args = [a for a in getattr(cls, "__args__", ()) if a is not Ellipsis]
            if not args:
                return ""
            cls = args[0]
            continue
        if not (isinstance(cls, type) and issubclass(cls, BaseModel)):
            return ""
        field = cls.model_fields.get(str(part))
        if field is None:
            return "allowed keys: " + ", ".join(cls.model_fields)
        cls = field.annotation
    if field is None:
        return ""
    lo = hi = None
    lo_op = hi_op = ""
    for m in field.metadata:
        if isinstance(m, at.Ge):
            lo, lo_op = m.ge, "<="
        elif isinstance(m, at.Gt):
            lo, lo_op = m.gt, "<"
        elif isinstance(m, at.Le):
            hi, hi_op = m.le, "<="
        elif isinstance(m, at.Lt):
            hi, hi_op = m.lt, "<"
    parts = []
    if lo is not None or hi is not None:
        parts.append(f"{lo if lo is not None else ''} {lo_op if lo is not None else ''} value "
                     f"{hi_op if hi is not None else ''} {hi if hi is not None else ''}".strip())
    if field.description:
        parts.append(field.description)
    return "; ".join(" ".join(p.split()) for p in parts)


def format_validation_error(err: ValidationError, model: type[BaseModel], prefix: str = "") -> list[str]:
    """pydantic's errors for ``model`` as ``prefix + key.path: what is wrong (got ...; allowed:
    range; description)`` lines (the one formatter of the coupling package)."""
    return [prefix + line for line in _format(err, model)]


def _format(err: ValidationError, model: type[BaseModel] | None = None) -> list[str]:
    model = CouplingConfig if model is None else model
    out = []
    for e in err.errors():
        loc = tuple(p for p in e["loc"])
        path = ".".join(str(p) for p in loc) or "(top level)"
        if e["type"] == "extra_forbidden":
            parent = loc[:-1]
            allowed = _allowed(model, parent + ("__none__",)) if parent else \
                "allowed keys: " + ", ".join(model.model_fields)
            out.append(f"{path}: unknown key ({allowed})")
            continue
        if e["type"] == "missing":
            out.append(f"{path}: required key missing")
            continue
        msg = e["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        if not loc:
            out.append(msg)
            continue
        # an error about a whole list item (schedule.phases.0) has no range of its own
        extra = "" if isinstance(loc[-1], int) else _allowed(model, loc)
        shown = e.get("input")
        text = f"{path}: {msg} (got {shown!r}"
        text += f"; allowed: {extra})" if extra else ")"
        out.append(text)
    return out


def parse_set(items: list[str] | None) -> list[tuple[list[str], Any]]:
    """``["a.b=1", ...]`` -> ``[(["a", "b"], 1), ...]``; values parsed as YAML scalars."""
    result = []
    for item in items or []:
        if "=" not in item:
            raise ConfigError([f"--set {item!r}: expected key.path=value"])
        key, _, value = item.partition("=")
        key = key.strip()
        if not key or any(not p for p in key.split(".")):
            raise ConfigError([f"--set {item!r}: empty key path"])
        try:
            parsed = yaml.safe_load(value) if value.strip() else None
        except yaml.YAMLError as exc:
            raise ConfigError([f"--set {key}: cannot parse value {value!r} ({exc})"]) from exc
        result.append((key.split("."), parsed))
    return result


def apply_overrides(raw: dict, overrides: list[tuple[list[str], Any]]) -> dict:
    """A copy of ``raw`` with each dotted path set; missing parents are created (and then
    rejected by validation if they are not keys of the schema).  ``mechanism.overrides.*``
    keys are kept as dotted strings for the mechanism config."""
    data = copy.deepcopy(raw)
    for path, value in overrides:
        if path[:2] == ["mechanism", "overrides"] and len(path) > 2:
            data.setdefault("mechanism", {}).setdefault("overrides", {})[".".join(path[2:])] = value
            continue
        node = data
        for part in path[:-1]:
            if not isinstance(node.get(part), dict):
                node[part] = {}
            node = node[part]
        node[path[-1]] = value
    return data


def load_config(path: str | Path, overrides: list[str] | None = None) -> tuple[CouplingConfig, Path]:
    """Read, override and validate ``path``. Returns the config and the folder it came from
    (mechanism.config is resolved against it). Raises :class:`ConfigError`."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError([f"config file {str(path)!r} does not exist"])
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError([f"{path}: not valid YAML ({exc})"]) from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError([f"{path}: cannot read ({exc})"]) from exc
    if raw is None:          # an empty file would silently run every default
        raise ConfigError([f"{path}: the file is empty; a coupled run needs at least its sections "
                           f"({', '.join(CouplingConfig.model_fields)}), see configs/smoke.yaml"])
    if not isinstance(raw, dict):
        raise ConfigError([f"{path}: top level must be a mapping of sections"])
    raw = apply_overrides(raw, parse_set(overrides))
    if (raw.get("run") or {}).get("name") is None:
        raw.setdefault("run", {})
        if isinstance(raw["run"], dict):
            raw["run"]["name"] = path.stem
    bed = raw.get("bed")
    if isinstance(bed, dict) and isinstance(bed.get("material"), str):
        m = Path(bed["material"])          # a file named by path: relative to this config's folder
        if (m.suffix in (".yaml", ".yml") or m.parent != Path(".")) and not m.is_absolute():
            raw["bed"] = dict(bed, material=str((path.resolve().parent / m).resolve()))
    cfg = validate(raw)
    check_material(cfg)
    return cfg, path.resolve().parent


# the config keys a materials-library file replaces (bed.material)
MATERIAL_KEYS = {"dem": ("k_n_N_m", "restitution", "friction", "k_t_ratio", "rolling_friction"),
                 "bed": ("solid_density_kg_m3", "radius_spread")}


def check_material(cfg: CouplingConfig) -> None:
    """ConfigError unless ``bed.material`` (when set) is a valid material (clumps: an engine with
    ``add_clumps``) and the config does not also set a key the material sets (which of the two would
    count would be a guess)."""
    if cfg.bed.material is None:
        return
    from coupling.core.material import load_material

    try:
        mat = load_material(cfg.bed.material)
    except ConfigError as exc:
        raise ConfigError([f"bed.material: {e}" for e in exc.errors]) from None
    errs = []
    if mat.shape.kind == "clump":
        from coupling.core.material import require_engine_shape

        try:
            require_engine_shape(mat)           # clumps need an engine with add_clumps
        except ConfigError as exc:
            errs += [f"bed.material: {e}" for e in exc.errors]
    for sec, keys in MATERIAL_KEYS.items():
        given = getattr(cfg, sec).model_fields_set
        errs += [f"{sec}.{k}: also set by bed.material ({mat.name}); remove one of the two" for k in keys
                 if k in given]
    if errs:
        raise ConfigError(errs)


def validate(raw: dict) -> CouplingConfig:
    try:
        return CouplingConfig.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(_format(exc)) from None


def mechanism_config_path(cfg: CouplingConfig, config_dir: Path) -> Path:
    p = Path(cfg.mechanism.config)
    return p if p.is_absolute() else (config_dir / p).resolve()


def mechanism_dict(cfg: CouplingConfig, config_dir: Path) -> dict:
    """The mechanism's config mapping after ``mechanism.overrides`` (dotted keys or nested)."""
    p = mechanism_config_path(cfg, config_dir)
    if not p.is_file():
        raise ConfigError([f"mechanism.config: file {str(p)!r} does not exist"])
    try:
        data = yaml.safe_load(p.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ConfigError([f"mechanism.config: {p} is not valid YAML ({exc})"]) from exc

    def merge(dst: dict, src: dict, prefix: str):
        # missing keys are created: the mechanism's own validation rejects unknown ones
        for k, v in src.items():
            parts = str(k).split(".")
            node = dst
            for part in parts[:-1]:
                if part not in node or node[part] is None:
                    node[part] = {}
                if not isinstance(node[part], dict):
                    raise ConfigError([f"mechanism.overrides.{prefix}{k}: "
                                       f"{part!r} is a value, not a section, in {p.name}"])
                node = node[part]
            last = parts[-1]
            if isinstance(v, dict) and isinstance(node.get(last), dict):
                merge(node[last], v, prefix + str(k) + ".")
            else:
                node[last] = v

    merge(data, dict(cfg.mechanism.overrides), "")
    ini = data.setdefault("initial", {})
    if cfg.drive.hoist_speed_m_s is not None:
        ini["hoist_speed_m_s"] = float(cfg.drive.hoist_speed_m_s)
    if cfg.drive.drag_speed_m_s is not None:
        ini["drag_speed_m_s"] = -float(cfg.drive.drag_speed_m_s)
    return data


def resolved_dict(cfg: CouplingConfig, config_dir: Path) -> dict:
    """Every value after defaults, with mechanism.config made absolute (re-runnable as is)."""
    d = cfg.model_dump(mode="json")
    d["mechanism"]["config"] = str(mechanism_config_path(cfg, config_dir))
    if cfg.bed.material is not None:      # the material sets these (summary.json: bed_contact)
        for sec, keys in MATERIAL_KEYS.items():
            for k in keys:
                d[sec].pop(k, None)
    return d


def physics_digest(cfg: CouplingConfig) -> str:
    """Digest of what changes the results (output and checkpoint settings may differ on resume):
    sha256 of the canonical JSON of the config without ``output``, ``checkpoint``, ``run.name``,
    ``run.replicates`` and ``bed.cache_dir``."""
    import hashlib
    import json

    d = cfg.model_dump(mode="json")
    d.pop("output")
    d.pop("checkpoint")
    d["run"].pop("name")
    d["run"].pop("replicates")     # how many runs, not what one run computes
    d["bed"].pop("cache_dir")
    if cfg.bed.material is not None:      # what the named material file holds, not only its name
        from coupling.core.material import load_material

        d["bed"]["material"] = load_material(cfg.bed.material).model_dump(mode="json")
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]
