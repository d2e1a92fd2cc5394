"""One coupled run from set-up to ``summary.json``: the world built in memory
(:func:`~coupling.core.world.build_world`), then the row loop (the exchange loop advanced one
output row at a time, a row recorded, the operating schedule applied, VTK/GIF/checkpoint when
due), the DEM-alone probe, and the result (:class:`~coupling.core.result.RunResult`).

Exit statuses of :meth:`CoupledSession.execute`: 0 done, 1 failed (a ``summary.json`` with
``status`` "failed" says why), 128 + signal stopped at a row's end (a checkpoint there).  A
ConfigError found at set-up is raised with the run folder untouched.
"""
from __future__ import annotations

import logging
import math
import os
import sys
import time
from pathlib import Path

from coupling.core.config import ConfigError, physics_digest
from coupling.core.resolution_rule import resolution_warning
from coupling.core.result import RunResult, Timings
from coupling.core.outputs import RunOutputs
from coupling.core.schedule import TriggerInputs
from coupling.core.world import World, build_world, is_physical, paper_model
from coupling.core.stop import StopOnSignal
from coupling.io import checkpoint as ckpt
from coupling.io.gif import render_gif
from coupling.io.recorder import Recorder
from mechanism import Pose

log = logging.getLogger("coupling.run")

