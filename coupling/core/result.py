"""A coupled run's result: :class:`RunResult`, built from the recorder's columns, the loop's
counters and the run's timings; its serialisation (:meth:`RunResult.summary`) is ``summary.json``
(keys in docs/COUPLING.md)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from coupling.core.loop import LoopCounters

J_PER_KWH = 3.6e6        # J in a kWh


@dataclass
class Timings:
    """Wall-clock timings of one run (not physics; kept across a resume where stated)."""
    wall_before_s: float = 0.0                 # wall time of the runs before a resume, s (kept)
    jit_compile_s: float = float("nan")        # the first exchange block (Taichi compiles its kernels), s (kept)
    dem_build_s: float = float("nan")          # the DEM built from the bed (or loaded from a checkpoint), s
    bed_wall_s: float = float("nan")           # the bed from the cache, or generated, s
    dem_alone_probe_ms_per_substep: float = float("nan")   # the DEM alone after the loop, ms (kept)
    loop_cpu_per_wall: float | None = None     # CPU time / wall time of the row loop
    output_wall_s: dict = field(default_factory=dict)      # rows, VTK, GIF, checkpoint, GIF render


@dataclass
class RunResult:
    """What a coupled run gives: status, counters, recorded columns and what the summary derives."""
    status: str                      # "ok" or "failed"
    columns: dict                    # the recorder's columns, name -> (n_rows,) array
    counters: LoopCounters
    timings: Timings
    wall_time_s: float
    n_discs: int
    disc_radius_m: float
    dt_s: float
    exchange_every: int
    bed_generated: bool
    bed_bulk_density_kg_m3: float
    bed_surface_y_m: float
    bucket_capacity_m3: float
    initial_tip_m: list
    gravity_m_s2: float
    dem_threads_pinned: int
    dem_rebuilds: int                # neighbour-list work since the start or resume: full rebuilds
    dem_wall_rebuilds: int           # ... and wall-table-only ones
    schedule: list                   # OperatingSchedule.summary()
    geometry: dict                   # the mechanism model's resolved geometry

    def summary(self) -> dict:
        """``summary.json``: non-finite floats as null."""
        c, a = self.counters, self.columns
        n = len(a["t_s"]) if "t_s" in a else 0
        t = a["t_s"] if n else np.zeros(0)
        peaks = {}
        for col, v in a.items():
            if (col.endswith("_N") or col.endswith("_Nm")) and len(v):
                i = int(np.argmax(np.abs(v)))
                peaks[col] = {"value": float(v[i]), "t_s": float(t[i]) if len(t) else None}
        payload_kg = float(a["payload_kg"][-1]) if "payload_kg" in a and n else 0.0
        bulk = self.bed_bulk_density_kg_m3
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
        ow = self.timings.output_wall_s
        s = {
            "status": self.status,
            "n_discs": self.n_discs,
            "disc_radius_m": self.disc_radius_m,
            "dt_s": self.dt_s,
            "substeps": c.substeps,
            "mechanism_steps": c.mech_steps,
            "exchange_every": self.exchange_every,
            "simulated_time_s": c.t_s,
            "wall_time_s": self.wall_time_s,
            # the first exchange block alone: Taichi compiles the stepping, pose and wrench kernels
            "jit_compile_s": self.timings.jit_compile_s,
            "dem_build_s": self.timings.dem_build_s,
            "bed_wall_s": self.timings.bed_wall_s,
            "bed_generated": self.bed_generated,
            # the DEM's own stepping inside the coupled loop (same substeps, same moment), and the
            # coupled loop per substep; the overhead is the exchange plus the mechanism step
            "dem_ms_per_substep": dem_ms,
            "coupled_ms_per_substep": coupled_ms,
            "coupling_overhead_fraction": coupled_ms / dem_ms - 1.0 if dem_ms > 0 else None,
            "dem_alone_probe_ms_per_substep": self.timings.dem_alone_probe_ms_per_substep,
            "loop_exchange_ms_per_substep": 1e3 * c.wall_exchange_s / max(c.substeps, 1),
            "loop_mechanism_ms_per_step": 1e3 * c.wall_mech_s / max(c.mech_steps, 1),
            "loop_cpu_per_wall": self.timings.loop_cpu_per_wall,
            "dem_threads_pinned": self.dem_threads_pinned,
            # neighbour-list work in this run (since its start or resume): full rebuilds (a disc
            # moved half the skin) and wall-table-only ones (the bucket moved half the skin)
            "dem_rebuilds": self.dem_rebuilds,
            "dem_wall_rebuilds": self.dem_wall_rebuilds,
            "output_wall_s": dict(ow),
            # GIF cost against the coupled loop: the time saving its frames held the loop, and that
            # saving's CPU time; the GIF itself is drawn after the loop (gif_render_s, wall)
            "gif_fraction_of_loop": ow.get("gif_s", 0.0) / wall_loop if wall_loop > 0 else None,
            "gif_cpu_fraction_of_loop": ow.get("gif_write_cpu_s", 0.0) / wall_loop if wall_loop > 0 else None,
            "gif_render_s": ow.get("gif_render_s"),
            "particle_steps_per_s": self.n_discs * c.substeps / wall_loop if wall_loop > 0 else 0.0,
            "final_payload_kg": payload_kg,
            "final_fill_m3": bank_m3,
            "bucket_capacity_m3": self.bucket_capacity_m3,
            "fill_factor": bank_m3 / self.bucket_capacity_m3,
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
            "max_overlap_ratio": float(a["max_overlap_ratio"].max()) if "max_overlap_ratio" in a and n else None,
            "bed_surface_y_m": self.bed_surface_y_m,
            "initial_tip_m": list(self.initial_tip_m),
            "peaks": peaks,
            "schedule": self.schedule,
            "geometry": self.geometry,
        }
        for k, v in list(s.items()):
            if isinstance(v, float) and not math.isfinite(v):
                s[k] = None
        for col in ("hoist_tension_N", "drag_tension_N"):
            if col in a and n:
                s[f"min_{col}"] = float(a[col].min())
        if self.status == "ok" and n:
            # W = m g (N), g the mechanism model's gravity
            w = float(a["payload_kg"][-1]) * self.gravity_m_s2 if "payload_kg" in a else 0.0
            s["final_hoist_tension_N"] = float(a["hoist_tension_N"][-1]) if "hoist_tension_N" in a else None
            s["final_payload_weight_N"] = w
        return s
