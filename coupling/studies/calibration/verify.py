"""Re-verification of a calibrated material (``python -m coupling.calibrate NAME --verify [--seeds K ...]``):
the material as it stands, calibrated on each bed seed as its own calibration (one child process per
bed, in parallel on the sweeps' Dask cluster, :class:`coupling.studies.calibration.search.Runner`),
and every target judged on the mean over the beds, as the search's verification judges it.

What it is for: a search verifies its choice on a few beds with the engine of its day.  The beds
are chaotic, so an engine change that only reorders floating-point sums (a new pair-pass variant, a
new neighbour layout) gives every bed another realisation from the same distribution, and a mean
over 4 beds moves by its standard error.  Re-verifying on more beds with the current engine gives
the estimate its error bars now.  It changes no parameter: it measures.

Writes ``DIR/verify.json`` (``measured``: per target the mean, spread, 95 % t interval and every
bed's value; ``pass``; ``material_spec``) and ``DIR/trials/verify_seedK/`` per bed; a rerun with the
same ``--out`` reuses every finished bed.  ``docs/img/calibration/NAME_verify.json`` is where the
validation cases look first (:mod:`coupling.studies.validation.calibration`).
"""
from __future__ import annotations

import time
from pathlib import Path

from coupling.core.material import MaterialSpec
from coupling.io.files import atomic_write_json
from coupling.studies.calibration.search import MEASURED, Runner, bed_stats, json_safe, judge, measured_of


def run_verify(mat: MaterialSpec, out: Path, seeds: tuple[int, ...], *, size: str = "quick", workers: int = 2,
               scheduler: str | None = None, timeout_s: float = 3600.0, log=print,
               runner: Runner | None = None) -> dict:
    """Calibrate ``mat`` on every seed of ``seeds`` and judge its targets on the means (module
    docstring); returns verify.json's contents."""
    if len(seeds) < 2 or len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds: need 2 or more distinct bed seeds for a mean with an interval (got {list(seeds)})")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    runner = runner or Runner(out, size=size, workers=workers, scheduler=scheduler, timeout_s=timeout_s, log=log)
    log(f"calibrate --verify: {mat.name} on beds {list(seeds)} (size {size})")
    try:
        jobs = [(f"verify_seed{k}", mat, (k,)) for k in seeds]
        res = runner.run(jobs)
    finally:
        runner.close()
    got = [(k, res[f"verify_seed{k}"]) for k in seeds if res.get(f"verify_seed{k}") is not None]
    if not got:
        raise RuntimeError(f"no verification bed finished: see the logs in {out / 'trials'}")
    measured = {k: bed_stats([measured_of(c)[k] for _, c in got]) for k in MEASURED}
    _, passes = judge(mat, measured, len(got))          # as the search's verification judges it
    searched = tuple(mat.search.parameters) or ("friction", "rolling_friction")
    result = {
        "material": mat.name, "size": size, "seeds": [k for k, _ in got],
        "seeds_failed": [k for k in seeds if res.get(f"verify_seed{k}") is None],
        "chosen": {**{k: mat.searched_value(k) for k in searched},
                   "solid_density_kg_m3": mat.contact.solid_density_kg_m3},
        "measured": measured, "pass": passes,
        "all_pass": all(v for v in passes.values() if v is not None),
        "measured_by": (f"python -m coupling.calibrate {mat.name} --verify --seeds "
                        f"{' '.join(str(k) for k, _ in got)} (size {size}): means over those beds"),
        "material_spec": mat.model_dump(mode="json"), "n_calibrations_run": runner.n_run,
        "wall_s": time.perf_counter() - t0,
    }
    atomic_write_json(out / "verify.json", json_safe(result))
    return result
