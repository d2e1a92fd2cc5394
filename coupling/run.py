"""``python -m coupling.run CONFIG [--out DIR] [--set key.path=value ...] [--quiet] [--gif] [--resume]``

The coupled dig: the front end (``mechanism``) moves the bucket through the settled DEM bed
(``taichi_dem``) every substep and takes the bucket wrench back (see :mod:`coupling.exchange`).

Exit status: 0 done; 1 the run failed (a ``summary.json`` with ``status`` "failed" says why);
2 bad configuration or command line (nothing written).  ``main(argv) -> int`` is the same
programmatically.

Run folder (``--out``, default ``runs/<config name>``): ``config.resolved.yaml``,
``bed_initial.npz``, ``timeseries.csv``, PNG plots, ``cutting.gif`` (``--gif``), ``vtk/``,
``checkpoint/`` and, written last, ``summary.json``.
"""
from __future__ import annotations

import argparse
import logging
import math
import os
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from . import bed as bedmod
from . import checkpoint as ckpt
from .bucket import BucketGeometry, default_bucket, payload, points_in_polygon, to_local, to_world
from .config import ConfigError, CouplingConfig, load_config, mechanism_dict, resolved_dict
from .exchange import BucketBody, CoupledLoop, FrontEnd, Pose
from .recorder import Recorder, atomic_savez, atomic_write_json, atomic_write_text
from .schedule import OperatingSchedule

log = logging.getLogger("coupling.run")

G = 9.81
J_PER_KWH = 3.6e6


# --------------------------------------------------------------------------------------------
# command line


class _ArgError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):           # exit status 2 through main's return, not SystemExit
        raise _ArgError(message)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m coupling.run", description=__doc__.splitlines()[2])
    p.add_argument("config", help="coupled-run YAML (e.g. configs/bench.yaml)")
    p.add_argument("--out", help="run folder (default runs/<config name>)")
    p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override one config value (repeatable)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, warnings only")
    p.add_argument("--gif", action="store_true", help="write cutting.gif (same as output.gif=true)")
    p.add_argument("--resume", action="store_true", help="continue from the run folder's checkpoint")
    return p


def main(argv: list[str] | None = None) -> int:
    t_start = time.perf_counter()
    try:
        args = _parser().parse_args(argv)
    except _ArgError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    _setup_logging(args.quiet)
    try:
        sets = list(args.set) + (["output.gif=true"] if args.gif else [])
        cfg, cfg_dir = load_config(args.config, sets)
        mech_raw = mechanism_dict(cfg, cfg_dir)
        import mechanism as mech
        try:
            model = mech.model_from_dict(mech_raw)
        except (ValueError, TypeError) as exc:        # mech.ConfigError is a ValueError
            raise ConfigError([f"mechanism ({cfg.mechanism.config}): {exc}"]) from None
        check_schedule(cfg, model)
        out = Path(args.out) if args.out else Path("runs") / cfg.run.name
        resume_from = None
        if args.resume:
            resume_from = ckpt.latest(out / "checkpoint")
            if resume_from is None:
                raise ConfigError([f"--resume: no checkpoint in {out / 'checkpoint'}"])
            saved = ckpt.load_state(resume_from)
            if saved.get("physics_digest") != physics_digest(cfg):
                raise ConfigError([f"--resume: the checkpoint in {resume_from} was made with a "
                                   "different configuration (physics sections differ)"])
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    run = CoupledRun(cfg, cfg_dir, model, mech_raw, out, quiet=args.quiet, t_start=t_start)
    return run.execute(resume_from)


def physics_digest(cfg: CouplingConfig) -> str:
    """Digest of what changes the results (output and checkpoint settings may differ on resume)."""
    import hashlib
    import json
    d = cfg.model_dump(mode="json")
    d.pop("output")
    d.pop("checkpoint")
    d["run"].pop("name")
    d["bed"].pop("cache_dir")
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


def check_schedule(cfg: CouplingConfig, model) -> None:
    """The schedule sets prescribed rates: refuse it where the mechanism integrates them instead."""
    phases = cfg.schedule.phases
    if not phases:
        return
    if model.cfg.mode != "prescribed":
        raise ConfigError([f"schedule.phases: rope-rate setpoints act on the prescribed rope motion, but the "
                           f"mechanism's mode is {model.cfg.mode!r} (use mechanism.overrides "
                           "motors.setpoints for winch commands, or mode: prescribed)"])
    free = model.cfg.rigging.theta5_mode == "free"
    for k, ph in enumerate(phases):
        if free and ph.rigging_rate_rad_s is not None:
            raise ConfigError([f"schedule.phases.{k}.rigging_rate_rad_s: the rigging hangs free "
                               "(mechanism rigging.theta5_mode: free); its rate cannot be set"])


