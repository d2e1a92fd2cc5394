# References, sources and tolerances of `python -m coupling.validate`, keyed by case id.
# A case whose entry is missing here has no source and no tolerance: it is reported as
# "reference missing" and fails the run.  `value` is a fixed reference; where a case computes its
# reference from a formula (cited in `source`), `value` is left out.
# compare: value (rel_tol / abs_tol) | range [lo, hi] (+ margin) | upper_bound | lower_bound.
# Paper = Demirel & Frimpong, "Dragline dynamic modelling for efficient excavation" (seed paper).

# ---------------------------------------------------------------- 1. the paper, front end alone
paper.closure_error:
  source: "Paper Sec. 4 (acceptance tolerance 1e-6 m) and Sec. 5 / Fig. 4 (maximum |E| about 4e-8 m)"
  compare: upper_bound
  value: 1.0e-6
  unit: m
  why_tolerance: "the paper's own acceptance limit for the loop-closure error of Eq. 10"
paper.alpha4:
  source: "Paper Sec. 5 / Fig. 6: 1.06e-3 <= alpha4 <= 1.08e-3 rad/s^2 (compared with the middle, 1.07e-3)"
  compare: factor
  value: 1.07e-3
  factor: 3.0
  unit: rad/s^2
  why_tolerance: "same sign and within a factor 3: the paper does not give R1, the fairlead position or the initial rope lengths, so the geometry is reconstructed"
paper.alpha6:
  source: "Paper Sec. 5 / Fig. 6: -1.3e-3 <= alpha6 <= -0.75e-3 rad/s^2 (compared with the middle, -1.025e-3)"
  compare: factor
  value: -1.025e-3
  factor: 3.0
  unit: rad/s^2
  why_tolerance: "same sign and within a factor 3, geometry reconstructed as for alpha4"
paper.hoist_rate_change:
  kind: consistency   # repeats an input: the hoist acceleration is prescribed (Table 1)
  source: "Paper Table 1: linear hoist acceleration r4'' = 0.01 m/s^2, held over the run (Delta r4' = r4'' T)"
  compare: value
  rel_tol: 0.02
  unit: m/s
  why_tolerance: "the prescribed motion must be followed; 2% covers the finite-difference rate of the recorded rope length"
paper.drag_rate_change:
  kind: consistency   # repeats an input: the drag acceleration is prescribed (Table 1)
  source: "Paper Table 1: linear drag acceleration r6'' = -0.03 m/s^2, held over the run (Delta r6' = r6'' T)"
  compare: value
  rel_tol: 0.02
  unit: m/s
  why_tolerance: "as for the hoist rope"
paper.hoist_speed_peak:
  kind: consistency   # repeats an input: the peak hoist speed is the prescribed initial speed plus the prescribed acceleration times the run, compared with the paper's text
  source: "Paper Sec. 5 body: 'the linear change in both drag and hoist ropes are 0.85 m/sec and 0.75 m/sec, respectively' (hoist 0.75 m/s)"
  compare: value
  value: 0.75
  rel_tol: 0.2
  unit: m/s
  why_tolerance: "Table 1 gives the hoist speed as 0.5-0.7 m/s; 20% spans the table's range against the body's figure"
paper.drag_speed_peak:
  kind: consistency   # repeats an input: the peak drag speed is the prescribed initial speed plus the prescribed acceleration times the run, compared with the paper's text
  source: "Paper Sec. 5 body: drag rope 0.85 m/s (same sentence); Table 1: drag speed -0.7 to -0.5 m/s"
  compare: value
  value: 0.85
  rel_tol: 0.2
  unit: m/s
  why_tolerance: "as for the hoist rope"
paper.cutting_peak:
  source: "Paper Sec. 5 body / Fig. 9: maximum cutting resistance about 100 kN (the abstract says 200 kN)"
  compare: factor
  value: 1.0e5
  factor: 2.0
  unit: N
  why_tolerance: "factor-of-two band: the paper's load came from its own 2-D DEM of unstated size and material, ours from the McKyes equation"
paper.cutting_peak_time:
  source: "Paper Sec. 5 body / Fig. 9: the peak occurs at 2.5 s, when the teeth are fully engaged"
  compare: value
  value: 2.5
  abs_tol: 2.5
  unit: s
  why_tolerance: "within the first 5 s of the 20 s dig"
paper.drag_peak:
  source: "Paper Sec. 5 body / Fig. 10: maximum drag force about 200 kN at 20 s (the abstract says 100 kN)"
  compare: factor
  value: 2.0e5
  factor: 2.0
  unit: N
  why_tolerance: "factor-of-two band, load model differs (see cutting_peak)"
paper.drag_peak_time:
  source: "Paper Sec. 5 body / Fig. 10: drag peak at 20 s (end of the run)"
  compare: value
  value: 20.0
  abs_tol: 2.5
  unit: s
  why_tolerance: "the last eighth of the run"
