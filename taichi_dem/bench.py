"""Benchmark: particle-steps per second of the full contact law on a settled bed.

    python -m taichi_dem.bench [--sizes 15000,60000,250000,1000000] [--precision f64]
                               [--steps 400] [--settle-steps 1500] [--arch cpu] [--threads N]
                               [--clumps K]

The bed matches the LAMMPS comparison (scripts/lammps_compare.py): r = 0.05 m discs on a jittered
hexagonal lattice in a box about 10 x wider than tall, density 2600 kg/m^3, restitution 0.5, friction 0.5,
tangential history and rotation on, dt = contact time / 30.  Kernel compilation (or loading from
Taichi's offline cache; ``--cold-cache`` forces a full compile) is timed apart as ``jit_s`` on a
200-disc warm-up bed; each size's first step (allocation, insertion checks, first neighbour build)
is ``build_s``.  CPU time / wall time of the process is printed too: on a shared machine it shows
how much of the 2 cores the run really had.

``--clumps K`` (2 to 4) builds the same box with rigid clumps of K member discs of the same radius
instead (members on a circle, neighbours one radius apart; about size / K clumps, turned alike in
tight rows that touch), settled the same way, and the rates are per member disc (particle-steps
count member discs).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

RADIUS_M = 0.05
DENSITY = 2600.0
K_N = 1e8            # N/m for a 1 m thick disc: overlap at the bottom of the 1M-disc bed (30 m) ~ 1.5% r
RESTITUTION = 0.5
FRICTION = 0.5
DT_FRACTION = 1.0 / 30.0
QUENCH = 300        # steps between kinetic-energy quenches while settling
GAP = 0.0           # discs start touching on the lattice, so the bed is dense from the start
JITTER = 1e-3       # then each centre moves by up to JITTER x r (overlaps of at most 2e-3 r)


def bed_box(n: int, radius: float = RADIUS_M, aspect: float = 10.0, gap: float = GAP):
    """(width, height) [m] of a box holding about n discs on a hex lattice, width ~ aspect x height.

    The width fits a whole number of lattice spacings, so the long rows touch both side walls and
    the lattice meets the two walls alike (a ragged right edge leaves gaps the bed collapses into).
    """
    a = 2.0 * radius * (1.0 + gap)
    area = n * a * a * math.sqrt(3.0) / 2.0          # hex lattice: a^2 sqrt(3)/2 per disc, m^2
    h = math.sqrt(area / aspect)
    cols = max(2, round(aspect * h / a))
    return (cols - 1) * a + 2.0 * radius, h


def bed_coordinates(n: int, seed: int = 0):
    """Centres (N, 2), radii (N,) and the box (width, height) [m] of the benchmark bed."""
    from .prep import fill_region

    w, h = bed_box(n)
    x, r = fill_region(0.0, 0.0, w, h * 1.3, RADIUS_M, jitter=0.0, gap=GAP, n_max=n, seed=seed)
    x = x + np.random.default_rng(seed).uniform(-JITTER * RADIUS_M, JITTER * RADIUS_M, x.shape)
    x[:, 0] = np.clip(x[:, 0], r, w - r)
    x[:, 1] = np.maximum(x[:, 1], r)
    return x, r, w, h


def clump_template(k: int, radius: float = RADIUS_M) -> np.ndarray:
    """The bench's clump of k discs: rows (dx, dy, r) on a circle, neighbours one radius apart."""
    if k == 2:
        rho = 0.5 * radius
    else:
        rho = radius / (2.0 * math.sin(math.pi / k))      # chord of a k-gon = radius
    a = 2.0 * math.pi * np.arange(k) / k
    return np.c_[rho * np.cos(a), rho * np.sin(a), np.full(k, radius)]


