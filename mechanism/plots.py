"""Figures drawn from timeseries columns alone (so they can be redrawn from a finished run, standalone or
coupled), in the manner of the paper's Figures 4, 6, 7, 8 (kinematics) and 10-13 (forces).

Every function takes `columns: dict[str, np.ndarray]` (the CSV columns) and an output folder and returns
the PNG path; a figure whose columns are missing is skipped by `plot_all`.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .files import atomic_path  # noqa: E402


def _save(fig, out_dir, name) -> Path:
    path = Path(out_dir) / name
    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)
    return path


def _lines(ax, c, names, scale=1.0, labels=None):
    t = np.asarray(c["t_s"])
    for i, n in enumerate(names):
        ax.plot(t, np.asarray(c[n]) * scale, label=labels[i] if labels else n)
    ax.set_xlabel("time (s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def plot_closure_error(c, out_dir) -> Path:
    """Fig. 4: loop-closure error |E| (Eq. 10) against time."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    t, e = np.asarray(c["t_s"]), np.asarray(c["closure_error_m"])
    ax.semilogy(t, np.maximum(e, 1e-18))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("closure error |E| (m)")
    ax.set_title("Loop-closure error (cf. paper Fig. 4)")
    ax.grid(alpha=0.3, which="both")
    return _save(fig, out_dir, "fig04_closure_error.png")


def plot_angular_accelerations(c, out_dir) -> Path:
    """Fig. 6: angular accelerations of the hoist (alpha4) and drag (alpha6) ropes."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    _lines(ax, c, ["alpha4_rad_s2", "alpha6_rad_s2"], labels=["alpha4 (hoist)", "alpha6 (drag)"])
    ax.set_ylabel("angular acceleration (rad/s$^2$)")
    ax.set_title("Rope angular accelerations (cf. paper Fig. 6)")
    return _save(fig, out_dir, "fig06_angular_accelerations.png")


def plot_bucket_trajectory(c, out_dir) -> Path:
    """Fig. 7: bucket-frame origin trajectory in the world frame."""
    fig, ax = plt.subplots(figsize=(6, 4))
    x, y = np.asarray(c["bucket_x_m"]), np.asarray(c["bucket_y_m"])
    ax.plot(x, y)
    ax.plot(x[:1], y[:1], "go", label="start")
    ax.plot(x[-1:], y[-1:], "rs", label="end")
    ax.set_xlabel("x (m, toward the bucket)")
    ax.set_ylabel("y (m, up)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("Bucket trajectory (cf. paper Fig. 7)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, out_dir, "fig07_bucket_trajectory.png")


def plot_hoist_accel_and_rope_speeds(c, out_dir) -> Path:
    """Fig. 8: alpha4 and the rope rates r4', r6'."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    _lines(ax, c, ["r4_dot_m_s", "r6_dot_m_s"], labels=["r4' hoist (m/s)", "r6' drag (m/s)"])
    ax.set_ylabel("rope rate (m/s)")
    ax2 = ax.twinx()
    ax2.plot(np.asarray(c["t_s"]), np.asarray(c["alpha4_rad_s2"]), "k--", label="alpha4")
    ax2.set_ylabel("alpha4 (rad/s$^2$)")
    ax2.legend(fontsize=8, loc="lower right")
    ax.set_title("Hoist angular acceleration and rope rates (cf. paper Fig. 8)")
    return _save(fig, out_dir, "fig08_rope_rates.png")


def plot_rope_forces(c, out_dir) -> Path:
    """Fig. 10: drag and hoist rope tensions (kN)."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    _lines(ax, c, ["drag_tension_N", "hoist_tension_N"], scale=1e-3, labels=["drag", "hoist"])
    ax.set_ylabel("rope tension (kN)")
    ax.set_title("Drag and hoist rope forces (cf. paper Fig. 10)")
    return _save(fig, out_dir, "fig10_rope_forces.png")


def plot_boom_forces(c, out_dir) -> Path:
    """Fig. 11: boom-foot F12, sheave F32 and pendant force components (kN)."""
    fig, ax = plt.subplots(figsize=(6, 3.8))
    names = ["F12x_N", "F12y_N", "F32x_N", "F32y_N", "pendant_x_N", "pendant_y_N"]
    _lines(ax, c, names, scale=1e-3)
    ax.set_ylabel("force on the boom (kN)")
    ax.set_title("Boom forces (cf. paper Fig. 11)")
    return _save(fig, out_dir, "fig11_boom_forces.png")


def plot_hoist_rope_forces(c, out_dir) -> Path:
    """Fig. 12: hoist rope joint forces F34 (sheave) and F54 (rigging) (kN)."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    _lines(ax, c, ["F34x_N", "F34y_N", "F54x_N", "F54y_N"], scale=1e-3)
    ax.set_ylabel("force on the hoist rope (kN)")
    ax.set_title("Hoist rope dynamics (cf. paper Fig. 12)")
    return _save(fig, out_dir, "fig12_hoist_rope_forces.png")


def plot_drag_rope_forces(c, out_dir) -> Path:
    """Fig. 13: drag rope joint forces at the rigging F56 and at the fairlead F16 (kN)."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    _lines(ax, c, ["F56x_N", "F56y_N", "F16x_N", "F16y_N"], scale=1e-3)
    ax.set_ylabel("force on the drag rope (kN)")
    ax.set_title("Drag rope dynamics (cf. paper Fig. 13)")
    return _save(fig, out_dir, "fig13_drag_rope_forces.png")


FIGURES = {
    plot_closure_error: ["closure_error_m"],
    plot_angular_accelerations: ["alpha4_rad_s2", "alpha6_rad_s2"],
    plot_bucket_trajectory: ["bucket_x_m", "bucket_y_m"],
    plot_hoist_accel_and_rope_speeds: ["alpha4_rad_s2", "r4_dot_m_s", "r6_dot_m_s"],
    plot_rope_forces: ["drag_tension_N", "hoist_tension_N"],
    plot_boom_forces: ["F12x_N", "F12y_N", "F32x_N", "F32y_N", "pendant_x_N", "pendant_y_N"],
    plot_hoist_rope_forces: ["F34x_N", "F34y_N", "F54x_N", "F54y_N"],
    plot_drag_rope_forces: ["F56x_N", "F56y_N", "F16x_N", "F16y_N"],
}


def plot_kinematics(columns, out_dir) -> list[Path]:
    """Figures 4, 6, 7, 8."""
    return [f(columns, out_dir) for f in list(FIGURES)[:4] if _has(columns, FIGURES[f])]


def plot_forces(columns, out_dir) -> list[Path]:
    """Figures 10-13."""
    return [f(columns, out_dir) for f in list(FIGURES)[4:] if _has(columns, FIGURES[f])]


def _has(columns, names):
    return "t_s" in columns and all(n in columns for n in names)


def plot_all(columns: dict[str, np.ndarray], out_dir) -> list[Path]:
    """Every figure whose columns are present; returns the written paths."""
    return [f(columns, out_dir) for f, need in FIGURES.items() if _has(columns, need)]


def read_columns(csv_path) -> dict[str, np.ndarray]:
    """timeseries.csv -> {column: array}."""
    data = np.genfromtxt(csv_path, delimiter=",", names=True)
    return {n: np.asarray(data[n], dtype=float) for n in data.dtype.names}
