"""The figures of a coupled run, one function each, ``fig(run, path) -> path``, in the manner of the
seed paper's Figures 4 and 6-13 (Demirel and Frimpong, "Dragline dynamic modelling for efficient
excavation") plus the coupling's own (trajectory over the bed, cutting resistance, payload and fill).
Each reads only a :class:`coupling.io.run_data.RunData`; the registry and the command are
:mod:`coupling.io.plots`."""
from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np

from coupling.core.bucket import to_world
from coupling.io.panels import (DEG, Line, MissingColumns, Panel, kN, need_any_column, need_columns, new_figure,
                                rate, save_figure, time_figure)
from coupling.io.run_data import RunData


def fig_kinematics(run: RunData, path: Path) -> Path:
    c = run.columns
    return time_figure(
        c,
        path,
        "Front-end kinematics",
        [
            Panel(
                "Length (m)",
                (("r4_m", "hoist rope r4", 1.0), ("r5_m", "rigging r5", 1.0), ("r6_m", "drag rope r6", 1.0)),
            ),
            Panel(
                "Angle (deg)",
                (("theta4_rad", "theta4", DEG), ("theta5_rad", "theta5", DEG), ("theta6_rad", "theta6", DEG)),
            ),
            Panel("Angular rate (rad/s)", (("omega4_rad_s", "omega4", 1.0), ("omega6_rad_s", "omega6", 1.0))),
        ],
    )


def fig04_closure_error(run: RunData, path: Path) -> Path:
    # |E| of the vector-loop closure, paper Eq. (10), m
    return time_figure(
        run.columns, path, "Loop-closure error (paper Fig. 4)",
        [Panel("|E| (m)", (("closure_error_m", "|E|", 1.0),), log=True)],
    )


def fig06_angular_accelerations(run: RunData, path: Path) -> Path:
    return time_figure(
        run.columns, path, "Rope angular accelerations (paper Fig. 6)",
        [
            Panel("alpha4 (rad/s^2)", (("alpha4_rad_s2", "hoist rope alpha4", 1.0),)),
            Panel("alpha6 (rad/s^2)", (("alpha6_rad_s2", "drag rope alpha6", 1.0),)),
        ],
    )


def fig07_bucket_trajectory(run: RunData, path: Path) -> Path:
    c = run.columns
    need_columns(c, "bucket_x_m", "bucket_y_m")
    fig, (ax,) = new_figure(1, "Bucket trajectory (paper Fig. 7)", height_per_panel=4.0)
    ax.plot(c["bucket_x_m"], c["bucket_y_m"], lw=1.5, color="C0")
    ax.plot(c["bucket_x_m"][:1], c["bucket_y_m"][:1], "o", color="C2", label="start")
    ax.plot(c["bucket_x_m"][-1:], c["bucket_y_m"][-1:], "s", color="C3", label="end")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.35)
    ax.legend(loc="best", fontsize=8)
    return save_figure(fig, path)