class CoupledSession:
    """A coupled run of ``cfg`` (its folder ``cfg_dir``) with the mechanism ``model`` (from the
    mapping ``mech_raw``) into ``outputs``."""

    def __init__(self, cfg, cfg_dir, model, mech_raw: dict, outputs: RunOutputs, *, quiet=False,
                 t_start: float | None = None, stop: StopOnSignal | None = None):
        self.cfg, self.cfg_dir, self.model, self.mech_raw = cfg, cfg_dir, model, mech_raw
        self.outputs = outputs
        self.quiet = quiet
        self.t_start = time.perf_counter() if t_start is None else t_start
        self.bonds_at_end: int | None = None    # intact contact bonds when the last row was recorded
        self.stop = stop if stop is not None else StopOnSignal()   # (not entered: never set)
        self.world: World | None = None          # set up by execute
        self.rec = Recorder()
        self.timings = Timings()
        self.stopped_at_s: float | None = None   # where a stop wrote its checkpoint

    # ---------------------------------------------------------------- the run
    def execute(self, resume_from: Path | None = None) -> int:
        """Set up in memory, then write: a configuration refused at set-up (ConfigError, raised)
        leaves the run folder as it was.  Returns the exit status (0, 1, or 130/143 stopped)."""
        out, row_index = self.outputs, 0
        try:
            w = self.world = build_world(self.cfg, self.model, resume_from)
            self.timings.bed_wall_s, self.timings.dem_build_s = w.bed_wall_s, w.dem_build_s
            st = ckpt.load_state(resume_from) if resume_from is not None else None
            out.claim(resumed=resume_from is not None)
            if st is not None:
                row_index = self._restore(st)
            out.write_inputs(self.cfg, self.cfg_dir, self.mech_raw, w)
            gif = out.open_gif(self.cfg, w.loop.c.t_s if resume_from is not None else None)
            self._rows(row_index, gif, resume_from is not None)
            self.bonds_at_end = w.sim.bond_count()     # before the probe steps the bed on
            self._probe_dem_alone()
            if gif is not None:     # drawn after the loop, from the frames it saved
                t0 = time.perf_counter()
                r = render_gif(out.out) if gif.n_frames else None
                ow = self.timings.output_wall_s
                ow["gif_render_s"] = time.perf_counter() - t0
                ow["gif_render_cpu_s"] = r.render_cpu_s if r else 0.0
                ow["gif_write_cpu_s"] = gif.write_cpu_s
                ow["gif_frames"] = gif.n_frames
            self.rec.write_csv(out.out / "timeseries.csv")
            bad = self.rec.nonfinite()
            if bad:
                raise FloatingPointError(f"non-finite values in columns {bad}")
            summary = self.result("ok").summary()
            out.write_summary(summary)
            plots = out.plots(self.cfg.output.plots)
            if plots:
                summary["plots"] = [p.name for p in plots]
                out.write_summary(summary)
            self._report(summary)
            return 0
        except ConfigError:
            if out.wrote:
                raise RuntimeError("a configuration error after the run started writing") from None
            raise
        except KeyboardInterrupt:
            if not out.wrote:
                raise                      # during set-up: nothing written (the CLI tidies up)
            at = (f"checkpoint written at t = {self.stopped_at_s:.4f} s" if self.stopped_at_s is not None
                  else "its last checkpoint stands")
            log.warning("stopped by %s (%s); continue with --resume", self.stop.name, at)
            return self.stop.exit_code
        except Exception as exc:                   # a failed run says why, then exits 1
            log.error("run failed: %s: %s", type(exc).__name__, exc)
            if not out.wrote:
                out.claim(resumed=resume_from is not None)
            if len(self.rec):
                self.rec.write_csv(out.out / "timeseries.csv")
            try:
                s = self.result("failed").summary() if self.world is not None else {"status": "failed"}
            except Exception:
                s = {"status": "failed"}
            s["error"] = f"{type(exc).__name__}: {exc}"
            out.write_summary(s)
            if os.environ.get("COUPLING_RAISE"):
                raise
            return 1

    def _restore(self, st: dict) -> int:
        """Continue from the checkpoint state ``st``; returns the rows already written."""
        w, tm = self.world, self.timings
        w.loop.load_state_dict(st["loop"])
        w.schedule.load_state_dict(st.get("schedule"))
        self.rec = Recorder.from_state_dict(st["recorder"])
        tm.jit_compile_s = float(st["jit_compile_s"])
        # the probe's time; checkpoints before its rename called it dem_ms_per_substep
        tm.dem_alone_probe_ms_per_substep = float(st.get("dem_alone_probe_ms_per_substep",
                                                         st.get("dem_ms_per_substep", float("nan"))))
        tm.wall_before_s = float(st["wall_before_s"])
        w.bonds0 = int(st.get("dem_bonds_made", w.bonds0))   # checkpoints before bonds: the count now
        log.info("resuming at t = %.4f s (row %d)", w.loop.c.t_s, int(st["row_index"]))
        return int(st["row_index"])

    def _rows(self, row_index: int, gif, resumed: bool) -> None:
        """Rows ``row_index`` .. the last: advance, record, schedule, outputs; a stop request
        writes a checkpoint at the row's end and raises KeyboardInterrupt."""
        w, rec, out, stop = self.world, self.rec, self.outputs, self.stop
        times, loop = w.times, w.loop
        ow = self.timings.output_wall_s
        ow.update(rows_s=0.0, vtk_s=0.0, gif_s=0.0, checkpoint_s=0.0)
        if row_index == 0 and not resumed:                       # a phase may start at t = 0
            self._apply_schedule(0, self._trigger_inputs(loop.mech.row(loop.last_wrench.total)))
        elif len(rec):                                            # resumed: the rates of its last row
            self._apply_schedule(row_index, self._trigger_inputs(rec.last_row()))
        stop.at_row_end = True          # SIGINT/SIGTERM from here: stop at the row's end
        done_in_row = 0
        if row_index == 0 and not resumed:
            # JIT: the first exchange block compiles the stepping, pose and wrench kernels
            t0 = time.perf_counter()
            loop.advance(loop.k)
            self.timings.jit_compile_s = time.perf_counter() - t0
            done_in_row = loop.k
        bar = _progress(self.cfg.run.duration_s, self.quiet, loop.c.t_s)
        wall0, steps0 = loop.c.wall_loop_s, loop.c.substeps
        cpu_t0, wall_t0 = time.process_time(), time.perf_counter()
        clock = time.perf_counter
        try:
            for i in range(row_index, times.n_rows):
                loop.advance(times.row_substeps(i) - done_in_row)
                done_in_row = 0
                t0 = clock()
                positions = w.sim.positions()
                row = self._row(positions)
                self._apply_schedule(i + 1, self._trigger_inputs(row))   # phases due now, rates to the next row
                row["schedule_phase"] = float(w.schedule.active)
                rec.append(row)
                n = i + 1
                t1 = clock()
                if times.vtk_due(n):
                    out.vtk(w, n, positions)
                t2 = clock()
                if gif is not None and times.gif_due(n):
                    out.gif_frame(gif, w, self.cfg.output.gif_colour, positions)
                t3 = clock()
                if times.checkpoint_due(n):
                    out.checkpoint(w, rec, self._checkpoint_state(n))
                if stop.signum is not None and n < times.n_rows:   # stopped: a checkpoint here
                    out.checkpoint(w, rec, self._checkpoint_state(n))
                    self.stopped_at_s = loop.c.t_s
                    raise KeyboardInterrupt(stop.name)
                t4 = clock()
                ow["rows_s"] += t1 - t0
                ow["vtk_s"] += t2 - t1
                ow["gif_s"] += t3 - t2
                ow["checkpoint_s"] += t4 - t3
                if bar is not None:
                    dw = loop.c.wall_loop_s - wall0
                    rate = w.n_discs * (loop.c.substeps - steps0) / dw if dw > 0 else 0.0
                    bar.set_postfix_str(f"{rate / 1e6:.2f} M particle-steps/s", refresh=False)
                    bar.update(loop.c.t_s - bar.n)
        finally:
            stop.at_row_end = False
            if bar is not None:
                bar.close()
            # how much of the machine the loop had: 2.0 = both of 2 cores busy (a shared machine
            # shows less, and its timings with it)
            dw = time.perf_counter() - wall_t0
            self.timings.loop_cpu_per_wall = (time.process_time() - cpu_t0) / dw if dw > 0 else None

    def _row(self, positions) -> dict:
        w = self.world
        loop = w.loop
        pose = loop.mech.pose()
        wrench = loop.last_wrench             # total and teeth (mechanism.Wrench, same point)
        front_row = loop.mech.row(wrench.total)   # the mechanism at this instant, under the last wrench
        energies = w.sim.energies() if w.sim.track_energy else None
        row = w.observables.row(front_row, wrench, positions, pose, loop.c.substeps, energies)
        row.setdefault("bucket_pitch_rad", row["bucket_angle_rad"])   # paper front end: the frame angle
        prev = self.rec.last_row() if len(self.rec) else None
        # drag distance: the tooth tip's path since the teeth first touched the bed (m), summed
        # chord by chord between output rows (a row is ~1 % of a bucket length at dig speeds)
        row["drag_distance_m"] = drag_distance(prev, row)
        row["bucket_lengths_dragged"] = row["drag_distance_m"] / w.geo.length_m
        return row

    def _trigger_inputs(self, row: dict) -> TriggerInputs:
        g = lambda k: float(row.get(k, float("nan")))      # noqa: E731
        return TriggerInputs(g("t_s"), g("fill_m3") / self.world.geo.capacity_m3 if "fill_m3" in row else 0.0,
                             g("bucket_x_m"), g("bucket_y_m"), g("hoist_tension_N"), g("drag_tension_N"))

    def _apply_schedule(self, next_row: int, inputs: TriggerInputs) -> None:
        """Start the schedule phases due at this output row; paper front end: set the prescribed
        accelerations for the next row interval, row ``next_row`` (0-based); physical: hand the
        front end the command ramp of the phase in force (coupling.core.schedule). Nothing before
        the first phase starts."""
        w = self.world
        times, schedule, front = w.times, w.schedule, w.front
        if schedule.channels == "commands":
            schedule.start_due(inputs, front.commands)
            r = schedule.ramp()
            if r is not None:
                front.ramp = r
            return
        # the next row's length, s: its whole substeps times dt (rows hold floor or ceil of I / dt)
        schedule.h = times.row_substeps(min(next_row, times.n_rows - 1)) * times.dt_s
        st = front.state
        acc = schedule.update(inputs, rates=(st.r4_dot_m_s, st.r6_dot_m_s, st.omega5_rad_s))
        if acc is not None:
            front.accelerations = acc          # an input of every following step

    def _probe_dem_alone(self) -> None:
        """DEM alone, for the coupling overhead: the same simulation stepped in one call with the
        bucket held at its last pose, after every result is recorded."""
        n_probe = self.cfg.coupling.overhead_probe_substeps
        if n_probe <= 0:
            return
        w = self.world
        try:
            p = w.loop.mech.pose()
            w.dem.set_pose(Pose(p.x_m, p.y_m, p.angle_rad))
            # warm both pair-pass launchers (one substep, and the fused run of four or more that a
            # long step() takes): the loop calls the first only, and the second's JIT compile would
            # otherwise be timed (the clump bench's probe read 41 ms per substep against 3.6 in the loop)
            w.sim.step(5)
            t0 = time.perf_counter()
            w.sim.step(n_probe)
            self.timings.dem_alone_probe_ms_per_substep = 1e3 * (time.perf_counter() - t0) / n_probe
        except Exception as exc:     # a reference timing only: never lose a finished run to it
            log.warning("DEM-alone probe failed (%s: %s)", type(exc).__name__, exc)

    def _checkpoint_state(self, row_index: int) -> dict:
        w, tm = self.world, self.timings
        return dict(physics_digest=physics_digest(self.cfg), row_index=row_index,
                    loop=w.loop.state_dict(), recorder=self.rec.state_dict(),
                    schedule=w.schedule.state_dict(),
                    seed=self.cfg.run.seed,      # the only random draws are the (cached) bed's
                    jit_compile_s=tm.jit_compile_s,
                    dem_alone_probe_ms_per_substep=tm.dem_alone_probe_ms_per_substep,
                    dem_bonds_made=int(w.bonds0),   # the bank's bonds when the run began, not at resume
                    wall_before_s=tm.wall_before_s + (time.perf_counter() - self.t_start))

    # ---------------------------------------------------------------- the result
    def result(self, status: str) -> RunResult:
        w = self.world
        sim = w.sim
        return RunResult(
            status=status, columns=self.rec.as_arrays() if len(self.rec) else {},
            counters=w.loop.c, timings=self.timings,
            wall_time_s=self.timings.wall_before_s + (time.perf_counter() - self.t_start),
            n_discs=w.n_discs, disc_radius_m=self.cfg.bed.disc_radius_m, dt_s=float(sim.dt),
            exchange_every=w.loop.k, bed_generated=w.bed.generated,
            bed_bulk_density_kg_m3=w.bed.bulk_density_kg_m3, bed_surface_y_m=w.bed.surface_y_m,
            bucket_capacity_m3=w.geo.capacity_m3, initial_tip_m=w.tip0_m.tolist(),
            gravity_m_s2=self.model.gravity_m_s2, dem_threads_pinned=len(w.td.thread_pinning()),
            dem_rebuilds=int(sim.rebuilds - w.rebuilds0[0]),
            dem_wall_rebuilds=int(sim.wall_rebuilds - w.rebuilds0[1]),
            schedule=w.schedule.summary(), geometry=paper_model(self.model).resolved_geometry(),
            front_end=self._front_end_summary(), bucket_length_m=w.geo.length_m,
            floor_angle_in_frame_rad=w.geo.floor_angle_in_frame_rad,
            initial_energies_J=(self.model.energies(self.model.initial_state())
                                if is_physical(self.model) else None),
            bed_contact=w.spec.contact_summary(), dem_bonds_made=int(w.bonds0),
            dem_bonds_left=int(sim.bond_count() if self.bonds_at_end is None else self.bonds_at_end))

    def _front_end_summary(self) -> dict:
        """What the front end was: its formulation and how the bucket's attitude was set."""
        m = self.model
        if is_physical(m):
            c = m.cfg
            return dict(formulation="physical", bucket_pitch="free (moment balance of ropes, weight and bed)",
                        dump_rope=c.dump_rope is not None, stable_dt_s=m.stable_dt_s(),
                        hoist_stall_pull_N=m.hoist_winch.stall_pull_N, drag_stall_pull_N=m.drag_winch.stall_pull_N)
        mc = m.cfg
        if mc.rigging.theta5_mode == "free":
            pitch = "free (rigging hangs on the rigid ropes)"
        elif mc.mode == "prescribed" and mc.prescribed.alpha5_rad_s2 == 0.0 and not self.cfg.schedule.phases:
            pitch = "held (prescribed: alpha5 = 0)"
        else:
            pitch = "prescribed"
        return dict(formulation="paper", mode=mc.mode, bucket_pitch=pitch)

    def _report(self, s: dict) -> None:
        for col in ("hoist_tension_N", "drag_tension_N"):
            v = s.get(f"min_{col}")
            if v is not None and v < 0:
                log.warning("%s went negative (%.0f N): a rigid rope would be pushing; the prescribed "
                            "path presses the bucket into the bank harder than it weighs", col, v)
        warn = resolution_warning(s.get("max_cut_depth_m"), s.get("cut_depth_in_diameters"))
        if warn:
            log.warning("%s", warn)
        if self.quiet:
            return
        log.info("done: %d discs, %.3f s simulated in %.1f s wall (JIT %.1f s, DEM build %.1f s); "
                 "%.2f M particle-steps/s; coupling overhead %.1f %%", s["n_discs"],
                 s["simulated_time_s"], s["wall_time_s"], s["jit_compile_s"] or 0.0,
                 s["dem_build_s"] or 0.0, s["particle_steps_per_s"] / 1e6,
                 100 * (s["coupling_overhead_fraction"] or 0.0))
        log.info("payload %.0f kg (fill factor %.2f), peak cutting resistance %.1f kN -> %s",
                 s["final_payload_kg"], s["fill_factor"], s["peak_cutting_resistance_N"] / 1e3, self.outputs.out)


def drag_distance(prev: dict | None, row: dict) -> float:
    """Tooth-tip path length since the first row whose teeth carry a force (m): the previous row's
    distance plus the chord |tip - tip_prev| once that has happened (0 before)."""
    if prev is None:
        return 0.0
    d = float(prev.get("drag_distance_m", 0.0))
    engaged = d > 0.0 or float(prev.get("cutting_resistance_N", 0.0)) > 0.0
    if not engaged:
        return 0.0
    return d + math.hypot(row["tip_x_m"] - float(prev["tip_x_m"]), row["tip_y_m"] - float(prev["tip_y_m"]))


def _progress(total_s: float, quiet: bool, start_s: float):
    if quiet:
        return None
    from tqdm import tqdm
    return tqdm(total=total_s, initial=start_s, unit="sim s", dynamic_ncols=True, file=sys.stderr,
                bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s simulated [{elapsed}<{remaining}{postfix}]")
