"""``python -m coupling.calibrate MATERIAL [--out DIR] [--size quick|full] [--threads N]``: run the
soil calibration tests (angle of repose, direct shear, confined compression, bulk density) on a
material file (``configs/materials/NAME.yaml`` or a bare NAME) and write ``DIR/calibration.json``
(default ``runs/calibrate/NAME``), each test's figure and numbers.  Exit 0 done, 1 a test failed,
2 bad material file or command line (nothing written).  See docs/CALIBRATION.md."""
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
    a = p.parse_args(argv)
    from coupling.core.material import load_material, require_engine_shape

    try:
        mat = load_material(a.material)
        require_engine_shape(mat)
    except ConfigError as exc:
        print(f"python -m coupling.calibrate: {exc}", file=sys.stderr)
        return 2
    out = a.out if a.out is not None else Path("runs") / "calibrate" / mat.name
    import taichi_dem as td

    from coupling.studies.calibration.run import run_calibration

    td.init(arch="cpu", precision="f64", cpu_max_num_threads=a.threads)
    try:
        res = run_calibration(mat, out, size=a.size)
    except (RuntimeError, td.DEMError) as exc:
        print(f"python -m coupling.calibrate: a test failed: {exc}", file=sys.stderr)
        return 1
    flags = ", ".join(f"{k} {'pass' if v else 'FAIL'}" for k, v in res["pass"].items() if v is not None)
    print(f"wrote {out / 'calibration.json'} ({res['wall_s']:.0f} s): {flags}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
