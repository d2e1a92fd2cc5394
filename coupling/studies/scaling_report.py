"""The scaling study's analysis and figure: power-law fit of the cost per substep against the disc
count, memory per disc, and ``scaling.png``. Both read rows of ``scaling.csv`` (as dicts), so the
figure can be redrawn from a finished study's file."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

from coupling.io.files import atomic_savefig
from coupling.studies.procs import finite_number as num

MiB = 2.0 ** 20   # bytes in a mebibyte (the unit of the peak_rss_MiB column)


# ----------------------------------------------------------------------------------------------
# Analysis: power-law fit, memory per disc
# ----------------------------------------------------------------------------------------------

def fit_power_law(n: Sequence[float], cost: Sequence[float]) -> tuple[float, float]:
    """Least squares of log(cost) = log(c) + p log(n); returns (p, c). Needs two distinct n."""
    import numpy as np

    x = np.log(np.asarray(n, dtype=float))
    y = np.log(np.asarray(cost, dtype=float))
    if x.size < 2 or np.ptp(x) == 0.0:
        raise ValueError("a power-law fit needs at least two distinct disc counts")
    p, log_c = np.polyfit(x, y, 1)
    return float(p), float(math.exp(log_c))


def fit_line(x: Sequence[float], y: Sequence[float]) -> tuple[float, float]:
    """Least squares y = a + b x; returns (b, a)."""
    import numpy as np

    xa = np.asarray(x, dtype=float)
    if xa.size < 2 or np.ptp(xa) == 0.0:
        raise ValueError("a line fit needs at least two distinct x")
    b, a = np.polyfit(xa, np.asarray(y, dtype=float), 1)
    return float(b), float(a)




def analyse(rows: Sequence[dict], fit_min_n_discs: int = 0) -> dict:
    """Fitted cost exponents (coupled and DEM alone) and memory slope over the successful rungs."""
    ok = [r for r in rows if r["status"] == "ok" and num(r.get("n_discs"))
          and (num(r["n_discs"]) or 0) >= fit_min_n_discs]
    out: dict[str, Any] = {"fit_min_n_discs": fit_min_n_discs}
    for key, col in (("cost_exponent", "coupled_ms_per_substep"),
                     ("dem_cost_exponent", "dem_ms_per_substep")):
        pts = [(num(r["n_discs"]), num(r.get(col))) for r in ok]
        pts = [(n, c) for n, c in pts if c is not None and c > 0]
        try:
            p, c = fit_power_law([n for n, _ in pts], [c for _, c in pts])
            out[key], out[f"{key}_prefactor_ms"] = p, c
        except ValueError as exc:
            out[key], out[f"{key}_prefactor_ms"] = None, None
            out[f"{key}_note"] = str(exc)
        if key == "cost_exponent":
            ns = [n for n, _ in pts]
            out["fit_n_discs_min"] = int(min(ns)) if ns else None
            out["fit_n_discs_max"] = int(max(ns)) if ns else None
            out["fit_rungs"] = [r["rung"] for r in ok if num(r.get(col)) and num(r[col]) > 0]
    every = [(num(r["n_discs"]), num(r.get("coupled_ms_per_substep"))) for r in rows
             if r["status"] == "ok" and num(r.get("n_discs"))]
    every = [(n, c) for n, c in every if c is not None and c > 0]
    try:  # the same fit over every successful rung, whatever fit_min_n_discs says
        out["cost_exponent_all_rungs"] = fit_power_law([n for n, _ in every], [c for _, c in every])[0]
    except ValueError:
        out["cost_exponent_all_rungs"] = None
    # memory against N over every successful rung (fit_min_n_discs is about timing)
    mem = [(num(r["n_discs"]), num(r.get("peak_rss_MiB"))) for r in rows
           if r["status"] == "ok" and num(r.get("n_discs"))]
    mem = [(n, m) for n, m in mem if m is not None]
    try:
        slope, icpt = fit_line([n for n, _ in mem], [m * MiB for _, m in mem])
        out["rss_slope_B_per_disc"], out["rss_intercept_MiB"] = slope, icpt / MiB
    except ValueError:
        out["rss_slope_B_per_disc"], out["rss_intercept_MiB"] = None, None
    return out


# ----------------------------------------------------------------------------------------------
# Plot
# ----------------------------------------------------------------------------------------------

def plot_scaling(rows: Sequence[dict], fit: dict, path: Path) -> None:
    """scaling.png: cost per substep vs disc count (log-log, O(N) line); resistance vs radius."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    ok = [r for r in rows if r["status"] == "ok" and num(r.get("n_discs"))]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.3))
    for col, label, marker in (("coupled_ms_per_substep", "coupled", "o"),
                               ("dem_ms_per_substep", "DEM alone", "s")):
        pts = sorted((num(r["n_discs"]), num(r.get(col))) for r in ok)
        pts = [(n, c) for n, c in pts if c is not None and c > 0]
        if pts:
            ax1.loglog(*zip(*pts), marker=marker, label=label)
    ref = [(num(r["n_discs"]), num(r.get("coupled_ms_per_substep")) or num(r.get("dem_ms_per_substep")))
           for r in ok]
    ref = [(n, c) for n, c in ref if c]
    if ref:
        n = np.array([p[0] for p in ref])
        c = np.array([p[1] for p in ref])
        k = float(np.exp(np.mean(np.log(c) - np.log(n))))  # O(N) line through the points' centre
        grid = np.geomspace(n.min() / 1.5, n.max() * 1.5, 20)
        ax1.loglog(grid, k * grid, "k--", lw=1, label="O(N) reference")
    title = "cost per substep"
    if fit.get("cost_exponent") is not None:
        title += (f": fitted exponent {fit['cost_exponent']:.3f} "
                  f"(N {fit['fit_n_discs_min']:,}..{fit['fit_n_discs_max']:,})")
    elif fit.get("cost_exponent_all_rungs") is not None:
        title += f": exponent over all rungs {fit['cost_exponent_all_rungs']:.3f}"
    ax1.set(xlabel="disc count N", ylabel="wall time per substep [ms]", title=title)
    for r in rows:
        if r["status"] != "ok":
            ax1.annotate(f"{r['rung']}: {r['status']}", xy=(0.02, 0.95 - 0.06 * rows.index(r)),
                         xycoords="axes fraction", fontsize=8, color="tab:red", va="top")
    if ok:
        ax1.legend(loc="lower right", fontsize=8)
    for col, label, marker in (("mean_cutting_resistance_N", "mean", "o"),
                               ("peak_cutting_resistance_N", "peak", "^")):
        pts = sorted((num(r["disc_radius_m"]), num(r.get(col))) for r in ok)
        pts = [(x * 1e3, y) for x, y in pts if x is not None and y is not None]
        if pts:
            ax2.plot(*zip(*pts), marker=marker, label=label)
    ax2.set_xscale("log")
    radii_mm = sorted({num(r["disc_radius_m"]) * 1e3 for r in ok if num(r["disc_radius_m"])})
    if radii_mm:  # label the rungs' radii themselves, not log-axis decades
        from matplotlib.ticker import NullFormatter

        ax2.set_xticks(radii_mm, [f"{x:g}" for x in radii_mm])
        ax2.xaxis.set_minor_formatter(NullFormatter())
    ax2.set(xlabel="disc radius [mm]", ylabel="cutting resistance [N]",
            title="cutting resistance in the window (does it converge?)")
    if ok:
        ax2.legend(fontsize=8)
    else:
        for ax in (ax1, ax2):
            ax.text(0.5, 0.5, "no successful rung", transform=ax.transAxes, ha="center")
    fig.tight_layout()
    try:
        atomic_savefig(fig, path, dpi=110)
    finally:
        plt.close(fig)
