"""The operating-envelope study: ``python -m coupling.sweep configs/envelope.yaml``.

A sweep YAML with an ``envelope:`` section (:mod:`coupling.studies.envelope_config`) runs its
factorial grid of the physical dig (the winch commands of the dig phase, say, with replicates) as
every sweep does; then this module reads each cell's replicates from their ``summary.json`` files
and writes, beside ``sweep.csv``:

- ``envelope.json``: every cell's mean, sample std and Student-t interval at ``envelope.level`` of
  each quantity (:data:`QUANTITIES`), its checks against the fill target and the limits, and
  ``recommended``: the chosen settings with their uncertainty (or null with ``reason``);
- ``envelope_<quantity>.png``: one map per quantity, the mean in colour, each cell annotated with
  its mean and the interval's half-width (:mod:`coupling.studies.envelope_report`);
- ``envelope.html``: one self-contained page, the maps embedded and a table of every cell.

The recommendation. A cell is *feasible* when, on the means over its ok replicates, its fill
factor (at ``fill_at`` bucket lengths of drag; a replicate that did not drag that far counts with
its final fill, ``fill_factor``) is at least ``fill_target``, its energy per bank m3 is defined (a
payload was won; its mean is over the replicates that won one) and every peak force named in
``limits`` is at most its limit.  The recommended
cell is the feasible cell of least mean ``specific_energy_kWh_per_bcm``.

Its uncertainty: the interval of its mean energy (Student-t, :func:`t_interval`), the intervals of
its fill and peaks against the target and the limits, and a nonparametric bootstrap of the choice
itself (Efron & Tibshirani 1993, "An Introduction to the Bootstrap", ch. 6): in each of
``bootstrap_resamples`` resamples every cell's replicates are drawn with replacement (numpy's
``Generator.integers``, seeded by ``bootstrap_seed``), the means, feasibility and the cheapest
feasible cell are found again; ``chosen_fraction`` is the share of resamples that choose the
recommended cell, ``alternatives`` the other cells chosen and how often, ``feasible_fraction``
per cell how often it is feasible.

The boom-foot force is ``hypot(|peak F12x|, |peak F12y|)`` of the run's peaks (each component's
largest magnitude over the run): an upper bound of the largest |F12| at any one time, so a cell
judged within ``max_boom_foot_force_N`` is within it.

``python -m coupling.studies.envelope CONFIG [--out DIR]`` rewrites the report from the runs
already in ``--out`` without running any (a changed limit or target, say).
"""
from __future__ import annotations

import argparse
import math
import sys
import warnings
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from coupling.io.files import atomic_write_json
from coupling.studies.ensemble_stats import t_interval
from coupling.studies.envelope_config import LIMITS, check_limits
from coupling.studies.procs import finite_number
from coupling.studies.study_config import EXIT_BAD_CONFIG, ConfigError, lookup

__all__ = ["QUANTITIES", "MAPS", "ENVELOPE_JSON", "ENVELOPE_HTML", "replicate_values", "cell_stats",
           "recommend", "envelope_cells", "write_envelope", "main"]

ENVELOPE_JSON = "envelope.json"
ENVELOPE_HTML = "envelope.html"
JUDGED = "fill_factor_judged"
ENERGY = "specific_energy_kWh_per_bcm"

