"""The coupled run's world, set up in memory before anything is written: the front end
(``mechanism.Stepper`` behind :class:`~coupling.core.adapters.FrontEnd`), the bucket section, the
settled bed (cached, :mod:`coupling.core.bed`), the DEM with the bucket as a kinematic body, the
exchange loop, the output times and the operating schedule.

A configuration refused here (ConfigError naming the key) leaves the run folder as it was.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coupling.core import bed as bedmod
from coupling.core.adapters import BucketBody, FrontEnd, PhysicalFrontEnd
from coupling.core.bed_spec import BedSpec
from coupling.core.bucket import BucketGeometry, default_bucket, to_world
from coupling.core.config import ConfigError, CouplingConfig
from coupling.core.loop import CoupledLoop
from coupling.core.observables import Observables
from coupling.core.output_times import OutputTimes, make_output_times
from coupling.core.schedule import OperatingSchedule
from coupling.io import checkpoint as ckpt
from mechanism import Pose

log = logging.getLogger("coupling.run")


@dataclass
class World:
    """Everything a coupled run steps and reads, built once by :func:`build_world`."""
    td: object                       # the taichi_dem module (imported at set-up, never at import)
    front: FrontEnd | PhysicalFrontEnd
    geo: BucketGeometry
    spec: BedSpec
    bed: bedmod.Bed
    sim: object                      # taichi_dem.Simulation
    body: object                     # its kinematic bucket body
    dem: BucketBody
    loop: CoupledLoop
    times: OutputTimes
    schedule: OperatingSchedule      # the operating cycle after the fill (rope-rate phases)
    observables: Observables
    pose0: Pose                      # the bucket at t = 0
    tip0_m: np.ndarray               # the tooth tip at t = 0, world frame (2,)
    rebuilds0: tuple[int, int]       # the DEM's (full, wall-only) neighbour rebuilds before the run
    bed_wall_s: float                # the bed from the cache (or generated), wall s
    dem_build_s: float               # the DEM built from the bed (or loaded from a checkpoint), wall s
    bonds0: int = 0                  # intact contact bonds at the start (bonded materials: the bank's)

    @property
    def n_discs(self) -> int:
        return len(self.observables.masses_kg)


def is_physical(model) -> bool:
    """Whether ``model`` is the physical front end (``mechanism.PhysicalModel``)."""
    import mechanism as mech

    return isinstance(model, mech.PhysicalModel)


def paper_model(model):
    """The paper model's geometry, boom and bucket (the physical front end shares them)."""
    return model.front if is_physical(model) else model


def front_end_model(cfg: CouplingConfig, mech_raw: dict):
    """The front end the mechanism config describes: ``mechanism.PhysicalModel`` where it has a
    ``physical`` section (the bucket on elastic ropes, winch-driven), else the paper's
    ``mechanism.FrontEndModel``.  ConfigError names the key."""
    import mechanism as mech

    physical = "physical" in mech_raw
    if physical:
        bad = [f"drive.{k}: the physical front end starts hanging at rest and is driven by winch "
               "commands (schedule.phases hoist_command / drag_command); remove it"
               for k in ("hoist_speed_m_s", "drag_speed_m_s") if getattr(cfg.drive, k) is not None]
        if bad:
            raise ConfigError(bad)
    try:
        return (mech.physical_model_from_dict if physical else mech.model_from_dict)(mech_raw)
    except (ValueError, TypeError) as exc:        # mech.ConfigError is a ValueError
        raise ConfigError([f"mechanism ({cfg.mechanism.config}): {exc}"]) from None


