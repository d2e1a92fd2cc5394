"""The whole calibration of one material: every test, its figure and numbers, and ``calibration.json``.

Sizes (``SIZES``): ``tiny`` (the test suite's smoke run only), ``quick`` (the default: a few hundred discs per test, about two minutes on two
cores) and ``full`` (larger beds, a second seed for the heaps).  Every length is in mean particle
diameters d = 2 r of the material's bed.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from coupling.core.material import TARGET_KEYS, MaterialSpec
from coupling.io.files import atomic_write_json

SIZES = {
    "tiny": dict(heap_discs=120, cylinder_d=(10, 6), shear_d=(16, 8), box_d=(12, 10), compression_steps=2,
                 seeds=(1,), inertial=1e-2),          # the CLI's own test: numbers are not meaningful
    "quick": dict(heap_discs=400, cylinder_d=(16, 12), shear_d=(24, 10), box_d=(20, 15), compression_steps=4,
                  seeds=(1,), inertial=2e-3),
    "full": dict(heap_discs=1200, cylinder_d=(30, 20), shear_d=(36, 14), box_d=(40, 30), compression_steps=6,
                 seeds=(1, 2), inertial=1e-3),
}
SCALARS = (int, float, str, bool, type(None))


def _finite(v):
    """NaN (a test that could not measure, see its note) as null in the JSON."""
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _numbers(d: dict) -> dict:
    """The scalar entries of a test's result (arrays and positions left out)."""
    out = {}
    for k, v in d.items():
        if isinstance(v, SCALARS):
            out[k] = _finite(v)
        elif isinstance(v, dict):
            out[k] = _numbers(v)
        elif isinstance(v, (list, tuple)) and v and all(isinstance(x, dict) for x in v):
            out[k] = [_numbers(x) for x in v]
        elif isinstance(v, (list, tuple)) and all(isinstance(x, SCALARS) for x in v) and len(v) <= 64:
            out[k] = [_finite(x) for x in v]
    return out


def _mean(xs) -> float:
    """Mean of the finite values, NaN if none."""
    xs = [x for x in xs if math.isfinite(x)]
    return float(np.mean(xs)) if xs else float("nan")


def _series(d: dict) -> dict:
    """The test's arrays as lists (for its own JSON)."""
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in d.items() if k not in ("pos", "rad")}