def _min_shift(tm: np.ndarray, direction, lo: float, hi: float) -> float:
    """Smallest s in [lo, hi] [m] for which the template tm and its copy moved by s x direction
    (plus direction[2:] unscaled) do not overlap (bisection)."""
    c, r = tm[:, :2], tm[:, 2]

    def overlaps(s):
        off = np.array([direction[0] * s + direction[2], direction[1] * s + direction[3]])
        d = np.hypot(*(c[:, None, :] + off - c[None, :, :]).transpose(2, 0, 1))
        return bool(np.any(d < r[:, None] + r[None, :]))

    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if overlaps(mid) else (lo, mid)
    return hi


def clump_coordinates(n: int, k: int, seed: int = 0):
    """Clump centres (about n / k, 2), angles (all 0) and the box (width, height) [m] of the clump
    bed: the disc bed's box, clumps turned alike in rows as tight as they go without overlapping
    (pitch px along a row, every other row shifted by px/2 and as low as it goes), the lowest
    touching the floor, so that, like the disc bed, it starts touching and settles in the settle
    steps."""
    w, h = bed_box(n)
    tm = clump_template(k)
    big = 4.0 * float(np.max(np.hypot(tm[:, 0], tm[:, 1]) + tm[:, 2]))
    px = _min_shift(tm, (1.0, 0.0, 0.0, 0.0), 0.0, big) * (1.0 + 1e-6)
    py = _min_shift(tm, (0.0, 1.0, 0.5 * px, 0.0), 0.0, big) * (1.0 + 1e-6)
    py = max(py, _min_shift(tm, (0.0, 1.0, -0.5 * px, 0.0), 0.0, big) * (1.0 + 1e-6))
    ex = float(np.max(tm[:, 0] + tm[:, 2]))                 # extent right of the centre, m
    exl = float(np.max(-tm[:, 0] + tm[:, 2]))
    ey = float(np.max(-tm[:, 1] + tm[:, 2]))                # below the centre, m
    want = max(1, n // k)
    pts, row = [], 0
    while sum(len(q) for q in pts) < want:
        x0 = exl + (0.5 * px if row % 2 else 0.0)
        xs = np.arange(x0, w - ex + 1e-12, px)
        pts.append(np.c_[xs, np.full(xs.size, ey + row * py)])
        row += 1
    x = np.vstack(pts)[:want]
    return x, np.zeros(x.shape[0]), w, h


def build_bed(td, n: int, seed: int = 0, max_segments_per_disc: int | None = None, clumps: int = 0,
              cohesion_N: float = 0.0, cohesion_range_m: float = 0.0, bond_strength_N: float = 0.0):
    if clumps:
        x, ang, w, h = clump_coordinates(n, clumps, seed)
    else:
        x, r, w, h = bed_coordinates(n, seed)
    law = td.LinearSpringDashpot(k_n=K_N, restitution=RESTITUTION, friction=FRICTION, k_t_ratio=2.0 / 7.0,
                                 cohesion_N=cohesion_N, cohesion_range_m=cohesion_range_m,
                                 bond_strength_N=bond_strength_N)
    sim = td.Simulation(law=law, gravity=(0.0, -9.81), thickness_m=1.0, dt_fraction=DT_FRACTION,
                        domain=((-0.5, -0.5), (w + 0.5, 2.0 * h + 1.0)),
                        **({} if max_segments_per_disc is None
                           else {"max_segments_per_disc": max_segments_per_disc}))
    if clumps:
        sim.add_clumps(x=x, members=clump_template(clumps), density=DENSITY, angle=ang)
    else:
        sim.add_discs(x=x, radius=r, density=DENSITY)
    sim.add_segment((0.0, 0.0), (w, 0.0))
    sim.add_segment((0.0, 0.0), (0.0, 2.0 * h))
    sim.add_segment((w, 0.0), (w, 2.0 * h))
    return sim


def run_size(td, n: int, steps: int, settle_steps: int, max_segments_per_disc: int | None = None,
             clumps: int = 0, cohesion_N: float = 0.0, cohesion_range_m: float = 0.0,
             bond_strength_N: float = 0.0) -> dict:
    t0 = time.perf_counter()
    sim = build_bed(td, n, max_segments_per_disc=max_segments_per_disc, clumps=clumps, cohesion_N=cohesion_N,
                    cohesion_range_m=cohesion_range_m, bond_strength_N=bond_strength_N)
    t1 = time.perf_counter()
    sim.step(1)                       # allocation, insertion checks, first rebuild (kernels warm)
    t2 = time.perf_counter()
    # settle: quench (stop every disc) every QUENCH steps for 3/4 of the settle steps, then run free
    quench_steps = (3 * settle_steps) // 4
    for k in range(0, quench_steps, QUENCH):
        sim.step(min(QUENCH, quench_steps - k))
        sim.zero_velocities()
    sim.step(settle_steps - quench_steps)
    bonds = sim.bond_contacts() if bond_strength_N > 0.0 else 0     # the settled bed, cemented
    r0 = sim.rebuilds
    t3 = time.perf_counter()
    c3 = time.process_time()
    sim.step(steps)
    sim.positions()                   # synchronise
    t4 = time.perf_counter()
    c4 = time.process_time()
    ke = sim.kinetic_energy() / sim.n_discs
    pairs = len(sim.contact_pairs()) if sim.n_discs <= 300_000 else None
    return dict(n_discs=sim.n_discs, n_clumps=sim.n_clumps, setup_s=t1 - t0, build_s=t2 - t1, settle_s=t3 - t2,
                steps=steps, run_s=t4 - t3, cpu_s=c4 - c3,
                particle_steps_per_s=sim.n_discs * steps / (t4 - t3),
                ns_per_particle_step=1e9 * (t4 - t3) / (sim.n_discs * steps),
                rebuilds_in_run=sim.rebuilds - r0, dt_s=sim.dt, ke_per_disc_J=ke,
                bonds_made=bonds, bonds_left=sim.bond_count(),
                contacts_per_disc=None if pairs is None else 2.0 * pairs / sim.n_discs)


def warm_up(td, clumps: int = 0) -> float:
    """Compile (or load from Taichi's offline cache) every kernel a run uses: seconds taken."""
    t0 = time.perf_counter()
    sim = build_bed(td, 200, clumps=clumps)
    sim.step(1)
    sim.step(4)
    sim.kinetic_energy()
    sim.contact_pairs()
    return time.perf_counter() - t0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m taichi_dem.bench", description=__doc__.split("\n")[0])
    p.add_argument("--sizes", default="15000,60000,250000,1000000",
                   help="comma-separated disc counts (default %(default)s)")
    p.add_argument("--precision", choices=["f64", "f32"], default="f64")
    p.add_argument("--arch", default="cpu")
    p.add_argument("--steps", type=int, default=400, help="timed steps per size")
    p.add_argument("--settle-steps", type=int, default=3000, help="untimed steps before timing")
    p.add_argument("--threads", type=int, default=None, help="CPU threads (default: all)")
    p.add_argument("--max-segments-per-disc", type=int, default=None,
                   help="segment slots per disc (default: the engine's default); the bench's box "
                        "needs 2, and fewer slots mean shorter history rows")
    p.add_argument("--clumps", type=int, default=0, metavar="K",
                   help="a bed of rigid clumps of K = 2..4 discs instead (rates per member disc)")
    p.add_argument("--cohesion-N", type=float, default=0.0,
                   help="contact pull-off force of the bed's law [N] (default 0: cohesionless)")
    p.add_argument("--cohesion-range-m", type=float, default=0.0,
                   help="capillary-style bridges' rupture gap [m] (with --cohesion-N; default 0: none)")
    p.add_argument("--bond-strength-N", type=float, default=0.0,
                   help="contact bonds' strength [N]: the settled bed is bonded before timing (default 0: none)")
    p.add_argument("--profile", action="store_true", help="print Taichi's kernel profiler table")
    p.add_argument("--json", default=None, help="also write the results to this JSON file")
    p.add_argument("--cold-cache", action="store_true",
                   help="compile into an empty offline cache, so jit_s is the full compile time")
    a = p.parse_args(argv)
    try:
        sizes = [int(s) for s in a.sizes.split(",") if s.strip()]
    except ValueError:
        p.error(f"--sizes must be comma-separated integers, got {a.sizes!r}")
    if not sizes or min(sizes) < 10:
        p.error("--sizes: each size must be >= 10")
    if a.clumps and not (2 <= a.clumps <= 4):
        p.error(f"--clumps must be 2, 3 or 4 discs per clump, got {a.clumps}")
    if not (a.cohesion_N >= 0.0 and a.cohesion_range_m >= 0.0):
        p.error("--cohesion-N and --cohesion-range-m must be >= 0")
    if not a.bond_strength_N >= 0.0:
        p.error("--bond-strength-N must be >= 0")
    if a.bond_strength_N > 0.0 and a.cohesion_range_m > 0.0:
        p.error("--bond-strength-N and --cohesion-range-m are exclusive")
    if a.cohesion_range_m > 0.0 and a.cohesion_N == 0.0:
        p.error("--cohesion-range-m needs --cohesion-N > 0 (a bridge of zero pull)")
    if a.cold_cache:
        import os
        import tempfile
        os.environ["TI_OFFLINE_CACHE_FILE_PATH"] = tempfile.mkdtemp(prefix="ti_cache_")
    import taichi_dem as td

    if a.profile:
        import taichi as ti
        td.init(a.arch, a.precision, cpu_max_num_threads=a.threads, kernel_profiler=True)
    else:
        td.init(a.arch, a.precision, cpu_max_num_threads=a.threads)
    rows = []
    jit = warm_up(td, a.clumps)
    print(f"taichi_dem bench: arch={a.arch} precision={a.precision} steps={a.steps} "
          f"settle_steps={a.settle_steps}" + (f" clumps of {a.clumps} discs (rates per member disc)"
                                              if a.clumps else "")
          + (f" cohesion_N={a.cohesion_N:g} cohesion_range_m={a.cohesion_range_m:g}" if a.cohesion_N else "")
          + (f" bond_strength_N={a.bond_strength_N:g} (the settled bed bonded)" if a.bond_strength_N else ""))
    print(f"JIT (compile{' into an empty cache' if a.cold_cache else ' or offline-cache load'}): {jit:.2f} s")
    print(f"{'discs':>9} {'Mps/s':>8} {'ns/ps':>7} {'cpu/wall':>8} {'build_s':>7} {'rebuilds':>8} "
          f"{'contacts/disc':>13}")
    for n in sizes:
        r = run_size(td, n, a.steps, a.settle_steps, a.max_segments_per_disc, a.clumps, a.cohesion_N,
                     a.cohesion_range_m, a.bond_strength_N)
        rows.append(r)
        cpd = "-" if r["contacts_per_disc"] is None else f"{r['contacts_per_disc']:.2f}"
        print(f"{r['n_discs']:>9d} {r['particle_steps_per_s'] / 1e6:>8.2f} {r['ns_per_particle_step']:>7.1f} "
              f"{r['cpu_s'] / r['run_s']:>8.2f} {r['build_s']:>7.2f} {r['rebuilds_in_run']:>8d} {cpd:>13}",
              flush=True)
    if a.profile:
        import taichi as ti
        ti.profiler.print_kernel_profiler_info()
    if a.json:
        with open(a.json, "w") as f:
            json.dump(dict(jit_s=jit, cold_cache=a.cold_cache, precision=a.precision, clumps=a.clumps,
                           cohesion_N=a.cohesion_N, cohesion_range_m=a.cohesion_range_m,
                           bond_strength_N=a.bond_strength_N, rows=rows), f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