paper.hoist_peak:
  source: "Paper Sec. 5 body / Fig. 10: maximum hoist force about 75 kN at 15 s"
  compare: factor
  value: 7.5e4
  factor: 2.0
  unit: N
  why_tolerance: "factor-of-two band, as for the other force peaks"
paper.hoist_peak_time:
  source: "Paper Sec. 5 body / Fig. 10: hoist peak at 15 s, 'at which the bucket is filled completely'"
  compare: value
  value: 15.0
  abs_tol: 2.5
  unit: s
  why_tolerance: "as for the drag peak time"

# ---------------------------------------------------------------- 2. DEM contact physics
contact.restitution_unclipped:
  source: "Linear spring-dashpot with attractive force allowed: e = exp(-pi zeta / sqrt(1 - zeta^2)) (Schwager & Poeschel, Phys. Rev. E 77, 011304, 2008, Eq. 8)"
  compare: value
  rel_tol: 0.01
  unit: "-"
  why_tolerance: "1%: the engine issue's acceptance for two-disc restitution"
contact.duration_unclipped:
  source: "t_c = pi / (omega_0 sqrt(1 - zeta^2)), omega_0 = sqrt(k_n / m_eff) (Schwager & Poeschel 2008, Eq. 7)"
  compare: value
  rel_tol: 0.01
  unit: s
  why_tolerance: "1%; the duration is resolved to dt = t_c / 400"
contact.restitution_clipped:
  source: "Configured restitution; with the normal force clipped at zero the damping is corrected so that the contact still returns e (Schwager & Poeschel 2008, Sec. III)"
  compare: value
  rel_tol: 0.01
  unit: "-"
  why_tolerance: "1%: the engine issue's acceptance"
contact.duration_clipped:
  source: "Force-contact duration of the clipped linear dashpot: omega_d t* with cot(omega_d t*) = (2 zeta^2 - 1) / (2 zeta sqrt(1 - zeta^2)) (Schwager & Poeschel 2008, Sec. III)"
  compare: value
  rel_tol: 0.01
  unit: s
  why_tolerance: "1%, duration resolved to t_c / 400"
contact.incline_rolling:
  source: "Rolling without slip of a uniform disc (I = m r^2/2): a = g sin(theta) / (1 + I/(m r^2)) = (2/3) g sin(theta) (rigid-body dynamics; no slip since mu >= tan(theta)/3)"
  compare: value
  rel_tol: 0.02
  unit: m/s^2
  why_tolerance: "2%: the engine issue's acceptance; the tangential spring adds a small elastic creep"
contact.incline_sliding:
  source: "Coulomb sliding (mu < tan(theta)/3): a = g (sin(theta) - mu cos(theta))"
  compare: value
  rel_tol: 0.02
  unit: m/s^2
  why_tolerance: "2%, as for rolling"
contact.bed_wall_force:
  source: "Static equilibrium of a settled bed: the walls carry the whole weight, sum F_y / sum m g = 1"
  compare: value
  abs_tol: 0.005
  unit: "-"
  why_tolerance: "0.5%: the engine issue's acceptance; the residual is the bed's remaining kinetic rattle"

# ---------------------------------------------------------------- 3. granular behaviour
granular.repose_no_rolling:
  kind: consistency   # judged against a band chosen by us (no published value for this contact law)
  source: "Trend, not a single published value: without rolling resistance frictional discs or spheres form shallow heaps, the angle rising with sliding friction (Zhou, Xu, Yu & Zulli, Phys. Rev. E 64, 021301, 2001; Ai, Chen, Rotter & Ooi, Powder Technol. 206, 269, 2011)"
  compare: range
  range: [10.0, 30.0]
  unit: deg
  why_tolerance: "a band, chosen by us, around the shallow heaps reported for round particles without rolling resistance; we do not know a published 2-D value for this exact contact law"
granular.repose_bench:
  source: "Caterpillar Performance Handbook, angles of repose (as quoted in REFERENCES.md, Calibrating a DEM soil): dry common earth 20-45 deg, the lowest of the handbook's overburden-like soils (moist earth 25-45, gravel 30-50); the bench's soil stands for overburden"
  compare: range
  range: [20.0, 45.0]
  unit: deg
  why_tolerance: "the cited range itself (issue 15: repose cases use the cited ranges, not bands of our own); the bench's material is not a calibrated library material"
granular.repose_rolling:
  kind: consistency   # judged against a band chosen by us
  source: "Trend: rolling resistance raises the angle of repose (Zhou et al. 2001, PRE 64, 021301; Ai et al. 2011, Powder Technol. 206, 269, EPSD model); angles of natural cohesionless soils 30-40 deg"
  compare: range
  range: [18.0, 40.0]
  unit: deg
  why_tolerance: "band chosen by us from the trend and the natural-soil range"
