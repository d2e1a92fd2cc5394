"""The sweep's figure: main effects, the mean of each response at each level of each factor
(``sweep.png``), from the rows of ``sweep.csv``."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from coupling.io.files import atomic_savefig
from coupling.studies.procs import finite_number as as_float
from coupling.studies.sweep_design import Sweep


# ----------------------------------------------------------------------------------------------
# Main-effects plot
# ----------------------------------------------------------------------------------------------



def main_effects(rows: Sequence[dict], factor: str, response: str,
                 max_levels: int = 8) -> tuple[list[Any], list[float], list[int]]:
    """Mean of ``response`` over the successful runs at each level of ``factor``.

    A factor with more than ``max_levels`` distinct values (a Latin hypercube) is cut into
    ``max(2, min(5, n // 2))`` equal-count bins, each labelled by its mean level.
    Returns (levels, means, counts); levels without a numeric response are left out.
    """
    import numpy as np

    pts = [(r[factor], as_float(r[response])) for r in rows if r.get("status") == "ok"]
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


def plot_main_effects(sweep: Sweep, rows: Sequence[dict], path: Path) -> None:
    """sweep.png: one panel per (response, factor), mean response at each factor level, with the
    grand mean as a dashed line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    responses, factors = sweep.config.responses, sweep.factor_keys
    # one y scale per response row, so the factors' effects on it compare at a glance
    fig, axes = plt.subplots(len(responses), len(factors), squeeze=False, sharey="row",
                             figsize=(3.2 * len(factors) + 0.8, 2.4 * len(responses) + 0.6))
    ok = [r for r in rows if r.get("status") == "ok"]
    for i, resp in enumerate(responses):
        grand = [as_float(r[resp]) for r in ok]
        grand = [g for g in grand if g is not None]
        for j, fac in enumerate(factors):
            ax = axes[i][j]
            levels, means, _ = main_effects(rows, fac, resp)
            if levels:
                numeric = all(as_float(v) is not None for v in levels)
                x = [float(v) for v in levels] if numeric else list(range(len(levels)))
                ax.plot(x, means, "o-")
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
    fig.suptitle(f"main effects: {sweep.config_path.name}, {len(ok)} runs ok"
                 + (f", {n_bad} not ok" if n_bad else ""), fontsize=10)
    fig.tight_layout()
    try:
        atomic_savefig(fig, path, dpi=100)
    finally:
        plt.close(fig)
