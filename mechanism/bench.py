"""`python -m mechanism.bench`: microseconds per Stepper.step (the solve the coupled loop makes on every
DEM substep, there through Stepper.advance, which skips the row).

Times N steps in each mode after a warm-up and prints the median of R repeats, as wall time and as
this process's CPU time (the latter is less disturbed by other jobs on a shared machine). Machines are shared:
numbers are noisy, compare medians on the same machine only.
"""
from __future__ import annotations

import argparse
import statistics
import time

from .rigid import Wrench
from .model import load_model, replace_cfg
from .stepper import Stepper

CASES = {
    "coupled default: motors + free theta5, projection": dict(mode="motors", rigging={"theta5_mode": "free"},
                                                              integration={"method": "projection"}),
    "paper kinematics: prescribed, projection": dict(mode="prescribed", rigging={"theta5_mode": "prescribed"},
                                                     integration={"method": "projection"}),
    "paper: prescribed, rk45": dict(mode="prescribed", rigging={"theta5_mode": "prescribed"},
                                    integration={"method": "rk45"}),
    "motors + free, projection, dense solve": dict(mode="motors", rigging={"theta5_mode": "free"},
                                                   integration={"method": "projection", "linear_solver": "dense"}),
}


def bench(config, n=2000, repeats=5, dt=1e-4):
    base = load_model(config)
    out = {}
    for name, over in CASES.items():
        m = replace_cfg(base, initial={"rest_equilibrium": True}, **over)
        st = Stepper(m)
        w = Wrench(1e5, -2e5, 1e4, about_m=(60.0, 0.0))
        s0 = st.initial_state()
        for _ in range(200):
            s0, _ = st.step(s0, w, dt)
        wall, cpu = [], []
        for _ in range(repeats):
            s = s0
            t0, c0 = time.perf_counter(), time.process_time()
            for _ in range(n):
                s, _ = st.step(s, w, dt)
            wall.append((time.perf_counter() - t0) / n * 1e6)
            cpu.append((time.process_time() - c0) / n * 1e6)
        out[name] = (statistics.median(wall), statistics.median(cpu))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m mechanism.bench")
    ap.add_argument("config", nargs="?", default="configs/marion7620.yaml")
    ap.add_argument("-n", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args(argv)
    print("  wall us/step   cpu us/step   case (median of repeats; CPU time = this process only)")
    for name, (w, c) in bench(a.config, a.n, a.repeats).items():
        print(f"{w:12.1f} {c:13.1f}   {name}")


if __name__ == "__main__":
    main()
