"""Angle of repose: a poured heap and a lifted cylinder, each fitted on both flanks.

(a) Poured heap: all discs start in a hopper (a reservoir over a funnel whose walls are 60 deg from
horizontal, outlet ``outlet_diameters`` mean diameters wide, closed by a gate) above a rough floor
(:func:`.scene.rough_floor`); once they are settled the gate opens and they drain onto the floor.
The hopper is a kinematic body that rises (at most 0.2 m/s) so that its outlet stays
``drop_diameters`` above the heap under it, as a pour from a spout held just above the heap: the
discs never fall far (a fall of a few decimetres at the soft stiffnesses of a calibration bed would
overlap discs by a quarter of their radius on landing).  A cohesive or rolling-resistant fill
arches over the outlet: when no disc has left for ``TAP_AFTER_S`` the funnel is tapped, shaken
sideways by half a diameter at 5 Hz (about 1 g) for the rest of the pour, as a lab taps a funnel
(``tapped_at_s`` in the result; ``tap=False`` never taps).  A hopper from which no disc leaves for
``jam_s`` (of tapping) ends the pour as "jammed" and stays where it is; a heap of fewer than half the
discs gets no angle (NaN, with the status).

(b) Lifted cylinder (the 2-D "container lift" test): a column of discs settled between two vertical
walls of one kinematic body; the walls are lifted together at ``lift_speed_m_s`` and the column
collapses to both sides.

A cohesive column may stand after the lift (vertical faces up to about 4 c / (rho g), Rankine):
then no flank has three bins between 15 % and 85 % of the height and the angle is NaN with a note.

Both: after the discs are still (kinetic energy per disc below 1e-6 m g r), the free surface is the
top max(y + r) of the discs in bins 2 r wide (:func:`coupling.studies.validation.dem.surface_height`),
each flank fitted by a straight line between 15 % and 85 % of the heap height
(:func:`.scene.fit_flanks`); the angle is reported per side and averaged.
"""
from __future__ import annotations

import math
import time

import numpy as np

from mechanism.model import GRAVITY_M_S2 as G

from coupling.core.material import MaterialSpec
from coupling.studies.calibration.scene import add_particles, fill_bed, fit_flanks, lift, rough_floor, td
from coupling.studies.validation.dem import settle_after, surface_height


def _ke_scale(mat: MaterialSpec) -> float:
    """m g r of a mean disc [J]: the kinetic-energy unit of the settle thresholds."""
    r = mat.bed.radius_m
    return mat.contact.solid_density_kg_m3 * math.pi * r * r * G * r


def _profile(sim, x0: float, x1: float, r: float, below_y: float = math.inf) -> tuple:
    p, rr = np.asarray(sim.positions()), np.asarray(sim.radii())
    keep = p[:, 1] < below_y
    xc, top = surface_height(p[keep], rr[keep], x0, x1, 2.0 * r)
    return p, rr, xc, top


# Tapping a stalled hopper: a horizontal shake x = A sin(2 pi f t) of the funnel, A = 0.5 d and
# f = 5 Hz, peak acceleration A (2 pi f)^2 = 1.0 g at d = 2 cm (a lab taps a funnel that arches);
# it starts when no disc has left for TAP_AFTER_S and runs to the end of the pour
TAP_AMPLITUDE_D, TAP_HZ, TAP_AFTER_S = 0.5, 5.0, 0.5