granular.repose_increase:
  kind: consistency   # a trend with a threshold chosen by us
  source: "Trend: rolling resistance raises the angle of repose (Zhou et al. 2001, PRE 64, 021301, Figs. on rolling friction; Ai et al. 2011)"
  compare: lower_bound
  value: 2.0
  unit: deg
  why_tolerance: "at least 2 deg, above the scatter of one heap (a few deg)"
granular.packing_fraction:
  source: "Between frictional random loose jamming of discs (~0.77 at high friction; Shundyak, van Hecke & van Saarloos, Phys. Rev. E 75, 010301, 2007) and hexagonal packing pi/(2 sqrt 3) = 0.9069; frictionless random close packing 0.82-0.84 (Berryman, Phys. Rev. A 27, 1053, 1983; O'Hern et al., Phys. Rev. E 68, 011306, 2003)"
  compare: range
  range: [0.77, 0.9069]
  unit: "-"
  why_tolerance: "physical bounds for a settled frictional disc bed"

# ---------------------------------------------------------------- 4. cutting
cutting.mckyes_depth1: &mckyes
  source: "McKyes fundamental earthmoving equation F = w (gamma d^2 N_gamma + q d N_q) (McKyes 1985, Soil Cutting and Tillage, ch. 4; Reece 1964), c = c_a = 0, surcharge q measured ahead of the blade, beta = 90 deg, delta = atan(mu_wall), phi from the repose test; mech.mckyes_cutting_force"
  compare: value
  rel_tol: 0.5
  unit: N/m
  why_tolerance: "50%: a few-disc-deep 2-D DEM cut against a continuum limit-equilibrium model whose phi is estimated from the angle of repose (a lower bound of the peak friction angle of a dense bed)"
cutting.mckyes_depth2: *mckyes
cutting.mckyes_depth3: *mckyes
cutting.rankine_depth1: &rankine
  source: "Rankine passive thrust on a smooth vertical wall with a uniform surcharge: F = (0.5 gamma d^2 + q d) K_p w, K_p = (1 + sin phi)/(1 - sin phi) (Rankine 1857; gravity term mech.rankine_passive_force)"
  compare: lower_bound
  unit: N/m
  why_tolerance: "a lower bound: wall friction raises the passive thrust above the smooth-wall value (Coulomb 1776 wedge with wall friction), and the DEM blade has friction 0.5"
cutting.rankine_depth2: *rankine
cutting.rankine_depth3: *rankine
cutting.depth_exponent:
  source: "Gravity term of McKyes and Rankine: F ~ gamma d^2, so n = 2 for cohesionless material without surcharge"
  compare: value
  value: 2.0
  abs_tol: 0.4
  unit: "-"
  why_tolerance: "+-0.4: three depths only, a few discs deep; a surcharge of bulldozed material adds a d^1 term"
cutting.energy_balance:
  source: "Work-energy theorem for the disc bed: work of the kinematic blade = Delta(KE + gravitational PE + elastic contact energy) + energy dissipated by contact damping and friction"
  compare: value
  rel_tol: 0.02
  unit: J
  why_tolerance: "2%: the engine integrates the dissipated power per step; the remainder is the time-discretisation error of symplectic Euler"

# ---------------------------------------------------------------- 5. convergence
convergence.cutting_radius_halving:
  source: "Self-convergence (grid-convergence practice, Roache 1998): the result on the finest rung is the reference for the next coarser rung"
  compare: value
  rel_tol: 0.25
  unit: N
  why_tolerance: "25%: in --quick the coarse rung has only 4-5 discs across the cut depth; expect tighter agreement in the full ladder"
convergence.scaling_single_pair:
  source: "Self-convergence (Roache 1998) of the prescribed bench cut's mean cutting resistance across the rungs of coupling.scaling (same cut, same window, radius halved per rung; one bed per rung, so one sample: the statistical case is convergence.scaling_study)"
  compare: value
  rel_tol: 0.25
  unit: N
  why_tolerance: "25%, as for the blade ladder; the rungs' windows are short, so the mean is noisy"

# ---------------------------------------------------------------- 6. the coupled bench
coupled.energy_balance:
  source: "Work-energy theorem for the front end as an open system (mechanism.energy): W_winch + W_load = Delta(KE + PE) - integral(flux) dt"
  compare: value
  rel_tol: 0.01
  unit: J
  why_tolerance: "1%: the integrals are trapezoidal sums over the recorded output rows"
coupled.bed_energy:
  source: "DEM energy conservation: work done on the bed by the bucket = Delta(KE + PE) of the discs + energy dissipated in contacts (damping, friction)"
  compare: value
  rel_tol: 0.05
  unit: J
  why_tolerance: "5%: the work is the DEM's per-substep ledger, but semi-implicit Euler books each contact's power at the start of its step, so the split between work, dissipation and energy rise carries an O(dt) error that adds up over a violent 6 s dig-and-carry (3% on the blade test of tests/test_dem_bodies.py)"
