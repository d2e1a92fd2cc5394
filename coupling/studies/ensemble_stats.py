"""Statistics of an ensemble of replicate runs (pure functions, no files).

Each replicate is one sample of the case: the same configuration on a bed drawn from another seed.
For a quantity X measured once per replicate (a ``summary.json`` scalar, or a time-series column
at one output time) over the n replicates where it is finite:

- mean  x_bar = sum(x_i) / n
- std   s = sqrt(sum((x_i - x_bar)^2) / (n - 1))            (sample standard deviation, ddof 1)
- sem   s / sqrt(n)                                          (standard error of the mean)
- ci    x_bar -+ t_{1 - a/2, n-1} s / sqrt(n), a = 1 - level  (Student's t interval for the mean;
  Student 1908, "The probable error of a mean", Biometrika 6(1); NIST/SEMATECH e-Handbook of
  Statistical Methods, section 7.2.2.1), the quantile from ``scipy.stats.t.ppf``.

The t interval assumes the replicate values are independent draws from one normal distribution;
it covers the true mean at the stated level exactly then, and approximately for moderately skewed
quantities at small n (tests/test_replicates.py measures the coverage).  With n < 2 there is no
spread to estimate: std, sem and the interval are None (JSON null) and NaN in the time series.
Units are those of the quantity (the interval of ``drag_tension_N`` is in N).
"""
from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

LEVEL = 0.95
METHOD = ("Student t interval for the mean over replicates: mean -+ t.ppf(1 - (1 - level) / 2, n - 1) "
          "* std / sqrt(n), std with ddof 1 (scipy.stats.t); n counts the replicates where the value "
          "is finite")

__all__ = ["LEVEL", "METHOD", "t_interval", "t_interval_rows", "summary_scalars", "ensemble_scalars",
           "ensemble_timeseries", "band_columns"]


def _t_quantile(level: float, df):
    """t_{1 - a/2, df}, a = 1 - level (two-sided); ``df`` a number or an array (>= 1)."""
    from scipy.stats import t as student_t

    if not 0.0 < level < 1.0:
        raise ValueError(f"level: must be in (0, 1), got {level}")
    return student_t.ppf(0.5 + 0.5 * level, df)


def t_interval(values: Sequence[float], level: float = LEVEL) -> dict:
    """``{"mean", "std", "sem", "ci95": [lo, hi], "n"}`` of the finite ``values`` (the key reads
    ``ci95`` whatever ``level``; pass the default for a 95 % interval).  n = 0: every field None
    but n; n = 1: the mean, the rest None."""
    x = np.asarray([float(v) for v in values], dtype=float)
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        return {"mean": None, "std": None, "sem": None, "ci95": None, "n": 0}
    mean = float(np.mean(x))
    if n < 2:
        return {"mean": mean, "std": None, "sem": None, "ci95": None, "n": n}
    std = float(np.std(x, ddof=1))
    sem = std / math.sqrt(n)
    half = float(_t_quantile(level, n - 1)) * sem
    return {"mean": mean, "std": std, "sem": sem, "ci95": [mean - half, mean + half], "n": n}


def t_interval_rows(samples: np.ndarray, level: float = LEVEL) -> dict[str, np.ndarray]:
    """Column-wise :func:`t_interval` of ``samples`` (replicates along axis 0): arrays ``mean``,
    ``std``, ``lo``, ``hi`` and ``n`` over the other axes; NaN samples are left out cell by cell,
    cells with n < 2 have NaN std and bounds (n = 0: NaN mean too)."""
    a = np.asarray(samples, dtype=float)
    ok = np.isfinite(a)
    n = ok.sum(axis=0)
    total = np.where(ok, a, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, total / np.maximum(n, 1), np.nan)
        dev2 = np.where(ok, (a - mean) ** 2, 0.0).sum(axis=0)
        std = np.where(n > 1, np.sqrt(dev2 / np.maximum(n - 1, 1)), np.nan)
        half = _t_quantile(level, np.maximum(n - 1, 1)) * std / np.sqrt(np.maximum(n, 1))
    half = np.where(n > 1, half, np.nan)
    return {"mean": mean, "std": std, "lo": mean - half, "hi": mean + half, "n": n}


def _number(v) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return float(v)