def fig07_bucket_trajectory_bed(run: RunData, path: Path, n_outlines: int = 5) -> Path:
    from matplotlib.collections import EllipseCollection

    c = run.columns
    need_columns(c, "bucket_x_m", "bucket_y_m")
    if run.bed is None:
        raise MissingColumns("bed_initial.npz")
    bed = run.bed
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 4.5), layout="constrained")  # height set once the extent is known
    ax = fig.subplots()
    fig.suptitle("Bucket trajectory over the bed")
    if len(bed.radius_m):
        d = 2.0 * bed.radius_m
        ax.add_collection(
            EllipseCollection(
                d, d, np.zeros_like(d), units="xy", offsets=bed.x_m,
                offset_transform=ax.transData, facecolors="#c8a878", edgecolors="none",
            )
        )
    x, y = c["bucket_x_m"], c["bucket_y_m"]
    ok = np.isfinite(x) & np.isfinite(y)
    ax.plot(x, y, lw=1.5, color="C0", label="bucket frame origin", zorder=3)
    pts = [bed.x_m - bed.radius_m[:, None], bed.x_m + bed.radius_m[:, None], np.column_stack([x[ok], y[ok]])]
    has_angle = "bucket_angle_rad" in c
    if len(bed.teeth_vertices_m) and has_angle and np.any(ok):
        # path of the teeth (their polygon's centroid), the part that cuts: same rigid motion
        tc = bed.teeth_vertices_m.mean(axis=0, keepdims=True)
        a = c["bucket_angle_rad"]
        tx, ty = np.array([to_world(tc, xi, yi, ai)[0] for xi, yi, ai in zip(x, y, a)]).reshape(-1, 2).T
        ax.plot(tx, ty, lw=1.2, ls="--", color="crimson", label="teeth path", zorder=3)
        pts.append(np.column_stack([tx[ok], ty[ok]]))
    if len(bed.bucket_vertices_m) >= 2 and has_angle and np.any(ok):
        idx = np.flatnonzero(ok)
        picks = idx[np.unique(np.linspace(0, len(idx) - 1, n_outlines).round().astype(int))]
        t = c.get("t_s")
        for k, i in enumerate(picks):
            poly = to_world(bed.bucket_vertices_m, x[i], y[i], c["bucket_angle_rad"][i])
            closed = np.vstack([poly, poly[:1]])
            lab = f"t = {t[i]:.2f} s" if t is not None else None
            ax.plot(closed[:, 0], closed[:, 1], lw=1.2, color=f"C{(k + 1) % 10}", label=lab, zorder=4)
            pts.append(poly)
            if len(bed.teeth_vertices_m) >= 3:
                teeth = to_world(bed.teeth_vertices_m, x[i], y[i], c["bucket_angle_rad"][i])
                ax.fill(teeth[:, 0], teeth[:, 1], color="crimson", alpha=0.8, zorder=5, lw=0)
    elif len(bed.bucket_vertices_m) >= 2:
        warnings.warn(
            f"plot_run: {path.name}: bucket_angle_rad absent, bucket outlines not drawn",
            RuntimeWarning, stacklevel=2,
        )
    allp = np.vstack([p for p in pts if len(p)])
    lo, hi = np.nanmin(allp, axis=0), np.nanmax(allp, axis=0)
    pad = 0.03 * float(max(hi - lo))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    aspect = (hi[1] - lo[1] + 2 * pad) / max(hi[0] - lo[0] + 2 * pad, 1e-9)
    fig.set_size_inches(9.0, float(np.clip(8.0 * aspect + 1.4, 3.0, 10.0)))
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{len(bed.radius_m)} discs", fontsize=9)
    ax.legend(loc="best", fontsize=8)
    return save_figure(fig, path)


_RATE_NAMES = {  # recorded rope speeds, if the mechanism writes them; else differentiated
    "r4": ("r4_dot_m_s", "v4_m_s", "hoist_speed_m_s"),
    "r6": ("r6_dot_m_s", "v6_m_s", "drag_speed_m_s"),
}


def fig08_rope_rates(run: RunData, path: Path) -> Path:
    c = dict(run.columns)
    lines = []
    for r in ("r4", "r6"):
        name = next((n for n in _RATE_NAMES[r] if n in c), None)
        if name is None and f"{r}_m" in c and "t_s" in c:
            name = f"d{r}_dt_m_s (from {r}_m)"
            c[name] = rate(c, f"{r}_m")
        if name is not None:
            lines.append((name, f"d{r}/dt", 1.0))
    return time_figure(
        c, path, "Hoist angular acceleration and rope speeds (paper Fig. 8)",
        [
            Panel("alpha4 (rad/s^2)", (("alpha4_rad_s2", "alpha4", 1.0),)),
            Panel("Rope speed (m/s)", tuple(lines)),
        ],
    )


