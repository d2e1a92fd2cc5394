"""Replicates of a sweep's design points: their seeds, each point's mean and confidence interval
over its replicates (the statistics columns of ``sweep.csv``), and the significance of the
differences between neighbouring design points (``sweep_significance.csv``).  Pure functions,
no files; docs/SWEEPS.md, section "Replicates".

Seeds. Replicate k of design point c runs with ``run.seed`` = ``replicate_seeds(cell_seed(b, c),
N)[k]`` (:func:`coupling.studies.replicates.replicate_seeds`, the seeds ``coupling.run`` gives its
own replicates), where ``b`` is the run.seed point c would run with (its design level, else the
sweep's ``set``, else the base config, else the run's default) and ``cell_seed(b, c)`` =
``SeedSequence(b, spawn_key=(h_c,)).generate_state(1)[0] & 0x7fffffff``, ``h_c`` the 40-bit hash
of c's factor levels in its run id (``run-<10 hex digits>``).  The seeds therefore depend on the
point's levels, not on its position in the design (adding a level keeps every other point's
seeds), and a larger N keeps the first replicates.  A seed that an earlier point of the design
already has is skipped for that point's next one, so no two runs of the sweep share a bed.

Statistics. Per point and response over its ok replicates where the response is a finite number:
mean, sample std and Student-t 95 % interval (:func:`coupling.studies.ensemble_stats.t_interval`),
and n.  Significance: for two neighbouring points (the same levels of every factor but one, whose
levels are adjacent in its ordered list of levels) Welch's unequal-variances t-test of the two
replicate samples (``scipy.stats.ttest_ind(..., equal_var=False)``; Welch 1947, "The
generalization of Student's problem when several different population variances are involved",
Biometrika 34(1/2)), two-sided, significant when p < the level; one test per pair and response,
not corrected for the number of tests.
"""
from __future__ import annotations

import json
import math
import warnings
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from coupling.studies.ensemble_stats import LEVEL, t_interval
from coupling.studies.procs import finite_number
from coupling.studies.replicates import replicate_name, replicate_seeds

__all__ = ["SEED_RULE", "STAT_SUFFIXES", "CELL_OK", "SIGNIFICANCE_COLUMNS", "cell_seed", "sweep_seeds",
           "stat_columns", "response_stats", "level_order", "neighbour_pairs", "significance_table",
           "significance_summary", "replicate_name"]

SEED_RULE = ("seed of replicate k of design point c: replicate_seeds(cell_seed, N)[k] "
             "(coupling.studies.replicates), cell_seed = numpy.random.SeedSequence(run.seed of c, "
             "spawn_key=(int(run_id[4:], 16),)).generate_state(1)[0] & 0x7fffffff; a seed an earlier "
             "design point already has is skipped")
STAT_SUFFIXES = ("_std", "_ci95_lo", "_ci95_hi", "_n")
# statuses of a design point whose responses have a mean: every replicate ok, or some of them
CELL_OK = ("ok", "partial")
SIGNIFICANCE_COLUMNS = ("response", "factor", "level_a", "level_b", "run_id_a", "run_id_b", "other_levels",
                        "mean_a", "mean_b", "mean_difference", "n_a", "n_b", "t_statistic", "welch_df",
                        "p_value", "significance_level", "significant", "note")


# ----------------------------------------------------------------------------------------------
# Seeds
# ----------------------------------------------------------------------------------------------

def cell_seed(base_seed: int, run_id: str) -> int:
    """The seed a design point's replicates are spawned from (module docstring), in 0 .. 2^31 - 1."""
    h = int(run_id.split("-", 1)[1], 16)  # the hash of the point's levels (sweep_design.run_id)
    word = np.random.SeedSequence(int(base_seed), spawn_key=(h,)).generate_state(1, np.uint32)[0]
    return int(word) & 0x7FFFFFFF