coupled.bed_packing:
  source: "As granular.packing_fraction: between frictional random loose jamming of discs (~0.77; Shundyak, van Hecke & van Saarloos, PRE 75, 010301, 2007) and hexagonal packing 0.9069; frictionless random close packing 0.82-0.84 (Berryman 1983; O'Hern et al. 2003)"
  compare: range
  range: [0.77, 0.9069]
  unit: "-"
  why_tolerance: "physical bounds for a settled frictional disc bed"
coupled.carry_support:
  source: "Static equilibrium of bucket, rigging and payload hanging at rest on the ropes (Newton's first law on link 5): -(F54y + F56y) = (m_bucket + m_payload) g, m_payload = mass of the discs whose centres lie in the bucket's payload region; carry window: after the run's last schedule phase has ramped down plus 0.3 s, bucket >= 1 m above the bed, teeth force <= 5 % of its peak (coupling/studies/validation/coupled.py)"
  compare: value
  rel_tol: 0.03
  unit: N
  why_tolerance: "3%: about a quarter of the payload's weight in the shipped carry runs (payload ~10 % of the 26-27 t hung), so a payload whose weight does not reach the ropes fails; discs lodged on the teeth or the outside of the shell hang on the bucket without being counted as payload (1-2 % of the hung weight, column outside_contact_kg)"

# ---------------------------------------------------------------- 7. the physical dig (issue 14)
physical.energy_ledger:
  source: "Conservation of energy over the run, each term integrated step by step by the physical front end (mechanism/physical.py): W_hoist + W_drag = d(KE + PE of the bucket + rope strain + drum KE) + rope damping + work done on the bed - reeling term"
  compare: value
  rel_tol: 0.01
  unit: J
  why_tolerance: "the issue's 1 %; the ledger is first order in the step (4.6e-4 of the motor work at dt = 2e-4 s, tests/test_mech_physical.py), far finer at the DEM substep"
physical.work_on_bed:
  source: "The DEM's own count of the bucket's work on the discs (taichi_dem energy ledger: contact force times the bucket surface velocity, every substep), against the front end's -integral (F v + M omega) dt of the bed's wrench"
  compare: value
  rel_tol: 0.02
  unit: J
  why_tolerance: "two discretisations of one integral (the DEM evaluates the body's velocity at its own substep, the front end averages the step's start and end): they differ by O(dt)"
physical.min_rope_tension:
  kind: consistency   # holds by construction: the rope law clips at zero
  source: "Tension-only ropes: a rope cannot push (issue 14); the rope law T = max(0, EA/L (s + eta s')) clips at zero (consistency check)"
  compare: lower_bound
  value: 0.0
  unit: N
  why_tolerance: "exact: any negative row is a bug"
physical.pitch_change:
  kind: consistency   # a behaviour threshold chosen by us (the pitch is free), not a measured reference
  source: "Issue 14: with no holding torque the pitch follows from the moment balance of the ropes, the weight and the bed, so it must move by itself during the dig (a held pitch would give 0)"
  compare: lower_bound
  value: 1.0
  unit: deg
  why_tolerance: "1 deg: well above round-off, well below the 5-15 deg the bench turns through as it lands and bites"
physical.hanging_statics:
  source: "Static equilibrium of the hanging bucket (sum F = 0, sum M = 0), rebuilt independently from the geometry: hoist tangent point by a root solve on the sheave, rope directions, tensions from the 2x2 force balance; the model's solved pitch must zero the moment"
  compare: upper_bound
  value: 1.0e-6
  unit: "(of W R)"
  why_tolerance: "the issue's 1e-6 relative"
physical.drag_pull_per_stall_pull:
  kind: consistency   # holds by construction: the drive's current limit caps its pull
  source: "The drive cannot pull more than its stall pull in steady state (Ward-Leonard current limit, mechanism/motors.py); rope snatch can exceed it briefly"
  compare: upper_bound
  value: 1.1
  unit: "-"
  why_tolerance: "10 % for dynamic snatch over the current limit"
physical.carry_angle:
  kind: consistency   # repeats an input: the dump rope's length was set for this band
  source: "REFERENCES.md, dragline operation: an acceptable carry angle (bucket floor to horizontal, lip up) is about 15-25 deg (rigging practice). Consistency check for the cycle's chained rigging: its dump rope length was set for this band (13.8 m carried at 13.6 deg, so 13.4 m is shipped), as a rigger sets it; it checks that the rigging carries as set, not a prediction"
  compare: range
  range: [15.0, 25.0]
  unit: deg
  why_tolerance: "the practice band itself"
physical.fill_at_3_bucket_lengths:
  source: "REFERENCES.md, dragline operation: large draglines usually fill within 2-3 bucket lengths of drag; compared as the fill factor (payload bank volume / struck capacity) after 3 bucket lengths, at least 0.8; not tuned to"
  compare: lower_bound
  value: 0.8
  unit: "-"
  why_tolerance: "a full bucket is fill factor ~0.9-1.0 (the Marion 8050 record: 0.95 bank m^3 per rated m^3); 0.8 allows for the 2-D section"