# quantity -> (label, unit, where it comes from in summary.json)
QUANTITIES: dict[str, tuple[str, str, str]] = {
    "fill_factor_at_2_bucket_lengths": ("fill factor at 2 bucket lengths", "-",
                                        "fill_factor_at_2_bucket_lengths (null: not dragged that far)"),
    "fill_factor_at_3_bucket_lengths": ("fill factor at 3 bucket lengths", "-",
                                        "fill_factor_at_3_bucket_lengths (null: not dragged that far)"),
    JUDGED: ("fill factor judged against the target", "-",
             "fill_factor_at_<fill_at> bucket lengths, else (not dragged that far) fill_factor"),
    "fill_factor": ("final fill factor", "-", "fill_factor"),
    ENERGY: ("energy per bank m3", "kWh/bcm", "specific_energy_kWh_per_bcm (null: no payload)"),
    "fill_time_s": ("dig time (to 90 % of the most payload)", "s", "fill_time_s (null: no payload)"),
    "peak_hoist_tension_N": ("peak hoist tension", "N", "|peaks.hoist_tension_N.value|"),
    "peak_drag_tension_N": ("peak drag tension", "N", "|peaks.drag_tension_N.value|"),
    "peak_boom_foot_force_N": ("peak boom-foot force (bound)", "N",
                               "hypot(|peaks.F12x_N.value|, |peaks.F12y_N.value|)"),
    "final_payload_kg": ("final payload", "kg", "final_payload_kg"),
}
# the quantities drawn as maps (the others are in envelope.json and the table)
MAPS = ("fill_factor_at_2_bucket_lengths", "fill_factor_at_3_bucket_lengths", JUDGED, ENERGY,
        "fill_time_s", "peak_hoist_tension_N", "peak_drag_tension_N", "peak_boom_foot_force_N")

FILL_RULE = ("fill factor at fill_at bucket lengths of drag (fill_factor_at_N_bucket_length(s) of "
             "summary.json); a replicate that did not drag that far counts with its final fill "
             "(fill_factor); fill_at: final: always the final fill")
RECOMMENDATION_RULE = ("among the cells whose mean fill (fill_rule) >= fill_target, whose mean "
                       "energy per bank m3 is defined and whose mean peak of each limited force <= "
                       "its limit, the one of least mean specific_energy_kWh_per_bcm")
UNCERTAINTY_RULE = ("Student-t interval of each mean at `level`; bootstrap of the choice: every "
                    "cell's replicates resampled with replacement, feasibility and the cheapest "
                    "feasible cell found again; chosen_fraction = share of resamples choosing the "
                    "recommended cell (Efron & Tibshirani 1993, ch. 6)")


# ----------------------------------------------------------------------------------------------
# One replicate, one cell
# ----------------------------------------------------------------------------------------------

def _abs(v: Any) -> float:
    x = finite_number(v)
    return abs(x) if x is not None else math.nan


def _num(v: Any) -> float:
    x = finite_number(v)
    return x if x is not None else math.nan


def replicate_values(summary: Mapping, fill_at: int | str) -> dict[str, float]:
    """Each of :data:`QUANTITIES` of one run's ``summary.json`` (NaN when the run has none), and
    ``fill_judged_on_final``: 1.0 when the judged fill is the final fill because the run did not
    drag ``fill_at`` bucket lengths, else 0.0."""
    out = {q: _num(summary.get(q)) for q in ("fill_factor_at_2_bucket_lengths",
                                            "fill_factor_at_3_bucket_lengths", "fill_factor",
                                            ENERGY, "fill_time_s", "final_payload_kg")}
    final = out["fill_factor"]
    if fill_at == "final":
        at = math.nan
    else:
        n = int(fill_at)
        at = _num(summary.get(f"fill_factor_at_{n}_bucket_length{'s' if n > 1 else ''}"))
    out[JUDGED] = at if math.isfinite(at) else final
    out["fill_judged_on_final"] = 0.0 if math.isfinite(at) else 1.0
    out["peak_hoist_tension_N"] = _abs(lookup(summary, "peaks.hoist_tension_N.value"))
    out["peak_drag_tension_N"] = _abs(lookup(summary, "peaks.drag_tension_N.value"))
    # |F12(t)| <= hypot(max|F12x|, max|F12y|): an upper bound of the boom-foot force's magnitude
    out["peak_boom_foot_force_N"] = float(np.hypot(_abs(lookup(summary, "peaks.F12x_N.value")),
                                                   _abs(lookup(summary, "peaks.F12y_N.value"))))
    return out


