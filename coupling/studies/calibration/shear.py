"""Direct shear box (2-D) and the Mohr-Coulomb fit.

The box: a lower half (a sawtooth floor, teeth r high and 2 r apart, two side walls of height y_s,
a flange to the left at y = y_s) and an
upper half (two side walls above y_s, a flange to the right at y = y_s), both kinematic bodies; the
flanges cover the gaps that open at the split as the halves separate.  A top platen (a sawtooth
like the floor) is servo-controlled (:class:`.scene.Servo`) to hold the normal force sigma_n L t
(t = 1 m).  Walls, floor and platen are frictionless (``wall_friction``): the teeth grip the sample
at floor and platen, so that each half is held over its whole length (with a smooth platen the upper
half is held by its end wall alone and tau / sigma falls as 1 / L), while the end walls carry no
shear and the side walls none of the normal load.  Gravity is off,
so the normal stress is uniform and equal to the platen's.  After consolidation at sigma_n the lower
half moves along +x at a constant speed v over ``travel_d`` mean diameters (default 8: the residual
window then spans 1.6 diameters), at most 35 % of L; a disc that straddles the split where the upper
half's end wall meets it is squeezed into the lower half's material (a lab box crushes a grain
there), so this box allows overlaps up to 0.4 of a radius before the engine's guard stops it; the shear stress on the split is
tau = (F_x,upper + F_x,platen) / (L t) (the platen rides in the upper half, as the load cap of a lab
box), on the nominal area L t (no area correction: tau / sigma is unaffected, as both would be
divided by the same contact length).

Quasi-static check: inertial number I = gamma_dot d sqrt(rho_s / sigma_n) with gamma_dot = v / h_b,
h_b = min(10 d, H) the shear band's thickness (about 10 grain diameters: GDR MiDi 2004); the speed
is chosen for a target I (default 2e-3) at the smallest normal stress.

Peak: the largest tau of the series smoothed over a window of 2 % of L travel (moving mean);
residual: the means of tau and sigma over the last 20 % of the travel.  Mohr-Coulomb:
tau = c + sigma tan(phi), least squares over the normal stresses (scipy.stats.linregress), with
standard errors of the slope s_b and intercept s_c; s_phi = s_b / (1 + b^2) [rad] (delta method).
"""
from __future__ import annotations

import math
import time

import numpy as np

from coupling.core.material import MaterialSpec
from coupling.studies.calibration.scene import (Servo, add_particles, fill_bed, inertial_number, lattice_height, sawtooth,
                                              servo_to, td)


# Quasi-static bound on the inertial number: mu(I) = mu_s + (mu_2 - mu_s) / (I_0 / I + 1) (Jop, Forterre
# & Pouliquen, Nature 441, 727, 2006, Eq. 2; mu_2 - mu_s = 0.26, I_0 = 0.279 for glass beads) rises by
# less than 0.005 above mu_s for I <= 5e-3.
QUASI_STATIC_I = 5e-3


def mohr_coulomb(sigma_Pa, tau_Pa) -> dict:
    """Fit tau = c + sigma tan(phi) [Pa] by least squares (scipy.stats.linregress).  Returns c and
    phi with standard errors (phi's by the delta method, s_phi = s_b / (1 + b^2)), the slope b,
    the points and the residual rms; and ``friction_angle_origin_deg``, the line through the origin
    (c = 0) with its standard error, the friction angle of a cohesionless material, whose free
    intercept over a few kPa trades off against the slope.  Needs three points or more (one degree
    of freedom)."""
    from scipy.stats import linregress

    s = np.asarray(sigma_Pa, float)
    t = np.asarray(tau_Pa, float)
    if s.size < 3:
        raise ValueError(f"mohr_coulomb: need at least 3 normal stresses for standard errors, got {s.size}")
    fit = linregress(s, t)
    b = float(fit.slope)
    res = t - (fit.intercept + b * s)
    # the line through the origin, tau = sigma tan(phi_0) (c = 0, a cohesionless material): least squares
    # b_0 = sum(s t) / sum(s^2), s_b0 = sqrt(sum(res0^2) / (n - 1) / sum(s^2)) (regression without intercept)
    b0 = float(np.sum(s * t) / np.sum(s * s))
    res0 = t - b0 * s
    se_b0 = float(np.sqrt(np.sum(res0 ** 2) / (s.size - 1) / np.sum(s * s)))
    return {"cohesion_Pa": float(fit.intercept), "cohesion_se_Pa": float(fit.intercept_stderr),
            "friction_angle_origin_deg": math.degrees(math.atan(b0)),
            "friction_angle_origin_se_deg": math.degrees(se_b0 / (1.0 + b0 * b0)),
            "friction_angle_deg": math.degrees(math.atan(b)),
            "friction_angle_se_deg": math.degrees(float(fit.stderr) / (1.0 + b * b)),
            "slope": b, "slope_se": float(fit.stderr), "r2": float(fit.rvalue ** 2),
            "sigma_Pa": s.tolist(), "tau_Pa": t.tolist(), "residual_rms_Pa": float(np.sqrt(np.mean(res ** 2)))}


