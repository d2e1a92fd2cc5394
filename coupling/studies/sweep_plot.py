"""The sweep's figure: main effects, the mean of each response at each level of each factor
(``sweep.png``), from the rows of ``sweep.csv``; with replicates, each design point's mean and its
Student-t 95 % interval (the ``<response>_ci95_lo/hi`` columns) drawn as an error bar beside it."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from coupling.io.files import atomic_savefig
from coupling.studies.procs import finite_number as as_float
from coupling.studies.sweep_design import Sweep
from coupling.studies.sweep_replicates import CELL_OK


# ----------------------------------------------------------------------------------------------
# Main-effects plot
# ----------------------------------------------------------------------------------------------



def main_effects(rows: Sequence[dict], factor: str, response: str,
                 max_levels: int = 8) -> tuple[list[Any], list[float], list[int]]:
    """Mean of ``response`` over the successful design points (status ok, or partial: some
    replicates failed, the mean is the others') at each level of ``factor``.

    A factor with more than ``max_levels`` distinct values (a Latin hypercube) is cut into
    ``max(2, min(5, n // 2))`` equal-count bins, each labelled by its mean level.
    Returns (levels, means, counts); levels without a numeric response are left out.
    """
    import numpy as np

    pts = [(r[factor], as_float(r[response])) for r in rows if r.get("status") in CELL_OK]
    pts = [(lvl, y) for lvl, y in pts if y is not None]
    if not pts:
        return [], [], []
    distinct = []
    for lvl, _ in pts:
        if lvl not in distinct:
            distinct.append(lvl)
    numeric = all(as_float(d) is not None for d in distinct)
    if numeric and len(distinct) > max_levels:
        xs = np.array([as_float(lvl) for lvl, _ in pts])
        ys = np.array([y for _, y in pts])
        order = np.argsort(xs)
        bins = np.array_split(order, max(2, min(5, len(xs) // 2)))
        return ([float(xs[b].mean()) for b in bins], [float(ys[b].mean()) for b in bins],
                [len(b) for b in bins])
    if numeric:
        distinct.sort(key=as_float)
    means, counts = [], []
    for d in distinct:
        ys = [y for lvl, y in pts if lvl == d]
        means.append(float(np.mean(ys)))
        counts.append(len(ys))
    return distinct, means, counts


def point_intervals(rows: Sequence[dict], factor: str, response: str) -> list[tuple[float, float, float, float]]:
    """``(x, mean, lo, hi)`` of every successful point with a finite interval of ``response``
    (``<response>_ci95_lo/hi``), x its level of ``factor`` (categorical levels: their index in
    :func:`main_effects`' order) nudged sideways so the points at one level do not overlap."""
    import numpy as np

    pts = []
    for r in rows:
        m, lo, hi = (as_float(r.get(response)), as_float(r.get(f"{response}_ci95_lo")),
                     as_float(r.get(f"{response}_ci95_hi")))
        if r.get("status") in CELL_OK and None not in (m, lo, hi):
            pts.append((r[factor], m, lo, hi))
    if not pts:
        return []
    distinct = []
    for lvl, *_ in pts:
        if lvl not in distinct:
            distinct.append(lvl)
    numeric = all(as_float(d) is not None for d in distinct)
    if numeric:
        distinct.sort(key=as_float)
        xs = [as_float(d) for d in distinct]
    else:
        xs = [float(i) for i in range(len(distinct))]
    gaps = np.diff(xs)
    width = 0.3 * (float(gaps[gaps > 0].min()) if np.any(gaps > 0) else 1.0)   # of the level spacing
    out = []
    for d, x in zip(distinct, xs):
        here = [p for p in pts if p[0] == d]
        for i, (_, m, lo, hi) in enumerate(here):
            dx = 0.0 if len(here) == 1 else width * (i / (len(here) - 1) - 0.5)
            out.append((x + dx, m, lo, hi))
    return out


def plot_main_effects(sweep: Sweep, rows: Sequence[dict], path: Path) -> None:
    """sweep.png: one panel per (response, factor), mean response at each factor level, with the
    grand mean as a dashed line; with replicates, every design point's mean and 95 % interval as a
    grey error bar at its level."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    responses, factors = sweep.config.responses, sweep.factor_keys
    # one y scale per response row, so the factors' effects on it compare at a glance
    fig, axes = plt.subplots(len(responses), len(factors), squeeze=False, sharey="row",
                             figsize=(3.2 * len(factors) + 0.8, 2.4 * len(responses) + 0.6))
    ok = [r for r in rows if r.get("status") in CELL_OK]
    replicated = getattr(sweep, "replicates", 1) > 1
    for i, resp in enumerate(responses):
        grand = [as_float(r[resp]) for r in ok]
        grand = [g for g in grand if g is not None]
        for j, fac in enumerate(factors):
            ax = axes[i][j]
            levels, means, _ = main_effects(rows, fac, resp)
            if levels:
                numeric = all(as_float(v) is not None for v in levels)
                x = [float(v) for v in levels] if numeric else list(range(len(levels)))
                if replicated:
                    bars = point_intervals(rows, fac, resp)
                    if bars:
                        bx, bm, blo, bhi = (np.array(c) for c in zip(*bars))
                        ax.errorbar(bx, bm, yerr=[bm - blo, bhi - bm], fmt=".", color="0.6", ms=3,
                                    elinewidth=0.8, capsize=2, zorder=1)
                ax.plot(x, means, "o-", zorder=2)
                if not numeric:
                    ax.set_xticks(x, [str(v) for v in levels])
                ax.axhline(float(np.mean(grand)), color="0.5", ls="--", lw=0.8)
            else:
                ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center")
            if i == len(responses) - 1:
                ax.set_xlabel(fac, fontsize=8)
            if j == 0:
                ax.set_ylabel(resp, fontsize=8)
            ax.tick_params(labelsize=7)
    n_bad = len(rows) - len(ok)
    what = (f"{len(ok)} points of {sweep.replicates} replicates (bars: each point's 95 % t-interval)"
            if replicated else f"{len(ok)} runs ok")
    fig.suptitle(f"main effects: {sweep.config_path.name}, {what}"
                 + (f", {n_bad} not ok" if n_bad else ""), fontsize=10)
    fig.tight_layout()
    try:
        atomic_savefig(fig, path, dpi=100)
    finally:
        plt.close(fig)