def _clean(v: Any) -> Any:
    """NaN and inf as None (JSON null)."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def cell_stats(values: Sequence[float], level: float) -> dict[str, Any]:
    """``{mean, std, ci_lo, ci_hi, half_width, n, values}`` of one quantity over a cell's ok
    replicates (the finite ones): Student-t interval at ``level``; n < 2: no interval."""
    finite = [float(v) for v in values if v is not None and math.isfinite(v)]
    st = t_interval(finite, level)
    lo, hi = st["ci95"] if st["ci95"] else (None, None)
    half = None if lo is None else (hi - lo) / 2.0
    return {"mean": st["mean"], "std": st["std"], "ci_lo": lo, "ci_hi": hi, "half_width": half,
            "n": st["n"], "values": [_clean(float(v)) for v in values]}


# ----------------------------------------------------------------------------------------------
# The recommendation
# ----------------------------------------------------------------------------------------------

def _feasible(fill: np.ndarray, energy: np.ndarray, peaks: Mapping[str, np.ndarray],
              fill_target: float, limits: Mapping[str, float]) -> np.ndarray:
    """Elementwise feasibility of means (NaN fails every comparison: infeasible)."""
    with np.errstate(invalid="ignore"):
        ok = (fill >= fill_target) & np.isfinite(energy)
        for key, limit in limits.items():
            ok &= peaks[LIMITS[key]] <= limit
    return ok


def _checks(stats: Mapping[str, dict], fill_target: float, limits: Mapping[str, float]) -> dict[str, bool]:
    def le(q, bound):
        m = stats[q]["mean"]
        return m is not None and m <= bound

    fill = stats[JUDGED]["mean"]
    out = {"fill_target": fill is not None and fill >= fill_target,
           "energy_defined": stats[ENERGY]["mean"] is not None}
    out.update({key: le(LIMITS[key], lim) for key, lim in limits.items()})
    return out


def recommend(cells: Sequence[Mapping], fill_target: float, limits: Mapping[str, float], *,
              level: float = 0.95, resamples: int = 2000, seed: int = 0) -> dict[str, Any]:
    """The envelope's statistics and choice from its cells.

    ``cells``: ``[{"run_id", "settings": {factor: level}, "samples": {quantity: [value per ok
    replicate, NaN where none]}}, ...]`` (every quantity of :data:`QUANTITIES` not given is NaN).
    Returns ``{"cells": [cell with "quantities" (cell_stats of each), "checks", "feasible",
    "feasible_fraction", "chosen_fraction"], "recommended": {...} or None, "reason": None or why,
    "no_feasible_fraction": share of resamples with no feasible cell}`` (module docstring)."""
    limits = check_limits(dict(limits))
    names = list(QUANTITIES)
    out_cells = []
    for c in cells:
        samples = {q: [float(v) for v in c["samples"].get(q, [])] for q in names}
        n = max((len(v) for v in samples.values()), default=0)
        samples = {q: v if len(v) == n else [math.nan] * n for q, v in samples.items()}
        stats = {q: cell_stats(samples[q], level) for q in names}
        checks = _checks(stats, fill_target, limits)
        out_cells.append({**{k: v for k, v in c.items() if k != "samples"}, "n_ok": n,
                          "quantities": stats, "checks": checks, "feasible": all(checks.values()),
                          "_samples": samples})
    # the bootstrap: every cell's replicates drawn with replacement, the choice made again
    rng = np.random.default_rng(seed)
    needed = [JUDGED, ENERGY, *{LIMITS[k] for k in limits}]
    boot = {q: np.full((len(out_cells), resamples), np.nan) for q in needed}
    for i, c in enumerate(out_cells):
        n = c["n_ok"]
        if n == 0:
            continue
        idx = rng.integers(0, n, size=(resamples, n))
        for q in needed:
            draws = np.asarray(c["_samples"][q], dtype=float)[idx]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)   # a resample of only NaN: NaN
                boot[q][i] = np.nanmean(draws, axis=1)
    feas = _feasible(boot[JUDGED], boot[ENERGY], boot, fill_target, limits)
    energy = np.where(feas, boot[ENERGY], np.inf)
    if out_cells:
        pick = np.where(np.isfinite(energy).any(axis=0), np.argmin(energy, axis=0), -1)
    else:
        pick = np.full(resamples, -1)
    for i, c in enumerate(out_cells):
        c["feasible_fraction"] = float(feas[i].mean()) if resamples else None
        c["chosen_fraction"] = float(np.mean(pick == i))
        del c["_samples"]
    none_fraction = float(np.mean(pick == -1))
    feasible = [i for i, c in enumerate(out_cells) if c["feasible"]]
    result: dict[str, Any] = {"cells": out_cells, "no_feasible_fraction": none_fraction}
    if not feasible:
        result.update(recommended=None, reason=_why_none(out_cells, fill_target, limits))
        return result
    best = min(feasible, key=lambda i: out_cells[i]["quantities"][ENERGY]["mean"])
    c = out_cells[best]
    q = c["quantities"]
    margins = {"fill_target": {"target": fill_target, "mean": q[JUDGED]["mean"], "ci_lo": q[JUDGED]["ci_lo"],
                               "met_at_ci_lo": None if q[JUDGED]["ci_lo"] is None
                               else q[JUDGED]["ci_lo"] >= fill_target}}
    for key, lim in limits.items():
        s = q[LIMITS[key]]
        margins[key] = {"limit": lim, "mean": s["mean"], "ci_hi": s["ci_hi"],
                        "within_at_ci_hi": None if s["ci_hi"] is None else s["ci_hi"] <= lim}
    alternatives = sorted(({"run_id": o["run_id"], "settings": o["settings"],
                            "chosen_fraction": o["chosen_fraction"]}
                           for o in out_cells if o is not c and o["chosen_fraction"] > 0),
                          key=lambda a: -a["chosen_fraction"])
    factors = list(c["settings"])
    spread = {f: {} for f in factors}
    for o in out_cells:
        if o["chosen_fraction"] > 0:
            for f in factors:
                key = str(o["settings"][f])
                spread[f][key] = spread[f].get(key, 0.0) + o["chosen_fraction"]
    e = q[ENERGY]
    result.update(reason=None, recommended={
        "run_id": c["run_id"], "settings": dict(c["settings"]),
        "specific_energy_kWh_per_bcm": {k: e[k] for k in ("mean", "std", "ci_lo", "ci_hi", "half_width", "n")},
        "fill_factor_judged": {k: q[JUDGED][k] for k in ("mean", "ci_lo", "ci_hi", "n")},
        "chosen_fraction": c["chosen_fraction"], "feasible_fraction": c["feasible_fraction"],
        "alternatives": alternatives, "settings_chosen_fraction": spread, "margins": margins,
        "level": level, "resamples": resamples,
        "statement": _statement(c, level, resamples)})
    return result


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def _statement(c: Mapping, level: float, resamples: int) -> str:
    e = c["quantities"][ENERGY]
    settings = ", ".join(f"{k} = {v}" for k, v in c["settings"].items())
    ci = (f" ({level:.0%} interval {_fmt(e['ci_lo'])} to {_fmt(e['ci_hi'])})" if e["ci_lo"] is not None
          else " (one replicate: no interval)")
    return (f"recommended: {settings}: {_fmt(e['mean'])} kWh per bank m3{ci}; chosen in "
            f"{c['chosen_fraction']:.0%} of {resamples} bootstrap resamples of the replicates")


def _why_none(cells: Sequence[Mapping], fill_target: float, limits: Mapping[str, float]) -> str:
    if not cells:
        return "no cell has a finished run"
    parts = []
    n = len(cells)
    for check, text in [("fill_target", f"below the fill target {fill_target}"),
                        ("energy_defined", "without payload (no energy per bank m3)"),
                        *[(k, f"above {k} = {_fmt(v)}") for k, v in limits.items()]]:
        bad = sum(not c["checks"][check] for c in cells)
        if bad:
            parts.append(f"{bad} {text}")
    empty = sum(c["n_ok"] == 0 for c in cells)
    if empty:
        parts.append(f"{empty} without an ok replicate")
    return (f"no cell meets the fill target and the limits on its means: of {n} cells, "
            + ", ".join(parts))


# ----------------------------------------------------------------------------------------------
# From the sweep's run folders to the report
# ----------------------------------------------------------------------------------------------

def envelope_cells(sweep, out_dir: Path) -> list[dict]:
    """Every design point's cell: run id, settings, status (ok: every replicate complete, partial,
    none) and the :func:`replicate_values` of its complete replicates' ``summary.json``."""
    from coupling.studies.sweep import finished_result, point_jobs

    env = sweep.config.envelope
    jobs = point_jobs(sweep, Path(out_dir).resolve())
    cells = []
    for p in sweep.points:
        done = [finished_result(j) for j in jobs[p.run_id]]
        ok = [d["summary"] for d in done if d is not None]
        vals = [replicate_values(s, env.fill_at) for s in ok]
        samples = {q: [v[q] for v in vals] for q in (*QUANTITIES, "fill_judged_on_final")}
        status = "ok" if len(ok) == len(done) else ("partial" if ok else "none")
        cells.append({"run_id": p.run_id, "settings": dict(p.levels), "status": status,
                      "replicates": len(done), "samples": samples,
                      "fill_judged_on_final": int(sum(samples["fill_judged_on_final"]))})
    return cells