physical.dumped_fraction:
  source: "Dragline operation: paying out the drag slackens the dump rope, the bucket tips on its trunnions and empties (REFERENCES.md: the Gregory Marion 8050 record averages 0.95 bank m^3 delivered per rated m^3, i.e. what is dug is dumped); compared as the share of the carried payload gone by the end of the dump phase, at least 0.8; not tuned to"
  compare: lower_bound
  value: 0.8
  unit: "-"
  why_tolerance: "a real dump leaves some carry-back (sticky material, a few per cent); 0.8 allows for the 2-D section and a dump phase cut short by the run's end"
convergence.ensemble_change:
  source: "Self-convergence over replicate ensembles (Roache 1998): |mean_fine - mean_coarse| / |mean_fine| of the bench cut's mean cutting resistance at the two finest radii of `python -m coupling.converge configs/converge.yaml`"
  compare: upper_bound
  value: 0.10
  unit: "-"
  why_tolerance: "issue 16/18: within 10 % between the finest two radii (or agreeing within their intervals: convergence.ensemble_agreement)"
convergence.ensemble_agreement:
  source: "Welch's unequal-variance t-test (Welch 1947) of the two finest radii's ensembles (scipy.stats.ttest_ind_from_stats): the two agree within their 95 % intervals when the difference is not significant at 5 %"
  compare: lower_bound
  value: 0.05
  unit: "-"
  why_tolerance: "the 95 % level of the ensembles' t intervals; a small ensemble passes easily: read it with its n and convergence.ensemble_change"
convergence.bench_radius_halving:
  source: "issue 18, Must show (Convergence): the shipped bench's mean cutting resistance, payload and peak drag tension, each agreeing between its radius and half of it within 10 % or within their 95 % intervals (Welch's test of the ensembles not significant at 5 %), from `python -m coupling.converge configs/converge.yaml`"
  compare: lower_bound
  value: 3
  unit: "-"
  why_tolerance: "all three headline figures must agree; the measured value is how many do"
convergence.scaling_study:
  source: "issue 16, item 3: the bench's mean cutting resistance over replicate ensembles at the two finest radii of `python -m coupling.converge configs/converge.yaml` agrees within 10 % or within its 95 % intervals (Welch's test not significant at 5 %); 1 = agrees, 0 = differs"
  compare: lower_bound
  value: 1
  unit: "-"
  why_tolerance: "a verdict on statistics, not on one pair of samples"
convergence.coarse_graining_repose:
  source: "issue 18, Must show (Coarse-graining): two beds of one material at r and r/2 (its coarse-graining rule, docs/RESOLUTION.md section 4; a heap of the same size in metres) give the same angle of repose within 2 deg; measured: the bound of the 95 % Welch interval of the difference of the ensemble means"
  compare: upper_bound
  value: 2.0
  unit: deg
  why_tolerance: "issue 18: 2 deg; the whole interval must lie inside it (the two shown to agree)"
convergence.coarse_graining_repose_grains:
  source: "issue 18, Must show (Coarse-graining): the same angle of repose within 2 deg at r and r/2, here of heaps of the same size in grains (the same discs at both radii, poured in diameters of each radius: python -m coupling.studies.coarse_graining --heap diameters), as the shear box is held in diameters; a heap's angle rises with its height in grains (docs/RESOLUTION.md, section 6), which the fixed-metres case above mixes in; measured: the bound of the 95 % Welch interval of the difference"
  compare: upper_bound
  value: 2.0
  unit: deg
  why_tolerance: "issue 18: 2 deg; the whole interval must lie inside it"
convergence.coarse_graining_friction_angle:
  source: "issue 18, Must show (Coarse-graining): the same shear-box peak friction angle within 2 deg at r and r/2 (python -m coupling.studies.coarse_graining); measured: the bound of the 95 % Welch interval of the difference"
  compare: upper_bound
  value: 2.0
  unit: deg
  why_tolerance: "issue 18: 2 deg; the whole interval must lie inside it"
convergence.coarse_graining_friction_angle_origin:
  source: "issue 18, Must show (Coarse-graining): the same shear-box peak friction angle within 2 deg at r and r/2, here of the Mohr-Coulomb line through the origin (c = 0), the friction angle of a cohesionless soil (Das 2010: c' = 0 for clean sand); the same boxes as the free fit's case; measured: the bound of the 95 % Welch interval of the difference"
  compare: upper_bound
  value: 2.0
  unit: deg
  why_tolerance: "issue 18: 2 deg; the whole interval must lie inside it"
