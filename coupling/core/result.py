"""A coupled run's result: :class:`RunResult`, built from the recorder's columns, the loop's
counters and the run's timings; its serialisation (:meth:`RunResult.summary`) is ``summary.json``
(keys in docs/COUPLING.md)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from coupling.core.loop import LoopCounters
from coupling.core.resolution_rule import RESOLVED_DEPTH_IN_DIAMETERS, error_band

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
    front_end: dict = field(default_factory=dict)   # formulation and how the bucket's pitch was set
    bucket_length_m: float = float("nan")           # inside heel to tooth tip (bucket_lengths_dragged)
    floor_angle_in_frame_rad: float = 0.0            # the floor's heel-to-lip direction in the bucket frame
    initial_energies_J: dict | None = None           # physical front end: its stored energies at t = 0
    bed_contact: dict | None = None                  # the bed's contact law and particles (SI) and its material
    dem_bonds_made: int = 0                          # contact bonds the settled bed got (bonded materials)
    dem_bonds_left: int = 0                          # ... of which intact at the end (the rest the bucket broke)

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
        s.update(self._dig_summary(a, n))
        if self.status == "ok" and n:
            # W = m g (N), g the mechanism model's gravity
            w = float(a["payload_kg"][-1]) * self.gravity_m_s2 if "payload_kg" in a else 0.0
            s["final_hoist_tension_N"] = float(a["hoist_tension_N"][-1]) if "hoist_tension_N" in a else None
            s["final_payload_weight_N"] = w
        return s

    # ------------------------------------------------------------ the dig's predictions
    def _phase_rows(self, a: dict, word: str):
        """(rows in the first phase whose name contains ``word``, index of its first row) or None."""
        if "schedule_phase" not in a:
            return None
        for k, ph in enumerate(self.schedule):
            if word in str(ph.get("name", "")).lower():
                rows = np.nonzero(a["schedule_phase"] == k + 1)[0]
                return (rows, int(rows[0])) if len(rows) else None
        return None

    def _dig_summary(self, a: dict, n: int) -> dict:
        """Fill against bucket lengths dragged, carry angle, stall time, dumped fraction and the
        front end's energy ledger (docs/COUPLING.md)."""
        out = {"front_end": self.front_end, "bucket_length_m": self.bucket_length_m}
        ff = (a["fill_m3"] / self.bucket_capacity_m3) if "fill_m3" in a and n else None
        lengths = a.get("bucket_lengths_dragged")
        for k, key in ((1, "fill_factor_at_1_bucket_length"), (2, "fill_factor_at_2_bucket_lengths"),
                       (3, "fill_factor_at_3_bucket_lengths")):
            v = None
            if ff is not None and lengths is not None and len(lengths) and lengths.max() >= k:
                # bucket_lengths_dragged never decreases: interpolate the fill factor at k lengths
                v = float(np.interp(k, np.maximum.accumulate(lengths), ff))
            out[key] = v
        out["bucket_lengths_dragged"] = float(lengths[-1]) if lengths is not None and n else None
        # how deep the teeth cut: the tooth tip's lowest point below the settled surface (m), and in
        # mean disc diameters (a cut a few diameters deep is grain-scale, not bulk: issue 18)
        if "tip_y_m" in a and n:
            depth = max(0.0, self.bed_surface_y_m - float(a["tip_y_m"].min()))
            out["max_cut_depth_m"] = depth
            out["cut_depth_in_diameters"] = depth / (2.0 * self.disc_radius_m)
            band = error_band(out["cut_depth_in_diameters"])
            out["cut_force_excess_band"] = list(band) if band is not None else None
        else:
            out["max_cut_depth_m"] = out["cut_depth_in_diameters"] = out["cut_force_excess_band"] = None
        out["resolved_depth_in_diameters"] = RESOLVED_DEPTH_IN_DIAMETERS
        # the bucket's inside length (heel to tooth tip) in mean disc diameters [-] (issue 18)
        out["bucket_length_in_diameters"] = (self.bucket_length_m / (2.0 * self.disc_radius_m)
                                             if math.isfinite(self.bucket_length_m) else None)
        out["bed_contact"] = self.bed_contact
        out["dem_bonds_made"], out["dem_bonds_left"] = self.dem_bonds_made, self.dem_bonds_left
        # carry angle: the floor's heel-to-lip line against the horizontal while carrying, + lip up
        carry = self._phase_rows(a, "carry")
        if carry is not None and "bucket_pitch_rad" in a:
            ang = a["bucket_pitch_rad"][carry[0]] + self.floor_angle_in_frame_rad
            dx, dy = np.cos(ang), np.sin(ang)
            out["carry_angle_deg"] = float(np.degrees(np.mean(np.arctan2(dy, np.abs(dx)))))
        else:
            out["carry_angle_deg"] = None
        for col in ("stall_time_s", "hoist_stall_time_s", "drag_stall_time_s"):
            out[col] = float(a[col][-1]) if col in a and n else (0.0 if col == "stall_time_s" else None)
        dump = self._phase_rows(a, "dump")
        out["dumped_fraction"] = None
        if dump is not None and "payload_kg" in a:
            i0 = max(dump[1] - 1, 0)
            held = float(a["payload_kg"][i0:].max())
            out["dumped_fraction"] = (held - float(a["payload_kg"][-1])) / held if held > 0 else None
        e0 = self.initial_energies_J
        if e0 is not None and n and "hoist_motor_work_J" in a:
            last = {k: float(v[-1]) for k, v in a.items()}
            stored = sum(last[k] - e0[k] for k in ("bucket_kinetic_J", "bucket_potential_J",
                                                   "rope_elastic_J", "drum_kinetic_J"))
            motor = last["hoist_motor_work_J"] + last["drag_motor_work_J"]
            # W_motor = d(KE + PE + E_ropes + KE_drums) + D + W_on_bed - W_reeling (mechanism.physical)
            on_bed = -last["external_work_J"]
            resid = motor - (stored + last["rope_damping_J"] + on_bed - last["rope_reeling_J"])
            scale = max(abs(motor), abs(stored), abs(on_bed), 1.0)
            out["energy_balance"] = {
                "motor_work_J": motor, "stored_change_J": stored, "rope_damping_J": last["rope_damping_J"],
                "work_on_bed_J": on_bed, "rope_reeling_J": last["rope_reeling_J"], "residual_J": resid,
                "residual_fraction": resid / scale,
                # the DEM's own count of the bucket's work on the discs (taichi_dem energy ledger)
                "dem_bucket_work_on_bed_J": last.get("bucket_work_on_bed_J"),
            }
        return out