def write_envelope(sweep, out_dir: Path, *, quiet: bool = False) -> dict:
    """envelope.json, the maps and envelope.html from the runs in ``out_dir``; returns the JSON."""
    from coupling.studies.envelope_report import write_html, write_maps

    out_dir = Path(out_dir)
    env = sweep.config.envelope
    cells = envelope_cells(sweep, out_dir)
    res = recommend(cells, env.fill_target, env.limits, level=env.level,
                    resamples=env.bootstrap_resamples, seed=env.bootstrap_seed)
    factors = sweep.config.design.factors
    doc = {
        "study": "operating envelope", "config": str(sweep.config_path), "base_config": str(sweep.base_config),
        "replicates": sweep.replicates,
        "x": {"key": env.x, "levels": list(factors[env.x])},
        "y": {"key": env.y, "levels": list(factors[env.y])},
        "other_factors": {k: list(v) for k, v in factors.items() if k not in (env.x, env.y)},
        "fill_target": env.fill_target, "fill_at": env.fill_at, "fill_rule": FILL_RULE,
        "limits": check_limits(env.limits), "level": env.level,
        "boom_foot_force_rule": QUANTITIES["peak_boom_foot_force_N"][2] + ": an upper bound of max |F12|",
        "recommendation_rule": RECOMMENDATION_RULE, "uncertainty_rule": UNCERTAINTY_RULE,
        "bootstrap": {"resamples": env.bootstrap_resamples, "seed": env.bootstrap_seed,
                      "method": "numpy.random.default_rng(seed).integers: replicates drawn with replacement per cell"},
        "quantities": {q: {"label": lab, "unit": u, "source": src} for q, (lab, u, src) in QUANTITIES.items()},
        "cells": res["cells"], "recommended": res["recommended"], "reason": res["reason"],
        "no_feasible_fraction": res["no_feasible_fraction"],
    }
    doc["maps"] = write_maps(doc, out_dir)
    doc["html"] = ENVELOPE_HTML
    atomic_write_json(out_dir / ENVELOPE_JSON, doc, allow_nan=False)
    write_html(doc, out_dir / ENVELOPE_HTML)
    if not quiet:
        rec = doc["recommended"]
        print(rec["statement"] if rec else f"no recommendation: {doc['reason']}", file=sys.stderr)
        print(f"wrote {out_dir / ENVELOPE_JSON}, {out_dir / ENVELOPE_HTML} and {len(doc['maps'])} maps",
              file=sys.stderr)
    return doc


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m coupling.studies.envelope CONFIG [--out DIR]``: the report from the runs already
    in DIR (none is run). 0, or 2 for a bad config or one without an envelope section."""
    from coupling.studies.sweep_design import load_sweep

    p = argparse.ArgumentParser(prog="python -m coupling.studies.envelope",
                                description="Write the operating-envelope report from a sweep's finished runs.")
    p.add_argument("config", help="sweep YAML with an envelope section, e.g. configs/envelope_smoke.yaml")
    p.add_argument("--out", help="the sweep's output folder (default runs/<config name>)")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    try:
        sweep = load_sweep(Path(args.config))
        if sweep.config.envelope is None:
            raise ConfigError(f"{args.config}: envelope: required key missing (an operating-envelope "
                              "study's axes, fill target and limits)")
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_CONFIG
    out = Path(args.out) if args.out else Path("runs") / Path(args.config).stem
    write_envelope(sweep, out, quiet=args.quiet)
    return 0


if __name__ == "__main__":
    sys.exit(main())
