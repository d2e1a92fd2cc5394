# A few-minute convergence ladder for a quick look: the smoke cut (configs/smoke.yaml, 0.3 s) at
# three radii, 2 replicates each. Not resolved (a cut a few discs deep): the verdict says so.
#   python -m coupling.converge configs/converge_smoke.yaml --workers 2
base_config: smoke.yaml
radii_m: [0.1, 0.08, 0.064]
replicates: 2
duration_s: 0.3
set:
  output.plots: false
  output.vtk_interval_s: null
  checkpoint.interval_s: null
level: 0.95
rel_tol: 0.10
