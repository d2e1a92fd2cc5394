"""Figures of a finished coupled run, in the manner of the paper's Figures 4 and 6-13.

Reads only what the run wrote (``timeseries.csv``, ``summary.json``, ``config.resolved.yaml``,
``bed_initial.npz``), so the plots can be redrawn at any time:

    python -m coupling.plots RUN_DIR [--out DIR]

Figures (PNG, in ``RUN_DIR/plots`` unless told otherwise); "paper" names the seed paper's figure
each one imitates (Demirel and Frimpong, "Dragline dynamic modelling for efficient excavation"):

- ``kinematics.png``                   rope lengths r4-r6, angles theta4-theta6, rates omega4, omega6
- ``fig04_closure_error.png``          loop-closure error |E| (paper Eq. 10, Fig. 4)
- ``fig06_angular_accelerations.png``  alpha4, alpha6 (paper Fig. 6)
- ``fig07_bucket_trajectory.png``      bucket path (paper Fig. 7)
- ``fig07_bucket_trajectory_bed.png``  the same path over the initial DEM bed, with the bucket
                                       outline at a few instants (coupling only)
- ``fig08_rope_rates.png``             alpha4 and the rope speeds dr4/dt, dr6/dt (paper Fig. 8)
- ``fig09_cutting_resistance.png``     teeth force and whole-bucket wrench from the DEM (Fig. 9)
- ``fig10_rope_forces.png``            drag and hoist tensions, with the payload weight (Fig. 10)
- ``fig11_boom_forces.png``            boom foot F12, sheave F32, pendant (paper Fig. 11)
- ``fig12_hoist_rope_forces.png``      hoist rope F34 at the sheave, F54 at the rigging (Fig. 12)
- ``fig13_drag_rope_forces.png``       drag rope F56 at the rigging, F16 at the fairlead (Fig. 13)
- ``fig14_payload_fill.png``           payload mass and fill volume (coupling only)
- ``winch_power.png``                  hoist and drag winch power

The file names are those of ``mechanism.plots``, so a front-end-only run and a coupled run share
them. The mechanism-only figures are drawn by ``mechanism.plots`` when it is importable (so a
coupled run and a front-end-only run look alike) and by this module otherwise. A figure whose
columns are absent is skipped with a ``RuntimeWarning``; a missing column never stops the others.
This module draws through matplotlib's object API on the Agg canvas (no display, no pyplot).
"""
from __future__ import annotations

import argparse
import csv
import inspect
import json
import math
import os
import re
import sys
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

__all__ = ["plot_run", "read_timeseries", "main", "FIGURES"]

Columns = Mapping[str, np.ndarray]


