"""Figures of an ensemble of replicates: one PNG per headline column, each replicate as a thin line,
the ensemble mean as a thick one and its confidence interval as a band (``fill_between``).
Drawn only from what the replicates and the ensemble wrote (``timeseries.csv``,
``ensemble_timeseries.csv``), written atomically (:func:`coupling.io.panels.save_figure`)."""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from coupling.io.panels import new_figure, save_figure
from coupling.studies.ensemble_stats import band_columns

# (column, axis label, scale to the axis unit)
HEADLINE = (("cutting_resistance_N", "Cutting resistance (kN)", 1e-3),
            ("hoist_tension_N", "Hoist rope tension (kN)", 1e-3),
            ("drag_tension_N", "Drag rope tension (kN)", 1e-3),
            ("payload_kg", "Payload (t)", 1e-3))


def plot_bands(ensemble: Mapping[str, np.ndarray], series: Mapping[str, Mapping[str, np.ndarray]],
               folder: Path, level_pct: float = 95.0) -> list[Path]:
    """``folder/<column>.png`` for each :data:`HEADLINE` column the ensemble has; returns the paths."""
    folder = Path(folder)
    t = ensemble["t_s"]
    written = []
    for col, label, scale in HEADLINE:
        m, lo, hi = band_columns(col)
        if m not in ensemble:
            continue
        fig, (ax,) = new_figure(1, f"{col}: {len(series)} replicates, mean and {level_pct:g} % CI")
        for name, s in series.items():
            ax.plot(s["t_s"], s[col] * scale, lw=0.6, alpha=0.45, color="0.45")
        ax.fill_between(t, ensemble[lo] * scale, ensemble[hi] * scale, color="C0", alpha=0.3,
                        lw=0, label=f"{level_pct:g} % CI of the mean")
        ax.plot(t, ensemble[m] * scale, color="C0", lw=1.8, label="mean")
        ax.plot([], [], lw=0.6, color="0.45", label="replicates")
        ax.set_xlabel("t (s)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.35)
        ax.legend(loc="best", fontsize=8)
        written.append(save_figure(fig, folder / f"{col}.png"))
    return written
