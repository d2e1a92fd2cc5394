"""The pieces every run figure is drawn with: stacked time-series panels of recorded columns
(:func:`time_figure`), an atomic PNG write, and the error a figure raises when its columns are absent.
Drawn through matplotlib's object API on the Agg canvas (no display, no pyplot)."""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from coupling.io.files import atomic_savefig

Columns = Mapping[str, np.ndarray]


class MissingColumns(Exception):
    """A figure cannot be drawn: the named columns are not in the time series."""


def need_columns(cols: Columns, *names: str) -> None:
    """Raise :class:`MissingColumns` naming every one of ``names`` absent from ``cols``."""
    missing = [n for n in names if n not in cols]
    if missing:
        raise MissingColumns(", ".join(missing))


def save_figure(fig, path: Path) -> Path:
    """Write a figure atomically (``coupling.io.files``)."""
    return atomic_savefig(fig, path, dpi=120, format="png")


def new_figure(n_panels: int, title: str, height_per_panel: float = 2.6):
    """A figure of ``n_panels`` stacked axes sharing t (Agg canvas); returns (figure, axes)."""
    from matplotlib.figure import Figure  # Agg canvas, no pyplot

    fig = Figure(figsize=(8.0, 0.9 + height_per_panel * n_panels), layout="constrained")
    axes = fig.subplots(n_panels, 1, sharex=True, squeeze=False)[:, 0]
    fig.suptitle(title)
    return fig, list(axes)


# one line of a time-series panel: (column, legend, scale to the axis unit)
Line = tuple[str, str, float]


@dataclass(frozen=True)
class Panel:
    """One axes of a time figure: its label, its lines, log scale, a column whose peak is marked."""
    ylabel: str
    lines: tuple[Line, ...]
    log: bool = False
    peak: str | None = None  # a column whose maximum is marked with its value and time


def time_figure(cols: Columns, path: Path, title: str, panels: Sequence[Panel]) -> Path:
    """Draw panels of columns against t_s; lines whose column is absent are left out (warned),
    a panel with none left is dropped, and a figure with no panel raises MissingColumns."""
    need_columns(cols, "t_s")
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
    fig, axes = new_figure(len(kept), title)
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
    return save_figure(fig, path)


def rate(cols: Columns, name: str) -> np.ndarray:
    """d(name)/dt by second-order differences on the recorded samples (np.gradient: central
    inside, one-sided second order at the ends; exact for a quadratic in t)."""
    t, y = cols["t_s"], cols[name]
    if len(t) < 3:
        return np.full_like(y, np.nan)
    return np.gradient(y, t, edge_order=2)


def need_any_column(cols: Columns, *names: str) -> None:
    """Raise :class:`MissingColumns` when none of ``names`` is in ``cols``."""
    if not any(n in cols for n in names):
        raise MissingColumns(", ".join(names))


kN = 1e-3  # N -> kN for axis scaling
DEG = 180.0 / math.pi  # rad -> degrees