# ---------------------------------------------------------------------------- reading a run
def read_timeseries(csv_path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Numeric columns of a run's ``timeseries.csv`` as float arrays (non-numeric ones dropped)."""
    path = Path(csv_path)
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise ValueError(f"{path}: empty file, expected a header row") from None
        rows = [r for r in reader if r]
    cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        vals = [r[j] if j < len(r) else "" for r in rows]
        try:
            cols[name] = np.array([float(v) if v.strip() else np.nan for v in vals], dtype=float)
        except ValueError:
            continue  # a text column (a status, a label): not plotted
    return cols


def _read_optional_json(path: Path) -> dict:
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except FileNotFoundError:
        return {}
    except (OSError, ValueError) as exc:
        warnings.warn(f"plot_run: cannot read {path.name}: {exc}", RuntimeWarning, stacklevel=3)
        return {}


def _read_optional_yaml(path: Path) -> dict:
    try:
        import yaml

        with open(path, encoding="utf-8") as fh:
            out = yaml.safe_load(fh)
        return out if isinstance(out, dict) else {}
    except FileNotFoundError:
        return {}
    except Exception as exc:  # a broken YAML must not stop the plots
        warnings.warn(f"plot_run: cannot read {path.name}: {exc}", RuntimeWarning, stacklevel=3)
        return {}


@dataclass(frozen=True)
class Bed:
    """The initial DEM bed and the bucket polygon in the bucket frame (from bed_initial.npz)."""

    x_m: np.ndarray  # (N, 2) disc centres, world frame, m
    radius_m: np.ndarray  # (N,) m
    bucket_vertices_m: np.ndarray  # (M, 2) bucket polygon, bucket frame, m
    teeth_vertices_m: np.ndarray  # (K, 2) teeth polygon, bucket frame, m (may be empty)


def _read_bed(path: Path) -> Bed | None:
    if not path.exists():
        return None
    try:
        with np.load(path) as z:
            x = np.asarray(z["x_m"], dtype=float).reshape(-1, 2)
            r = np.asarray(z["radius_m"], dtype=float).reshape(-1)
            v = (
                np.asarray(z["bucket_vertices_m"], dtype=float).reshape(-1, 2)
                if "bucket_vertices_m" in z.files
                else np.zeros((0, 2))
            )
            teeth = (
                np.asarray(z["teeth_vertices_m"], dtype=float).reshape(-1, 2)
                if "teeth_vertices_m" in z.files
                else np.zeros((0, 2))
            )
    except Exception as exc:
        warnings.warn(f"plot_run: cannot read {path.name}: {exc}", RuntimeWarning, stacklevel=3)
        return None
    if len(r) != len(x):
        warnings.warn(
            f"plot_run: {path.name}: x_m has {len(x)} discs but radius_m {len(r)}; bed not drawn",
            RuntimeWarning,
            stacklevel=3,
        )
        return None
    return Bed(x, r, v, teeth)


@dataclass(frozen=True)
class RunData:
    """Everything a figure may draw from: columns, summary, resolved config, bed."""

    columns: dict[str, np.ndarray]
    summary: dict
    config: dict
    bed: Bed | None
    name: str


# ---------------------------------------------------------------------------- helpers
class MissingColumns(Exception):
    """A figure cannot be drawn: the named columns are not in the time series."""


def _need(cols: Columns, *names: str) -> None:
    missing = [n for n in names if n not in cols]
    if missing:
        raise MissingColumns(", ".join(missing))


def _save(fig, path: Path) -> Path:
    """Write a figure atomically (temporary name, then os.replace)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120, format="png")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def _figure(n_panels: int, title: str, height_per_panel: float = 2.6):
    from matplotlib.figure import Figure  # Agg canvas, no pyplot

    fig = Figure(figsize=(8.0, 0.9 + height_per_panel * n_panels), layout="constrained")
    axes = fig.subplots(n_panels, 1, sharex=True, squeeze=False)[:, 0]
    fig.suptitle(title)
    return fig, list(axes)


# one line of a time-series panel: (column, legend, scale to the axis unit)
Line = tuple[str, str, float]


@dataclass(frozen=True)
class Panel:
    ylabel: str
    lines: tuple[Line, ...]
    log: bool = False
    peak: str | None = None  # a column whose maximum is marked with its value and time


def _time_figure(cols: Columns, path: Path, title: str, panels: Sequence[Panel]) -> Path:
    """Draw panels of columns against t_s; lines whose column is absent are left out (warned),
    a panel with none left is dropped, and a figure with no panel raises MissingColumns."""
    _need(cols, "t_s")
    kept: list[Panel] = []
    missing: list[str] = []
    for p in panels:
        lines = tuple(ln for ln in p.lines if ln[0] in cols)
        missing += [ln[0] for ln in p.lines if ln[0] not in cols]
        if lines:
            kept.append(Panel(p.ylabel, lines, p.log, p.peak if p.peak in cols else None))
    if not kept:
        raise MissingColumns(", ".join(missing))
    if missing:
        warnings.warn(
            f"plot_run: {path.name}: columns absent, lines left out: {', '.join(missing)}",
            RuntimeWarning,
            stacklevel=3,
        )
    t = cols["t_s"]
    fig, axes = _figure(len(kept), title)
    for ax, p in zip(axes, kept):
        for name, label, scale in p.lines:
            y = cols[name] * scale
            if p.log:
                y = np.where(y > 0.0, y, np.nan)
            ax.plot(t, y, label=label, lw=1.3)
        if p.log and np.any(np.isfinite(np.concatenate([cols[n] for n, _, _ in p.lines]))):
            ax.set_yscale("log")
        if p.peak is not None and np.any(np.isfinite(cols[p.peak])):
            scale = next((sc for n, _, sc in p.lines if n == p.peak), 1.0)
            i = int(np.nanargmax(cols[p.peak]))
            ax.plot(t[i], cols[p.peak][i] * scale, "v", color="k", ms=6)
            right_half = t[i] > 0.5 * (np.nanmin(t) + np.nanmax(t))
            ax.annotate(
                f"peak {cols[p.peak][i] * scale:.3g} at t = {t[i]:.2f} s", (t[i], cols[p.peak][i] * scale),
                textcoords="offset points", xytext=(-8 if right_half else 8, -14), fontsize=8,
                ha="right" if right_half else "left",
            )
        ax.set_ylabel(p.ylabel)
        ax.grid(True, alpha=0.35)
        if len(p.lines) > 1:
            ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("Time (s)")
    return _save(fig, path)


def _rate(cols: Columns, name: str) -> np.ndarray:
    """d(name)/dt by second-order differences on the recorded samples (np.gradient: central
    inside, one-sided second order at the ends; exact for a quadratic in t)."""
    t, y = cols["t_s"], cols[name]
    if len(t) < 3:
        return np.full_like(y, np.nan)
    return np.gradient(y, t, edge_order=2)


kN = 1e-3  # N -> kN for axis scaling
DEG = 180.0 / math.pi


# ---------------------------------------------------------------------------- figures
def fig_kinematics(run: RunData, path: Path) -> Path:
    c = run.columns
    return _time_figure(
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
    return _time_figure(
        run.columns, path, "Loop-closure error (paper Fig. 4)",
        [Panel("|E| (m)", (("closure_error_m", "|E|", 1.0),), log=True)],
    )


def fig06_angular_accelerations(run: RunData, path: Path) -> Path:
    return _time_figure(
        run.columns, path, "Rope angular accelerations (paper Fig. 6)",
        [
            Panel("alpha4 (rad/s^2)", (("alpha4_rad_s2", "hoist rope alpha4", 1.0),)),
            Panel("alpha6 (rad/s^2)", (("alpha6_rad_s2", "drag rope alpha6", 1.0),)),
        ],
    )


def fig07_bucket_trajectory(run: RunData, path: Path) -> Path:
    c = run.columns
    _need(c, "bucket_x_m", "bucket_y_m")
    fig, (ax,) = _figure(1, "Bucket trajectory (paper Fig. 7)", height_per_panel=4.0)
    ax.plot(c["bucket_x_m"], c["bucket_y_m"], lw=1.5, color="C0")
    ax.plot(c["bucket_x_m"][:1], c["bucket_y_m"][:1], "o", color="C2", label="start")
    ax.plot(c["bucket_x_m"][-1:], c["bucket_y_m"][-1:], "s", color="C3", label="end")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.35)
    ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


def bucket_outline_world(vertices_local: np.ndarray, x_m: float, y_m: float, angle_rad: float) -> np.ndarray:
    """Bucket-frame polygon -> world frame: p_world = R(angle) p_local + (x, y), rigid motion."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    v = np.asarray(vertices_local, dtype=float).reshape(-1, 2)
    return np.column_stack([x_m + c * v[:, 0] - s * v[:, 1], y_m + s * v[:, 0] + c * v[:, 1]])


def fig07_bucket_trajectory_bed(run: RunData, path: Path, n_outlines: int = 5) -> Path:
    from matplotlib.collections import EllipseCollection

    c = run.columns
    _need(c, "bucket_x_m", "bucket_y_m")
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
        tc = bed.teeth_vertices_m.mean(axis=0)
        a = c["bucket_angle_rad"]
        tx = x + np.cos(a) * tc[0] - np.sin(a) * tc[1]
        ty = y + np.sin(a) * tc[0] + np.cos(a) * tc[1]
        ax.plot(tx, ty, lw=1.2, ls="--", color="crimson", label="teeth path", zorder=3)
        pts.append(np.column_stack([tx[ok], ty[ok]]))
    if len(bed.bucket_vertices_m) >= 2 and has_angle and np.any(ok):
        idx = np.flatnonzero(ok)
        picks = idx[np.unique(np.linspace(0, len(idx) - 1, n_outlines).round().astype(int))]
        t = c.get("t_s")
        for k, i in enumerate(picks):
            poly = bucket_outline_world(bed.bucket_vertices_m, x[i], y[i], c["bucket_angle_rad"][i])
            closed = np.vstack([poly, poly[:1]])
            lab = f"t = {t[i]:.2f} s" if t is not None else None
            ax.plot(closed[:, 0], closed[:, 1], lw=1.2, color=f"C{(k + 1) % 10}", label=lab, zorder=4)
            pts.append(poly)
            if len(bed.teeth_vertices_m) >= 3:
                teeth = bucket_outline_world(bed.teeth_vertices_m, x[i], y[i], c["bucket_angle_rad"][i])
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
    return _save(fig, path)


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
            c[name] = _rate(c, f"{r}_m")
        if name is not None:
            lines.append((name, f"d{r}/dt", 1.0))
    return _time_figure(
        c, path, "Hoist angular acceleration and rope speeds (paper Fig. 8)",
        [
            Panel("alpha4 (rad/s^2)", (("alpha4_rad_s2", "alpha4", 1.0),)),
            Panel("Rope speed (m/s)", tuple(lines)),
        ],
    )


def _need_any(cols: Columns, *names: str) -> None:
    if not any(n in cols for n in names):
        raise MissingColumns(", ".join(names))


def fig09_cutting_resistance(run: RunData, path: Path) -> Path:
    c = dict(run.columns)
    _need_any(c, "cutting_fx_N", "cutting_fy_N", "bucket_fx_N", "bucket_fy_N", "bucket_moment_Nm")
    teeth = [("cutting_fx_N", "Fx", kN), ("cutting_fy_N", "Fy", kN)]
    shell = [("bucket_fx_N", "Fx", kN), ("bucket_fy_N", "Fy", kN)]
    if "cutting_fx_N" in c and "cutting_fy_N" in c:  # the cutting resistance is |F| on the teeth
        c["|F_cut|"] = np.hypot(c["cutting_fx_N"], c["cutting_fy_N"])
        teeth.append(("|F_cut|", "|F|", kN))
    if "bucket_fx_N" in c and "bucket_fy_N" in c:
        c["|F_bucket|"] = np.hypot(c["bucket_fx_N"], c["bucket_fy_N"])
        shell.append(("|F_bucket|", "|F|", kN))
    return _time_figure(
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
        # weight of the payload alone, W = m g (g = 9.81 m/s^2): the hoist must carry at least this
        c["payload weight"] = c["payload_kg"] * 9.81
        panels[0] = Panel("Tension (kN)", panels[0].lines + (("payload weight", "payload weight m g", kN),))
    return _time_figure(c, path, "Drag and hoist rope forces (paper Fig. 10)", panels)


def fig11_boom_forces(run: RunData, path: Path) -> Path:
    return _time_figure(
        run.columns, path, "Boom forces (paper Fig. 11)",
        [
            Panel("Boom foot F12 (kN)", (("F12x_N", "F12x", kN), ("F12y_N", "F12y", kN))),
            Panel("Sheave F32 (kN)", (("F32x_N", "F32x", kN), ("F32y_N", "F32y", kN))),
            Panel("Pendant (kN)", (("pendant_x_N", "x", kN), ("pendant_y_N", "y", kN))),
        ],
    )


def fig12_hoist_rope_forces(run: RunData, path: Path) -> Path:
    return _time_figure(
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
    return _time_figure(c, path, "Drag rope forces (paper Fig. 13)", panels)


def fig14_payload_fill(run: RunData, path: Path) -> Path:
    c = dict(run.columns)
    _need_any(c, "payload_kg", "fill_m3")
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
    return _time_figure(c, path, title, panels)


def fig_winch_power(run: RunData, path: Path) -> Path:
    return _time_figure(
        run.columns, path, "Winch power",
        [Panel("Power (kW)", (("hoist_power_W", "hoist", kN), ("drag_power_W", "drag", kN)))],
    )


def _never(c: Columns) -> bool:
    return False


def _always(c: Columns) -> bool:
    return True


def _without_payload(c: Columns) -> bool:
    # with a payload column, Fig. 10 is drawn here with the payload weight m g beside the tensions
    return "payload_kg" not in c


# name -> (drawer, whether mechanism.plots may draw it instead, given the columns)
FIGURES: dict[str, tuple[Callable[[RunData, Path], Path], Callable[[Columns], bool]]] = {
    "kinematics": (fig_kinematics, _never),
    "fig04_closure_error": (fig04_closure_error, _always),
    "fig06_angular_accelerations": (fig06_angular_accelerations, _always),
    "fig07_bucket_trajectory": (fig07_bucket_trajectory, _always),
    "fig07_bucket_trajectory_bed": (fig07_bucket_trajectory_bed, _never),
    "fig08_rope_rates": (fig08_rope_rates, _always),
    "fig09_cutting_resistance": (fig09_cutting_resistance, _never),
    "fig10_rope_forces": (fig10_rope_forces, _without_payload),
    "fig11_boom_forces": (fig11_boom_forces, _always),
    "fig12_hoist_rope_forces": (fig12_hoist_rope_forces, _always),
    "fig13_drag_rope_forces": (fig13_drag_rope_forces, _always),
    "fig14_payload_fill": (fig14_payload_fill, _never),
    "winch_power": (fig_winch_power, _never),
}


# ---------------------------------------------------------------------------- mechanism.plots
# our figure name -> candidate function names in mechanism.plots, first found wins
_MECH_FUNCTIONS: dict[str, tuple[str, ...]] = {
    "fig04_closure_error": ("plot_closure_error",),
    "fig06_angular_accelerations": ("plot_angular_accelerations",),
    "fig07_bucket_trajectory": ("plot_bucket_trajectory",),
    "fig08_rope_rates": ("plot_hoist_accel_and_rope_speeds", "plot_rope_rates"),
    "fig10_rope_forces": ("plot_rope_forces",),
    "fig11_boom_forces": ("plot_boom_forces",),
    "fig12_hoist_rope_forces": ("plot_hoist_rope_forces",),
    "fig13_drag_rope_forces": ("plot_drag_rope_forces",),
}


def _mechanism_plots():
    try:
        import mechanism.plots as mp
    except Exception:  # absent or broken: this module draws the figures itself
        return None
    return mp


def _mechanism_function(mp, name: str, cols: Columns) -> Callable | None:
    """The mechanism.plots function for this figure, if it exists and its columns are present
    (its ``FIGURES`` table lists what each function needs); else None and we draw it here."""
    if mp is None:
        return None
    fn = next((getattr(mp, f) for f in _MECH_FUNCTIONS.get(name, ()) if callable(getattr(mp, f, None))), None)
    if fn is None:
        return None
    needs = getattr(mp, "FIGURES", {}).get(fn, ())
    if "t_s" not in cols or any(n not in cols for n in needs):
        return None
    return fn


def _call_mechanism(fn: Callable, cols: Columns, out_dir: Path, path: Path) -> Path | None:
    """Call one mechanism.plots figure function; accept a returned path, list or Figure."""
    params = list(inspect.signature(fn).parameters)
    second = params[1] if len(params) > 1 else ""
    target = path if ("path" in second or "file" in second) else out_dir
    result = fn(dict(cols), target) if len(params) > 1 else fn(dict(cols))
    if isinstance(result, (list, tuple)):
        result = result[0] if result else None
    if result is None and target == path and path.exists():
        return path
    if hasattr(result, "savefig"):
        return _save(result, path)
    if isinstance(result, (str, os.PathLike)) and Path(result).exists():
        got = Path(result)
        if got.resolve() != path.resolve():  # one naming for coupled runs: ours
            os.replace(got, path)
        return path
    return None


# ---------------------------------------------------------------------------- entry points
def load_run(run_dir: str | os.PathLike) -> RunData:
    run = Path(run_dir)
    csv_path = run / "timeseries.csv"
    if not csv_path.exists():
        raise FileNotFoundError(f"run_dir: no timeseries.csv in {run}")
    return RunData(
        columns=read_timeseries(csv_path),
        summary=_read_optional_json(run / "summary.json"),
        config=_read_optional_yaml(run / "config.resolved.yaml"),
        bed=_read_bed(run / "bed_initial.npz"),
        name=run.name,
    )


def plot_run(run_dir: Path, out_dir: Path | None = None, *, use_mechanism: bool = True) -> list[Path]:
    """Draw every figure the run's files allow; return the PNG paths written.

    out_dir defaults to ``run_dir/plots``. Figures whose inputs are missing are skipped with a
    RuntimeWarning. Set use_mechanism=False to draw the mechanism figures here as well.
    """
    run = load_run(run_dir)
    out = Path(out_dir) if out_dir is not None else Path(run_dir) / "plots"
    out.mkdir(parents=True, exist_ok=True)
    mp = _mechanism_plots() if use_mechanism else None
    written: list[Path] = []
    for name, (drawer, mech_may_draw) in FIGURES.items():
        path = out / f"{name}.png"
        try:
            result = None
            fn = _mechanism_function(mp, name, run.columns) if mech_may_draw(run.columns) else None
            if fn is not None:
                try:
                    result = _call_mechanism(fn, run.columns, out, path)
                except Exception as exc:  # fall back to our own drawing
                    warnings.warn(
                        f"plot_run: mechanism.plots.{fn.__name__} failed ({exc!r}); drawing {name} here",
                        RuntimeWarning, stacklevel=2,
                    )
            if result is None:
                result = drawer(run, path)
            written.append(Path(result))
        except MissingColumns as exc:
            warnings.warn(f"plot_run: skipping {name}: missing {exc}", RuntimeWarning, stacklevel=2)
        except Exception as exc:  # a figure that fails must not stop the others
            warnings.warn(f"plot_run: {name} failed: {exc!r}", RuntimeWarning, stacklevel=2)
    return written


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m coupling.plots", description="Redraw the figures of a finished run."
    )
    ap.add_argument("run_dir", type=Path, help="run folder holding timeseries.csv")
    ap.add_argument("--out", type=Path, default=None, help="figure folder (default RUN_DIR/plots)")
    args = ap.parse_args(argv)
    try:
        paths = plot_run(args.run_dir, args.out)
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for p in paths:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
