# Convergence with the disc radius, honestly (issue 16): the prescribed bench cut for 1.2 s (the teeth
# reach the bed ~0.14 s in) at r0 = 30 mm, r0/2 and r0/4, each radius an ensemble of 4 replicate beds.
#   python -m coupling.converge configs/converge_prescribed.yaml [--out DIR] [--workers 2]
# Writes runs/converge/converge.csv, converge.json (per radius: mean, Student-t interval, n; the finest
# two compared by Welch's test and against rel_tol; a Richardson estimate where the trend is monotone)
# and converge.png. Long: the 263k-disc radius is ~15 min per replicate on 2 cores.
base_config: bench_prescribed.yaml   # relative to this file's folder
radii_m: [0.03, 0.015, 0.0075]
replicates: 4
duration_s: 1.2
set:
  output.plots: false
  output.gif: false
  output.vtk_interval_s: null
  checkpoint.interval_s: 0.4
quantities:
  - mean_cutting_resistance_N
  - final_payload_kg
  - peaks.drag_tension_N.value
  - peaks.hoist_tension_N.value
level: 0.95
rel_tol: 0.10
timeout_s: 36000