def fig09_cutting_resistance(run: RunData, path: Path) -> Path:
    c = dict(run.columns)
    need_any_column(c, "cutting_fx_N", "cutting_fy_N", "bucket_fx_N", "bucket_fy_N", "bucket_moment_Nm")
    teeth = [("cutting_fx_N", "Fx", kN), ("cutting_fy_N", "Fy", kN)]
    shell = [("bucket_fx_N", "Fx", kN), ("bucket_fy_N", "Fy", kN)]
    if "cutting_fx_N" in c and "cutting_fy_N" in c:  # the cutting resistance is |F| on the teeth
        c["|F_cut|"] = np.hypot(c["cutting_fx_N"], c["cutting_fy_N"])
        teeth.append(("|F_cut|", "|F|", kN))
    if "bucket_fx_N" in c and "bucket_fy_N" in c:
        c["|F_bucket|"] = np.hypot(c["bucket_fx_N"], c["bucket_fy_N"])
        shell.append(("|F_bucket|", "|F|", kN))
    return time_figure(
        c, path, "Cutting resistance on the teeth and DEM wrench on the bucket (paper Fig. 9)",
        [
            Panel("Teeth force (kN)", tuple(teeth), peak="|F_cut|"),
            Panel("Bucket force (kN)", tuple(shell)),
            Panel("Bucket moment (kN m)", (("bucket_moment_Nm", "M", kN),)),
        ],
    )


def fig10_rope_forces(run: RunData, path: Path) -> Path:
    c = dict(run.columns)
    tensions = (("drag_tension_N", "drag rope", kN), ("hoist_tension_N", "hoist rope", kN))
    panels = [Panel("Tension (kN)", tensions)]
    if "payload_kg" in c:
        # weight of the payload alone, W = m g (N; g the run's mechanism model's, m/s^2): the hoist
        # must carry at least this
        c["payload weight"] = c["payload_kg"] * run.gravity_m_s2
        panels[0] = Panel("Tension (kN)", panels[0].lines + (("payload weight", "payload weight m g", kN),))
    return time_figure(c, path, "Drag and hoist rope forces (paper Fig. 10)", panels)


def fig11_boom_forces(run: RunData, path: Path) -> Path:
    return time_figure(
        run.columns, path, "Boom forces (paper Fig. 11)",
        [
            Panel("Boom foot F12 (kN)", (("F12x_N", "F12x", kN), ("F12y_N", "F12y", kN))),
            Panel("Sheave F32 (kN)", (("F32x_N", "F32x", kN), ("F32y_N", "F32y", kN))),
            Panel("Pendant (kN)", (("pendant_x_N", "x", kN), ("pendant_y_N", "y", kN))),
        ],
    )


def fig12_hoist_rope_forces(run: RunData, path: Path) -> Path:
    return time_figure(
        run.columns, path, "Hoist rope forces (paper Fig. 12)",
        [
            Panel("At the sheave F34 (kN)", (("F34x_N", "F34x", kN), ("F34y_N", "F34y", kN))),
            Panel("At the rigging F54 (kN)", (("F54x_N", "F54x", kN), ("F54y_N", "F54y", kN))),
        ],
    )


# drag-rope joint forces (rigging side, fairlead side) in the F_ij naming of ARCHITECTURE.md
_DRAG_COMPONENT = re.compile(r"^(F(56|65|16|61|06|60|6[0-9])[xy]_N|drag_.*_[xy]_N)$")


def fig13_drag_rope_forces(run: RunData, path: Path) -> Path:
    c = run.columns
    comps = sorted(n for n in c if _DRAG_COMPONENT.match(n))
    panels = [Panel("Drag tension (kN)", (("drag_tension_N", "tension", kN),))]
    if comps:
        panels.append(Panel("Components (kN)", tuple((n, n.removesuffix("_N"), kN) for n in comps)))
    else:
        warnings.warn(
            f"plot_run: {path.name}: no drag-rope component columns (F56x_N, ...), tension only",
            RuntimeWarning, stacklevel=2,
        )
    return time_figure(c, path, "Drag rope forces (paper Fig. 13)", panels)


