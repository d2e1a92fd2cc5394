"""The calibration search (issue 15, item 4): find the contact micro-parameters that meet a material's
targets, and say how much each target depends on each parameter.

``python -m coupling.calibrate NAME --search`` runs it (docs/CALIBRATION.md, "The search"):

1. **Design.** A Latin hypercube (``scipy.stats.qmc.LatinHypercube``) of ``search.trials`` points over
   the box of ``search.parameters`` (contact keys, and ``shape.spacing`` for a clump's shape, with their
   bounds).  Every trial is one calibration
   (``python -m coupling.calibrate TRIAL.yaml --seeds K``) run as a child process in a Dask task on the
   sweeps' cluster (:func:`coupling.studies.sweep.start_client`), on each bed seed of
   ``search.design_seeds`` (default bed 1 alone), the same beds for every point, so that the trials
   differ by their parameters and not by their beds (common random numbers); with k beds a point
   has k trials, and the surfaces fit them all.
2. **Fit.** A response surface per target over the parameters scaled to [0, 1], by least squares:
   linear or full quadratic, whichever predicts the trials left out one at a time better (the PRESS
   statistic; the quadratic needs two spare trials).  Its residual standard deviation and its
   leave-one-out error are the fit's error.
3. **Choose.** ``scipy.optimize.minimize`` (L-BFGS-B in the box, started from the best trials and the
   centre) of the misfit sum_k ((y_k(x) - target_k) / tolerance_k)^2 over the fitted targets.  The
   bulk density is not searched: the solid density becomes target / predicted area fraction
   (rho_bulk = phi_2D rho_s, docs/CALIBRATION.md), and cohesion_N scales with it so that the heaps'
   cohesion-to-weight ratio (the Bond number) stays as searched.
4. **Verify.** The choice is calibrated again on the ``search.verify_seeds`` beds; the measured values
   are the means over those beds, each with its spread.  When every fitted target and the density
   pass on the means the search ends; otherwise the verification runs join the trials and the surface is refitted
   (up to ``search.rounds`` times).  The answer is the verified round with the lowest misfit of the
   verified means (a refit on noisy trials can verify worse than an earlier round).

Sensitivities: the gradient of each fitted surface at the choice, per unit of each parameter and
over the parameter's searched range, and the standardised coefficients of a linear regression over
the whole design (the share of a target's spread over the design that each parameter explains).

Outputs in DIR: ``trials/NNN_*/`` (each trial's material file, calibration and log), ``search.json``,
``search.png``, and ``NAME.yaml``: the material with the chosen parameters and a ``calibrated``
section holding the verified means.  A rerun with the same ``--out`` reuses every finished trial.
"""
from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from coupling.core.material import TARGET_KEYS, MaterialSpec, clump_aspect_ratio
from coupling.io.files import atomic_write_json, atomic_write_text


# ---------------------------------------------------------------- design and response surfaces
def latin_hypercube(bounds: dict[str, tuple[float, float]], n: int, seed: int) -> list[dict[str, float]]:
    """``n`` points of a Latin hypercube over the box ``bounds`` (scipy.stats.qmc, optimised for
    low centred discrepancy), as dicts of parameter values in their own units."""
    from scipy.stats import qmc

    names = list(bounds)
    u = qmc.LatinHypercube(d=len(names), seed=seed, optimization="random-cd").random(n)
    lo = np.array([bounds[k][0] for k in names])
    hi = np.array([bounds[k][1] for k in names])
    x = qmc.scale(u, lo, hi)
    return [{k: float(v) for k, v in zip(names, row)} for row in x]


def to_unit(params: dict[str, float], bounds: dict[str, tuple[float, float]]) -> np.ndarray:
    """Parameters scaled to [0, 1] over their searched range: u = (p - lo) / (hi - lo)."""
    return np.array([(params[k] - lo) / (hi - lo) for k, (lo, hi) in bounds.items()])


def from_unit(u: np.ndarray, bounds: dict[str, tuple[float, float]]) -> dict[str, float]:
    return {k: float(lo + ui * (hi - lo)) for ui, (k, (lo, hi)) in zip(u, bounds.items())}