def shear_speed(mat: MaterialSpec, sigma_Pa: float, height_m: float, inertial: float) -> float:
    """Speed [m/s] of the lower half that gives inertial number ``inertial`` at ``sigma_Pa``."""
    d = 2.0 * mat.bed.radius_m
    h_b = min(10.0 * d, height_m)
    return inertial * h_b / (d * math.sqrt(mat.contact.solid_density_kg_m3 / sigma_Pa))


def shear_box(mat: MaterialSpec, sigma_Pa: float, *, length_m: float, height_m: float,
              travel_d: float = 8.0, speed_m_s: float | None = None, inertial: float = 2e-3,
              seed: int = 1, law_over: dict | None = None, every: int = 16,
              wall_friction: float = 0.0) -> dict:
    """One direct shear test at normal stress ``sigma_Pa`` (module docstring).  ``length_m``, ``height_m``:
    the sample's length and (consolidated, aimed at) height; ``law_over`` replaces contact-law fields
    (``{"friction": 0.0}``); ``wall_friction``: of the box walls, flanges and platen (default 0:
    smooth walls, so that the end walls carry no shear and the side walls none of the normal load).  Returns the series (travel, tau, sigma, platen height), peak and
    residual values, the inertial number, disc count, step count and wall time."""
    t_wall = time.perf_counter()
    law_over = dict(law_over or {})
    r = mat.bed.radius_m
    rmax = r * (1.0 + mat.bed.radius_spread)
    L, H = float(length_m), float(height_m)
    y_s = 0.5 * H
    H_fill = lattice_height(mat, H)                 # a loose lattice fill compacts to about H
    travel = min(travel_d * 2.0 * r, 0.35 * L)       # travel in mean diameters, at most 35 % of L, m
    D = travel + 4.0 * rmax                          # flange length
    y_top = H_fill + 6.0 * rmax
    wall_over = {k: v for k, v in law_over.items()
                 if k not in ("cohesion_N", "friction", "bond_strength_N", "bond_shear_strength_N")}
    wall_over["friction"] = wall_friction
    sim = td().Simulation(law=mat.law(**law_over), wall_law=mat.wall_law(**wall_over), gravity=(0.0, 0.0),
                          thickness_m=1.0, dt=None, max_overlap_fraction=0.4,
                          domain=((-D - 0.5 * L, -0.5 * H), (L + D + 0.5 * L, 2.0 * y_top)))
    tooth = r                                       # rough floor and platen: teeth r high, 2 r apart
    lv = np.vstack([[[-D, y_s], [0.0, y_s]], sawtooth(0.0, L, 2.0 * tooth, tooth), [[L, y_s]]])
    lower = sim.add_body(vertices=lv, segments=np.c_[np.arange(len(lv) - 1), np.arange(1, len(lv))],
                         tags=["lower"] * (len(lv) - 1))
    upper = sim.add_body(vertices=np.array([[0.0, y_top], [0.0, y_s], [L, y_s], [L, y_top], [L + D, y_s]]),
                         segments=np.array([[0, 1], [3, 2], [2, 4]]), tags=["upper"] * 3)
    lower.set_pose(0.0, 0.0, 0.0)
    upper.set_pose(0.0, 0.0, 0.0)
    x, rad = fill_bed(mat, 0.0, tooth, L, H_fill, seed)
    add_particles(sim, mat, x, rad, seed=seed)
    k_est = mat.contact.k_n_N_m * L / H              # an upper estimate of the sample's stiffness, N/m
    platen = Servo(sim, 0.0, L, H_fill + tooth + 0.05 * rmax, k_est, v_max_m_s=0.3, teeth_m=tooth)
    F = sigma_Pa * L                                 # normal force per metre of depth, N
    dt = sim.dt
    h = every * dt                                   # servo update interval, s

    # consolidation: servo to sigma_n until the force holds within 2 % and the discs are still
    ke_tol = 1e-4 * F * r / max(len(rad), 1)         # kinetic energy per disc well below sigma's work scale
    # (with background damping, preparation only: without gravity, rattlers and the servo's small
    # jumps keep a little kinetic energy alive for seconds)
    sim.background_damping_per_s = 10.0
    cons = servo_to(sim, platen, F, every=every, tol=0.02, n_ok=100, ke_per_disc_J=ke_tol, max_s=5.0)
    sim.background_damping_per_s = 0.0
    # a bonded material is the bank: cemented where its grains touch once consolidated under sigma_n
    bonds_made = sim.bond_contacts() if sim.law.bonds else 0
    steps, t_cons = cons["steps"], cons["time_s"]
    H_c = platen.y
    platen.v_max = 0.1
    v = shear_speed(mat, sigma_Pa, H_c, inertial) if speed_m_s is None else float(speed_m_s)
    n_upd = int(math.ceil(travel / (v * h)))
    rec = np.zeros((n_upd, 4))
    xl = 0.0
    for k in range(n_upd):
        platen.update(F, h)
        xl += v * h
        lower.set_pose(xl, 0.0, 0.0, vx=v, vy=0.0, omega=0.0)
        sim.step(every)
        fu, fp = upper.force(), platen.force()
        rec[k] = (xl, (fu[0] + fp[0]) / L, fp[1] / L, platen.y)
    steps += n_upd * every
    d_mean = 2.0 * r
    h_b = min(10.0 * d_mean, H_c)
    I = inertial_number(v / h_b, d_mean, mat.contact.solid_density_kg_m3, sigma_Pa)
    win = max(3, int(round(0.02 * L / (v * h))))
    kern = np.ones(win) / win
    tau_s = np.convolve(rec[:, 1], kern, mode="valid")
    sig_s = np.convolve(rec[:, 2], kern, mode="valid")
    ip = int(np.argmax(tau_s))
    tail = rec[:, 0] >= 0.8 * travel
    return {"sigma_target_Pa": sigma_Pa, "x_m": rec[:, 0], "tau_Pa": rec[:, 1], "sigma_Pa": rec[:, 2],
            "platen_y_m": rec[:, 3],
            "peak_tau_Pa": float(tau_s[ip]), "peak_sigma_Pa": float(sig_s[ip]),
            "peak_travel_m": float(rec[ip + win // 2, 0]),
            "residual_tau_Pa": float(rec[tail, 1].mean()), "residual_sigma_Pa": float(rec[tail, 2].mean()),
            "residual_tau_sd_Pa": float(rec[tail, 1].std()),
            "peak_ratio": float(tau_s[ip] / sig_s[ip]),
            "residual_ratio": float(rec[tail, 1].mean() / rec[tail, 2].mean()),
            "dilation_m": float(rec[-1, 3] - H_c),
            "speed_m_s": v, "inertial_number": I, "shear_band_m": h_b,
            "n_discs": int(sim.n_discs), "seed": seed, "length_m": L, "height_m": float(H_c),
            "split_y_m": y_s, "travel_m": travel, "dt_s": dt, "steps": int(steps),
            "consolidation_s": t_cons, "bonds_made": int(bonds_made), "bonds_left": int(sim.bond_count()),
            "simulated_s": float(sim.time), "wall_s": time.perf_counter() - t_wall}


def shear_series(mat: MaterialSpec, sigmas_Pa, *, length_m: float, height_m: float, seed: int = 1,
                 inertial: float = 2e-3, travel_d: float = 8.0, law_over: dict | None = None) -> dict:
    """Shear tests at every normal stress (one speed: that of the smallest stress at ``inertial``),
    the Mohr-Coulomb fits of the peak and residual points."""
    sig0 = min(sigmas_Pa)
    v = shear_speed(mat, sig0, height_m, inertial)
    runs = [shear_box(mat, s, length_m=length_m, height_m=height_m, speed_m_s=v, seed=seed,
                      travel_d=travel_d, law_over=law_over) for s in sigmas_Pa]
    peak = mohr_coulomb([x["peak_sigma_Pa"] for x in runs], [x["peak_tau_Pa"] for x in runs])
    resid = mohr_coulomb([x["residual_sigma_Pa"] for x in runs], [x["residual_tau_Pa"] for x in runs])
    i_max = max(x["inertial_number"] for x in runs)
    return {"runs": runs, "peak": peak, "residual": resid, "speed_m_s": v, "inertial_number_max": i_max,
            "quasi_static": bool(i_max <= QUASI_STATIC_I)}
