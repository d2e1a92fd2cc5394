"""Run the benchmark bed in LAMMPS (granular package) and in taichi_dem, and print both rates.

    python scripts/lammps_compare.py [--sizes 10000,100000,400000] [--steps 1000] [--settle 2000]
                                     [--np 2] [--lmp lmp] [--out lammps_runs] [--no-taichi]

The bed is the one of ``python -m taichi_dem.bench``: r = 0.05 m discs on a jittered hex lattice
(the same coordinates, written as a LAMMPS data file), density 2600 kg/m^3 per unit thickness,
restitution 0.5, friction 0.5, k_t = 2/7 k_n, dt = contact time / 30, floor and side walls.
LAMMPS side: ``dimension 2``, ``pair_style gran/hooke/history``, ``fix enforce2d``,
``set ... density/disc`` (m = rho pi r^2) and ``fix nve/sphere disc`` (I = m r^2 / 2).
Each code first runs ``--settle`` untimed steps (stopping every disc every 300 steps for the
first three quarters of them, as the benchmark does), then ``--steps`` timed ones.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from taichi_dem import bench  # noqa: E402  (no Taichi needed until init)
from taichi_dem.params import damping_ratio_unclipped  # noqa: E402


def lammps_input(n: int, folder: Path, settle: int, steps: int) -> Path:
    """Write data + input files for an n-disc bed; returns the input path."""
    x, r, w, h = bench.bed_coordinates(n)                      # the same coordinates as the benchmark
    m = bench.DENSITY * math.pi * bench.RADIUS_M ** 2            # kg per m of thickness
    m_eff = 0.5 * m
    zeta = damping_ratio_unclipped(bench.RESTITUTION)           # LAMMPS hooke does not clip F_n
    w0 = math.sqrt(bench.K_N / m_eff)
    t_c = math.pi / (w0 * math.sqrt(1.0 - zeta * zeta))         # Schwager & Poeschel 2008, Eq. 7
    dt = t_c * bench.DT_FRACTION
    gamma_n = 2.0 * zeta * w0                                   # LAMMPS: F_damp = m_eff gamma_n v_n, 1/s
    k_t = bench.K_N * 2.0 / 7.0
    folder.mkdir(parents=True, exist_ok=True)
    data = folder / f"bed_{n}.data"
    top = 2.0 * h + 1.0
    with open(data, "w") as f:
        f.write(f"bed of {x.shape[0]} discs for taichi_dem comparison\n\n{x.shape[0]} atoms\n1 atom types\n\n")
        f.write(f"-0.5 {w + 0.5} xlo xhi\n-0.5 {top} ylo yhi\n-0.5 0.5 zlo zhi\n\nAtoms # sphere\n\n")
        for k, (p, rr) in enumerate(zip(x, r)):
            f.write(f"{k + 1} 1 {2 * rr:.10g} {bench.DENSITY} {p[0]:.12g} {p[1]:.12g} 0\n")
    pair = f"{bench.K_N} {k_t} {gamma_n} {0.5 * gamma_n} {bench.FRICTION} 1"
    # the same settling as taichi_dem.bench: stop every disc every QUENCH steps for 3/4 of it
    quench_steps = (3 * settle) // 4
    quench = ""
    for k in range(0, quench_steps, bench.QUENCH):
        quench += (f"run {min(bench.QUENCH, quench_steps - k)}\nvelocity all set 0.0 0.0 0.0\n"
                   "set group all omega 0.0 0.0 0.0\n")
    inp = folder / f"in.bed_{n}"
    inp.write_text(f"""# taichi_dem benchmark bed, {x.shape[0]} discs
units si
dimension 2
boundary f f p
atom_style sphere
comm_modify vel yes
read_data {data.name}
set type 1 density/disc {bench.DENSITY}
pair_style gran/hooke/history {pair}
pair_coeff * *
neighbor {0.25 * bench.RADIUS_M} bin
neigh_modify delay 0 every 1 check yes
fix integ all nve/sphere disc
fix grav all gravity 9.81 vector 0 -1 0
fix floor all wall/gran hooke/history {pair} yplane 0.0 NULL
fix sides all wall/gran hooke/history {pair} xplane 0.0 {w}
fix 2d all enforce2d
timestep {dt}
thermo 1000
{quench}run {settle - quench_steps}
run {steps}
""")
    return inp


def run_lammps(lmp: str, np_: int, inp: Path) -> dict:
    cmd = [lmp, "-in", inp.name, "-log", f"log.{inp.name}"]
    if np_ > 1 and shutil.which("mpirun"):
        cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(np_)] + cmd
    proc = subprocess.run(cmd, cwd=inp.parent, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"LAMMPS failed ({' '.join(cmd)}):\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms",
                       proc.stdout)
    if not loops:
        raise RuntimeError(f"no 'Loop time' line in LAMMPS output:\n{proc.stdout[-2000:]}")
    t, procs, steps, atoms = loops[-1]
    t, steps, atoms = float(t), int(steps), int(atoms)
    return dict(code="lammps", n_discs=atoms, procs=int(procs), steps=steps, run_s=t,
                particle_steps_per_s=atoms * steps / t)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sizes", default="10000,100000,400000")
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--settle", type=int, default=2000)
    p.add_argument("--np", type=int, default=2, help="MPI ranks for LAMMPS")
    p.add_argument("--lmp", default=None, help="LAMMPS executable (default: lmp, lmp_mpi or lmp_serial)")
    p.add_argument("--out", default="lammps_runs", help="folder for the LAMMPS inputs and logs")
    p.add_argument("--no-taichi", action="store_true")
    p.add_argument("--precision", choices=["f64", "f32"], default="f64")
    a = p.parse_args(argv)
    sizes = [int(s) for s in a.sizes.split(",") if s.strip()]
    lmp = a.lmp or next((c for c in ("lmp", "lmp_mpi", "lmp_serial") if shutil.which(c)), None)
    rows = []
    if lmp is None:
        print("LAMMPS not found (apt-get install lammps); running taichi_dem only")
    else:
        for n in sizes:
            inp = lammps_input(n, Path(a.out), a.settle, a.steps)
            r = run_lammps(lmp, a.np, inp)
            rows.append(r)
            print(f"lammps     {r['n_discs']:>8d} discs  {r['particle_steps_per_s'] / 1e6:7.2f} M particle-steps/s "
                  f"({r['procs']} ranks)", flush=True)
    if not a.no_taichi:
        import taichi_dem as td

        td.init("cpu", a.precision)
        for n in sizes:
            r = bench.run_size(td, n, a.steps, a.settle)
            r["code"] = "taichi_dem"
            rows.append(r)
            print(f"taichi_dem {r['n_discs']:>8d} discs  {r['particle_steps_per_s'] / 1e6:7.2f} M particle-steps/s "
                  f"({os.cpu_count()} threads, {a.precision})", flush=True)
    Path(a.out).mkdir(parents=True, exist_ok=True)
    with open(Path(a.out) / "compare.json", "w") as f:
        json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