def poured_heap(mat: MaterialSpec, *, n_discs: int, seed: int = 1, outlet_diameters: float = 8.0,
                drop_diameters: float = 3.0, max_s: float = 30.0, jam_s: float = 2.0,
                tap: bool = True) -> dict:
    """Pour ``n_discs`` from a hopper onto a rough floor and fit both flanks (module docstring)."""
    t_wall = time.perf_counter()
    r = mat.bed.radius_m
    s = mat.bed.radius_spread
    rmax = r * (1.0 + s)
    d = 2.0 * r
    area_bulk = n_discs * math.pi * r * r * (1.0 + s * s / 3.0) / 0.8     # heap area at area fraction 0.8
    half = 1.3 * math.sqrt(area_bulk / math.tan(math.radians(8.0)))      # floor half-length: an 8 deg heap
    w = outlet_diameters * d
    a_need = 1.3 * n_discs * math.pi * rmax * rmax / 0.55               # area the loose lattice needs
    W = max(3.0 * w, 1.5 * math.sqrt(a_need))                           # reservoir width
    y_f = 0.5 * (W - w) * math.tan(math.radians(60.0))                  # funnel top above the outlet
    H_res = max(a_need - 0.5 * (W + w) * y_f, 0.0) / W + 4.0 * rmax     # reservoir above the funnel
    y_o = drop_diameters * d + rmax                                     # outlet height at the start
    dom = ((-half - 1.0, -0.5), (half + 1.0, 40.0 * (y_f + H_res) + 1.0))
    sim = td().Simulation(law=mat.law(), wall_law=mat.wall_law(), gravity=(0.0, -G), thickness_m=1.0,
                          dt=None, domain=dom)
    rough_floor(sim, -half, half, r)
    for xs in (-half, half):                                             # stops at the floor's ends
        sim.add_segment((xs, 0.0), (xs, 3.0 * d))
    # the hopper in its own frame (outlet at y = 0): two funnel walls at 60 deg, two reservoir walls
    hv = np.array([[-0.5 * w, 0.0], [-0.5 * W, y_f], [-0.5 * W, y_f + H_res],
                   [0.5 * w, 0.0], [0.5 * W, y_f], [0.5 * W, y_f + H_res]])
    hopper = sim.add_body(vertices=hv, segments=np.array([[0, 1], [1, 2], [3, 4], [4, 5]]), tags=["hopper"] * 4)
    gate = sim.add_body(vertices=np.array([[-0.5 * w - rmax, 0.0], [0.5 * w + rmax, 0.0]]),
                        segments=np.array([[0, 1]]), tags=["gate"])
    hopper.set_pose(0.0, y_o, 0.0)
    gate.set_pose(0.0, y_o, 0.0)
    x, rad = fill_bed(mat, -0.5 * W, y_o + rmax, 0.5 * W, y_o + y_f + H_res, seed)
    # keep the discs inside the funnel: clear of both walls by their radius (wall normal (sin 60, -cos 60))
    sn, cs = math.sin(math.radians(60.0)), math.cos(math.radians(60.0))
    clear = (np.abs(x[:, 0]) - 0.5 * w) * sn - (x[:, 1] - y_o) * cs
    keep = (clear < -rad * 1.02) | (x[:, 1] - y_o > y_f + rad)
    x, rad = x[keep], rad[keep]
    if len(rad) < n_discs:
        raise RuntimeError(f"poured heap: the reservoir holds {len(rad)} discs, fewer than {n_discs}")
    add_particles(sim, mat, x[:n_discs], rad[:n_discs], seed=seed)
    e = _ke_scale(mat)
    td().settle(sim, ke_per_disc_J=1e-4 * e, max_time_s=4.0, check_every_s=0.02, quench=True)
    gate.set_pose(0.0, 50.0 * (y_f + H_res), 0.0)                       # open: out of reach
    # pour: the hopper rises so that its outlet stays drop_diameters above the heap below it
    every, v_lift, status = 4, 0.2, "drained"
    h = every * sim.dt
    n_check = max(1, int(round(0.02 / h)))
    last_n, last_t = -1, sim.time
    t_pour, tap_from = sim.time, None                   # the pour began, the tapping began [s]
    x_h = 0.0                                           # the hopper's sideways offset (tapping) [m]
    amp, omega = TAP_AMPLITUDE_D * d, 2.0 * math.pi * TAP_HZ
    while True:
        p = np.asarray(sim.positions())
        rr = np.asarray(sim.radii())
        below = p[:, 1] < y_o - rmax
        under = below & (np.abs(p[:, 0]) < 0.5 * w + rmax)
        top = float(np.max(p[under, 1] + rr[under])) if under.any() else 0.0
        n_up = int(np.count_nonzero(~below))
        if n_up == 0:
            break
        if n_up != last_n:
            last_n, last_t = n_up, sim.time
        elif tap and tap_from is None and sim.time - last_t > TAP_AFTER_S:
            tap_from, last_t = sim.time, sim.time                      # an arch: tap the funnel
        elif sim.time - last_t > jam_s:
            status = (f"jammed: no disc left the hopper for {jam_s} s"
                      + (" of tapping" if tap_from is not None else "") + f", {n_up} still in it")
            break
        want = top + drop_diameters * d + rmax
        for _ in range(n_check):
            vy = v_lift if want > y_o else 0.0
            y_o += vy * h
            x_h, vx = 0.0, 0.0
            if tap_from is not None:
                ph = omega * (sim.time + h - tap_from)
                x_h, vx = amp * math.sin(ph), amp * omega * math.cos(ph)
            hopper.set_pose(x_h, y_o, 0.0, vx=vx, vy=vy, omega=0.0)
            sim.step(every)
        if sim.time > max_s:
            status = f"stopped at max_s = {max_s} s with {n_up} discs still in the hopper"
            break
    if status == "drained":
        hopper.set_pose(0.0, 50.0 * (y_f + H_res), 0.0)                # empty: out of reach
    else:
        # the hopper stays where it is, holding what it holds (a jump would drop them on the heap),
        # and stops: a pose's velocity drags the discs touching it (contact damping and friction)
        hopper.set_pose(x_h, y_o, 0.0)
    try:
        s2 = settle_after(sim, ke_per_disc_J=1e-6 * e, max_s=10.0, check_every_s=0.1, min_s=0.3)
    except RuntimeError as exc:
        if status == "drained":
            raise
        status += f"; the heap did not come to rest ({exc})"      # a jammed pour gets no angle anyway
        s2 = {"settle_time_s": float("nan")}
    n_heap = int(np.count_nonzero(np.asarray(sim.positions())[:, 1] < y_o - rmax))
    p, rr, xc, top = _profile(sim, -half, half, r, below_y=y_o - rmax)
    fit = fit_flanks(xc, top)
    # too small a heap, or still moving (discs counted as the engine's: a clump's members each)
    if n_heap < 0.5 * sim.n_discs or "did not come to rest" in status:
        for side in ("left", "right"):
            fit[side] = dict(fit[side], angle_deg=float("nan"),
                             note=f"heap of {n_heap} of {sim.n_discs} discs only ({status})")
        fit["mean_deg"] = float("nan")
    return {"method": "poured heap (rising hopper)", **_angles(fit), "fit": fit, "pos": p, "rad": rr,
            "xc": xc, "top": top, "n_discs": int(sim.n_discs), "outlet_width_m": w,
            "drop_height_m": drop_diameters * d, "outlet_final_m": y_o, "floor_half_length_m": half,
            "status": status, "tapped_at_s": None if tap_from is None else float(tap_from - t_pour),
            "n_in_heap": n_heap, "settle_s": s2["settle_time_s"], "seed": seed, "dt_s": sim.dt,
            "simulated_s": float(sim.time), "wall_s": time.perf_counter() - t_wall}


