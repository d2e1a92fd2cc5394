# Convergence of the cutting forces with disc radius: the bench cut for 1.2 s (the teeth reach the
# bed ~0.14 s in, so ~1 s of cutting) at r0 = 30 mm, r0/2 and r0/4, each rung in a fresh process.
#   python -m coupling.scaling configs/scaling_converge.yaml [--out DIR]
# ~20 min on 2 cores with cached beds (the 263k rung is ~15 of them); configs/scaling.yaml is the
# short-window ladder that times the cost per substep up to 1M discs.
base_config: bench_prescribed.yaml  # relative to this file's folder: the prescribed cut (configs/bench.yaml is the physical dig)
keys:
  disc_radius: bed.disc_radius_m
  duration: run.duration_s
  arch: run.arch
duration_s: 1.2                     # simulated window per rung [s]
timeout_s: 5400
set:
  output.plots: false
  output.gif: false
  output.vtk_interval_s: null
  checkpoint.interval_s: null
  output.bed_energy: false          # a diagnostic; the cut is the same without it
ladder:
  rungs:
    - {name: rung0, disc_radius_m: 0.03}
    - {name: rung1, disc_radius_m: 0.015}
    - {name: rung2, disc_radius_m: 0.0075}
fit_min_n_discs: 50000