def fig14_payload_fill(run: RunData, path: Path) -> Path:
    c = dict(run.columns)
    need_any_column(c, "payload_kg", "fill_m3")
    if "payload_kg" in c:
        c["payload_t"] = c["payload_kg"] * 1e-3
    title = "Bucket payload and fill"
    s = run.summary
    bits = []
    if isinstance(s.get("final_payload_kg"), (int, float)):
        bits.append(f"final payload {s['final_payload_kg'] * 1e-3:.1f} t")
    if isinstance(s.get("fill_factor"), (int, float)):
        bits.append(f"fill factor {s['fill_factor']:.2f}")
    if bits:
        title += " (" + ", ".join(bits) + ")"
    fill_lines: tuple[Line, ...] = (("fill_m3", "fill", 1.0),)
    cap = s.get("bucket_capacity_m3")
    if isinstance(cap, (int, float)) and math.isfinite(cap) and "t_s" in c and "fill_m3" in c:
        c["struck capacity"] = np.full_like(c["t_s"], float(cap))  # summary.json, m^3
        fill_lines += (("struck capacity", f"struck capacity {cap:.1f} m^3", 1.0),)
    panels = [Panel("Fill (m^3)", fill_lines)]
    if "payload_t" in c:
        panels.insert(0, Panel("Payload (t)", (("payload_t", "payload", 1.0),)))
    return time_figure(c, path, title, panels)


def fig_winch_power(run: RunData, path: Path) -> Path:
    return time_figure(
        run.columns, path, "Winch power",
        [Panel("Power (kW)", (("hoist_power_W", "hoist", kN), ("drag_power_W", "drag", kN)))],
    )


def fig_physical_dig(run: RunData, path: Path) -> Path:
    """The physical front end's own figure: pitch, rope tensions (slack spans shaded), winch speeds
    and motor forces, with the operating phases marked."""
    c = run.columns
    need_columns(c, "t_s", "bucket_pitch_rad", "hoist_tension_N", "drag_tension_N", "hoist_slack",
                 "drag_slack", "hoist_winch_speed_m_s", "drag_winch_speed_m_s")
    fig, ax = new_figure(4, "Physical dig: pitch, ropes and winches")
    t = c["t_s"]
    ax[0].plot(t, np.degrees(c["bucket_pitch_rad"]), color="C0")
    ax[0].set_ylabel("Pitch (deg, + lip down)")
    for col, name, colour in (("hoist", "hoist", "C1"), ("drag", "drag", "C2")):
        ax[1].plot(t, c[f"{col}_tension_N"] / 1e3, color=colour, label=f"{name} tension")
        slack = c[f"{col}_slack"] > 0.5
        if slack.any():
            top = float(np.nanmax(c[f"{col}_tension_N"]) / 1e3) or 1.0
            ax[1].fill_between(t, 0.0, top, where=slack, color=colour, alpha=0.12, step="mid",
                               label=f"{name} slack")
        ax[2].plot(t, c[f"{col}_winch_speed_m_s"], color=colour, label=f"{name} (+ hauls in)")
        if f"{col}_motor_force_N" in c:
            ax[3].plot(t, c[f"{col}_motor_force_N"] / 1e3, color=colour, label=f"{name} motor")
    ax[1].set_ylabel("Tension (kN)")
    ax[2].set_ylabel("Winch speed (m/s)")
    ax[3].set_ylabel("Motor force (kN)")
    ax[3].set_xlabel("t (s)")
    phases = [p.get("name", "") for p in (run.summary.get("schedule") or [])]
    if "schedule_phase" in c and phases:
        k = c["schedule_phase"].astype(int)
        starts = np.nonzero(np.diff(np.r_[0, k]))[0]
        for i in starts:
            for a in ax:
                a.axvline(t[i], color="0.6", lw=0.8, ls=":")
            if 1 <= k[i] <= len(phases):
                ax[0].annotate(phases[k[i] - 1], (t[i], 1.0), xycoords=("data", "axes fraction"),
                               fontsize=8, va="top", ha="left", color="0.3")
    for a in ax[1:]:
        a.legend(fontsize=8, loc="upper right")
    return save_figure(fig, path)
