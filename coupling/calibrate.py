"""``python -m coupling.calibrate MATERIAL [--out DIR] [--size quick|full] [--threads N] [--seeds K ...]``:
run the soil calibration tests (angle of repose, direct shear, confined compression, bulk density) on
a material file (``configs/materials/NAME.yaml`` or a bare NAME) and write ``DIR/calibration.json``
(default ``runs/calibrate/NAME``), each test's figure and numbers.

``--search [--workers W] [--scheduler ADDR]``: the calibration search of the file's ``search``
section instead (issue 15, item 4; :mod:`coupling.studies.calibration.search`): a Latin-hypercube
design of calibrations run in parallel on Dask, response surfaces, a minimised misfit, verification
on independent beds; writes ``DIR/search.json``, ``search.png`` and the calibrated ``DIR/NAME.yaml``
(default DIR ``runs/calibrate/NAME_search``).

``--verify [--seeds K ...]``: the material as it stands calibrated on each bed seed (default its
``search.verify_seeds``) in parallel on Dask, every target judged on the mean over the beds; writes
``DIR/verify.json`` (default DIR ``runs/calibrate/NAME_verify``;
:mod:`coupling.studies.calibration.verify`).

Exit 0 done, 1 a test failed (``calibration.json`` is still written, with the other tests' numbers
and the failure under ``errors``) or a search could not fit, 2 bad material file or command line
(nothing written).  See docs/CALIBRATION.md."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from coupling.core.config import ConfigError


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m coupling.calibrate", description=__doc__.splitlines()[0])
    p.add_argument("material", help="configs/materials/NAME.yaml, another path, or a bare NAME")
    p.add_argument("--out", type=Path, default=None, help="output folder (default runs/calibrate/NAME)")
    p.add_argument("--size", choices=("tiny", "quick", "full"), default="quick",
                   help="bed sizes (docs/CALIBRATION.md); tiny is the smoke test's")
    p.add_argument("--threads", type=int, default=1,
                   help="Taichi CPU threads (default 1: the beds are small, one thread wastes least)")
    p.add_argument("--seeds", type=int, nargs="+", default=None,
                   help="bed seeds of the tests (default: the size's; the first seeds the shear box and density bed)")
    p.add_argument("--search", action="store_true", help="run the calibration search of the file's search section")
    p.add_argument("--verify", action="store_true",
                   help="re-verify the material as it stands on each of --seeds (default its search.verify_seeds)")
    p.add_argument("--workers", type=int, default=2, help="--search, --verify: local Dask workers (default 2)")
    p.add_argument("--scheduler", default=None, help="--search, --verify: address of a running Dask scheduler")
    p.add_argument("--timeout-s", type=float, default=3600.0,
                   help="--search, --verify: the most seconds one calibration may take")
    a = p.parse_args(argv)
    from coupling.core.material import load_material, require_engine_shape

    def bad(msg: str) -> int:
        print(f"python -m coupling.calibrate: {msg}", file=sys.stderr)
        return 2

    try:
        mat = load_material(a.material)
        require_engine_shape(mat)
    except ConfigError as exc:
        return bad(str(exc))
    if a.threads < 1:
        return bad(f"--threads: need >= 1 (got {a.threads})")
    if a.seeds is not None and any(k < 0 for k in a.seeds):
        return bad(f"--seeds: need non-negative integers (got {a.seeds})")
    if a.search and a.verify:
        return bad("--search and --verify: one at a time")
    if a.search or a.verify:
        if a.workers < 1:
            return bad(f"--workers: need >= 1 (got {a.workers})")
        if not a.timeout_s > 0:
            return bad(f"--timeout-s: need > 0 (got {a.timeout_s})")
    if a.verify:
        seeds = tuple(a.seeds) if a.seeds is not None else tuple(mat.search.verify_seeds)
        if len(seeds) < 2 or len(set(seeds)) != len(seeds):
            return bad(f"--seeds: --verify needs 2 or more distinct bed seeds (got {list(seeds)})")
        from coupling.studies.calibration.verify import run_verify

        out = a.out if a.out is not None else Path("runs") / "calibrate" / f"{mat.name}_verify"
        try:
            res = run_verify(mat, out, seeds, size=a.size, workers=a.workers, scheduler=a.scheduler,
                             timeout_s=a.timeout_s)
        except RuntimeError as exc:
            print(f"python -m coupling.calibrate --verify: {exc}", file=sys.stderr)
            return 1
        flags = ", ".join(f"{k} {'pass' if v else 'FAIL'}" for k, v in res["pass"].items() if v is not None)
        print(f"wrote {out / 'verify.json'} ({res['wall_s']:.0f} s, {len(res['seeds'])} beds): {flags}")
        return 1 if res["seeds_failed"] else 0
    if a.search:
        if not mat.search.parameters:
            return bad(f"search.parameters: {a.material} names no contact key or shape.spacing to search (add a search "
                       "section: docs/CALIBRATION.md, The search)")
        if not mat.search_fit_keys():
            return bad("search.fit: no target to fit (set targets, or search.fit)")
        if a.seeds is not None:
            return bad("--seeds: not with --search (the design uses bed 1, verification search.verify_seeds)")
        from coupling.studies.calibration.search import run_search

        out = a.out if a.out is not None else Path("runs") / "calibrate" / f"{mat.name}_search"
        try:
            res = run_search(mat, out, size=a.size, workers=a.workers, scheduler=a.scheduler,
                             timeout_s=a.timeout_s)
        except ConfigError as exc:
            return bad(str(exc))
        except RuntimeError as exc:
            print(f"python -m coupling.calibrate --search: {exc}", file=sys.stderr)
            return 1
        flags = ", ".join(f"{k} {'pass' if v else 'FAIL'}" for k, v in res["pass"].items() if v is not None)
        print(f"wrote {out / 'search.json'} and {out / res['calibrated_material']} ({res['wall_s']:.0f} s, "
              f"{res['n_calibrations_run']} calibrations run): {flags}")
        return 0
    out = a.out if a.out is not None else Path("runs") / "calibrate" / mat.name
    import taichi_dem as td

    from coupling.studies.calibration.run import run_calibration

    td.init(arch="cpu", precision="f64", cpu_max_num_threads=a.threads)
    try:
        res = run_calibration(mat, out, size=a.size, seeds=None if a.seeds is None else tuple(a.seeds))
    except (RuntimeError, td.DEMError) as exc:
        print(f"python -m coupling.calibrate: a test failed: {exc}", file=sys.stderr)
        return 1
    flags = ", ".join(f"{k} {'pass' if v else 'FAIL'}" for k, v in res["pass"].items() if v is not None)
    print(f"wrote {out / 'calibration.json'} ({res['wall_s']:.0f} s): {flags}")
    if res["errors"]:
        print(f"python -m coupling.calibrate: a test failed ({', '.join(res['errors'])}), its quantities "
              f"unmeasured: " + "; ".join(f"{k}: {v}" for k, v in res["errors"].items()), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