def _features(u: np.ndarray, quadratic: bool) -> np.ndarray:
    """Rows [1, u_i, (u_i u_j for i <= j)] of a quadratic (or linear) response surface."""
    u = np.atleast_2d(u)
    cols = [np.ones(len(u))] + [u[:, i] for i in range(u.shape[1])]
    if quadratic:
        p = u.shape[1]
        cols += [u[:, i] * u[:, j] for i in range(p) for j in range(i, p)]
    return np.column_stack(cols)


def n_quadratic_terms(p: int) -> int:
    """(p + 1)(p + 2) / 2 coefficients of a full quadratic in p variables."""
    return (p + 1) * (p + 2) // 2


def _least_squares(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Least-squares coefficients, residuals and the leave-one-out prediction error sum of squares
    PRESS = sum_i (e_i / (1 - h_ii))^2 [target units^2], h_ii the hat matrix's diagonal (Allen 1974;
    Montgomery, Design and Analysis of Experiments, the PRESS statistic): the squared error of
    predicting each trial from a surface fitted to the others, without refitting.  Infinite when a
    trial is fitted exactly (h_ii = 1: no spare point to predict it from)."""
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    res = y - X @ coef
    h = np.einsum("ij,ji->i", X, np.linalg.pinv(X))         # diag(X X^+)
    if np.any(h > 1.0 - 1e-9):
        return coef, res, math.inf
    return coef, res, float(np.sum((res / (1.0 - h)) ** 2))


@dataclass(frozen=True)
class Surface:
    """A least-squares response surface y(u) of one target over the scaled parameters u in [0, 1]^p."""
    coef: np.ndarray
    quadratic: bool
    residual_std: float     # sqrt(SSR / (n - terms)) in the target's units; NaN with no spare points
    r2: float
    n: int
    loo_rms: float = float("nan")   # sqrt(PRESS / n): the leave-one-out prediction error, target units

    @classmethod
    def fit(cls, u: np.ndarray, y: np.ndarray, quadratic: bool | None = None) -> "Surface":
        """The surface of the degree (linear or full quadratic) that predicts left-out trials best,
        by the PRESS statistic (:func:`_least_squares`); the quadratic is tried only with two spare
        trials at least.  On trials whose noise is larger than their curvature (a single bed per
        trial), the quadratic fits the noise and predicts worse: the linear one is then chosen.
        ``quadratic`` forces the degree."""
        u, y = np.atleast_2d(np.asarray(u, float)), np.asarray(y, float)
        n, p = u.shape
        fits = {}
        for quad in ((False, True) if quadratic is None else (quadratic,)):
            if quad and quadratic is None and n < n_quadratic_terms(p) + 2:
                continue
            X = _features(u, quad)
            fits[quad] = (X.shape[1],) + _least_squares(X, y)
        # the lower PRESS wins; a tie (both infinite) keeps the linear surface
        quad = min(fits, key=lambda q: (fits[q][3], q))
        terms, coef, res, press = fits[quad]
        dof = n - terms
        ss_tot = float(np.sum((y - y.mean()) ** 2))
        return cls(coef=coef, quadratic=quad,
                   residual_std=float(np.sqrt(res @ res / dof)) if dof > 0 else float("nan"),
                   r2=1.0 - float(res @ res) / ss_tot if ss_tot > 0 else float("nan"), n=n,
                   loo_rms=float(np.sqrt(press / n)) if math.isfinite(press) else float("nan"))

    def __call__(self, u: np.ndarray) -> float:
        return float((_features(np.asarray(u, float), self.quadratic) @ self.coef)[0])

    def gradient(self, u: np.ndarray) -> np.ndarray:
        """dy/du at ``u`` (target units per unit of the scaled parameter), analytic."""
        u = np.asarray(u, float)
        p = len(u)
        g = self.coef[1:1 + p].copy()
        if self.quadratic:
            k = 1 + p
            for i in range(p):
                for j in range(i, p):
                    c = self.coef[k]
                    if i == j:
                        g[i] += 2.0 * c * u[i]
                    else:
                        g[i] += c * u[j]
                        g[j] += c * u[i]
                    k += 1
        return g


def _scale(value: float, tol: float) -> float:
    """A target's misfit unit: its tolerance, or for a zero tolerance 1 % of the value (at least 1)."""
    return tol if tol > 0 else max(abs(value) * 0.01, 1.0)


