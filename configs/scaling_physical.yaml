# The coupling overhead of the physical dig (issue 14) as the disc radius halves: configs/bench.yaml
# (the bucket on elastic ropes, winch-driven) for a short window at the bench's r0 = 20 mm and r0/2
# (~15k, ~58k discs; the measurements in BENCHMARKS.md before the eighth session were of the 30 mm bench
# on its 17 m x 3.2 m bed, at 16k and 66k discs), each rung in a fresh process, with the same study tool as the prescribed cut's ladder.
#   python -m coupling.scaling configs/scaling_physical.yaml [--out DIR] [--rungs 0,1]
# The window covers the lowering (the teeth reach the bed ~0.6 s in, so no cut: a timing study); the
# overhead is the exchange plus the front end's step against the DEM's own stepping.
base_config: bench.yaml             # relative to this file's folder: the physical dig
keys:
  disc_radius: bed.disc_radius_m
  duration: run.duration_s
  arch: run.arch
duration_s: 0.4                     # simulated window per rung [s]
timeout_s: 5400
set:
  output.plots: false
  output.gif: false
  output.vtk_interval_s: null
  checkpoint.interval_s: null
  output.bed_energy: false          # as configs/scaling.yaml: timing, not the ledger
ladder:
  rungs:
    - {name: rung0, disc_radius_m: 0.02}
    - {name: rung1, disc_radius_m: 0.01}
fit_min_n_discs: 10000
