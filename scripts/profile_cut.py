"""Where a coupled cut's DEM time goes, on a saved state (a run's checkpoint dem.sim, or a bed).

    python scripts/profile_cut.py runs/<run>/checkpoint/ckpt-<substep>/dem.sim [--reps 12] [--threads N]

Times, in one process so that the machine's load falls on every line alike (min and median over
``--reps`` launches, ms, and CPU seconds per wall second): the substep as the coupled loop launches it (one per launch) and as
``sim.step(n)`` does (four per launch), each with the energy ledger on and off; the full neighbour
rebuild; the wall-table-only rebuild.  Rebuilds are held off while
substeps are timed (the lists stay valid for the few steps taken), so the lines add up as
substep + rebuild / (substeps between rebuilds), the latter from the run's summary.json
(``dem_rebuilds``, ``dem_wall_rebuilds``).  Uses the engine's internals: a developer's tool.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("state", help="a Simulation.save file (e.g. a checkpoint's dem.sim)")
    p.add_argument("--reps", type=int, default=12, help="launches per timing (default %(default)s)")
    p.add_argument("--threads", type=int, default=None, help="CPU threads (default: all)")
    a = p.parse_args(argv)
    if not Path(a.state).is_file():
        p.error(f"{a.state}: no such file")
    import taichi as ti

    import taichi_dem as td
    from taichi_dem import kernels as K
    from taichi_dem.simulation import _NO_POSE

    td.init("cpu", "f64", **({} if a.threads is None else {"cpu_max_num_threads": a.threads}))
    sim = td.Simulation.load(a.state)
    sim.step(4)                                   # build, compile, first rebuild

    def substeps(per_launch, energy, reps):
        kern = K.substep4 if per_launch == 4 else K.substep
        out = []
        for _ in range(reps):
            c = sim._cur
            t0 = time.perf_counter()
            ret = kern(sim._state[c], sim._state[1 - c], sim._props, sim._nbr, sim._hist, sim._wnbr[0],
                       sim._whist[0], sim._geo, sim._iaux, sim._eacc, sim._tagacc, sim._ring, sim._n, 1e30,
                       sim._rolling, energy, *_NO_POSE)
            out.append((time.perf_counter() - t0) / per_launch)
            sim._cur = c ^ ((ret >> 16) & 1)
        return np.array(out) * 1e3

    def rebuilds(fn, reps):
        out = []
        for _ in range(reps):
            t0 = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t0)
        return np.array(out) * 1e3

    lines = [("substep, 1 per launch, ledger on", lambda r: substeps(1, True, r)),
             ("substep, 1 per launch, ledger off", lambda r: substeps(1, False, r)),
             ("substep, 4 per launch, ledger on", lambda r: substeps(4, True, r)),
             ("substep, 4 per launch, ledger off", lambda r: substeps(4, False, r)),
             ("full rebuild", lambda r: rebuilds(sim._rebuild, r)),
             ("wall-table rebuild", lambda r: rebuilds(sim._rebuild_walls, r))]
    for _, f in lines:                            # compile every variant before timing any
        f(1)
    print(f"{sim.n_discs} discs, {sim._maxn} neighbour slots, rolling={sim._rolling}, "
          f"{len(sim._bodies)} bodies, {sim._seg_local.shape[0]} segments")
    print(f"{'':36s} {'min ms':>8} {'median':>8} {'cpu/wall':>8}")
    for name, f in lines:
        c0, w0 = time.process_time(), time.perf_counter()
        t = f(a.reps)
        ti.sync()
        cw = (time.process_time() - c0) / (time.perf_counter() - w0)
        print(f"{name:36s} {t.min():8.3f} {np.median(t):8.3f} {cw:8.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