def run_calibration(mat: MaterialSpec, out: Path, size: str = "quick", log=print,
                    seeds: tuple[int, ...] | None = None) -> dict:
    """Run every test on ``mat``, write figures, per-test JSON and ``calibration.json`` into ``out``.

    ``seeds`` replaces the size's bed seeds (the first one seeds the shear box and the density bed):
    the calibration search verifies its choice on independent beds this way."""
    from coupling.studies.calibration import compression, density, plots, repose, shear

    cfg = dict(SIZES[size])
    if seeds is not None:
        if not seeds or any(int(k) < 0 for k in seeds):
            raise ValueError(f"seeds: need one or more non-negative integers (got {seeds!r})")
        cfg["seeds"] = tuple(int(k) for k in seeds)
    d = 2.0 * mat.bed.radius_m
    out.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    tests = {}

    import taichi_dem as td

    nan = float("nan")
    errors: dict[str, str] = {}

    def guarded(name: str, fn) -> bool:
        """Run one test; a test the DEM's guard or a servo stopped is recorded (``errors``) and its
        quantities stay unmeasured (NaN), so the other tests' numbers are kept."""
        try:
            fn()
            return True
        except (RuntimeError, td.DEMError) as exc:
            errors[name] = f"{type(exc).__name__}: {exc}"
            log(f"calibrate: {name} FAILED: {exc}")
            return False

    nan_summary = {"left_deg": nan, "right_deg": nan, "mean_deg": nan}
    summary = {"poured_heap": dict(nan_summary), "lifted_cylinder": dict(nan_summary)}
    rep: dict = {"poured_heap": [], "lifted_cylinder": []}
    sh: dict = {"peak": {"friction_angle_deg": nan, "cohesion_Pa": nan, "friction_angle_se_deg": nan,
                         "cohesion_se_Pa": nan, "friction_angle_origin_deg": nan,
                         "friction_angle_origin_se_deg": nan},
                "residual": {"friction_angle_deg": nan, "cohesion_Pa": nan, "friction_angle_se_deg": nan}}
    dens: dict = {"bulk_density_kg_m3": nan, "area_fraction": nan}
    comp: dict = {"modulus_Pa": nan, "modulus_se_Pa": nan}
    box: dict = {}

    def repose_test():
        # angle of repose: poured heap and lifted cylinder, both flanks
        heaps = {}
        for seed in cfg["seeds"]:
            h = repose.poured_heap(mat, n_discs=cfg["heap_discs"], seed=seed)
            log(f"calibrate: poured heap, seed {seed}: left {h['left_deg']:.1f}, right {h['right_deg']:.1f} deg "
                f"({h['n_discs']} discs, {h['wall_s']:.0f} s)")
            heaps[f"poured heap (seed {seed})"] = h
            rep["poured_heap"].append(h)
            c = repose.lifted_cylinder(mat, width_m=cfg["cylinder_d"][0] * d, height_m=cfg["cylinder_d"][1] * d,
                                       seed=seed)
            log(f"calibrate: lifted cylinder, seed {seed}: left {c['left_deg']:.1f}, right {c['right_deg']:.1f} deg "
                f"({c['n_discs']} discs, {c['wall_s']:.0f} s)")
            heaps[f"lifted cylinder (seed {seed})"] = c
            rep["lifted_cylinder"].append(c)
        fig = plots.repose_figure(heaps, out / "repose.png")
        for name, hs in rep.items():
            summary[name] = {k: _mean([h[k] for h in hs]) for k in ("left_deg", "right_deg", "mean_deg")}
            summary[name]["runs"] = [_numbers(h) for h in hs]
        tests["repose"] = {**{k: _numbers(v) for k, v in summary.items()}, "figure": Path(fig).name,
                           "fit": "straight line per flank between 15 % and 85 % of the heap height"}
        atomic_write_json(out / "repose.json", {k: [_series(h) for h in hs] for k, hs in rep.items()}, indent=None)

    def shear_test():
        # direct shear box over the material's normal stresses
        L, H = cfg["shear_d"][0] * d, cfg["shear_d"][1] * d
        res = shear.shear_series(mat, mat.tests.normal_stresses_Pa, length_m=L, height_m=H, seed=cfg["seeds"][0],
                                 inertial=cfg["inertial"])
        sh.update(res)
        for run in sh["runs"]:
            log(f"calibrate: shear box at {run['sigma_target_Pa']:.4g} Pa: peak tau/sigma {run['peak_ratio']:.3f}, "
                f"residual {run['residual_ratio']:.3f}, I = {run['inertial_number']:.2g} "
                f"({run['n_discs']} discs, {run['wall_s']:.0f} s)")
        fig = plots.shear_figure(sh, out / "shear.png")
        tests["shear"] = {"peak": _numbers(sh["peak"]), "residual": _numbers(sh["residual"]),
                          "speed_m_s": sh["speed_m_s"], "inertial_number_max": sh["inertial_number_max"],
                          "quasi_static": sh["quasi_static"], "runs": [_numbers(r) for r in sh["runs"]],
                          "figure": Path(fig).name}
        atomic_write_json(out / "shear.json", {"runs": [_series(r) for r in sh["runs"]], "peak": sh["peak"],
                                               "residual": sh["residual"]}, indent=None)

    W, Hb = cfg["box_d"][0] * d, cfg["box_d"][1] * d

    def density_test():
        # bulk density of a settled box bed (kept for the compression test)
        t0 = time.perf_counter()
        sim, prep = density.settled_box(mat, width_m=W, height_m=Hb, seed=cfg["seeds"][0])
        dens.update(density.bulk_density_of(sim, mat.contact.solid_density_kg_m3, mat.bed.radius_m, W))
        dens.update(prep=prep, seed=cfg["seeds"][0], wall_s=time.perf_counter() - t0)
        fig = plots.density_figure(np.asarray(sim.positions()), np.asarray(sim.radii()), dens, out / "density.png")
        tests["bulk_density"] = {**_numbers(dens), "figure": Path(fig).name}
        log(f"calibrate: bulk density {dens['bulk_density_kg_m3']:.0f} kg/m^3 (area fraction "
            f"{dens['area_fraction']:.3f}, {dens['n_discs']} discs)")
        box.update(sim=sim, prep=prep)

    def compression_test():
        # confined compression of the density test's bed
        comp.update(compression.confined_compression(mat, width_m=W, height_m=Hb, sim=box["sim"],
                                                     n_steps=cfg["compression_steps"]))
        comp["prep"] = box["prep"]
        fig = plots.compression_figure(comp, out / "compression.png")
        tests["compression"] = {**_numbers(comp), "figure": Path(fig).name}
        log(f"calibrate: constrained modulus {comp['modulus_Pa']:.4g} +- {comp['modulus_se_Pa']:.2g} Pa "
            f"({comp['wall_s']:.0f} s)")
        atomic_write_json(out / "compression.json", _series(comp), indent=None)

    guarded("repose", repose_test)
    guarded("shear", shear_test)
    if guarded("bulk_density", density_test):
        guarded("compression", compression_test)
    else:
        errors["compression"] = "not run: the density test's bed is its sample"

    measured = {
        "repose_deg": summary["poured_heap"]["mean_deg"],
        "friction_angle_deg": sh["peak"]["friction_angle_deg"],
        "residual_friction_angle_deg": sh["residual"]["friction_angle_deg"],
        "cohesion_Pa": sh["peak"]["cohesion_Pa"],
        "bulk_density_kg_m3": dens["bulk_density_kg_m3"],
        "bulk_stiffness_Pa": comp["modulus_Pa"],
    }
    targets, passes = {}, {}
    for k in TARGET_KEYS:
        t = getattr(mat.targets, k)
        targets[k] = None if t is None else t.model_dump()
        passes[k] = None if t is None else bool(t.passes(measured[k]))
    result = {
        "material": mat.name, "size": size, "seeds": list(cfg["seeds"]), **{k: _finite(v) for k, v in measured.items()},
        "repose_lifted_cylinder_deg": _finite(summary["lifted_cylinder"]["mean_deg"]),
        "repose_left_deg": _finite(summary["poured_heap"]["left_deg"]),
        "repose_right_deg": _finite(summary["poured_heap"]["right_deg"]),
        "repose_status": [h["status"] for h in rep["poured_heap"]],
        "friction_angle_se_deg": _finite(sh["peak"]["friction_angle_se_deg"]),
        "friction_angle_origin_deg": _finite(sh["peak"]["friction_angle_origin_deg"]),
        "friction_angle_origin_se_deg": _finite(sh["peak"]["friction_angle_origin_se_deg"]),
        "residual_friction_angle_se_deg": _finite(sh["residual"]["friction_angle_se_deg"]),
        "cohesion_se_Pa": _finite(sh["peak"]["cohesion_se_Pa"]),
        "residual_cohesion_Pa": _finite(sh["residual"]["cohesion_Pa"]),
        "bulk_stiffness_se_Pa": _finite(comp["modulus_se_Pa"]),
        "area_fraction": _finite(dens["area_fraction"]),
        "targets": targets, "pass": passes,
        "errors": errors,
        "definitions": {
            "repose_deg": "poured heap, mean of the left and right flank fits (15-85 % of its height)",
            "friction_angle_deg": "peak Mohr-Coulomb angle of the direct shear box",
            "friction_angle_origin_deg": "the same peaks' line through the origin, tau = sigma tan(phi_0) (c = 0)",
            "residual_friction_angle_deg": "Mohr-Coulomb angle of the means over the last 20 % of travel",
            "cohesion_Pa": "intercept of the peak Mohr-Coulomb line",
            "bulk_density_kg_m3": "2-D bulk density: area fraction x solid density (discs 1 m thick)",
            "bulk_stiffness_Pa": "constrained (oedometric) modulus, loading slope of confined compression"},
        "material_spec": mat.model_dump(mode="json"),
        "tests": tests,
        "wall_s": time.perf_counter() - t_all,
    }
    atomic_write_json(out / "calibration.json", result)
    return result