def sweep_seeds(cells: Iterable[tuple[str, int]], n: int) -> dict[str, list[int]]:
    """``{run_id: [seed of replicate 0 .. n-1]}`` for ``(run_id, base seed)`` in design order; no
    seed twice in the sweep (a seed an earlier point has is skipped: the next child is taken)."""
    used: set[int] = set()
    out: dict[str, list[int]] = {}
    for rid, base in cells:
        root = cell_seed(base, rid)
        m = n
        while True:   # replicate_seeds(root, m) extends replicate_seeds(root, m - 1)
            seeds = [s for s in replicate_seeds(root, m) if s not in used]
            if len(seeds) >= n:
                break
            m += n - len(seeds)
        out[rid] = seeds[:n]
        used.update(out[rid])
    return out


# ----------------------------------------------------------------------------------------------
# One design point's statistics
# ----------------------------------------------------------------------------------------------

def stat_columns(responses: Sequence[str]) -> list[str]:
    """The statistics columns of sweep.csv after the means: ``<r>_std, <r>_ci95_lo, <r>_ci95_hi,
    <r>_n`` for each response in turn."""
    return [f"{r}{s}" for r in responses for s in STAT_SUFFIXES]


def response_stats(values: Sequence[Any], level: float = LEVEL) -> dict[str, Any]:
    """``{mean, std, ci95_lo, ci95_hi, n, finite}`` of one response over a point's ok replicates:
    the finite numbers among ``values`` (``finite``), their Student-t interval
    (:func:`coupling.studies.ensemble_stats.t_interval`); n < 2: std and bounds None."""
    finite = [v for v in (finite_number(x) for x in values) if v is not None]
    st = t_interval(finite, level)
    lo, hi = st["ci95"] if st["ci95"] else (None, None)
    return {"mean": st["mean"], "std": st["std"], "ci95_lo": lo, "ci95_hi": hi, "n": st["n"],
            "finite": finite}


# ----------------------------------------------------------------------------------------------
# Neighbouring design points and their differences
# ----------------------------------------------------------------------------------------------

def _key(v: Any) -> str:
    return json.dumps(v, sort_keys=True)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def level_order(points: Sequence, factor: str) -> list[Any]:
    """The distinct levels of ``factor`` among ``points`` (objects with ``levels``: ``((key,
    value), ...)``), ascending when all are numbers, else in the order of the design."""
    seen: dict[str, Any] = {}
    for p in points:
        v = dict(p.levels)[factor]
        seen.setdefault(_key(v), v)
    levels = list(seen.values())
    if all(_is_number(v) for v in levels):
        levels.sort(key=float)
    return levels


def neighbour_pairs(points: Sequence, factor_keys: Sequence[str]) -> list[tuple[str, Any, Any]]:
    """``(factor, point_a, point_b)`` for every two points that have the same level of every factor
    but ``factor``, whose levels are adjacent in :func:`level_order` (a's the lower); in the order of
    point a in the design, then of the factors.  A full factorial of levels L_1 .. L_F has
    sum_i (L_i - 1) prod_{j != i} L_j of them; a Latin hypercube (no two points share a level) none."""
    index = {f: {_key(v): i for i, v in enumerate(level_order(points, f))} for f in factor_keys}
    coords = {}
    for p in points:
        lv = dict(p.levels)
        coords[tuple(index[f][_key(lv[f])] for f in factor_keys)] = p
    pairs = []
    for p in points:
        lv = dict(p.levels)
        c = tuple(index[f][_key(lv[f])] for f in factor_keys)
        for i, f in enumerate(factor_keys):
            q = coords.get(c[:i] + (c[i] + 1,) + c[i + 1:])
            if q is not None:
                pairs.append((f, p, q))
    return pairs


def _welch(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    """(t, df, p) of Welch's two-sided t-test of mean(b) - mean(a) (scipy.stats.ttest_ind with
    equal_var=False; Welch 1947); NaN where scipy gives NaN (both samples constant and equal)."""
    from scipy.stats import ttest_ind

    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)   # scipy's precision note on constant samples
        res = ttest_ind(np.asarray(b, float), np.asarray(a, float), equal_var=False)
    df = getattr(res, "df", float("nan"))
    return float(res.statistic), float(df), float(res.pvalue)