def misfit(pred: dict[str, float], targets: dict[str, tuple[float, float]]) -> float:
    """sum_k ((y_k - value_k) / tolerance_k)^2 over the fitted targets [-] (units: :func:`_scale`)."""
    return sum(((pred[k] - value) / _scale(value, tol)) ** 2 for k, (value, tol) in targets.items())


def choose(surfaces: dict[str, Surface], targets: dict[str, tuple[float, float]],
           starts: list[np.ndarray]) -> tuple[np.ndarray, float]:
    """The scaled point in [0, 1]^p that minimises the surfaces' misfit (scipy.optimize.minimize,
    L-BFGS-B with the analytic gradient, from each start; the best end wins)."""
    from scipy.optimize import minimize

    keys = list(targets)

    def f(u):
        pred = {k: surfaces[k](u) for k in keys}
        val = misfit(pred, targets)
        grad = np.zeros_like(u)
        for k in keys:
            value, tol = targets[k]
            grad += 2.0 * (pred[k] - value) / _scale(value, tol) ** 2 * surfaces[k].gradient(u)
        return val, grad

    best_u, best_f = None, math.inf
    p = len(starts[0])
    for u0 in starts:
        r = minimize(f, np.clip(u0, 0.0, 1.0), jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * p)
        if r.fun < best_f:
            best_u, best_f = np.asarray(r.x, float), float(r.fun)
    return best_u, best_f


