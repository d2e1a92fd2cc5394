# Replicates in a sweep: 2 drag speeds x 2 replicates of the smoke config, each replicate on a bed
# of its own seed (tests/test_sweep.py::test_real_sweep_smoke_replicates; each new seed settles
# its own bed once, cached in bed.cache_dir).
#   python -m coupling.sweep configs/sweep_smoke_replicates.yaml --workers 2
base_config: smoke.yaml             # relative to this file's folder
design:
  kind: factorial
  factors:                          # key paths of the coupled run's config, levels in SI
    drive.drag_speed_m_s: [0.6, 1.0]
replicates: 2                       # runs per design point, seeds by the rule of docs/SWEEPS.md
significance_level: 0.05            # Welch t-test of the two points' replicates, per response
responses:                          # dotted key paths into each run's summary.json
  - drag_energy_J
  - final_payload_kg
  - peaks.drag_tension_N.value
  - bed_bulk_density_kg_m3          # a property of the bed itself: differs from seed to seed
set:                                # the same for every run: a third of the smoke window,
  run.duration_s: 0.1               # no VTK, plots or checkpoints (tiny and quick)
  drive.hoist_speed_m_s: 0.4        # a level of configs/sweep_smoke.yaml
  output.vtk_interval_s: null
  output.plots: false
  checkpoint.interval_s: null
timeout_s: 600
retries: 1
workers: 2
threads_key: run.cpu_threads        # each run's Taichi CPU threads = cores // runs at once