def _num(x: float) -> float | None:
    return x if x is not None and math.isfinite(x) else None


def significance_table(points: Sequence, factor_keys: Sequence[str], responses: Sequence[str],
                       samples: Mapping[str, Mapping[str, Sequence[float]]],
                       level: float = 0.05) -> list[dict]:
    """One row (:data:`SIGNIFICANCE_COLUMNS`) per neighbouring pair (:func:`neighbour_pairs`) and
    response, pairs first: ``samples[run_id][response]`` is the point's replicate values (finite
    numbers; a point absent from ``samples`` has none).  ``mean_difference`` = mean_b - mean_a, in
    the response's unit; ``t_statistic``, ``welch_df`` and ``p_value`` from :func:`_welch`;
    ``significant`` = p < ``level``, None (blank) where there is no test: fewer than 2 values in a
    point (``note``), or both points constant (p NaN: False when their means are equal)."""
    if not 0.0 < level < 1.0:
        raise ValueError(f"significance_level: must be in (0, 1), got {level}")
    rows = []
    for factor, pa, pb in neighbour_pairs(points, factor_keys):
        la, lb = dict(pa.levels), dict(pb.levels)
        other = "; ".join(f"{k}={la[k]}" for k in factor_keys if k != factor)
        for resp in responses:
            a = list(samples.get(pa.run_id, {}).get(resp, ()))
            b = list(samples.get(pb.run_id, {}).get(resp, ()))
            ma = float(np.mean(a)) if a else None
            mb = float(np.mean(b)) if b else None
            row = {"response": resp, "factor": factor, "level_a": la[factor], "level_b": lb[factor],
                   "run_id_a": pa.run_id, "run_id_b": pb.run_id, "other_levels": other,
                   "mean_a": ma, "mean_b": mb,
                   "mean_difference": (mb - ma) if a and b else None, "n_a": len(a), "n_b": len(b),
                   "t_statistic": None, "welch_df": None, "p_value": None,
                   "significance_level": level, "significant": None, "note": ""}
            if len(a) < 2 or len(b) < 2:
                row["note"] = "fewer than 2 replicate values in a point: no test"
            else:
                t, df, p = _welch(a, b)
                row.update(t_statistic=_num(t), welch_df=_num(df), p_value=_num(p))
                if math.isnan(p):
                    row["significant"] = False
                    row["note"] = "no spread in either point and equal means"
                else:
                    row["significant"] = bool(p < level)
                    if math.isinf(t):
                        row["note"] = "no spread in either point: the difference is exact"
            rows.append(row)
    return rows


def significance_summary(rows: Sequence[dict], level: float) -> list[str]:
    """A few lines for the console: how many differences are significant, per response and factor,
    beside how many a sweep in which nothing mattered would flag by chance (level x tests)."""
    tested = [r for r in rows if r["significant"] is not None]
    if not rows:
        return ["significance: no two design points are neighbours (same levels but one, adjacent); "
                "no table"]
    sig = [r for r in tested if r["significant"]]
    lines = [f"significance (Welch t-test, two-sided, level {level:g}, per comparison, uncorrected): "
             f"{len(sig)} of {len(tested)} neighbour differences significant, ~{level * len(tested):.1f} "
             f"expected by chance if no factor mattered" + (f"; {len(rows) - len(tested)} not testable "
                                                             "(fewer than 2 values)" if len(tested) < len(rows) else "")]
    responses = list(dict.fromkeys(r["response"] for r in rows))
    factors = list(dict.fromkeys(r["factor"] for r in rows))
    for resp in responses:
        parts = []
        for f in factors:
            t = [r for r in tested if r["response"] == resp and r["factor"] == f]
            if t:
                parts.append(f"{f} {sum(r['significant'] for r in t)}/{len(t)}")
        if parts:
            lines.append(f"  {resp}: " + ", ".join(parts))
    return lines