convergence.coarse_graining_wall_pressure:
  source: "issue 18, Must show (Coarse-graining): the same lateral wall pressure within 2 % at r and r/2 (a settled box bed of the same size in metres); measured: the bound of the 95 % Welch interval of the difference, over the mean at r"
  compare: upper_bound
  value: 0.02
  unit: "-"
  why_tolerance: "issue 18: 2 %; the whole interval must lie inside it"
convergence.coarse_graining_bulk_density:
  source: "issue 15's density tolerance applied to issue 18's coarse-graining check: the same bulk density within 3 % at r and r/2; measured: the bound of the 95 % Welch interval of the difference, over the mean at r"
  compare: upper_bound
  value: 0.03
  unit: "-"
  why_tolerance: "issue 15: bulk density within 3 %"
convergence.blade_rule_resolved:
  source: "Self-convergence under radius halving (Roache 1998) of the blade force at fixed depth, from the coarsest radius whose cut is at least the rule's 15 diameters deep (coupling.core.resolution_rule; docs/RESOLUTION.md)"
  compare: upper_bound
  value: 0.10
  unit: "-"
  why_tolerance: "issue 18: within 10 % under radius halving at a depth-to-diameter ratio the rule allows"
convergence.blade_rule_shallow:
  source: "The same blade, halving from the finest radius whose cut is under the rule's 15 diameters: the rule's check must fail there, or the rule is not measured but assumed (issue 18)"
  compare: lower_bound
  value: 0.10
  unit: "-"
  why_tolerance: "issue 18: the blade fails the rule's 10 % check below the rule's depth-to-diameter ratio"
calibration.dry_sand_repose:
  source: "issue 15, Must show: the calibrated angle of repose within 2 deg of its target, measured by `python -m coupling.calibrate dry_sand --search` on its verification beds; the target is the Caterpillar Performance Handbook's range of angles of repose for the material (configs/materials/dry_sand.yaml, targets.repose_deg: the middle of the range)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.dry_sand_friction_angle:
  source: "issue 15, Must show: the calibrated shear-box peak friction angle within 2 deg of its target, measured by `python -m coupling.calibrate dry_sand --search` on its verification beds; the target is the standard geotechnical range of drained friction angles for the material (configs/materials/dry_sand.yaml, targets.friction_angle_deg, with its citation)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.dry_sand_bulk_density:
  source: "issue 15, Must show: the calibrated bulk density within 3 % of its target, measured by `python -m coupling.calibrate dry_sand --search` on its verification beds; the target is the Caterpillar Performance Handbook's loose-to-bank weights of the material (configs/materials/dry_sand.yaml, targets.bulk_density_kg_m3: the middle of the range)"
  compare: upper_bound
  value: 0.03
  unit: "-"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target| / target"
calibration.dry_sand_clumps_repose:
  source: "issue 15, Must show: the calibrated angle of repose within 2 deg of its target, measured by `python -m coupling.calibrate dry_sand_clumps --search` on its verification beds; the target is the Caterpillar Performance Handbook's range of angles of repose for the material (configs/materials/dry_sand_clumps.yaml, targets.repose_deg: the middle of the range)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.dry_sand_clumps_friction_angle:
  source: "issue 15, Must show: the calibrated shear-box peak friction angle within 2 deg of its target, measured by `python -m coupling.calibrate dry_sand_clumps --search` on its verification beds; the target is the standard geotechnical range of drained friction angles for the material (configs/materials/dry_sand_clumps.yaml, targets.friction_angle_deg, with its citation)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.dry_sand_clumps_bulk_density:
  source: "issue 15, Must show: the calibrated bulk density within 3 % of its target, measured by `python -m coupling.calibrate dry_sand_clumps --search` on its verification beds; the target is the Caterpillar Performance Handbook's loose-to-bank weights of the material (configs/materials/dry_sand_clumps.yaml, targets.bulk_density_kg_m3: the middle of the range)"
  compare: upper_bound
  value: 0.03
  unit: "-"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target| / target"
calibration.moist_sand_repose:
  source: "issue 15, Must show: the calibrated angle of repose within 2 deg of its target, measured by `python -m coupling.calibrate moist_sand --search` on its verification beds; the target is the Caterpillar Performance Handbook's range of angles of repose for the material (configs/materials/moist_sand.yaml, targets.repose_deg: the middle of the range)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.moist_sand_friction_angle:
  source: "issue 15, Must show: the calibrated shear-box peak friction angle within 2 deg of its target, measured by `python -m coupling.calibrate moist_sand --search` on its verification beds; the target is the standard geotechnical range of drained friction angles for the material (configs/materials/moist_sand.yaml, targets.friction_angle_deg, with its citation)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.moist_sand_bulk_density:
  source: "issue 15, Must show: the calibrated bulk density within 3 % of its target, measured by `python -m coupling.calibrate moist_sand --search` on its verification beds; the target is the Caterpillar Performance Handbook's loose-to-bank weights of the material (configs/materials/moist_sand.yaml, targets.bulk_density_kg_m3: the middle of the range)"
  compare: upper_bound
  value: 0.03
  unit: "-"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target| / target"