def summary_scalars(summary: Mapping) -> dict[str, float | None]:
    """The numbers of one ``summary.json``: every top-level int or float (booleans aside), a null
    kept as None (a quantity this run did not reach, e.g. ``fill_time_s``), and each peak's value
    as ``peaks.<column>.value``; lists and other mappings are not scalars."""
    out: dict[str, float | None] = {}
    for key, v in summary.items():
        if key == "peaks" and isinstance(v, Mapping):
            for col, peak in v.items():
                if isinstance(peak, Mapping) and "value" in peak:
                    out[f"peaks.{col}.value"] = _number(peak["value"])
            continue
        if v is None:
            out[key] = None
        elif _number(v) is not None:
            out[key] = _number(v)
    return out


def ensemble_scalars(summaries: Mapping[str, Mapping], level: float = LEVEL) -> dict[str, dict]:
    """For every scalar key of any replicate's summary (``{name: summary}``), its
    :func:`t_interval` over the replicates, plus ``missing``: the names whose value is absent,
    null or not finite (left out of n), when there are any.  Keys in first-seen order."""
    per = {name: summary_scalars(s) for name, s in summaries.items()}
    keys: list[str] = []
    for vals in per.values():
        keys += [k for k in vals if k not in keys]
    out = {}
    for key in keys:
        got, missing = [], []
        for name, vals in per.items():
            v = vals.get(key)
            if v is None or not math.isfinite(v):
                missing.append(name)
            else:
                got.append(v)
        stat = t_interval(got, level)
        if missing:
            stat["missing"] = missing
        out[key] = stat
    return out


def band_columns(col: str) -> tuple[str, str, str]:
    """The ensemble time-series columns of ``col``: mean and the interval's bounds."""
    return f"{col}_mean", f"{col}_ci95_lo", f"{col}_ci95_hi"


def ensemble_timeseries(series: Mapping[str, Mapping[str, np.ndarray]], level: float = LEVEL,
                        time_key: str = "t_s", time_tol_s: float = 0.0) -> dict[str, np.ndarray]:
    """The mean and interval of every column across replicates (``{name: {column: array}}``), row by
    row on their common time grid: ``{t_s, <col>_mean, <col>_ci95_lo, <col>_ci95_hi, ...}``, ``t_s``
    the replicates' mean row time.

    Row n of a coupled run lies within half a substep of n ``run.output_interval_s``, and each bed
    has its own substep (from its smallest disc), so the replicates' row times of one case differ
    by up to the largest substep: pass that as ``time_tol_s``.  Raises ValueError naming the
    replicate whose row count, row times (beyond ``time_tol_s``) or columns differ from the
    first's (then they are not one ensemble).
    """
    if not series:
        raise ValueError("no replicate time series to combine")
    names = list(series)
    first = series[names[0]]
    if time_key not in first:
        raise ValueError(f"{names[0]}: no {time_key} column")
    t = np.asarray(first[time_key], dtype=float)
    cols = [c for c in first if c != time_key]
    for name in names[1:]:
        s = series[name]
        other = [c for c in s if c != time_key]
        if set(other) != set(cols):
            diff = sorted(set(other) ^ set(cols))
            raise ValueError(f"{name}: columns differ from {names[0]}'s ({', '.join(diff[:6])})")
        ts = np.asarray(s.get(time_key, []), dtype=float)
        off = float(np.max(np.abs(ts - t))) if ts.shape == t.shape and t.size else 0.0
        if ts.shape != t.shape or not off <= time_tol_s:
            raise ValueError(f"{name}: output times differ from {names[0]}'s ({ts.size} rows against "
                             f"{t.size}, at most {off:.3g} s apart, allowed {time_tol_s:.3g} s); "
                             "replicates must share run.duration_s and run.output_interval_s")
    t_mean = np.mean(np.stack([np.asarray(series[n][time_key], dtype=float) for n in names]), axis=0)
    out: dict[str, np.ndarray] = {time_key: t_mean}
    for col in cols:
        st = t_interval_rows(np.stack([np.asarray(series[n][col], dtype=float) for n in names]), level)
        m, lo, hi = band_columns(col)
        out[m], out[lo], out[hi] = st["mean"], st["lo"], st["hi"]
    return out
