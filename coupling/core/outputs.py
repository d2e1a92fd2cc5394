"""What a coupled run writes into its folder (``--out``): the resolved configs, the initial bed,
VTK snapshots, GIF frames, checkpoints, plots and, last, ``summary.json`` (folder rules:
:mod:`coupling.io.run_folder`).  The writers themselves are in :mod:`coupling.io`; this is the
run's side of them."""
from __future__ import annotations

import logging
import math
import shutil
from pathlib import Path

import numpy as np
import yaml

from coupling.core.bucket import to_world
from coupling.core.config import resolved_dict
from coupling.io import checkpoint as ckpt
from coupling.io.files import atomic_savez, atomic_write_json, atomic_write_text
from coupling.io.gif import FrameWriter
from coupling.io.plots import plot_run
from coupling.io.recorder import Recorder
from coupling.io.run_folder import remove_outputs
from coupling.io.vtk import write_series, write_snapshot

log = logging.getLogger("coupling.run")


class RunOutputs:
    """The run folder ``out`` of one run; ``wrote`` tells whether anything was written to it yet
    (before that, a refused or interrupted run leaves the folder as it was)."""

    def __init__(self, out: Path, overwrite: bool = False):
        self.out = Path(out)
        self.overwrite = overwrite       # remove the earlier run's outputs once set up
        self.wrote = False

    @property
    def summary_path(self) -> Path:
        return self.out / "summary.json"

    def claim(self, resumed: bool) -> None:
        """The run folder becomes this run's: with --overwrite the earlier run's outputs go; a
        stale summary (it would mark the folder complete) goes; a new run starts without the
        old checkpoint, GIF frames and time series."""
        self.wrote = True
        if self.overwrite:
            gone = remove_outputs(self.out)
            if gone:
                log.info("--overwrite: removed the earlier run's %s from %s", ", ".join(gone), self.out)
        self.summary_path.unlink(missing_ok=True)
        if not resumed:
            shutil.rmtree(self.out / "checkpoint", ignore_errors=True)
            shutil.rmtree(self.out / "gif_frames", ignore_errors=True)
            (self.out / "timeseries.csv").unlink(missing_ok=True)

    def write_inputs(self, cfg, cfg_dir, mech_raw: dict, world) -> None:
        """``config.resolved.yaml``, ``mechanism.resolved.yaml`` and ``bed_initial.npz``."""
        self.out.mkdir(parents=True, exist_ok=True)
        geo, spec, bed, p0 = world.geo, world.spec, world.bed, world.pose0
        resolved = resolved_dict(cfg, cfg_dir)
        resolved["bucket"]["inner_width_m"] = geo.inner_width_m
        text = ("# every value of the coupled run after defaults and --set overrides\n"
                + yaml.safe_dump(resolved, sort_keys=False))
        atomic_write_text(self.out / "mechanism.resolved.yaml",
                          "# the mechanism config after mechanism.overrides\n"
                          + yaml.safe_dump(mech_raw, sort_keys=False))
        atomic_write_text(self.out / "config.resolved.yaml", text)
        a = bed.arrays()
        atomic_savez(self.out / "bed_initial.npz", x_m=a["x_m"], radius_m=a["radius_m"],
                     bucket_vertices_m=geo.outline_m(), teeth_vertices_m=geo.teeth_polygon_m,
                     inner_polygon_m=geo.inner_polygon_m,
                     bucket_pose0=np.array([p0.x_m, p0.y_m, p0.angle_rad]),
                     bed_box_m=np.array([spec.x_min_m, spec.floor_y_m, spec.x_max_m, bed.surface_y_m]))

    def open_gif(self, cfg, resume_at_s: float | None = None) -> FrameWriter | None:
        """The GIF frame writer (``gif_frames/``); on ``--resume`` it keeps the frames saved up to
        the checkpoint time. ``cutting.gif`` is rendered from them after the loop."""
        if not cfg.output.gif:
            return None
        o = cfg.output
        return FrameWriter(self.out, fps=o.gif_fps, width_px=o.gif_width_px, every_s=o.gif_every_s,
                           resume_at_s=resume_at_s)

    @staticmethod
    def gif_frame(gif: FrameWriter, world, colour_by: str, positions: np.ndarray) -> None:
        """One GIF frame: the discs coloured by speed or contact force, the bucket and the ropes."""
        loop, geo, sim = world.loop, world.geo, world.sim
        pose = loop.mech.pose()
        if colour_by == "speed":
            v = sim.velocities()
            colour, label = np.hypot(v[:, 0], v[:, 1]), "speed (m/s)"
        else:
            colour, label = sim.contact_force_magnitudes() / 1e3, "contact force (kN)"
        teeth = loop.last_wrench.teeth
        ropes = loop.mech.rope_lines()             # (p0, p1, slack)
        k = world.schedule.active
        phase = world.schedule.phases[k - 1].name if k else ""
        gif.add(loop.c.t_s, positions, world.observables.radii_m, colour, label,
                to_world(geo.outline_m(), pose.x_m, pose.y_m, pose.angle_rad),
                to_world(geo.teeth_polygon_m, pose.x_m, pose.y_m, pose.angle_rad),
                [(a, b) for a, b, _ in ropes], math.hypot(teeth.fx_N, teeth.fy_N),
                rope_slack=[bool(sl) for _, _, sl in ropes], phase=phase,
                pitch_rad=float(pose.angle_rad))

    def vtk(self, world, index: int, positions: np.ndarray) -> None:
        """Snapshot ``vtk/discs_<row>.vtu`` and the series ``vtk/discs.pvd`` of every snapshot so
        far (row n is at t = n x the row interval; a resumed run lists the earlier ones too)."""
        folder, sim = self.out / "vtk", world.sim
        write_snapshot(folder / f"discs_{index:06d}", positions, world.observables.radii_m,
                       sim.velocities(), sim.spins(), sim.contact_force_magnitudes())
        snaps = sorted(folder.glob("discs_*.vtu"))
        write_series(folder / "discs.pvd", [(world.times.row_time_s(int(f.stem.split("_")[1])), f)
                                            for f in snaps if int(f.stem.split("_")[1]) <= index])

    def checkpoint(self, world, rec: Recorder, state: dict) -> None:
        """The time series so far and a checkpoint (:mod:`coupling.io.checkpoint`) of ``state``."""
        rec.write_csv(self.out / "timeseries.csv")
        ckpt.save(self.out / "checkpoint", world.loop.c.substeps, world.sim, state)

    def plots(self, enabled: bool) -> list[Path]:
        if not enabled:
            return []
        try:
            return list(plot_run(self.out))
        except Exception as exc:  # plots are redrawable from the run folder; never lose a run
            log.warning("plots failed (%s: %s); redraw with python -m coupling.plots %s",
                        type(exc).__name__, exc, self.out)
            return []

    def write_summary(self, summary: dict) -> None:
        atomic_write_json(self.summary_path, summary)