calibration.moist_sand_clumps_repose:
  source: "issue 15, Must show: the calibrated angle of repose within 2 deg of its target, measured by `python -m coupling.calibrate moist_sand_clumps --search` on its verification beds; the target is the Caterpillar Performance Handbook's range of angles of repose for the material (configs/materials/moist_sand_clumps.yaml, targets.repose_deg: the middle of the range)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.moist_sand_clumps_friction_angle:
  source: "issue 15, Must show: the calibrated shear-box peak friction angle within 2 deg of its target, measured by `python -m coupling.calibrate moist_sand_clumps --search` on its verification beds; the target is the standard geotechnical range of drained friction angles for the material (configs/materials/moist_sand_clumps.yaml, targets.friction_angle_deg, with its citation)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.moist_sand_clumps_bulk_density:
  source: "issue 15, Must show: the calibrated bulk density within 3 % of its target, measured by `python -m coupling.calibrate moist_sand_clumps --search` on its verification beds; the target is the Caterpillar Performance Handbook's loose-to-bank weights of the material (configs/materials/moist_sand_clumps.yaml, targets.bulk_density_kg_m3: the middle of the range)"
  compare: upper_bound
  value: 0.03
  unit: "-"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target| / target"
calibration.common_earth_repose:
  source: "issue 15, Must show: the calibrated angle of repose within 2 deg of its target, measured by `python -m coupling.calibrate common_earth --search` on its verification beds; the target is the Caterpillar Performance Handbook's range of angles of repose for the material (configs/materials/common_earth.yaml, targets.repose_deg: the middle of the range)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.common_earth_friction_angle:
  source: "issue 15, Must show: the calibrated shear-box peak friction angle within 2 deg of its target, measured by `python -m coupling.calibrate common_earth --search` on its verification beds; the target is the standard geotechnical range of drained friction angles for the material (configs/materials/common_earth.yaml, targets.friction_angle_deg, with its citation)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.common_earth_bulk_density:
  source: "issue 15, Must show: the calibrated bulk density within 3 % of its target, measured by `python -m coupling.calibrate common_earth --search` on its verification beds; the target is the Caterpillar Performance Handbook's loose-to-bank weights of the material (configs/materials/common_earth.yaml, targets.bulk_density_kg_m3: the middle of the range)"
  compare: upper_bound
  value: 0.03
  unit: "-"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target| / target"
calibration.common_earth_clumps_repose:
  source: "issue 15, Must show: the calibrated angle of repose within 2 deg of its target, measured by `python -m coupling.calibrate common_earth_clumps --search` on its verification beds; the target is the Caterpillar Performance Handbook's range of angles of repose for the material (configs/materials/common_earth_clumps.yaml, targets.repose_deg: the middle of the range)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.common_earth_clumps_friction_angle:
  source: "issue 15, Must show: the calibrated shear-box peak friction angle within 2 deg of its target, measured by `python -m coupling.calibrate common_earth_clumps --search` on its verification beds; the target is the standard geotechnical range of drained friction angles for the material (configs/materials/common_earth_clumps.yaml, targets.friction_angle_deg, with its citation)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.common_earth_clumps_bulk_density:
  source: "issue 15, Must show: the calibrated bulk density within 3 % of its target, measured by `python -m coupling.calibrate common_earth_clumps --search` on its verification beds; the target is the Caterpillar Performance Handbook's loose-to-bank weights of the material (configs/materials/common_earth_clumps.yaml, targets.bulk_density_kg_m3: the middle of the range)"
  compare: upper_bound
  value: 0.03
  unit: "-"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target| / target"
calibration.gravel_repose:
  source: "issue 15, Must show: the calibrated angle of repose within 2 deg of its target, measured by `python -m coupling.calibrate gravel --search` on its verification beds; the target is the Caterpillar Performance Handbook's range of angles of repose for the material (configs/materials/gravel.yaml, targets.repose_deg: the middle of the range)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.gravel_friction_angle:
  source: "issue 15, Must show: the calibrated shear-box peak friction angle within 2 deg of its target, measured by `python -m coupling.calibrate gravel --search` on its verification beds; the target is the standard geotechnical range of drained friction angles for the material (configs/materials/gravel.yaml, targets.friction_angle_deg, with its citation)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.gravel_bulk_density:
  source: "issue 15, Must show: the calibrated bulk density within 3 % of its target, measured by `python -m coupling.calibrate gravel --search` on its verification beds; the target is the Caterpillar Performance Handbook's loose-to-bank weights of the material (configs/materials/gravel.yaml, targets.bulk_density_kg_m3: the middle of the range)"
  compare: upper_bound
  value: 0.03
  unit: "-"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target| / target"