def linear_standardised(u: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Standardised coefficients beta_i = b_i std(u_i) / std(y) of the linear regression of y on u
    over the design (dimensionless; their squares sum to about R^2 for a near-orthogonal design)."""
    u, y = np.atleast_2d(np.asarray(u, float)), np.asarray(y, float)
    X = _features(u, quadratic=False)
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    sy = float(np.std(y))
    return coef[1:] * np.std(u, axis=0) / sy if sy > 0 else np.full(u.shape[1], np.nan)


def sensitivities(surfaces: dict[str, Surface], u_opt: np.ndarray, bounds: dict[str, tuple[float, float]],
                  u_all: dict[str, np.ndarray], y_all: dict[str, np.ndarray]) -> dict:
    """Per target and parameter: dy/dp at the choice (target units per parameter unit), the change
    of y across the parameter's searched range at the choice (dy/du), and the standardised linear
    coefficient over the trials that measured it (``u_all[key]``: their scaled parameters)."""
    out = {}
    names = list(bounds)
    for key, s in surfaces.items():
        g = s.gradient(u_opt)
        beta = linear_standardised(u_all[key], y_all[key])
        out[key] = {name: {"per_unit": float(g[i] / (bounds[name][1] - bounds[name][0])),
                           "over_range": float(g[i]),
                           "standardised": float(beta[i])}
                    for i, name in enumerate(names)}
    return out


# ---------------------------------------------------------------- trials
def trial_material(mat: MaterialSpec, params: dict[str, float], solid_density_kg_m3: float | None = None,
                   tag: str = "") -> MaterialSpec:
    """``mat`` with the searched parameters (contact keys, ``shape.spacing``) and the solid density
    replaced; its search section dropped (a trial does not search)."""
    changes = dict(params)
    if solid_density_kg_m3 is not None:
        changes["solid_density_kg_m3"] = float(solid_density_kg_m3)
    m = mat.with_searched(**changes)
    raw = m.model_dump(mode="json", exclude_none=True)
    raw.pop("search", None)
    raw["name"] = f"{mat.name}{tag}"
    return MaterialSpec.model_validate(raw)


def material_yaml(mat: MaterialSpec, header: str = "") -> str:
    raw = mat.model_dump(mode="json", exclude_none=True)
    body = yaml.safe_dump(raw, sort_keys=False, default_flow_style=None, width=110)
    return "".join(f"# {line}\n" for line in header.splitlines()) + body


def _run_trial_task(task: dict) -> dict:
    """Dask task: one calibration as a child process (``python -m coupling.calibrate``), so that every
    trial has its own Taichi runtime; returns how it ended."""
    from coupling.studies.procs import child_env, run_child
    from coupling.studies.sweep import _kill_children_at_exit

    _kill_children_at_exit()
    argv = [sys.executable, "-m", "coupling.calibrate", task["material_path"], "--out", task["out"],
            "--size", task["size"], "--threads", "1", "--seeds", *map(str, task["seeds"])]
    res = run_child(argv, log_path=Path(task["out"]) / "calibrate.log", timeout_s=task["timeout_s"],
                    env=child_env(1), cwd=task["cwd"])
    return {"returncode": res.returncode, "wall_s": res.wall_time_s, "error": res.error()}


def _finished(out: Path, mat: MaterialSpec) -> dict | None:
    """The calibration.json in ``out`` when it was made from exactly ``mat``, else None."""
    try:
        res = json.loads((out / "calibration.json").read_text())
    except (OSError, ValueError):
        return None
    return res if res.get("material_spec") == mat.model_dump(mode="json") else None


# the targets, the area fraction (the density's reset), and the peak line through the origin (c = 0;
# reported: the friction angle of a soil whose contacts carry no tension, cutting_material's McKyes)
MEASURED = TARGET_KEYS + ("area_fraction", "friction_angle_origin_deg")


def measured_of(cal: dict) -> dict[str, float]:
    """The numbers of one calibration.json that the search uses (NaN where not measured)."""
    return {k: (float(cal[k]) if cal.get(k) is not None else float("nan")) for k in MEASURED}


class Runner:
    """Runs batches of calibrations in parallel on a Dask cluster (started on first use)."""

    def __init__(self, out: Path, *, size: str, workers: int, scheduler: str | None, timeout_s: float,
                 log: Callable[[str], None]):
        self.out, self.size, self.workers, self.scheduler = out, size, workers, scheduler
        self.timeout_s, self.log = timeout_s, log
        self.client = self.cluster = None
        self.n_run = 0

    def _client(self):
        if self.client is None:
            from coupling.studies.sweep import KillRunsOnClose, start_client

            self.client, self.cluster = start_client(self.scheduler, self.workers)
            self.client.register_plugin(KillRunsOnClose())
        return self.client

    def run(self, jobs: list[tuple[str, MaterialSpec, tuple[int, ...]]]) -> dict[str, dict | None]:
        """Calibrate every (name, material, seeds); returns name -> calibration.json (None: failed,
        with its reason logged).  Finished ones in ``out/trials/NAME`` are read, not rerun."""
        import os

        results: dict[str, dict | None] = {}
        todo = {}
        for name, mat, seeds in jobs:
            d = self.out / "trials" / name
            done = _finished(d, mat)
            if done is not None and done.get("seeds") == list(seeds):
                results[name] = done
                continue
            d.mkdir(parents=True, exist_ok=True)
            path = d / "material.yaml"
            atomic_write_text(path, material_yaml(mat, f"trial {name} of the calibration search"))
            todo[name] = (d, mat, seeds, path)
        if not todo:
            return results
        from distributed import as_completed

        client = self._client()
        futs = {}
        for name, (d, mat, seeds, path) in todo.items():
            task = dict(material_path=str(path.resolve()), out=str(d.resolve()), size=self.size,
                        seeds=list(seeds), timeout_s=self.timeout_s, cwd=os.getcwd())
            futs[client.submit(_run_trial_task, task, key=f"calibrate-{self.out.name}-{name}", pure=False)] = name
        for fut in as_completed(list(futs)):
            name = futs[fut]
            d, mat = todo[name][0], todo[name][1]
            try:
                how = fut.result()
            except Exception as exc:  # a worker that died
                how = {"returncode": None, "wall_s": float("nan"), "error": f"{type(exc).__name__}: {exc}"}
            cal = _finished(d, mat)
            self.n_run += 1
            if cal is None:
                self.log(f"calibrate --search: trial {name} FAILED ({how['error'] or 'no calibration.json'}); "
                         f"excluded (log: {d / 'calibrate.log'})")
            else:
                m = measured_of(cal)
                failed = f" ({', '.join(cal['errors'])} failed: unmeasured)" if cal.get("errors") else ""
                self.log(f"calibrate --search: trial {name} done in {how['wall_s']:.0f} s: " + ", ".join(
                    f"{k} {m[k]:.4g}" for k in ("repose_deg", "friction_angle_deg", "area_fraction")) + failed)
            results[name] = cal
        return results

    def close(self):
        from coupling.studies.sweep import close_client

        close_client(self.client, self.cluster)


# ---------------------------------------------------------------- the search
def _fmt(params: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.4g}" for k, v in params.items())


def bed_stats(values: list[float]) -> dict:
    """The verification beds' values with their mean, standard deviation and 95 % t interval
    (:func:`coupling.studies.ensemble_stats.t_interval`, the ensembles' own statistics)."""
    from coupling.studies.ensemble_stats import t_interval

    return {**t_interval(values), "values": [float(x) for x in values]}


def judge(mat: MaterialSpec, measured: dict, n_beds: int) -> tuple[dict[str, bool], dict[str, bool | None]]:
    """(whole, passes) of verified means ``measured`` (:func:`bed_stats` per key) over ``n_beds``
    beds: ``whole[k]``, every bed measured k; ``passes[k]``, the target of k met by the mean (None:
    no target).  A target is judged on every bed's value: a bed that could not measure it (a jammed
    heap) fails it, however well the others did."""
    whole = {k: measured[k]["mean"] is not None and measured[k]["n"] == n_beds for k in measured}
    passes = {}
    for k in TARGET_KEYS:
        t = getattr(mat.targets, k)
        passes[k] = None if t is None else bool(whole[k] and t.passes(measured[k]["mean"]))
    return whole, passes


def run_search(mat: MaterialSpec, out: Path, *, size: str = "quick", workers: int = 2,
               scheduler: str | None = None, timeout_s: float = 3600.0, log=print,
               runner: Runner | None = None) -> dict:
    """The whole search on ``mat`` (its ``search`` section); writes ``out/search.json``, ``search.png``
    and ``out/NAME.yaml`` (the calibrated material).  Returns search.json's contents."""
    from coupling.studies.calibration import plots

    s = mat.search
    if not s.parameters:
        raise ValueError("search.parameters: empty; name the contact keys (or shape.spacing) to search and their bounds "
                         "(docs/CALIBRATION.md, The search)")
    bounds = {k: (float(lo), float(hi)) for k, (lo, hi) in s.parameters.items()}
    fit_keys = mat.search_fit_keys()
    if not fit_keys:
        raise ValueError("search.fit: no target to fit (set targets, or search.fit)")
    targets = {k: (getattr(mat.targets, k).value, getattr(mat.targets, k).tolerance) for k in fit_keys}
    dens_t = mat.targets.bulk_density_kg_m3
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    runner = runner or Runner(out, size=size, workers=workers, scheduler=scheduler, timeout_s=timeout_s, log=log)
    rows: list[dict] = []       # every finished calibration: params, seeds, measured, role
    try:
        design = latin_hypercube(bounds, s.trials, s.seed)
        log(f"calibrate --search: {mat.name}: {s.trials} design trials over {', '.join(bounds)} on beds "
            f"{list(s.design_seeds)}; fitting "
            f"{', '.join(fit_keys)}; up to {s.rounds} verification rounds on beds {list(s.verify_seeds)}")
        ds = tuple(s.design_seeds)
        # one job per design point and bed; a single bed keeps the name "NNN_design" (a rerun of an
        # earlier search's --out reuses its trials)
        jobs = [(f"{i:03d}_design" + (f"_seed{k}" if len(ds) > 1 else ""),
                 trial_material(mat, p, tag=f"_trial{i:03d}"), (k,), p)
                for i, p in enumerate(design) for k in ds]
        res = runner.run([j[:3] for j in jobs])
        for name, _, seeds, p in jobs:
            if res.get(name) is not None:
                rows.append({"name": name, "role": "design", "params": p, "seeds": list(seeds),
                             "measured": measured_of(res[name])})
        rounds = []
        choice = None
        for rnd in range(1, s.rounds + 1):
            keys_needed = list(fit_keys) + ["area_fraction"]
            # each target's surface from the trials that measured it: a jammed heap (no repose) still
            # tells the shear box's and the density's surfaces what its parameters give
            per = {k: [r for r in rows if math.isfinite(r["measured"][k])] for k in keys_needed}
            # a surface needs distinct points: replicate beds of one point (design_seeds) count once
            distinct = {k: len({tuple(r["params"][b] for b in bounds) for r in v}) for k, v in per.items()}
            short = {k: n for k, n in distinct.items() if n < len(bounds) + 2}
            if short:
                raise RuntimeError("too few trials measured " + ", ".join(f"{k} ({n})" for k, n in short.items())
                                   + f"; a fit needs {len(bounds) + 2}: see the trials' logs in {out / 'trials'}")
            U = {k: np.array([to_unit(r["params"], bounds) for r in per[k]]) for k in keys_needed}
            Y = {k: np.array([r["measured"][k] for r in per[k]]) for k in keys_needed}
            surfaces = {k: Surface.fit(U[k], Y[k]) for k in keys_needed}
            usable = [r for r in rows if all(math.isfinite(r["measured"][k]) for k in keys_needed)]
            order = np.argsort([misfit({k: r["measured"][k] for k in fit_keys}, targets) for r in usable])
            starts = [np.asarray(to_unit(usable[i]["params"], bounds)) for i in order[:3]] \
                + [np.full(len(bounds), 0.5)]
            u_opt, f_opt = choose({k: surfaces[k] for k in fit_keys}, targets, starts)
            params = from_unit(u_opt, bounds)
            pred = {k: surfaces[k](u_opt) for k in keys_needed}
            # bulk density in closed form: rho_bulk = phi_2D rho_s (docs/CALIBRATION.md), so rho_s =
            # target / phi at the choice; cohesion_N [N per m] scales with it (the same Bond number)
            rho_s = mat.contact.solid_density_kg_m3
            if dens_t is not None and pred["area_fraction"] > 0:
                rho_s = dens_t.value / pred["area_fraction"]
            coh = params.get("cohesion_N", mat.contact.cohesion_N)
            scale = rho_s / mat.contact.solid_density_kg_m3
            chosen = dict(params, cohesion_N=coh * scale) if coh > 0 else dict(params)
            log(f"calibrate --search: round {rnd}: surfaces from {len(usable)} trials choose {_fmt(chosen)}, "
                f"solid density {rho_s:.0f} kg/m^3 (predicted misfit {f_opt:.3g}); verifying on beds "
                f"{list(s.verify_seeds)}")
            vname = f"{100 + rnd:03d}_verify"
            vmat = trial_material(mat, chosen, rho_s, tag=f"_verify{rnd}")
            vjobs = [(f"{vname}_seed{k}", vmat, (k,)) for k in s.verify_seeds]
            vres = runner.run(vjobs)
            got = [(n, vres[n]) for n, _, _ in vjobs if vres.get(n) is not None]
            measured = {k: bed_stats([measured_of(c)[k] for _, c in got]) for k in MEASURED}
            whole, passes = judge(mat, measured, len(got))
            rounds.append({"round": rnd, "trials_fitted": len(usable),
                           "trials_fitted_per_target": {k: len(v) for k, v in per.items()}, "params": chosen,
                           "solid_density_kg_m3": rho_s, "predicted": pred, "predicted_misfit": f_opt,
                           "surfaces": {k: {"quadratic": v.quadratic, "residual_std": v.residual_std,
                                            "loo_rms": v.loo_rms, "r2": v.r2, "n": v.n} for k, v in surfaces.items()},
                           "verified": measured, "pass": passes,
                           "verified_runs": [n for n, _ in got],
                           "sensitivity": sensitivities({k: surfaces[k] for k in keys_needed}, u_opt, bounds,
                                                        U, Y)})
            # the verified misfit over the targets the search controls (the fitted ones and the
            # density, at their tolerances): the round that scores lowest is the answer, since a
            # refit on noisy trials can verify worse than an earlier round
            controlled_t = dict(targets)
            if dens_t is not None:
                controlled_t["bulk_density_kg_m3"] = (dens_t.value, dens_t.tolerance)
            means = {k: measured[k]["mean"] for k in controlled_t}
            v_misfit = misfit(means, controlled_t) if got and all(whole[k] for k in controlled_t) else math.inf
            rounds[-1]["verified_misfit"] = v_misfit
            if choice is None or v_misfit < choice[4]:
                choice = (vmat, measured, passes, rnd, v_misfit)
            # the verification runs sit at params' scaled point; with another solid density, the
            # density's area fraction and the angles are the same functions of the searched keys
            for n, c in got:
                rows.append({"name": n, "role": f"verify {rnd}", "params": params, "seeds": c.get("seeds"),
                             "measured": measured_of(c)})
            verdict = ", ".join(f"{k} {measured[k]['mean']:.4g} {'pass' if ok else 'FAIL'}"
                                for k, ok in passes.items() if ok is not None and measured[k]["mean"] is not None)
            log(f"calibrate --search: round {rnd} verified on {len(got)} beds: {verdict}")
            # done when every target the search controls passes (the fitted ones and the density;
            # the stiffness is k_n's, not searched)
            controlled = [k for k in (*fit_keys, "bulk_density_kg_m3") if passes.get(k) is not None]
            if got and all(passes[k] for k in controlled):
                break
    finally:
        if runner is not None:
            runner.close()
    vmat, measured, passes, rnd, _ = choice
    calibrated = {k: measured[k]["mean"] for k in (*TARGET_KEYS, "friction_angle_origin_deg")
                  if (measured.get(k) or {}).get("mean") is not None}
    seeds = " ".join(map(str, s.verify_seeds))
    calibrated["measured_by"] = (f"python -m coupling.calibrate {mat.name} --search (size {size}), "
                                 f"round {rnd}: means over beds {seeds}")
    raw = vmat.model_dump(mode="json", exclude_none=True)
    raw["calibrated"] = calibrated       # this search's values only: none left from the file it started from
    raw["name"] = mat.name
    raw["search"] = mat.search.model_dump(mode="json")
    final = MaterialSpec.model_validate(raw)
    header = (f"{mat.name}: calibrated by python -m coupling.calibrate {mat.name} --search (size {size}); "
              f"see search.json.\nEvery target's pass flag: " +
              ", ".join(f"{k} {'pass' if v else 'FAIL'}" for k, v in passes.items() if v is not None))
    atomic_write_text(out / f"{mat.name}.yaml", material_yaml(final, header))
    result = {
        "material": mat.name, "size": size, "parameters": {k: list(v) for k, v in bounds.items()},
        "fit": list(fit_keys), "targets": {k: {"value": v, "tolerance": t} for k, (v, t) in targets.items()},
        "design": {"kind": "Latin hypercube (scipy.stats.qmc, random-cd)", "trials": s.trials, "seed": s.seed,
                   "bed_seeds": list(s.design_seeds)},
        "surface": "least squares in the parameters scaled to [0, 1], linear or full quadratic per target by "
                   "the lower leave-one-out error (PRESS)",
        "optimiser": "scipy.optimize.minimize L-BFGS-B on sum ((y - target) / tolerance)^2",
        "chosen": {**{k: final.searched_value(k) for k in bounds},
                   "solid_density_kg_m3": final.contact.solid_density_kg_m3,
                   "cohesion_N": final.contact.cohesion_N},
        "clump_aspect_ratio": clump_aspect_ratio(final.shape.member_rows) if final.shape.kind == "clump" else None,
        "chosen_round": rnd,
        "measured": measured, "pass": passes, "all_pass": all(v for v in passes.values() if v is not None),
        "rounds": rounds, "trials": rows, "n_calibrations_run": runner.n_run,
        "calibrated_material": f"{mat.name}.yaml", "wall_s": time.perf_counter() - t0,
    }
    # the stiffness in closed form (not searched: k_n sets the time step, dt ~ sqrt(m / k_n)): a
    # linear contact law gives the same packing with every force scaled, so M ~ k_n at a fixed
    # overlap per radius [Pa per N/m]; the k_n that would meet the target, for the record
    st, M = mat.targets.bulk_stiffness_Pa, measured["bulk_stiffness_Pa"]["mean"]
    result["k_n_for_bulk_stiffness_target_N_m"] = (
        final.contact.k_n_N_m * st.value / M if st is not None and M is not None and M > 0 else None)
    result["figure"] = Path(plots.search_figure(result, out / "search.png")).name
    atomic_write_json(out / "search.json", json_safe(result))
    return result


def json_safe(o):
    """JSON-safe: NaN and inf as null, numpy numbers as floats."""
    if isinstance(o, dict):
        return {k: json_safe(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [json_safe(v) for v in o]
    if isinstance(o, (float, np.floating)):
        return float(o) if math.isfinite(o) else None
    if isinstance(o, np.integer):
        return int(o)
    return o
