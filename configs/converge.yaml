# Convergence with the disc radius, honestly (issues 16 and 18): the shipped bench itself
# (configs/bench.yaml, the physical dig, 2.5 s) at r = 40 mm, the bench's 20 mm and half of it, 10 mm,
# each radius an ensemble of 3 replicate beds (independent seeds). Nothing else changes with the
# radius: the material is the bench's as written (k_n, friction, rolling friction, density).
#   python -m coupling.converge configs/converge.yaml [--out DIR] [--workers 1]
# Writes runs/converge/converge.csv, converge.json (per radius: mean, Student-t interval, n; the finest
# two compared by Welch's test and against rel_tol; a Richardson estimate where the trend is monotone)
# and converge.png. docs/VALIDATION.md's convergence.ensemble_* cases read converge.json
# (python -m coupling.validate --cases convergence --converge-json runs/converge/converge.json --update).
# Cost on 2 cores (eighth session, 2 workers, other work beside): 31-40 s per replicate at 40 mm, 5.5-5.8 min
# at 20 mm, 20-39 min at 10 mm; 73 min in all (BENCHMARKS.md). Result: docs/RESOLUTION.md, section 3.
# The first bench's ladder (r = 60/30/15 mm on its 17 m x 3.2 m bed) is in docs/RESOLUTION.md, section 3.
# The prescribed cut's ladder (the first version's bench) is configs/converge_prescribed.yaml.
base_config: bench.yaml   # relative to this file's folder
radii_m: [0.03, 0.015, 0.0075]
replicates: 3
duration_s: 2.5
set:
  output.plots: false
  output.gif: false
  output.vtk_interval_s: null
  checkpoint.interval_s: 0.5
quantities:
  - mean_cutting_resistance_N
  - final_payload_kg
  - peaks.drag_tension_N.value
  - peaks.hoist_tension_N.value
  - fill_factor_at_2_bucket_lengths
level: 0.95
rel_tol: 0.10
timeout_s: 36000