def build_world(cfg: CouplingConfig, model, resume_from: Path | None = None) -> World:
    """The world for ``cfg`` and the front-end ``model`` (:func:`front_end_model`): from the cached
    bed, or on ``--resume`` from the checkpoint folder ``resume_from`` (its DEM state; the loop
    state is loaded by the caller)."""
    import mechanism as mech
    import taichi_dem as td

    physical = is_physical(model)
    paper = paper_model(model)
    front = PhysicalFrontEnd(model) if physical else FrontEnd(mech, mech.Stepper(model))
    pose0 = front.pose()
    width = cfg.bucket.inner_width_m or float(paper.cfg.bucket.inner_width_m)
    geo = default_bucket(cfg.bucket, width, tuple(paper.cfg.bucket.teeth_local_m))
    world0 = to_world(geo.vertices_m, pose0.x_m, pose0.y_m, pose0.angle_rad)
    tip0 = to_world(geo.tip_m[None], pose0.x_m, pose0.y_m, pose0.angle_rad)[0]
    heel0 = to_world(geo.heel_m[None], pose0.x_m, pose0.y_m, pose0.angle_rad)[0]
    forward_x = float(np.sign(tip0[0] - heel0[0]) or -1.0)
    spec = bedmod.place_bed(cfg, float(world0[:, 1].min()), float(tip0[0]), forward_x, width,
                            model.gravity_m_s2)
    bedmod.check_size(spec)                # no disc, or beyond this machine's memory: refused
    kw = {}
    if cfg.run.cpu_threads is not None:
        kw["cpu_max_num_threads"] = cfg.run.cpu_threads
    td.init(cfg.run.arch, cfg.run.precision, **kw)
    bedmod.check_dt(td, spec)              # dem.dt_s above the stable bound: refused
    t0 = time.perf_counter()
    bed = bedmod.get_bed(td, spec, cfg.bed.cache_dir)
    bed_wall_s = time.perf_counter() - t0
    for msg in bedmod.settled_bed_warnings(cfg, spec, bed.surface_y_m, bed.bulk_density_kg_m3):
        log.warning("%s", msg)
    t0 = time.perf_counter()
    if resume_from is None:
        try:
            sim, body = _build_dem(td, cfg, geo, bed.sim_path, pose0)
        except Exception as exc:
            if bed.generated:
                raise
            # a cache entry the engine cannot read (truncated, or a format change): make it again
            bedmod.set_aside(bed.folder, f"{bed.sim_path.name}: {type(exc).__name__}: {exc}")
            bed = bedmod.get_bed(td, spec, cfg.bed.cache_dir)
            bed_wall_s = time.perf_counter() - t0
            sim, body = _build_dem(td, cfg, geo, bed.sim_path, pose0)
    else:
        sim, body = _load_dem(td, ckpt.dem_path(resume_from))
    dem_build_s = time.perf_counter() - t0
    if physical:
        _check_physical_dt(model, float(sim.dt) * cfg.coupling.exchange_every)
    obs = Observables.for_bed(geo, sim, bed, spec)
    if resume_from is None:
        _check_clear(obs, sim.positions(), pose0)
    dem = BucketBody(sim, body)
    loop = CoupledLoop(front, dem, cfg.coupling.exchange_every)
    times = make_output_times(cfg, float(sim.dt))
    # the operating cycle after the fill: rope-rate setpoints applied once per output row
    # (h, the row's duration, is set for each row by the session)
    schedule = OperatingSchedule(cfg.schedule.phases, times.row_time_s(1),
                                 "commands" if physical else "rates")
    return World(td=td, front=front, geo=geo, spec=spec, bed=bed, sim=sim, body=body, dem=dem,
                 loop=loop, times=times, schedule=schedule, observables=obs, pose0=pose0,
                 tip0_m=tip0, rebuilds0=(sim.rebuilds, sim.wall_rebuilds), bed_wall_s=bed_wall_s,
                 dem_build_s=dem_build_s, bonds0=sim.bond_count())


def _check_physical_dt(model, h_s: float) -> None:
    """The physical front end steps at h = coupling.exchange_every x the DEM substep: refuse a step
    above its stable bound (mechanism.physical: the ropes' axial frequency)."""
    if h_s > model.stable_dt_s():
        raise ConfigError([f"dem.dt_s: the mechanism step coupling.exchange_every x DEM substep = "
                           f"{h_s:.4g} s is above the physical front end's stable bound "
                           f"{model.stable_dt_s():.4g} s (rope axial frequency {model.omega_max_rad_s:.4g} "
                           "rad/s from physical.*_rope.EA_N and min_free_length_m); lower dem.dt_s or "
                           "coupling.exchange_every"])


def _build_dem(td, cfg: CouplingConfig, geo: BucketGeometry, bed_sim_path, pose0: Pose):
    """The settled bed (with its contact history) plus the bucket as a kinematic body."""
    sim = td.Simulation.load(str(bed_sim_path))
    body = sim.add_body(vertices=geo.vertices_m, segments=geo.segments, tags=list(geo.tags))
    # damping/friction dissipation and the bucket's work, accumulated inside the substep kernel
    sim.track_energy = bool(cfg.output.bed_energy)
    body.set_pose(pose0.x_m, pose0.y_m, pose0.angle_rad, pose0.vx_m_s, pose0.vy_m_s, pose0.omega_rad_s)
    if sim.law.bonds:
        # a bonded material's settled bed is the bank: every pair touching now is cemented, and the
        # bucket breaks what it cuts (a checkpoint carries the bonds left, _load_dem)
        log.info("bed: %d contact bonds made (bond strength %.4g N)", sim.bond_contacts(),
                 sim.law.bond_strength_N)
    return sim, body


def _load_dem(td, path: str):
    try:
        sim = td.Simulation.load(path)
    except Exception as exc:                # truncated or not a DEM state: refused, exit 2
        raise ckpt.unreadable(Path(path), exc) from None
    bodies = sim.bodies                     # the kinematic bodies (walls are sim.walls)
    if not bodies:
        raise RuntimeError(f"checkpoint {path}: the DEM state holds no bucket body")
    return sim, bodies[-1]


def _check_clear(obs: Observables, positions: np.ndarray, pose0: Pose) -> None:
    """Refuse to start with discs already overlapping the bucket (the bed sits too high)."""
    worst = obs.worst_bucket_overlap(positions, pose0)
    if worst is not None:
        i, ov = worst
        raise ConfigError([f"bed.surface_gap_m: disc {i} at {positions[i].round(3).tolist()} overlaps the "
                           f"bucket by {ov:.3g} m at t = 0; raise bed.surface_gap_m"])
