# Particle-count scaling of the bench cut: the same window of simulated time at a ladder of disc
# radii, each rung in a fresh process.
#   python -m coupling.scaling configs/scaling.yaml [--out DIR] [--rungs 0,1] [--arch cuda]
# Writes runs/scaling/scaling.csv, scaling.png and summary.json (fitted cost exponent).
base_config: bench_prescribed.yaml  # relative to this file's folder: the prescribed cut (configs/bench.yaml is the physical dig)
keys:                               # where the study's values go in the coupled run's config
  disc_radius: bed.disc_radius_m
  duration: run.duration_s
  arch: run.arch
duration_s: 0.24                    # simulated window per rung [s]: the teeth reach the bed
                                    # ~0.14 s in (configs/bench_prescribed.yaml), the rest is cutting
timeout_s: 5400                     # a rung still running after this is killed, recorded as timeout
set:                                # the same for every rung: timing, not pictures
  output.plots: false
  output.gif: false
  output.vtk_interval_s: null
  checkpoint.interval_s: null
  output.bed_energy: false          # the bed's energy ledger is a diagnostic (per-contact power in
                                    # every substep, ~15 % of the DEM's time); the cut is the same
                                    # without it, and peers' rates are measured without one
ladder:                             # radius r0, r0/2, r0/4, r0/8 with r0 = 30 mm from bench.yaml:
  rungs:                            # in 2-D ~4x the discs per halving (~16k, 66k, 263k, ~1M)
    - {name: rung0, disc_radius_m: 0.03}
    - {name: rung1, disc_radius_m: 0.015}
    - {name: rung2, disc_radius_m: 0.0075}
    # dt falls with r (dt ~ t_c ~ r at fixed k_n), so a window costs ~8x more per halving: the
    # finest rung times a short window of the bucket approaching the bed (the teeth reach it
    # ~0.14 s in), enough substeps for a per-substep cost but no cut; the convergence case of
    # coupling.validate uses the rungs that ran the full window
    - {name: rung3, disc_radius_m: 0.00375, set: {run.duration_s: 0.03, run.output_interval_s: 0.005,
                                                  coupling.overhead_probe_substeps: 100}}
fit_min_n_discs: 50000              # the cost exponent is fitted from ~60k discs up (issue 5)