calibration.gravel_clumps_repose:
  source: "issue 15, Must show: the calibrated angle of repose within 2 deg of its target, measured by `python -m coupling.calibrate gravel_clumps --search` on its verification beds; the target is the Caterpillar Performance Handbook's range of angles of repose for the material (configs/materials/gravel_clumps.yaml, targets.repose_deg: the middle of the range)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.gravel_clumps_friction_angle:
  source: "issue 15, Must show: the calibrated shear-box peak friction angle within 2 deg of its target, measured by `python -m coupling.calibrate gravel_clumps --search` on its verification beds; the target is the standard geotechnical range of drained friction angles for the material (configs/materials/gravel_clumps.yaml, targets.friction_angle_deg, with its citation)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.gravel_clumps_bulk_density:
  source: "issue 15, Must show: the calibrated bulk density within 3 % of its target, measured by `python -m coupling.calibrate gravel_clumps --search` on its verification beds; the target is the Caterpillar Performance Handbook's loose-to-bank weights of the material (configs/materials/gravel_clumps.yaml, targets.bulk_density_kg_m3: the middle of the range)"
  compare: upper_bound
  value: 0.03
  unit: "-"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target| / target"
calibration.blasted_overburden_repose:
  source: "issue 15, Must show: the calibrated angle of repose within 2 deg of its target, measured by `python -m coupling.calibrate blasted_overburden --search` on its verification beds; the target is the Caterpillar Performance Handbook's range of angles of repose for the material (configs/materials/blasted_overburden.yaml, targets.repose_deg: the middle of the range)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.blasted_overburden_friction_angle:
  source: "issue 15, Must show: the calibrated shear-box peak friction angle within 2 deg of its target, measured by `python -m coupling.calibrate blasted_overburden --search` on its verification beds; the target is the standard geotechnical range of drained friction angles for the material (configs/materials/blasted_overburden.yaml, targets.friction_angle_deg, with its citation)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.blasted_overburden_bulk_density:
  source: "issue 15, Must show: the calibrated bulk density within 3 % of its target, measured by `python -m coupling.calibrate blasted_overburden --search` on its verification beds; the target is the Caterpillar Performance Handbook's loose-to-bank weights of the material (configs/materials/blasted_overburden.yaml, targets.bulk_density_kg_m3: the middle of the range)"
  compare: upper_bound
  value: 0.03
  unit: "-"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target| / target"
calibration.blasted_overburden_clumps_repose:
  source: "issue 15, Must show: the calibrated angle of repose within 2 deg of its target, measured by `python -m coupling.calibrate blasted_overburden_clumps --search` on its verification beds; the target is the Caterpillar Performance Handbook's range of angles of repose for the material (configs/materials/blasted_overburden_clumps.yaml, targets.repose_deg: the middle of the range)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.blasted_overburden_clumps_friction_angle:
  source: "issue 15, Must show: the calibrated shear-box peak friction angle within 2 deg of its target, measured by `python -m coupling.calibrate blasted_overburden_clumps --search` on its verification beds; the target is the standard geotechnical range of drained friction angles for the material (configs/materials/blasted_overburden_clumps.yaml, targets.friction_angle_deg, with its citation)"
  compare: upper_bound
  value: 2.0
  unit: "deg"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target|"
calibration.blasted_overburden_clumps_bulk_density:
  source: "issue 15, Must show: the calibrated bulk density within 3 % of its target, measured by `python -m coupling.calibrate blasted_overburden_clumps --search` on its verification beds; the target is the Caterpillar Performance Handbook's loose-to-bank weights of the material (configs/materials/blasted_overburden_clumps.yaml, targets.bulk_density_kg_m3: the middle of the range)"
  compare: upper_bound
  value: 0.03
  unit: "-"
  why_tolerance: "issue 15's tolerance; measured: |verified mean - target| / target"
cutting.mckyes_material_depth1: &mckyes_material
  source: "McKyes fundamental earthmoving equation F = w (gamma d^2 N_gamma + c d N_c + q d N_q) (McKyes 1985, Soil Cutting and Tillage, ch. 4; Reece 1964) with phi and c measured by the calibrated material's own shear box (configs/materials/dry_sand.yaml, calibrated; python -m coupling.calibrate dry_sand --verify): its contacts carry no cohesion, so the box's peak line through the origin (friction_angle_origin_deg, c = 0; the free line's intercept is the envelope's curvature, Bolton 1986; coupling.studies.validation.cutting_material.strength_of), c_a = 0, surcharge q measured ahead of the blade, beta = 90 deg, delta = atan(wall_friction); mech.mckyes_cutting_force"
  compare: value
  rel_tol: 0.5
  unit: N/m
  why_tolerance: "50 %, as case 4: a 2-D DEM cut 6-14 diameters deep against a continuum limit-equilibrium model; here phi and c come from a separate test (issue 15), so the ratio is a prediction"
cutting.mckyes_material_depth2: *mckyes_material
cutting.mckyes_material_depth3: *mckyes_material
