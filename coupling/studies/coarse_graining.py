"""``python -m coupling.studies.coarse_graining MATERIAL [--out DIR] [--size tiny|quick]
[--replicates N] [--replicates-r M] [--threads N] [--cohesion-exponent X] [--tests repose,shear,box] [--box-diameters W H]
[--heap-discs N] [--heap metres|diameters] [--pour diameters|metres] [--first-seed K]``,
or ``python -m coupling.studies.coarse_graining --reanalyse DIR/coarse_graining.json`` (judge a finished
study again from its stored runs and redraw its figure),
or ``python -m coupling.studies.coarse_graining --merge A.json B.json ... --out DIR`` (pool the runs of
studies of the same material and settings on disjoint seeds, e.g. one run with ``--first-seed 49``
beside an earlier one of seeds 1..48, and judge the pooled ensemble):
does the bulk response of a material stay the same when its discs are halved by the coarse-graining
rule (issue 18)?  ``--tests`` runs some of the three tests (the others' quantities are "not run");
``--box-diameters`` sets the box bed in diameters of r (a box 20 diameters wide is too narrow for its
wall pressure to be the bulk's: docs/RESOLUTION.md, section 6).

For one material file (``configs/materials/NAME.yaml``) the bulk response is measured at the file's
mean radius r and at r / 2, the second material being ``with_bed(mat, radius_m=r / 2)``, whose contact
law already follows the rule p(r) = p_ref (r / r_ref)^n of its ``coarse_graining`` section
(:class:`coupling.core.material.CoarseGrainingSection`: n = 0 for k_n, n = 1 for cohesion in 2-D).
Each radius gets N independent replicates (seeds K..K+N-1, K = ``--first-seed``, default 1; the beds at
the two radii are different draws); ``--replicates-r M`` gives the radius r M of them instead (seeds
K..K+M-1): its beds are the cheaper (a
quarter of the discs of the fixed-size tests) and they scatter more, so that more of them narrow the
interval of the difference for the least cost (Neyman allocation, n_i ~ s_i / sqrt(cost_i)).

Quantities (one value per replicate and radius):

1. ``repose_deg``: poured heap (:func:`coupling.studies.calibration.repose.poured_heap`), mean of the
   two flank fits.  By default (``--heap metres``) the heap's PHYSICAL size is fixed: at r / 2 it has
   (r / r_2)^2 = 4 times the discs, so that its height and the gravity stresses in it are those of the
   heap at r.  With ``--heap diameters`` it is fixed in grains instead: the same number of discs at
   both radii, half as high in metres at r / 2, as the shear box below is held in diameters.  A
   heap's angle rises with its height in diameters at these sizes (docs/RESOLUTION.md, section 6:
   +1.7 deg from 10 to 19 diameters), so the fixed-metres heap compares two heap sizes in grains as
   well as two radii; the fixed-grains heap isolates the contact law's scaling.  The pour
   (``--pour``, :data:`POURS`) is by default the calibration's own, in diameters of each radius
   (outlet 8 d, drop 3 d): a slow feed whose avalanches are a few grains thick at both radii.  With
   ``--pour metres`` the outlet and drop are the same in metres (16 and 6 diameters at r / 2): then the
   fine heap is fed 2^1.5 faster in its own grain units (Beverloo's W^1.5 in 2-D) and its surface
   flows are twice as many grains thick, which lowers the angle they stop at (Pouliquen 1999,
   h_stop(theta) / d); measured in docs/RESOLUTION.md, section 6.
2. ``friction_angle_deg`` and ``cohesion_Pa``: the peak Mohr-Coulomb line of the direct shear box
   (:func:`coupling.studies.calibration.shear.shear_series`) at the file's ``tests.normal_stresses_Pa``.
   The stress is imposed, so the box is sized in diameters of each radius (as the calibration's
   ``SIZES``) and holds the same number of discs at both radii.  ``friction_angle_origin_deg``: the
   same boxes' peak line through the origin (c = 0), the friction angle of a cohesionless material
   (:func:`coupling.studies.calibration.shear.mohr_coulomb`); over three stresses a few kPa apart the
   free intercept trades off against the slope and scatters the free fit's angle between beds.
3. ``lateral_pressure_Pa``, ``K`` and ``bulk_density_kg_m3``: a box bed of FIXED physical width and
   height (:func:`coupling.studies.calibration.density.settled_box`, 4x the discs at r / 2).  Over a
   window after settling the horizontal force per metre of depth F_h [N/m] of the discs on each side
   wall is averaged in time (samples of ``Simulation.wall_contacts``, as the vertical analogue in
   :mod:`coupling.studies.validation.contact`, ``contact.bed_wall_force``), and

       p_lat = F_h / H_s                                   [Pa, discs 1 m thick]

   is the mean lateral pressure over the wetted wall height H_s (the bed's median surface height),
   the mean of the two walls.  K = p_lat / p_v with p_v = rho_b g H_s / 2 the mean geostatic vertical
   stress over the same height (rho_b the bed's 2-D bulk density,
   :func:`coupling.studies.calibration.density.bulk_density_of`); the floor's mean vertical stress
   F_v / W is reported beside it (below rho_b g H_s where wall friction carries part of the weight,
   Janssen 1895).

Statistics per quantity and radius: mean, std (ddof 1), 95 % Student-t interval and n over the finite
replicates (:func:`coupling.studies.ensemble_stats.t_interval`); the difference mean(r / 2) - mean(r),
its 95 % Welch interval (Welch-Satterthwaite degrees of freedom) and Welch's t-test p
(``scipy.stats.ttest_ind(equal_var=False)``).  Verdict: pass when the whole 95 % interval of the
difference lies within +-tolerance (``TOLERANCES``: 2 deg for the angles, 2 % of the value at r for
the lateral pressure, 3 % for the bulk density, max(25 % of |c(r)|, 5 % of the largest normal stress)
for the cohesion intercept), i.e. when the two radii are shown to agree, as the validation cases
``convergence.coarse_graining_*`` judge it; a difference of the means inside the tolerance with a
wider interval fails ("not shown").  ``K`` and the floor stress are reported, not judged.

``--cohesion-exponent X`` replaces ``coarse_graining.cohesion_exponent`` (X = 0: the cohesion force
does not scale with r, which doubles the tensile strength of the bed at r / 2; the study must then
fail on ``cohesion_Pa`` for a cohesive material).

Writes ``DIR/coarse_graining.json`` and ``DIR/coarse_graining.png`` (default DIR
``runs/coarse_graining/NAME``), atomically, and logs one line per run with its wall time.  Exit 0
when every judged quantity passes, 1 when one fails or a run failed (the engine's guard; kept in
``failed_runs``, its values NaN), 2 on bad input (a
``ConfigError`` naming the key; nothing written).  Sizes: ``tiny`` is the test suite's smoke run
(numbers not meaningful), ``quick`` the measurement (a heap of 1200 discs at r / 2 takes about two
minutes on one thread).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from coupling.core.config import ConfigError

# lengths of the shear box in mean diameters of each radius; the heap in discs at r (x4 at r / 2);
# the box bed in mean diameters of the material's radius r (the same metres at r / 2)
SIZES = {
    "tiny": dict(heap_discs=12, shear_d=(8, 4), travel_d=1.0, inertial=5e-2, box_d=(10, 7),
                 wall_window_s=0.02, wall_samples=4),        # the tests' smoke run: numbers not meaningful
    "quick": dict(heap_discs=300, shear_d=(24, 10), travel_d=8.0, inertial=2e-3, box_d=(20, 15),
                  wall_window_s=0.5, wall_samples=100),
    # the calibration's full shear box (coupling.studies.calibration.run.SIZES["full"])
    "full": dict(heap_discs=1200, shear_d=(36, 14), travel_d=8.0, inertial=1e-3, box_d=(40, 30),
                 wall_window_s=0.5, wall_samples=100),
}
# quantity -> (kind, tolerance): "abs" in its units, "rel" a fraction of the value at r;
# cohesion's is computed (:func:`_cohesion_tolerance`); None: reported, not judged
TOLERANCES = {
    "repose_deg": ("abs", 2.0),
    "friction_angle_deg": ("abs", 2.0),
    "friction_angle_origin_deg": ("abs", 2.0),
    "cohesion_Pa": ("abs", None),
    "lateral_pressure_Pa": ("rel", 0.02),
    "bulk_density_kg_m3": ("rel", 0.03),
    "K": (None, None),
    "floor_pressure_Pa": (None, None),
}
DEFINITIONS = {
    "repose_deg": "poured heap, mean of both flank fits; of fixed physical size (4x the discs at r/2) or, with "
                  "sizes.heap = diameters, of the same discs at both radii [deg]",
    "friction_angle_deg": "peak Mohr-Coulomb angle of the direct shear box at tests.normal_stresses_Pa [deg]",
    "friction_angle_origin_deg": "peak Mohr-Coulomb angle of the same boxes, the line through the origin (c = 0) [deg]",
    "cohesion_Pa": "intercept of the peak Mohr-Coulomb line of the shear box [Pa]",
    "lateral_pressure_Pa": "time-averaged horizontal force per metre on a side wall / bed height, mean of "
                           "both walls, box bed of fixed physical size [Pa, discs 1 m thick]",
    "bulk_density_kg_m3": "2-D bulk density (area fraction x solid density) of the same box bed [kg/m^3]",
    "K": "lateral_pressure_Pa / (rho_b g H / 2), the mean geostatic vertical stress over the wall height [-]",
    "floor_pressure_Pa": "time-averaged vertical force per metre on the floor / box width [Pa]",
}
COHESION_REL, COHESION_SIGMA_FRAC = 0.25, 0.05


# ------------------------------------------------------------------ measurements (one run each)
def classify_walls(points_m: np.ndarray, segments: np.ndarray, width_m: float, r_mean: float) -> dict:
    """Segment index of the left wall (x = 0), right wall (x = W) and floor (y = 0) of a box, from the
    contact points of ``Simulation.wall_contacts`` (each segment's median point): {name: index or None}."""
    out = {"left": None, "right": None, "floor": None}
    for s in np.unique(segments):
        xm, ym = np.median(points_m[segments == s], axis=0)
        if abs(xm) < 0.5 * r_mean:
            out["left"] = int(s)
        elif abs(xm - width_m) < 0.5 * r_mean:
            out["right"] = int(s)
        elif abs(ym) < 0.5 * r_mean:
            out["floor"] = int(s)
    return out


def wall_forces(sim, width_m: float, r_mean: float, window_s: float, samples: int) -> dict:
    """Time averages over ``window_s`` (``samples`` equally spaced) of the forces per metre of depth
    [N/m] the discs exert on the left wall (-F_x), right wall (+F_x) and floor (-F_y) of a
    :func:`~coupling.studies.calibration.density.settled_box` (positive = pushing outwards)."""
    left, right, floor = [], [], []
    seg_of = None
    for _ in range(samples):
        sim.advance(window_s / samples)
        c = sim.wall_contacts()
        seg, f = c["segment"], c["force_N"]
        if seg_of is None or None in seg_of.values():
            found = classify_walls(c["point_m"], seg, width_m, r_mean)
            seg_of = {k: (v if v is not None else (seg_of or {}).get(k)) for k, v in found.items()}
        fx = {k: float(f[seg == v, 0].sum()) if v is not None else 0.0 for k, v in seg_of.items()}
        fy = float(f[seg == seg_of["floor"], 1].sum()) if seg_of["floor"] is not None else 0.0
        left.append(-fx["left"])
        right.append(fx["right"])
        floor.append(-fy)
    if seg_of["left"] is None or seg_of["right"] is None:
        raise RuntimeError(f"wall pressure: no disc touches a side wall of the box ({seg_of})")
    return {"left_N_m": float(np.mean(left)), "right_N_m": float(np.mean(right)),
            "floor_N_m": float(np.mean(floor)), "left_sd_N_m": float(np.std(left)),
            "right_sd_N_m": float(np.std(right)), "window_s": window_s, "samples": samples}


def box_bed(mat, *, width_m: float, height_m: float, seed: int, window_s: float, samples: int) -> dict:
    """Settle a box bed of the given physical size, then its bulk density and wall pressures."""
    from mechanism.model import GRAVITY_M_S2 as G

    from coupling.studies.calibration import density

    t0 = time.perf_counter()
    sim, prep = density.settled_box(mat, width_m=width_m, height_m=height_m, seed=seed)
    dens = density.bulk_density_of(sim, mat.contact.solid_density_kg_m3, mat.bed.radius_m, width_m)
    wf = wall_forces(sim, width_m, mat.bed.radius_m, window_s, samples)
    Hs = dens["surface_m"]
    p_lat = 0.5 * (wf["left_N_m"] + wf["right_N_m"]) / Hs          # mean lateral pressure over H_s, Pa
    p_v = 0.5 * dens["bulk_density_kg_m3"] * G * Hs                # mean geostatic vertical stress, Pa
    return {"bulk_density_kg_m3": dens["bulk_density_kg_m3"], "area_fraction": dens["area_fraction"],
            "lateral_pressure_Pa": p_lat, "K": p_lat / p_v, "floor_pressure_Pa": wf["floor_N_m"] / width_m,
            "floor_over_geostatic": wf["floor_N_m"] / (width_m * 2.0 * p_v),
            "lateral_left_Pa": wf["left_N_m"] / Hs, "lateral_right_Pa": wf["right_N_m"] / Hs,
            "wall_forces": wf, "surface_m": Hs, "width_m": width_m, "n_discs": int(sim.n_discs),
            "settle_s": prep["settle_s"], "seed": seed, "dt_s": sim.dt, "simulated_s": float(sim.time),
            "wall_s": time.perf_counter() - t0}


OUTLET_D, DROP_D = 8.0, 3.0      # poured_heap's defaults, in mean diameters of the radius r
# the hopper's outlet and drop held in diameters of each radius (default), or in metres of r's
POURS = ("diameters", "metres")
# the heap held in metres (4x the discs at r / 2; default) or in diameters (the same discs at both radii)
HEAPS = ("metres", "diameters")


def heap(mat, *, n_discs: int, seed: int, scale: float = 1.0) -> dict:
    """A poured heap with the outlet ``OUTLET_D * scale`` and the drop ``DROP_D * scale`` mean diameters
    of ``mat``'s radius: ``scale`` = 1 pours in diameters (the default ``--pour``), ``scale`` = r / r_mat
    the same pour in metres as the heap at r (module docstring, item 1)."""
    from coupling.studies.calibration import repose

    h = repose.poured_heap(mat, n_discs=n_discs, seed=seed, outlet_diameters=OUTLET_D * scale,
                           drop_diameters=DROP_D * scale)
    return {**{k: h[k] for k in ("mean_deg", "left_deg", "right_deg", "height_m", "status", "n_discs", "n_in_heap",
                                 "outlet_width_m", "drop_height_m", "seed", "dt_s", "simulated_s", "wall_s")}}


def shear(mat, *, size: dict, seed: int) -> dict:
    from coupling.studies.calibration import shear as sh

    t0 = time.perf_counter()
    d = 2.0 * mat.bed.radius_m
    s = sh.shear_series(mat, mat.tests.normal_stresses_Pa, length_m=size["shear_d"][0] * d,
                        height_m=size["shear_d"][1] * d, seed=seed, inertial=size["inertial"],
                        travel_d=size["travel_d"])
    return {"friction_angle_deg": s["peak"]["friction_angle_deg"], "cohesion_Pa": s["peak"]["cohesion_Pa"],
            "friction_angle_origin_deg": s["peak"]["friction_angle_origin_deg"],
            "friction_angle_se_deg": s["peak"]["friction_angle_se_deg"], "cohesion_se_Pa": s["peak"]["cohesion_se_Pa"],
            "residual_friction_angle_deg": s["residual"]["friction_angle_deg"],
            "peak_ratio": [r["peak_ratio"] for r in s["runs"]], "sigma_Pa": s["peak"]["sigma_Pa"],
            "tau_Pa": s["peak"]["tau_Pa"], "speed_m_s": s["speed_m_s"],
            "inertial_number_max": s["inertial_number_max"], "quasi_static": s["quasi_static"],
            "n_discs": s["runs"][0]["n_discs"], "seed": seed, "wall_s": time.perf_counter() - t0}


# ------------------------------------------------------------------ statistics (pure)
def welch(a, b, level: float = 0.95) -> dict:
    """Difference mean(b) - mean(a) of the finite values, its Welch interval (Welch-Satterthwaite
    df; Welch 1947, Biometrika 34, 28) and Welch's t-test p (scipy.stats.ttest_ind, equal_var=False).
    None where undefined (fewer than 2 values on a side, or no spread at all)."""
    from scipy import stats

    a = np.asarray([x for x in a if x is not None and math.isfinite(x)], float)
    b = np.asarray([x for x in b if x is not None and math.isfinite(x)], float)
    if a.size == 0 or b.size == 0:
        return {"diff": None, "diff_ci95": None, "p": None}
    diff = float(b.mean() - a.mean())
    if a.size < 2 or b.size < 2:
        return {"diff": diff, "diff_ci95": None, "p": None}
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = math.sqrt(va + vb)
    if se == 0.0:
        return {"diff": diff, "diff_ci95": None, "p": None}
    df = (va + vb) ** 2 / (va ** 2 / (a.size - 1) + vb ** 2 / (b.size - 1))
    half = float(stats.t.ppf(0.5 + 0.5 * level, df)) * se
    p = float(stats.ttest_ind(b, a, equal_var=False).pvalue)
    return {"diff": diff, "diff_ci95": [diff - half, diff + half], "p": p if math.isfinite(p) else None}


def _cohesion_tolerance(mat, mean_r) -> float:
    """max(25 % of |c(r)|, 5 % of the largest normal stress) [Pa]: a relative bound for a cohesive
    material, a floor at the scatter of a cohesionless one's intercept (the shear stress of 1-2 deg of
    friction angle at the largest stress)."""
    c = abs(mean_r) if mean_r is not None else 0.0
    return max(COHESION_REL * c, COHESION_SIGMA_FRAC * max(mat.tests.normal_stresses_Pa))


def compare(name: str, at_r, at_half, mat) -> dict:
    """Per-radius statistics, the difference and the verdict of one quantity (module docstring)."""
    from coupling.studies.ensemble_stats import t_interval

    sr, sh = t_interval(at_r), t_interval(at_half)
    w = welch(at_r, at_half)
    kind, tol = TOLERANCES[name]
    if name == "cohesion_Pa":
        tol = _cohesion_tolerance(mat, sr["mean"])
    out = {"r": {**sr, "values": [_finite(x) for x in at_r]}, "r_half": {**sh, "values": [_finite(x) for x in at_half]},
           **w, "tolerance": tol, "tolerance_kind": kind, "definition": DEFINITIONS[name]}
    if kind is None:
        out["pass"] = None
        return out
    if not any(v is not None and math.isfinite(v) for v in list(at_r) + list(at_half)):
        out["pass"], out["note"] = None, "not run (--tests)"
        return out
    if w["diff"] is None or sr["n"] < 2 or sh["n"] < 2:
        out["pass"], out["note"] = False, f"fewer than 2 finite replicates (n = {sr['n']} at r, {sh['n']} at r/2)"
        return out
    # equivalence: the whole 95 % Welch interval of the difference lies within +-tolerance (the two radii
    # shown to agree, not merely not shown to differ); its bound max(|lo|, |hi|) is kept as "bound"
    lo, hi = w["diff_ci95"]
    bound = max(abs(lo), abs(hi))
    if kind == "rel":
        scale = abs(sr["mean"]) if sr["mean"] else math.nan
        out["rel_diff"] = w["diff"] / sr["mean"] if sr["mean"] else None
        bound = bound / scale if math.isfinite(scale) else math.inf
    out["bound"] = bound
    out["pass"] = bool(bound <= tol)
    return out


def _finite(v):
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v


def _clean(o):
    """NaN as null, numpy scalars as numbers, recursively (strict JSON)."""
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        o = o.item()
    return _finite(o) if isinstance(o, float) else o


# ------------------------------------------------------------------ the study
def validate_args(size: str, replicates: int, threads: int, first_seed: int = 1) -> None:
    errors = []
    if size not in SIZES:
        errors.append(f"size: {size!r} is not a size (allowed: {', '.join(SIZES)})")
    if not isinstance(replicates, int) or replicates < 2:
        errors.append(f"replicates: {replicates!r} is too few for a spread (allowed: an integer >= 2)")
    if not isinstance(threads, int) or threads < 1:
        errors.append(f"threads: {threads!r} (allowed: an integer >= 1)")
    if isinstance(first_seed, bool) or not isinstance(first_seed, int) or not 1 <= first_seed <= 10**6:
        errors.append(f"first_seed: {first_seed!r} (allowed: an integer in [1, 1000000])")
    if errors:
        raise ConfigError(errors)


def variants(mat, cohesion_exponent: float | None = None):
    """The material at r (its file's radius) and at r / 2 by its coarse-graining rule, with
    ``coarse_graining.cohesion_exponent`` replaced first if given (ConfigError if out of range)."""
    from coupling.core.material import replace_section, with_bed

    if cohesion_exponent is not None:
        mat = replace_section(mat, "coarse_graining", cohesion_exponent=float(cohesion_exponent))
    return mat, with_bed(mat, radius_m=0.5 * mat.bed.radius_m)


def _attempt(log, tag: str, what: str, fn, line) -> dict:
    """Run one measurement; a run the engine stops (``taichi_dem.DEMError``, e.g. its overlap guard)
    or that cannot measure (RuntimeError) is logged and kept as ``{"error", "wall_s"}``: its values are
    NaN (left out of the statistics, n says how many remain) and the study exits 1."""
    import taichi_dem as td

    t0 = time.perf_counter()
    try:
        out = fn()
    except (RuntimeError, td.DEMError) as exc:
        out = {"error": f"{type(exc).__name__}: {exc}", "wall_s": time.perf_counter() - t0}
        log(f"{tag}: {what} FAILED ({out['error']}, {out['wall_s']:.1f} s)")
        return out
    log(f"{tag}: {line(out)}")
    return out


TESTS = ("repose", "shear", "box")


def run_study(mat, out: Path, *, size: str = "quick", replicates: int = 3, replicates_r: int | None = None,
              cohesion_exponent=None,
              tests=TESTS, box_d=None, heap_discs=None, pour: str = "diameters", heap_size: str = "metres",
              first_seed: int = 1, log=print) -> dict:
    """Measure every quantity at r and r / 2 on ``replicates`` seeds, write the JSON and figure;
    ``tests`` picks some of :data:`TESTS` (the others' quantities are reported as not run), ``box_d``
    replaces the size's box bed (width, height) in mean diameters of r, ``pour`` is one of :data:`POURS`
    and ``heap_size`` one of :data:`HEAPS`; the seeds are ``first_seed`` onwards."""
    validate_args(size, replicates, 1, first_seed)
    n_r = replicates if replicates_r is None else replicates_r
    validate_args(size, n_r, 1)
    if pour not in POURS:
        raise ConfigError([f"pour: {pour!r} (allowed: {', '.join(POURS)})"])
    if heap_size not in HEAPS:
        raise ConfigError([f"heap: {heap_size!r} (allowed: {', '.join(HEAPS)})"])
    cfg = dict(SIZES[size])
    if box_d is not None:
        cfg["box_d"] = tuple(float(x) for x in box_d)
    if heap_discs is not None:
        cfg["heap_discs"] = int(heap_discs)
    m_r, m_h = variants(mat, cohesion_exponent)
    r = m_r.bed.radius_m
    W, H = cfg["box_d"][0] * 2.0 * r, cfg["box_d"][1] * 2.0 * r
    skipped = {"mean_deg": math.nan, "friction_angle_deg": math.nan, "cohesion_Pa": math.nan,
               "wall_s": 0.0, "status": "not run"}
    def heap_discs(rr: float) -> int:
        """The heap's discs at radius rr: (r / rr)^2 times r's for a heap held in metres, r's in diameters."""
        return int(round(cfg["heap_discs"] * ((r / rr) ** 2 if heap_size == "metres" else 1.0)))

    t_all = time.perf_counter()
    runs = {"r": [], "r_half": []}
    for seed in range(first_seed, first_seed + max(replicates, n_r)):
        for key, m in (("r", m_r), ("r_half", m_h)):
            if seed >= first_seed + (n_r if key == "r" else replicates):
                continue
            rr = m.bed.radius_m
            n_heap = heap_discs(rr)
            tag = f"coarse_graining: {key} = {rr:g} m, seed {seed}"
            h = dict(skipped) if "repose" not in tests else _attempt(
                log, tag, "heap", lambda: heap(m, n_discs=n_heap, seed=seed,
                                                   scale=r / rr if pour == "metres" else 1.0),
                         lambda h: f"heap {h['mean_deg']:.2f} deg ({h['n_discs']} discs, {h['status']}, "
                                   f"{h['wall_s']:.1f} s)")
            s = dict(skipped) if "shear" not in tests else _attempt(
                log, tag, "shear box", lambda: shear(m, size=cfg, seed=seed),
                         lambda s: f"shear box phi {s['friction_angle_deg']:.2f} deg, c {s['cohesion_Pa']:.0f} Pa, "
                                   f"phi through the origin {s['friction_angle_origin_deg']:.2f} deg, "
                                   f"I_max {s['inertial_number_max']:.2g} ({s['n_discs']} discs x "
                                   f"{len(s['sigma_Pa'])} stresses, {s['wall_s']:.1f} s)")
            b = dict(skipped) if "box" not in tests else _attempt(
                log, tag, "box bed", lambda: box_bed(m, width_m=W, height_m=H, seed=seed,
                                                              window_s=cfg["wall_window_s"],
                                                              samples=cfg["wall_samples"]),
                         lambda b: f"box bed p_lat {b['lateral_pressure_Pa']:.1f} Pa, K {b['K']:.3f}, rho_b "
                                   f"{b['bulk_density_kg_m3']:.0f} kg/m^3 ({b['n_discs']} discs, {b['wall_s']:.1f} s)")
            runs[key].append({"seed": seed, "radius_m": rr, "heap": h, "shear": s, "box": b})

    quantities, judged = judge(runs, m_r)
    wall = {k: [{"seed": x["seed"], "heap_s": x["heap"]["wall_s"], "shear_s": x["shear"]["wall_s"],
                 "box_s": x["box"]["wall_s"]} for x in v] for k, v in runs.items()}
    failed = [f"{k} seed {x['seed']} {t}: {x[t]['error']}" for k, v in runs.items() for x in v
              for t in ("heap", "shear", "box") if "error" in x[t]]
    g = m_r.coarse_graining
    result = _clean({
        "material": m_r.name, "size": size, "tests": [x for x in TESTS if x in tests], "replicates": replicates,
        "seeds": [x["seed"] for x in runs["r_half"]], "replicates_r": n_r, "seeds_r": [x["seed"] for x in runs["r"]],
        "radius_m": {"r": r, "r_half": m_h.bed.radius_m},
        "rule": {"reference_radius_m": g.reference_radius_m, "k_n_exponent": g.k_n_exponent,
                 "cohesion_exponent": g.cohesion_exponent,
                 "cohesion_exponent_overridden": cohesion_exponent is not None,
                 "contact_r": m_r.contact_at(), "contact_r_half": m_h.contact_at()},
        "sizes": {**cfg, "heap_discs_r_half": heap_discs(m_h.bed.radius_m),
                  "box_m": [W, H], "pour": pour, "heap": heap_size},
        "quantities": quantities, "pass": judged, "all_pass": bool(all(judged.values()) and not failed),
        "failed_runs": failed,
        "runs": runs, "run_wall_s": wall, "wall_s": time.perf_counter() - t_all,
        "statistics": "per radius: mean, std (ddof 1), 95 % Student t interval, n over finite replicates "
                      "(coupling.studies.ensemble_stats.t_interval); diff = mean(r/2) - mean(r), 95 % Welch "
                      "interval, Welch t-test p (scipy.stats.ttest_ind equal_var=False); pass: |diff| <= "
                      "tolerance (rel: |diff| / |mean(r)| <= tolerance)",
        "material_spec": m_r.model_dump(mode="json"),
    })
    from coupling.io.files import atomic_write_json

    out.mkdir(parents=True, exist_ok=True)
    figure(result, out / "coarse_graining.png")
    atomic_write_json(out / "coarse_graining.json", result, allow_nan=False)
    return result


def _values(runs: dict, key: str, q: str) -> list[float]:
    """The replicates' values of quantity ``q`` at radius ``key`` ("r" or "r_half"), NaN where a run
    did not measure it (not run, failed, or an older record without the quantity)."""
    src = {"repose_deg": ("heap", "mean_deg"), "friction_angle_deg": ("shear", "friction_angle_deg"),
           "friction_angle_origin_deg": ("shear", "friction_angle_origin_deg"),
           "cohesion_Pa": ("shear", "cohesion_Pa")}.get(q, ("box", q))
    out = []
    for x in runs[key]:
        v = x[src[0]].get(src[1])
        out.append(math.nan if v is None else float(v))
    return out


def judge(runs: dict, mat) -> tuple[dict, dict]:
    """Every quantity's statistics and verdict (:func:`compare`) from the stored runs, and the judged
    verdicts alone."""
    quantities = {q: compare(q, _values(runs, "r", q), _values(runs, "r_half", q), mat) for q in TOLERANCES}
    return quantities, {q: v["pass"] for q, v in quantities.items() if v["pass"] is not None}


def reanalyse(path: Path) -> dict:
    """Judge a finished study's JSON again from its stored runs (the current statistics and verdicts),
    rewrite it and its figure beside it, atomically; the runs themselves are not touched."""
    import json

    from coupling.core.material import MaterialSpec
    from coupling.io.files import atomic_write_json

    path = Path(path)
    d = json.loads(path.read_text())
    mat = MaterialSpec.model_validate(d["material_spec"])
    quantities, judged = judge(d["runs"], mat)
    d["quantities"], d["pass"] = _clean(quantities), judged
    d["all_pass"] = bool(all(judged.values()) and not d.get("failed_runs"))
    d.setdefault("replicates_r", d.get("replicates"))
    figure(d, path.with_suffix(".png"))
    atomic_write_json(path, d, allow_nan=False)
    return d


# the records that must be equal for two studies' runs to be pooled (merge); of the material_spec, all
# but its calibrated section, which records the material's measured means and is not read by a run
MERGE_KEYS = ("material", "size", "tests", "radius_m", "rule", "sizes", "material_spec")


def _pooled_setting(d: dict, key: str):
    """The record ``key`` of a study, as compared for pooling (:data:`MERGE_KEYS`); a study written
    before ``--heap`` existed held its heap in metres (as the validation cases read it); a material is
    compared as validated now (a key added since with its default, such as ``shape.spacing``, is the
    material the study ran), less its ``calibrated`` record (no run reads it)."""
    v = d.get(key)
    if key == "material_spec" and v:
        from coupling.core.material import stored_spec

        return {k: x for k, x in stored_spec(v).items() if k != "calibrated"}
    if key == "sizes" and v is not None:
        return {"heap": "metres", **v}
    return v


def merge(paths, out: Path) -> dict:
    """Pool the stored runs of finished studies (their ``coarse_graining.json``) of one material and
    the same settings (:data:`MERGE_KEYS`) on disjoint seeds into one study at ``out``, judged again
    (:func:`judge`) with its figure, written atomically. A setting that differs, or a seed run twice at
    one radius, raises ConfigError naming it, and nothing is written."""
    import json

    from coupling.core.material import MaterialSpec
    from coupling.io.files import atomic_write_json

    paths = [Path(p) for p in paths]
    if len(paths) < 2:
        raise ConfigError([f"merge: {len(paths)} file(s) (allowed: two or more studies' JSON)"])
    docs = [json.loads(p.read_text()) for p in paths]
    first = docs[0]
    for p, d in zip(paths[1:], docs[1:]):
        for k in MERGE_KEYS:
            if _pooled_setting(d, k) != _pooled_setting(first, k):
                raise ConfigError([f"merge.{k}: {p} differs from {paths[0]} (only one setting's runs pool)"])
    runs = {"r": [], "r_half": []}
    wall = {"r": [], "r_half": []}
    for p, d in zip(paths, docs):
        for key in runs:
            seen = {x["seed"] for x in runs[key]}
            twice = sorted(seen & {x["seed"] for x in d["runs"][key]})
            if twice:
                raise ConfigError([f"merge.runs.{key}: seeds {twice} of {p} are already in the pool "
                                   "(the beds must be independent draws)"])
            runs[key] += d["runs"][key]
            wall[key] += d["run_wall_s"][key]
    for key in runs:
        pairs = sorted(zip(runs[key], wall[key]), key=lambda rw: rw[0]["seed"])
        runs[key], wall[key] = [x for x, _ in pairs], [w for _, w in pairs]
    mat = MaterialSpec.model_validate(first["material_spec"])
    quantities, judged = judge(runs, mat)
    failed = [f for d in docs for f in d.get("failed_runs", [])]
    result = {**{k: first[k] for k in MERGE_KEYS}, "sizes": _pooled_setting(first, "sizes"),
              "replicates": len(runs["r_half"]), "seeds": [x["seed"] for x in runs["r_half"]],
              "replicates_r": len(runs["r"]), "seeds_r": [x["seed"] for x in runs["r"]],
              "quantities": _clean(quantities), "pass": judged,
              "all_pass": bool(all(judged.values()) and not failed), "failed_runs": failed,
              "runs": runs, "run_wall_s": wall, "wall_s": float(sum(d.get("wall_s", 0.0) for d in docs)),
              "statistics": first.get("statistics"), "merged_from": [str(p) for p in paths]}
    out.mkdir(parents=True, exist_ok=True)
    figure(result, out / "coarse_graining.png")
    atomic_write_json(out / "coarse_graining.json", result, allow_nan=False)
    return result


def figure(result: dict, path: Path) -> Path:
    """One panel per quantity: each replicate (small points) and the mean with its 95 % interval at
    r and r / 2, the verdict in the title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from coupling.io.files import atomic_savefig

    qs = [q for q, v in result["quantities"].items()          # the quantities this study measured
          if any(x is not None for k in ("r", "r_half") for x in v[k].get("values", []))] or list(result["quantities"])
    ncol = min(4, len(qs))
    nrow = (len(qs) + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(2.7 * ncol, 2.9 * nrow + 0.4), squeeze=False)
    for ax in axes.flat[len(qs):]:
        ax.set_visible(False)
    for ax, q in zip(axes.flat, qs):
        v = result["quantities"][q]
        for i, key in enumerate(("r", "r_half")):
            st = v[key]
            xs = [x for x in st["values"] if x is not None]
            ax.plot(np.full(len(xs), i) + np.linspace(-0.12, 0.12, max(len(xs), 1))[:len(xs)], xs, ".",
                    color="0.6", ms=5)
            if st["mean"] is not None:
                lo, hi = st["ci95"] if st["ci95"] else (st["mean"], st["mean"])
                ax.errorbar([i], [st["mean"]], yerr=[[st["mean"] - lo], [hi - st["mean"]]], fmt="o",
                            color="C0" if i == 0 else "C1", capsize=4)
        verdict = {True: "pass", False: "FAIL", None: "reported"}[v["pass"]]
        p = f"p={v['p']:.2g}" if v.get("p") is not None else "p=n/a"
        bnd = v.get("bound")
        bnd = "" if bnd is None or v["pass"] is None else (
            f", |diff| <= {100 * bnd:.1f} %" if v.get("tolerance_kind") == "rel" else f", |diff| <= {bnd:.2g}")
        ax.set_title(f"{q}\n{verdict}, {p}{bnd}", fontsize=8)
        ax.set_xticks([0, 1])
        ax.set_xticklabels([f"r={result['radius_m']['r']:g}", f"r/2={result['radius_m']['r_half']:g}"], fontsize=7)
        ax.set_xlim(-0.5, 1.5)
        ax.tick_params(axis="y", labelsize=7)
    rule = result["rule"]
    fig.suptitle(f"{result['material']}: coarse graining r -> r/2 (k_n exponent {rule['k_n_exponent']:g}, "
                 f"cohesion exponent {rule['cohesion_exponent']:g}), {result.get('replicates_r', result['replicates'])} / {result['replicates']} seeds at r / r/2,\n"
                 f"mean and 95 % t interval; pass: the 95 % Welch interval of the difference within the tolerance",
                 fontsize=8)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------------ CLI
def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m coupling.studies.coarse_graining",
                                description=__doc__.splitlines()[0])
    p.add_argument("material", nargs="?", help="configs/materials/NAME.yaml, another path, or a bare NAME")
    p.add_argument("--reanalyse", type=Path, default=None, metavar="JSON",
                   help="judge a finished study's coarse_graining.json again from its stored runs and redraw "
                        "its figure (no run)")
    p.add_argument("--merge", type=Path, nargs="+", default=None, metavar="JSON",
                   help="pool finished studies' coarse_graining.json (same material and settings, disjoint "
                        "seeds) into --out and judge the pool (no run)")
    p.add_argument("--first-seed", type=int, default=1,
                   help="the first bed seed at both radii (default 1; to extend a study, then --merge)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default runs/coarse_graining/NAME)")
    p.add_argument("--size", default="quick", help=f"one of {', '.join(SIZES)} (tiny: the tests' smoke run)")
    p.add_argument("--replicates", type=int, default=3, help="seeds per radius (>= 2, default 3)")
    p.add_argument("--replicates-r", type=int, default=None,
                   help="seeds at r if not --replicates (its beds are cheaper and scatter more)")
    p.add_argument("--threads", type=int, default=1, help="Taichi CPU threads (default 1)")
    p.add_argument("--cohesion-exponent", type=float, default=None,
                   help="replace the material's coarse_graining.cohesion_exponent (0: a wrong rule to detect)")
    p.add_argument("--tests", default=",".join(TESTS),
                   help=f"comma-separated subset of {', '.join(TESTS)} (default all)")
    p.add_argument("--box-diameters", type=float, nargs=2, metavar=("W", "H"), default=None,
                   help="box bed width and height in mean diameters of r (default the size's)")
    p.add_argument("--heap-discs", type=int, default=None,
                   help="discs of the poured heap at r (4x at r/2 with --heap metres; default the size's)")
    p.add_argument("--heap", default="metres",
                   help="the heap held in metres (default: 4x the discs at r/2) or in diameters (the same discs)")
    p.add_argument("--pour", default="diameters",
                   help="the hopper's outlet and drop held in diameters of each radius (default) or in metres")
    a = p.parse_args(argv)
    from coupling.core.material import load_material, require_engine_shape

    if a.reanalyse is not None:
        try:
            res = reanalyse(a.reanalyse)
        except (OSError, ValueError, KeyError, ConfigError) as exc:
            print(f"{p.prog}: --reanalyse {a.reanalyse}: {type(exc).__name__}: {exc}", file=sys.stderr)
            return 2
        flags = ", ".join(f"{k} {'pass' if v else 'FAIL'}" for k, v in res["pass"].items())
        print(f"rewrote {a.reanalyse} and its figure: {flags}")
        return 0 if res["all_pass"] else 1
    if a.merge is not None:
        try:
            if a.out is None:
                raise ConfigError(["out: required with --merge (the pooled study's folder)"])
            res = merge(a.merge, a.out)
        except (OSError, ValueError, KeyError, ConfigError) as exc:
            print(f"{p.prog}: --merge: {type(exc).__name__}: {exc}", file=sys.stderr)
            return 2
        flags = ", ".join(f"{k} {'pass' if v else 'FAIL'}" for k, v in res["pass"].items())
        print(f"wrote {a.out / 'coarse_graining.json'} ({res['replicates_r']} / {res['replicates']} beds at "
              f"r / r/2): {flags}")
        return 0 if res["all_pass"] else 1
    if a.material is None:
        print(f"{p.prog}: material: required (or --reanalyse JSON, or --merge JSON ...)", file=sys.stderr)
        return 2

    try:
        tests = tuple(x.strip() for x in a.tests.split(",") if x.strip())
        bad = [x for x in tests if x not in TESTS]
        if bad or not tests:
            raise ConfigError([f"tests: {', '.join(bad) or 'none given'} (allowed: a comma-separated subset "
                               f"of {', '.join(TESTS)})"])
        if a.heap_discs is not None and not 10 <= a.heap_discs <= 20000:
            raise ConfigError([f"heap_discs: {a.heap_discs} (allowed: 10 to 20000 discs at r)"])
        if a.box_diameters is not None and not all(4.0 <= x <= 400.0 for x in a.box_diameters):
            raise ConfigError([f"box_diameters: {a.box_diameters} (allowed: each in [4, 400] diameters)"])
        if a.pour not in POURS:
            raise ConfigError([f"pour: {a.pour!r} (allowed: {', '.join(POURS)})"])
        if a.heap not in HEAPS:
            raise ConfigError([f"heap: {a.heap!r} (allowed: {', '.join(HEAPS)})"])
        validate_args(a.size, a.replicates, a.threads, a.first_seed)
        if a.replicates_r is not None and (a.replicates_r < 2):
            raise ConfigError([f"replicates_r: {a.replicates_r} is too few for a spread (allowed: an integer >= 2)"])
        mat = load_material(a.material)
        require_engine_shape(mat)
        variants(mat, a.cohesion_exponent)
    except ConfigError as exc:
        print(f"{p.prog}: {exc}", file=sys.stderr)
        return 2
    out = a.out if a.out is not None else Path("runs") / "coarse_graining" / mat.name
    import taichi_dem as td

    td.init(arch="cpu", precision="f64", cpu_max_num_threads=a.threads)
    try:
        res = run_study(mat, out, size=a.size, replicates=a.replicates, replicates_r=a.replicates_r,
                        cohesion_exponent=a.cohesion_exponent,
                        tests=tests, box_d=a.box_diameters, heap_discs=a.heap_discs, pour=a.pour,
                        heap_size=a.heap, first_seed=a.first_seed)
    except (RuntimeError, td.DEMError) as exc:
        print(f"{p.prog}: a run failed: {exc}", file=sys.stderr)
        return 1
    flags = ", ".join(f"{k} {'pass' if v else 'FAIL'}" for k, v in res["pass"].items())
    failed = f"; {len(res['failed_runs'])} run(s) failed" if res["failed_runs"] else ""
    print(f"wrote {out / 'coarse_graining.json'} ({res['wall_s']:.0f} s): {flags}{failed}")
    return 0 if res["all_pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