def _setup_logging(quiet: bool) -> None:
    root = logging.getLogger("coupling")
    if not root.handlers:
        h = logging.StreamHandler(sys.stderr)
        h.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        root.addHandler(h)
    root.setLevel(logging.WARNING if quiet else logging.INFO)


# --------------------------------------------------------------------------------------------
# the run


@dataclass
class Schedule:
    """Output schedule in whole substeps (exchange blocks)."""
    substeps_per_row: int
    n_rows: int
    rows_per_vtk: int | None
    rows_per_gif: int | None
    rows_per_ckpt: int | None

    @property
    def total_substeps(self) -> int:
        return self.substeps_per_row * self.n_rows


def make_schedule(cfg: CouplingConfig, dt_s: float) -> Schedule:
    k = cfg.coupling.exchange_every
    per_row = max(k, int(round(cfg.run.output_interval_s / (dt_s * k))) * k)
    row_dt = per_row * dt_s
    # as many rows as output intervals in the duration: a row is a whole number of substeps, so
    # the simulated time differs from duration_s by at most half a substep per row
    n_rows = max(1, int(round(cfg.run.duration_s / cfg.run.output_interval_s)))

    def every(interval):
        return None if interval is None else max(1, int(round(interval / row_dt)))

    gif = every(cfg.output.gif_every_s) if cfg.output.gif else None
    return Schedule(per_row, n_rows, every(cfg.output.vtk_interval_s), gif,
                    every(cfg.checkpoint.interval_s))