def lifted_cylinder(mat: MaterialSpec, *, width_m: float, height_m: float, seed: int = 1,
                    lift_speed_m_s: float = 0.2) -> dict:
    """Settle a column between two walls, lift the walls together, fit both flanks (module docstring)."""
    t_wall = time.perf_counter()
    r = mat.bed.radius_m
    W, H = float(width_m), float(height_m)
    half = 0.5 * W + 2.5 * H / math.tan(math.radians(15.0))
    dom = ((-half - 0.1, -0.1), (half + 0.1, 12.0 * H))
    sim = td().Simulation(law=mat.law(), wall_law=mat.wall_law(), gravity=(0.0, -G), thickness_m=1.0,
                          dt=None, domain=dom)
    rough_floor(sim, -half, half, r)
    for xs in (-half, half):
        sim.add_segment((xs, 0.0), (xs, 0.5 * H))
    gate_h = 1.5 * H
    walls = sim.add_body(vertices=np.array([[-0.5 * W, 0.0], [-0.5 * W, gate_h], [0.5 * W, 0.0], [0.5 * W, gate_h]]),
                         segments=np.array([[0, 1], [2, 3]]), tags=["left", "right"])
    walls.set_pose(0.0, 0.0, 0.0)
    x, rad = fill_bed(mat, -0.5 * W, 1.1 * r, 0.5 * W, 1.2 * H, seed)
    add_particles(sim, mat, x, rad, seed=seed)
    e = _ke_scale(mat)
    s1 = settle_after(sim, ke_per_disc_J=1e-5 * e, max_s=3.0, check_every_s=0.05, min_s=0.3)
    lift(sim, walls, 0.0, 1.3 * H, lift_speed_m_s, park_y=10.0 * H)
    s2 = settle_after(sim, ke_per_disc_J=1e-6 * e, max_s=5.0, check_every_s=0.1, min_s=0.5)
    p, rr, xc, top = _profile(sim, -half, half, r)
    fit = fit_flanks(xc, top)
    return {"method": "lifted cylinder", **_angles(fit), "fit": fit, "pos": p, "rad": rr, "xc": xc, "top": top,
            "n_discs": int(sim.n_discs), "column_width_m": W, "column_height_m": H, "lift_speed_m_s": lift_speed_m_s,
            "settle_s": s1["settle_time_s"], "collapse_s": s2["settle_time_s"], "seed": seed, "dt_s": sim.dt,
            "simulated_s": float(sim.time), "wall_s": time.perf_counter() - t_wall}


def _angles(fit: dict) -> dict:
    return {"left_deg": fit["left"]["angle_deg"], "right_deg": fit["right"]["angle_deg"],
            "mean_deg": fit["mean_deg"], "height_m": fit["height_m"]}
