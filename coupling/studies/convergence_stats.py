"""Convergence with resolution over replicate ensembles (pure functions, no files): issue 16,
Build item 3.

Each radius r_k of a ladder (coarsest first) has an ensemble of N replicate runs; for a quantity
(a ``summary.json`` scalar, e.g. ``mean_cutting_resistance_N``) its ``ensemble.json`` entry gives
the mean, the sample standard deviation and n (:mod:`coupling.studies.ensemble_stats`).

- **The finest two agree** when their difference is not significant at the stated level: Welch's
  unequal-variance t-test on the two ensembles' means (Welch 1947, Biometrika 34; the statistic
  and its Welch-Satterthwaite degrees of freedom from ``scipy.stats.ttest_ind_from_stats``), and
  the two t intervals are reported with whether they overlap.  Separately, the relative change
  |f_fine - f_coarse| / |f_fine| is compared with a tolerance (the grid-convergence test of Roache
  1998, Verification and Validation in Computational Science and Engineering).
- **Richardson extrapolation** over the three finest radii r1 > r2 > r3 with one refinement ratio
  q = r1 / r2 = r2 / r3, where the means change monotonically and by less at each refinement:
  observed order p = ln((f1 - f2) / (f2 - f3)) / ln q, limit f_inf = f3 + (f3 - f2) / (q^p - 1)
  (Richardson 1911; Roache 1998, ch. 5).  Otherwise no estimate, with the reason.
"""
from __future__ import annotations

import math
from typing import Mapping, Sequence

LEVEL = 0.95
RATIO_TOL = 0.05      # refinement ratios within 5 % of each other count as one ratio


def _stat(ens: Mapping, q: str) -> dict | None:
    s = ens.get(q)
    if not isinstance(s, Mapping) or s.get("mean") is None:
        return None
    return s


def finest_pair(rows: Sequence[Mapping], q: str, level: float = LEVEL, rel_tol: float = 0.10) -> dict:
    """The two finest rows (``rows`` coarsest first, each ``{"disc_radius_m", "ensemble"}``) for
    quantity ``q``: means, intervals, n, relative change, Welch p, whether the intervals overlap,
    whether the difference is significant at ``level``, and whether the change is within ``rel_tol``."""
    from scipy.stats import ttest_ind_from_stats

    if len(rows) < 2:
        raise ValueError("need at least two radii")
    a, b = rows[-2], rows[-1]                       # coarser, finer
    sa, sb = _stat(a["ensemble"], q), _stat(b["ensemble"], q)
    out = {"quantity": q, "coarse_radius_m": a["disc_radius_m"], "fine_radius_m": b["disc_radius_m"]}
    if sa is None or sb is None:
        return {**out, "verdict": f"{q}: not measured at the two finest radii"}
    ma, mb = float(sa["mean"]), float(sb["mean"])
    rel = 0.0 if ma == mb else (abs(mb - ma) / abs(mb) if mb != 0 else math.inf)
    out.update(coarse_mean=ma, fine_mean=mb, coarse_ci95=sa.get("ci95"), fine_ci95=sb.get("ci95"),
               coarse_n=sa.get("n"), fine_n=sb.get("n"), relative_change=rel, rel_tol=rel_tol,
               within_tolerance=bool(rel <= rel_tol), level=level)
    if sa.get("std") is None or sb.get("std") is None or (sa.get("n") or 0) < 2 or (sb.get("n") or 0) < 2:
        out.update(welch_p=None, significant=None, ci_overlap=None,
                   verdict=("within tolerance" if rel <= rel_tol else "outside tolerance")
                   + " (fewer than 2 replicates: no interval, no test)")
        return out
    t, p = ttest_ind_from_stats(mb, float(sb["std"]), int(sb["n"]), ma, float(sa["std"]), int(sa["n"]),
                                equal_var=False)
    if not math.isfinite(p):          # no spread in either ensemble: equal means agree, others differ
        p = 1.0 if ma == mb else 0.0
    (alo, ahi), (blo, bhi) = sa["ci95"], sb["ci95"]
    overlap = not (ahi < blo or bhi < alo)
    significant = bool(p < 1.0 - level)
    out.update(welch_t=float(t), welch_p=float(p), significant=significant, ci_overlap=bool(overlap))
    if rel <= rel_tol:
        verdict = f"converged: the finest two differ by {100 * rel:.1f} % <= {100 * rel_tol:.0f} %"
    elif not significant:
        verdict = (f"not shown converged: the finest two differ by {100 * rel:.1f} % but not significantly "
                   f"(Welch p = {p:.2f}); more replicates would tell")
    else:
        verdict = (f"not converged: the finest two differ by {100 * rel:.1f} %, significantly "
                   f"(Welch p = {p:.2g} < {1 - level:.2f})")
    out["verdict"] = verdict
    return out


def richardson(radii: Sequence[float], means: Sequence[float]) -> dict:
    """Richardson extrapolation over the three finest (``radii`` coarsest first): ``{"order_p",
    "extrapolated", "ratio"}`` or ``{"reason"}`` where it does not apply (module docstring)."""
    if len(radii) < 3:
        return {"reason": "fewer than three radii"}
    (r1, r2, r3), (f1, f2, f3) = radii[-3:], means[-3:]
    if None in (f1, f2, f3):
        return {"reason": "a mean is missing"}
    q1, q2 = r1 / r2, r2 / r3
    if not (q1 > 1 and q2 > 1) or abs(q1 - q2) > RATIO_TOL * q2:
        return {"reason": f"refinement ratios differ ({q1:.3g}, {q2:.3g})"}
    d1, d2 = f1 - f2, f2 - f3
    if d1 == 0 or d2 == 0 or d1 * d2 < 0:
        return {"reason": "the means do not change monotonically"}
    if abs(d2) >= abs(d1):
        return {"reason": "the change does not shrink with refinement (no asymptotic range)"}
    q = 0.5 * (q1 + q2)
    p = math.log(d1 / d2) / math.log(q)                   # observed order (Richardson 1911)
    f_inf = f3 + (f3 - f2) / (q ** p - 1.0)               # extrapolated limit, same unit as f
    return {"order_p": p, "extrapolated": f_inf, "ratio": q}