class CoupledRun:
    def __init__(self, cfg, cfg_dir, model, mech_raw, out: Path, quiet=False, t_start=None):
        self.cfg, self.cfg_dir, self.model, self.mech_raw = cfg, cfg_dir, model, mech_raw
        self.out = Path(out)
        self._gif = None                     # the GIF recorder while the loop runs
        self.quiet = quiet
        self.t_start = time.perf_counter() if t_start is None else t_start

    # ---------------------------------------------------------------- set-up
    def _setup(self, resume_from):
        import mechanism as mech
        import taichi_dem as td

        cfg = self.cfg
        kw = {}
        if cfg.run.cpu_threads is not None:
            kw["cpu_max_num_threads"] = cfg.run.cpu_threads
        td.init(cfg.run.arch, cfg.run.precision, **kw)
        self.td, self.mech = td, mech
        stepper = mech.Stepper(self.model)
        self.front = FrontEnd(mech, stepper)
        pose0 = self.front.pose()
        width = cfg.bucket.inner_width_m or float(self.model.cfg.bucket.inner_width_m)
        self.geo: BucketGeometry = default_bucket(cfg.bucket, width,
                                                  tuple(self.model.cfg.bucket.teeth_local_m))
        world0 = to_world(self.geo.vertices_m, pose0.x_m, pose0.y_m, pose0.angle_rad)
        tip0 = to_world(self.geo.tip_m[None], pose0.x_m, pose0.y_m, pose0.angle_rad)[0]
        heel0 = to_world(np.zeros((1, 2)) + self.geo.inner_polygon_m[0], pose0.x_m, pose0.y_m,
                         pose0.angle_rad)[0]
        forward_x = float(np.sign(tip0[0] - heel0[0]) or -1.0)
        spec = bedmod.place_bed(cfg, float(world0[:, 1].min()), float(tip0[0]), forward_x, width)
        self._tip0 = tip0
        t0 = time.perf_counter()
        self.bed = bedmod.get_bed(td, spec, cfg.bed.cache_dir)
        self.bed_wall_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        if resume_from is None:
            try:
                sim, body = self._build_dem(self.bed.sim_path, spec, pose0)
            except (ValueError, KeyError, OSError) as exc:
                if self.bed.generated:
                    raise
                # a cache entry the engine can no longer read (format change): make it again
                log.warning("bed: cached %s unreadable (%s); generating it again", self.bed.folder, exc)
                shutil.rmtree(self.bed.folder, ignore_errors=True)
                self.bed = bedmod.get_bed(td, spec, cfg.bed.cache_dir)
                self.bed_wall_s = time.perf_counter() - t0
                sim, body = self._build_dem(self.bed.sim_path, spec, pose0)
            self._check_clear(sim, pose0)
        else:
            sim, body = self._load_dem(ckpt.dem_path(resume_from))
        self.sim_build_s = time.perf_counter() - t0
        self.sim, self.body = sim, body
        self._rebuilds0 = (sim.rebuilds, sim.wall_rebuilds)   # the bed's own, before the run
        self.dem = BucketBody(sim, body)
        self.masses = sim.masses()
        self.radii = sim.radii()
        self.n_discs = len(self.masses)
        self.loop = CoupledLoop(self.front, self.dem, cfg.coupling.exchange_every)
        self.sched = make_schedule(cfg, float(sim.dt))
        self.pose0, self.spec = pose0, spec
        # the operating cycle after the fill: rope-rate setpoints applied once per output row
        self.schedule = OperatingSchedule(cfg.schedule.phases, self.sched.substeps_per_row * float(sim.dt))

    def _build_dem(self, bed_sim_path, spec, pose0: Pose):
        """The settled bed (with its contact history) plus the bucket as a kinematic body."""
        td = self.td
        sim = td.Simulation.load(str(bed_sim_path))
        body = sim.add_body(vertices=self.geo.vertices_m, segments=self.geo.segments,
                            tags=list(self.geo.tags))
        # damping/friction dissipation and the bucket's work, accumulated inside the substep kernel
        sim.track_energy = bool(self.cfg.output.bed_energy)
        body.set_pose(pose0.x_m, pose0.y_m, pose0.angle_rad, pose0.vx_m_s, pose0.vy_m_s,
                      pose0.omega_rad_s)
        return sim, body

    def _check_clear(self, sim, pose0: Pose):
        """Refuse to start with discs already overlapping the bucket (the bed sits too high)."""
        x, r = sim.positions(), sim.radii()
        segs = to_world(self.geo.vertices_m, pose0.x_m, pose0.y_m, pose0.angle_rad)[self.geo.segments]
        lo, hi = segs.reshape(-1, 2).min(axis=0) - r.max(), segs.reshape(-1, 2).max(axis=0) + r.max()
        near = np.nonzero(np.all((x >= lo) & (x <= hi), axis=1))[0]
        if not len(near):
            return
        a, b = segs[:, 0], segs[:, 1]
        e = b - a
        p = x[near][:, None, :]
        u = np.clip(np.sum((p - a) * e, axis=2) / np.sum(e * e, axis=1), 0.0, 1.0)
        d = np.linalg.norm(a + u[..., None] * e - p, axis=2).min(axis=1)
        ov = r[near] - d
        if ov.max() > 0:
            i = int(near[np.argmax(ov)])
            raise ConfigError([f"bed.surface_gap_m: disc {i} at {x[i].round(3).tolist()} overlaps the "
                               f"bucket by {ov.max():.3g} m at t = 0; raise bed.surface_gap_m"])

    def _load_dem(self, path):
        sim = self.td.Simulation.load(path)
        bodies = [b for b in getattr(sim, "bodies", []) if not getattr(b, "static", False)]
        if not bodies:
            raise RuntimeError(f"checkpoint {path}: the DEM state holds no bucket body")
        return sim, bodies[-1]

    # ---------------------------------------------------------------- helpers
    def _payload(self, positions, pose: Pose):
        return payload(positions, self.masses, self.geo, pose.x_m, pose.y_m, pose.angle_rad)

    def _row(self, positions) -> dict:
        loop, geo = self.loop, self.geo
        pose = loop.mech.pose()
        w = loop.last_wrench
        m_kg, n_in = self._payload(positions, pose)
        tip = to_world(geo.tip_m[None], pose.x_m, pose.y_m, pose.angle_rad)[0]
        row = loop.mech.row(w)            # the mechanism at this instant, under the last wrench
        row.update(cutting_fx_N=w.teeth_fx_N, cutting_fy_N=w.teeth_fy_N, bucket_fx_N=w.fx_N,
                   bucket_fy_N=w.fy_N, bucket_moment_Nm=w.moment_Nm, payload_kg=m_kg,
                   fill_m3=m_kg / self.bed.bulk_density_kg_m3,
                   cutting_resistance_N=math.hypot(w.teeth_fx_N, w.teeth_fy_N),
                   cutting_moment_Nm=w.teeth_moment_Nm, payload_discs=float(n_in),
                   tip_x_m=float(tip[0]), tip_y_m=float(tip[1]), dem_substep=float(loop.c.substeps),
                   max_overlap_ratio=bedmod.max_overlap_ratio(positions, self.radii,
                                                              self._segments_world(pose)),
                   **self._outside_contacts(positions, pose))
        if self.sim.track_energy:
            # the bed's energy ledger (taichi_dem Simulation.energies), J; the bucket is the last body
            e = self.sim.energies()
            row.update(bed_kinetic_J=e["kinetic_J"], bed_potential_J=e["gravity_potential_J"],
                       bed_elastic_J=e["elastic_J"], bed_dissipated_J=e["dissipated_J"],
                       bucket_work_on_bed_J=e["body_work_J"][-1])
        return row

    def _outside_contacts(self, positions, pose: Pose) -> dict:
        """Columns ``outside_contact_discs`` and ``outside_contact_kg``: discs touching a bucket segment
        (distance to it < radius) whose centres lie outside the payload region, and their mass: the bed
        under the bucket, or discs lodged on its outside or teeth (carried, not counted as payload)."""
        none = dict(outside_contact_discs=0.0, outside_contact_kg=0.0)
        segs = to_world(self.geo.vertices_m, pose.x_m, pose.y_m, pose.angle_rad)[self.geo.segments]
        r_max = float(self.radii.max())
        lo, hi = segs.reshape(-1, 2).min(axis=0) - r_max, segs.reshape(-1, 2).max(axis=0) + r_max
        near = np.nonzero(np.all((positions >= lo) & (positions <= hi), axis=1))[0]
        if not len(near):
            return none
        a, b = segs[:, 0], segs[:, 1]
        e = b - a
        p = positions[near][:, None, :]
        u = np.clip(np.sum((p - a) * e, axis=2) / np.sum(e * e, axis=1), 0.0, 1.0)
        d = np.linalg.norm(a + u[..., None] * e - p, axis=2).min(axis=1)   # distance to the nearest segment, m
        touch = near[d < self.radii[near]]
        if not len(touch):
            return none
        local = to_local(positions[touch], pose.x_m, pose.y_m, pose.angle_rad)
        out = touch[~points_in_polygon(local, self.geo.inner_polygon_m)]
        return dict(outside_contact_discs=float(len(out)), outside_contact_kg=float(self.masses[out].sum()))

    def _apply_schedule(self, t_s: float, fill_m3: float) -> None:
        """Start the schedule phases due at this output row and set the prescribed accelerations
        for the next row interval (coupling.schedule); nothing before the first phase starts."""
        st = self.front.state
        acc = self.schedule.update(t_s, fill_m3 / self.geo.capacity_m3,
                                   (st.r4_dot_m_s, st.r6_dot_m_s, st.omega5_rad_s))
        if acc is not None:
            self.front.stepper.set_prescribed_accelerations(*acc)

    def _segments_world(self, pose: Pose) -> np.ndarray:
        """(S, 2, 2) end points of the bed walls and the bucket's segments, world frame."""
        walls = np.array(bedmod.bed_walls(self.spec), dtype=float)
        bucket = to_world(self.geo.vertices_m, pose.x_m, pose.y_m, pose.angle_rad)[self.geo.segments]
        return np.concatenate([walls, bucket])

    def _rope_lines(self, pose: Pose):
        """Hoist rope (boom point -> hoist hitch H), drag rope (fairlead -> drag hitch D) and the
        rigging link R5 (D -> H) that carries the bucket.

        The R5 frame has its origin at D, u along R5 (D -> H); the bucket frame sits at
        ``bucket.origin_local_m`` in it, turned by ``bucket.angle_offset_deg``."""
        m = self.model
        th5 = pose.angle_rad - m.bucket_angle_offset_rad
        c, s = math.cos(th5), math.sin(th5)
        ox, oy = m.cfg.bucket.origin_local_m
        d = np.array([pose.x_m - (c * ox - s * oy), pose.y_m - (s * ox + c * oy)])
        h = d + m.r5_m * np.array([c, s])
        return [(np.asarray(m.boom_point_m, float), h), (np.asarray(m.fairlead_m, float), d), (d, h)]

    def _contact_force(self):
        return self.sim.contact_force_magnitudes()

    # ---------------------------------------------------------------- outputs
    def _write_inputs(self):
        self.out.mkdir(parents=True, exist_ok=True)
        resolved = resolved_dict(self.cfg, self.cfg_dir)
        resolved["bucket"]["inner_width_m"] = self.geo.inner_width_m
        text = ("# every value of the coupled run after defaults and --set overrides\n"
                + yaml.safe_dump(resolved, sort_keys=False))
        atomic_write_text(self.out / "mechanism.resolved.yaml",
                          "# the mechanism config after mechanism.overrides\n"
                          + yaml.safe_dump(self.mech_raw, sort_keys=False))
        atomic_write_text(self.out / "config.resolved.yaml", text)
        a = self.bed.arrays()
        p0 = self.pose0
        atomic_savez(self.out / "bed_initial.npz", x_m=a["x_m"], radius_m=a["radius_m"],
                     bucket_vertices_m=self.geo.outline_m(), teeth_vertices_m=self.geo.teeth_polygon_m,
                     inner_polygon_m=self.geo.inner_polygon_m,
                     bucket_pose0=np.array([p0.x_m, p0.y_m, p0.angle_rad]),
                     bed_box_m=np.array([self.spec.x_min_m, self.spec.floor_y_m, self.spec.x_max_m,
                                         self.bed.surface_y_m]))

    def _open_gif(self, resume_at_s=None):
        """The GIF recorder; its frames are spooled to ``gif_spool/`` so that ``--resume`` keeps the
        frames drawn before the checkpoint (the spool is removed once the GIF is written)."""
        if not self.cfg.output.gif:
            return None
        try:
            from .animation import GifRecorder
        except ImportError as exc:
            log.warning("GIF skipped: coupling.animation is not available (%s)", exc)
            return None
        o = self.cfg.output
        return GifRecorder(self.out / "cutting.gif", fps=o.gif_fps, every_s=o.gif_every_s,
                           width_px=o.gif_width_px, spool_dir=self.out / "gif_spool",
                           resume_at_s=resume_at_s)

    def _gif_frame(self, gif, positions):
        pose = self.loop.mech.pose()
        if self.cfg.output.gif_colour == "speed":
            v = self.sim.velocities()
            colour, label = np.hypot(v[:, 0], v[:, 1]), "speed (m/s)"
        else:
            colour, label = self._contact_force() / 1e3, "contact force (kN)"
        w = self.loop.last_wrench
        gif.add_frame(self.loop.c.t_s, positions, self.radii, colour, label,
                      to_world(self.geo.outline_m(), pose.x_m, pose.y_m, pose.angle_rad),
                      to_world(self.geo.teeth_polygon_m, pose.x_m, pose.y_m, pose.angle_rad),
                      self._rope_lines(pose), math.hypot(w.teeth_fx_N, w.teeth_fy_N))

    def _vtk(self, index, positions):
        if self._vtk_write is None:
            return
        (self.out / "vtk").mkdir(exist_ok=True)
        self._vtk_write(self.out / "vtk" / f"discs_{index:06d}", positions, self.radii,
                        self.sim.velocities(), self._contact_force())

    def _checkpoint(self, row_index: int, rec: Recorder):
        if self._gif is not None:
            self._gif.flush()               # the spool must hold every frame up to this checkpoint
        rec.write_csv(self.out / "timeseries.csv")
        state = dict(physics_digest=physics_digest(self.cfg), row_index=row_index,
                     loop=self.loop.state_dict(), recorder=rec.state_dict(),
                     schedule=self.schedule.state_dict(),
                     seed=self.cfg.run.seed,      # the only random draws are the (cached) bed's
                     jit_compile_s=self.jit_compile_s, dem_ms_per_substep=self.dem_ms,
                     wall_before_s=self.wall_before_s + (time.perf_counter() - self.t_start))
        ckpt.save(self.out / "checkpoint", self.loop.c.substeps, self.sim, state)

    # ---------------------------------------------------------------- main loop
    def execute(self, resume_from=None) -> int:
        self.out.mkdir(parents=True, exist_ok=True)
        summary_path = self.out / "summary.json"
        if summary_path.exists():
            summary_path.unlink()           # a stale summary would mark this folder complete
        rec = Recorder()
        row_index = 0
        self.wall_before_s = 0.0
        self.jit_compile_s = float("nan")
        self.dem_ms = float("nan")
        try:
            self._setup(resume_from)
            if resume_from is None:
                shutil.rmtree(self.out / "checkpoint", ignore_errors=True)
                shutil.rmtree(self.out / "gif_spool", ignore_errors=True)
                (self.out / "timeseries.csv").unlink(missing_ok=True)
            else:
                st = ckpt.load_state(resume_from)
                self.loop.load_state_dict(st["loop"])
                self.schedule.load_state_dict(st.get("schedule"))
                rec = Recorder.from_state_dict(st["recorder"])
                row_index = int(st["row_index"])
                self.jit_compile_s = float(st["jit_compile_s"])
                self.dem_ms = float(st["dem_ms_per_substep"])
                self.wall_before_s = float(st["wall_before_s"])
                log.info("resuming at t = %.4f s (row %d)", self.loop.c.t_s, row_index)
            self._write_inputs()
            try:
                from .vtk_out import write_snapshot
                self._vtk_write = write_snapshot
            except ImportError as exc:
                self._vtk_write = None
                if self.sched.rows_per_vtk:
                    log.warning("VTK skipped: coupling.vtk_out is not available (%s)", exc)
            gif = self._gif = self._open_gif(self.loop.c.t_s if resume_from is not None else None)
            self._loop(rec, row_index, gif, resume_from is not None)
            if gif is not None:
                t0 = time.perf_counter()
                gif.close()
                self.out_wall["gif_s"] += time.perf_counter() - t0
                self.out_wall["gif_render_cpu_s"] = float(getattr(gif, "render_cpu_s_total", 0.0)
                                                          + getattr(gif, "encode_cpu_s", 0.0))
                self.out_wall["gif_frames"] = int(getattr(gif, "n_frames", 0))
            rec.write_csv(self.out / "timeseries.csv")
            bad = rec.nonfinite()
            if bad:
                raise FloatingPointError(f"non-finite values in columns {bad}")
            summary = self._summary(rec, "ok")
            atomic_write_json(summary_path, summary)
            plots = self._plots()
            if plots:
                summary["plots"] = [p.name for p in plots]
                atomic_write_json(summary_path, summary)
            self._report(summary)
            return 0
        except KeyboardInterrupt:
            log.warning("interrupted; resume with --resume (from the last checkpoint)")
            raise
        except Exception as exc:                   # a failed run says why, then exits 1
            log.error("run failed: %s: %s", type(exc).__name__, exc)
            if len(rec):
                rec.write_csv(self.out / "timeseries.csv")
            try:
                s = self._summary(rec, "failed") if hasattr(self, "loop") else {"status": "failed"}
            except Exception:
                s = {"status": "failed"}
            s["error"] = f"{type(exc).__name__}: {exc}"
            atomic_write_json(summary_path, s)
            if os.environ.get("COUPLING_RAISE"):
                raise
            return 1

    def _loop(self, rec: Recorder, row_index: int, gif, resumed: bool):
        sched, loop = self.sched, self.loop
        n_particles = self.n_discs
        self.out_wall = dict(rows_s=0.0, vtk_s=0.0, gif_s=0.0, checkpoint_s=0.0)
        if row_index == 0 and not resumed:
            self._apply_schedule(self.front.state.t_s, 0.0)         # a phase may start at t = 0
        elif len(rec):                                              # resumed: the rates of its last row
            self._apply_schedule(float(rec.column("t_s")[-1]), float(rec.column("fill_m3")[-1]))
        # JIT: the first exchange block compiles the stepping, pose and wrench kernels
        if row_index == 0 and not resumed:
            t0 = time.perf_counter()
            loop.advance(loop.k)
            first = time.perf_counter() - t0
            self.jit_compile_s = first + self.sim_build_s
            done_in_row = loop.k
        else:
            done_in_row = 0
        bar = _progress(self.cfg.run.duration_s, self.quiet, loop.c.t_s)
        wall0, steps0 = loop.c.wall_loop_s, loop.c.substeps
        cpu_t0, wall_t0 = time.process_time(), time.perf_counter()
        try:
            for i in range(row_index, sched.n_rows):
                loop.advance(sched.substeps_per_row - done_in_row)
                done_in_row = 0
                t0 = time.perf_counter()
                positions = self.sim.positions()
                row = self._row(positions)
                self._apply_schedule(row["t_s"], row["fill_m3"])     # phases due now, rates to the next row
                row["schedule_phase"] = float(self.schedule.active)
                rec.append(row)
                n = i + 1
                t1 = time.perf_counter()
                if sched.rows_per_vtk and n % sched.rows_per_vtk == 0:
                    self._vtk(n, positions)
                t2 = time.perf_counter()
                if gif is not None and sched.rows_per_gif and (n - 1) % sched.rows_per_gif == 0:
                    self._gif_frame(gif, positions)
                t3 = time.perf_counter()
                if sched.rows_per_ckpt and n % sched.rows_per_ckpt == 0 and n < sched.n_rows:
                    self._checkpoint(n, rec)
                t4 = time.perf_counter()
                self.out_wall["rows_s"] += t1 - t0
                self.out_wall["vtk_s"] += t2 - t1
                self.out_wall["gif_s"] += t3 - t2
                self.out_wall["checkpoint_s"] += t4 - t3
                if bar is not None:
                    dw = loop.c.wall_loop_s - wall0
                    rate = n_particles * (loop.c.substeps - steps0) / dw if dw > 0 else 0.0
                    bar.set_postfix_str(f"{rate / 1e6:.2f} M particle-steps/s", refresh=False)
                    bar.update(loop.c.t_s - bar.n)
        finally:
            if bar is not None:
                bar.close()
            # how much of the machine the loop had: 2.0 = both of 2 cores busy (a shared machine
            # shows less, and its timings with it)
            dw = time.perf_counter() - wall_t0
            self.loop_cpu_per_wall = (time.process_time() - cpu_t0) / dw if dw > 0 else None
        # DEM alone, for the coupling overhead: the same simulation stepped in one call with the
        # bucket held at its last pose, after every result is recorded
        n_probe = self.cfg.coupling.overhead_probe_substeps
        if n_probe > 0:
            try:
                p = loop.mech.pose()
                self.dem.set_pose(Pose(p.x_m, p.y_m, p.angle_rad))
                self.sim.step(1)
                t0 = time.perf_counter()
                self.sim.step(n_probe)
                self.dem_ms = 1e3 * (time.perf_counter() - t0) / n_probe
            except Exception as exc:     # a reference timing only: never lose a finished run to it
                log.warning("DEM-alone probe failed (%s: %s)", type(exc).__name__, exc)

    def _plots(self):
        if not self.cfg.output.plots:
            return []
        try:
            from .plots import plot_run
        except ImportError as exc:
            log.warning("plots skipped: coupling.plots is not available (%s)", exc)
            return []
        try:
            return list(plot_run(self.out))
        except Exception as exc:  # plots are redrawable from the run folder; never lose a run
            log.warning("plots failed (%s: %s); redraw with coupling.plots.plot_run", type(exc).__name__, exc)
            return []

    # ---------------------------------------------------------------- summary
    def _summary(self, rec: Recorder, status: str) -> dict:
        c = self.loop.c
        a = rec.as_arrays() if len(rec) else {}
        t = a.get("t_s", np.zeros(0))
        peaks = {}
        for col, v in a.items():
            if (col.endswith("_N") or col.endswith("_Nm")) and len(v):
                i = int(np.argmax(np.abs(v)))
                peaks[col] = {"value": float(v[i]), "t_s": float(t[i]) if len(t) else None}
        payload_kg = float(a["payload_kg"][-1]) if "payload_kg" in a and len(t) else 0.0
        bulk = self.bed.bulk_density_kg_m3
        bank_m3 = payload_kg / bulk                   # bank volume: payload at the bed's in-situ density
        energy = c.hoist_energy_J + c.drag_energy_J
        fill_time = None
        if payload_kg > 0:
            pk = a["payload_kg"]
            fill_time = float(t[int(np.argmax(pk >= 0.9 * pk.max()))])
        cut = a.get("cutting_resistance_N", np.zeros(0))
        wall_loop = c.wall_loop_s
        coupled_ms = 1e3 * wall_loop / c.substeps if c.substeps else float("nan")
        dem_ms = 1e3 * c.wall_dem_s / c.substeps if c.substeps else float("nan")
        wall = self.wall_before_s + (time.perf_counter() - self.t_start)
        s = {
            "status": status,
            "n_discs": self.n_discs,
            "disc_radius_m": self.cfg.bed.disc_radius_m,
            "dt_s": float(self.sim.dt),
            "substeps": c.substeps,
            "mechanism_steps": c.mech_steps,
            "exchange_every": self.loop.k,
            "simulated_time_s": c.t_s,
            "wall_time_s": wall,
            "jit_compile_s": self.jit_compile_s,
            "bed_wall_s": self.bed_wall_s,
            "bed_generated": self.bed.generated,
            # the DEM's own stepping inside the coupled loop (same substeps, same moment), and the
            # coupled loop per substep; the overhead is the exchange plus the mechanism step
            "dem_ms_per_substep": dem_ms,
            "coupled_ms_per_substep": coupled_ms,
            "coupling_overhead_fraction": coupled_ms / dem_ms - 1.0 if dem_ms > 0 else None,
            "dem_alone_probe_ms_per_substep": self.dem_ms,
            "loop_exchange_ms_per_substep": 1e3 * c.wall_exchange_s / max(c.substeps, 1),
            "loop_mechanism_ms_per_step": 1e3 * c.wall_mech_s / max(c.mech_steps, 1),
            "loop_cpu_per_wall": getattr(self, "loop_cpu_per_wall", None),
            "dem_threads_pinned": len(self.td.thread_pinning()),
            # neighbour-list work in this run (since its start or resume): full rebuilds (a disc
            # moved half the skin) and wall-table-only ones (the bucket moved half the skin)
            "dem_rebuilds": int(self.sim.rebuilds - self._rebuilds0[0]),
            "dem_wall_rebuilds": int(self.sim.wall_rebuilds - self._rebuilds0[1]),
            "output_wall_s": dict(getattr(self, "out_wall", {})),
            # GIF cost against the coupled loop: time it held the run, and its CPU time
            # (rendering runs in a background thread, so on a loaded machine both matter)
            "gif_fraction_of_loop": (getattr(self, "out_wall", {}).get("gif_s", 0.0) / wall_loop
                                     if wall_loop > 0 else None),
            "gif_cpu_fraction_of_loop": (getattr(self, "out_wall", {}).get("gif_render_cpu_s", 0.0)
                                         / wall_loop if wall_loop > 0 else None),
            "particle_steps_per_s": self.n_discs * c.substeps / wall_loop if wall_loop > 0 else 0.0,
            "final_payload_kg": payload_kg,
            "final_fill_m3": bank_m3,
            "bucket_capacity_m3": self.geo.capacity_m3,
            "fill_factor": bank_m3 / self.geo.capacity_m3,
            "fill_time_s": fill_time,
            "bed_bulk_density_kg_m3": bulk,
            "hoist_energy_J": c.hoist_energy_J,
            "drag_energy_J": c.drag_energy_J,
            "hoist_net_energy_J": c.hoist_net_energy_J,
            "drag_net_energy_J": c.drag_net_energy_J,
            "specific_energy_kWh_per_bcm": (energy / J_PER_KWH / bank_m3) if bank_m3 > 0 else None,
            "mean_cutting_resistance_N": (c.cutting_impulse_Ns / c.engaged_time_s
                                          if c.engaged_time_s > 0 else 0.0),
            # the largest of any substep's exchange (the output rows sample it)
            "peak_cutting_resistance_N": max(c.cutting_peak_N, float(cut.max()) if len(cut) else 0.0),
            "teeth_engaged_time_s": c.engaged_time_s,
            "max_overlap_ratio": float(a["max_overlap_ratio"].max()) if "max_overlap_ratio" in a and len(t) else None,
            "bed_surface_y_m": self.bed.surface_y_m,
            "initial_tip_m": self._tip0.tolist(),
            "peaks": peaks,
            "schedule": self.schedule.summary(),
            "geometry": self.model.resolved_geometry(),
        }
        for k, v in list(s.items()):
            if isinstance(v, float) and not math.isfinite(v):
                s[k] = None
        for col in ("hoist_tension_N", "drag_tension_N"):
            if col in a and len(t):
                s[f"min_{col}"] = float(a[col].min())
        if status == "ok" and len(rec):
            w = float(a["payload_kg"][-1]) * G if "payload_kg" in a else 0.0
            s["final_hoist_tension_N"] = float(a["hoist_tension_N"][-1]) if "hoist_tension_N" in a else None
            s["final_payload_weight_N"] = w
        return s

    def _report(self, s: dict):
        for col in ("hoist_tension_N", "drag_tension_N"):
            v = s.get(f"min_{col}")
            if v is not None and v < 0:
                log.warning("%s went negative (%.0f N): a rigid rope would be pushing; the prescribed "
                            "path presses the bucket into the bank harder than it weighs", col, v)
        if self.quiet:
            return
        log.info("done: %d discs, %.3f s simulated in %.1f s wall (JIT %.1f s); %.2f M particle-steps/s; "
                 "coupling overhead %.1f %%", s["n_discs"], s["simulated_time_s"], s["wall_time_s"],
                 s["jit_compile_s"], s["particle_steps_per_s"] / 1e6,
                 100 * (s["coupling_overhead_fraction"] or 0.0))
        log.info("payload %.0f kg (fill factor %.2f), peak cutting resistance %.1f kN -> %s",
                 s["final_payload_kg"], s["fill_factor"], s["peak_cutting_resistance_N"] / 1e3, self.out)


def _progress(total_s: float, quiet: bool, start_s: float):
    if quiet:
        return None
    from tqdm import tqdm
    bar = tqdm(total=total_s, initial=start_s, unit="sim s", dynamic_ncols=True, file=sys.stderr,
               bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s simulated [{elapsed}<{remaining}{postfix}]")
    return bar


if __name__ == "__main__":
    sys.exit(main())
