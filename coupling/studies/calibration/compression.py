"""Confined (oedometric) compression: the constrained modulus of a bed in a rigid box.

A bed in a box with a rigid floor and side walls (:func:`.density.settled_box`), struck off flush
at the lowest point of its surface (:func:`strike_off`, as a lab specimen is trimmed level with its
mould), is loaded by a platen (:class:`.scene.Servo`) in equal stress steps from a seating stress
sigma_0 to sigma_max (incremental loading, as a lab oedometer); at each step the servo holds
sigma_k W t (t = 1 m) until the force stays within 1 % and the discs are still, and the platen
height y_k is recorded.
Strain eps_k = (y_0 - y_k) / y_0 from the platen's travel over the platen-floor distance at seating
(as a lab measures it; it includes the two wall contacts' compliance); the constrained modulus

    M = d sigma / d eps                                                           [Pa]

is the slope of a least-squares line through the loading points (scipy.stats.linregress, with its
standard error), also given per step (tangent moduli).  Lateral strain is zero (rigid walls), so M
is the oedometric modulus, M = E (1 - nu) / ((1 + nu)(1 - 2 nu)) for an isotropic elastic solid.

Closed form used by the tests: a hexagonal lattice of equal discs (rows along x, pitch a = 2r)
with normal springs k_n and tangential springs k_t that do not slide, compressed affinely along y
with no lateral strain: bonds at +-60 deg shorten by (3/4) a eps and shear by (sqrt(3)/4) a eps,
the 0 deg bonds not at all, so with one disc per cell of area (sqrt(3)/2) a^2 t and three bonds per
disc, sigma_yy = (1 / (A t)) sum f l n_y n_y gives

    M_hex = (sqrt(3) / 4) (3 k_n + k_t) / t                                       (frictionless: k_t = 0)

(the Voigt/affine modulus of a triangular spring network, e.g. Kruyt & Rothenburg, J. Appl. Mech.
63, 1996, for the isotropic contact-network form); with the two wall contacts of each column (a disc
against the platen and one on the floor, each k_n, carrying sigma a t) in series.
"""
from __future__ import annotations

import math
import time

import numpy as np

from mechanism.model import GRAVITY_M_S2 as G

from coupling.core.material import MaterialSpec
from coupling.studies.calibration.density import settled_box
from coupling.studies.calibration.scene import Servo, particle_extent, servo_to
from coupling.studies.validation.dem import surface_height


def hex_modulus(k_n: float, k_t: float = 0.0, thickness_m: float = 1.0) -> float:
    """Oedometric modulus [Pa] of a hexagonal lattice of equal discs: (sqrt 3 / 4)(3 k_n + k_t) / t."""
    return math.sqrt(3.0) / 4.0 * (3.0 * k_n + k_t) / thickness_m


def hex_column_modulus(k_n: float, k_t: float, n_rows: int, radius_m: float, thickness_m: float = 1.0) -> float:
    """sigma / (platen travel / platen-floor distance) [Pa] of an n_rows hexagonal lattice between a
    platen and a floor: the lattice (n_rows - 1 row spacings h = sqrt(3) r) in series with two wall
    contacts per column (compliance a t / k_n each, a = 2 r)."""
    a = 2.0 * radius_m
    h = math.sqrt(3.0) / 2.0 * a
    H0 = (n_rows - 1) * h + a
    compliance = 2.0 * a * thickness_m / k_n + (n_rows - 1) * h / hex_modulus(k_n, k_t, thickness_m)
    return H0 / compliance


# The compression box's overlap guard [fraction of the smaller radius]: the platen, seated on a
# struck-off surface that still varies by a diameter, carries the first load steps on its highest
# few grains, and a grain over a stiff force chain (one at a side wall) is pressed into the platen
# past the engine's default 0.25 r before the grains around it take their share (moist_sand bed 4
# at full size); as the shear box allows 0.4 r where a grain at the split is squeezed (shear.py)
PLATEN_OVERLAP_FRACTION = 0.4


def strike_off(sim, mat: MaterialSpec, *, width_m: float, height_m: float, seed: int = 1,
               gravity_m_s2: float = G, law_over: dict | None = None):
    """The settled box bed struck off flush, as a lab specimen is trimmed level with its mould
    before the load cap goes on: the particles that reach above the lowest point of the surface
    (the surface's tops in bins 2 mean radii wide, :func:`~coupling.studies.validation.dem.surface_height`)
    are taken out, and the rest is placed as it lay in a new box and settled again.  A free-fall bed's
    surface is not flat (0.80 m wide dry_sand: tops 0.57-0.65 m, 4 diameters apart), and a rigid
    platen seated on it rests on its highest grains alone: at the seating stress of a 0.8 m box
    (1.6 kN) a single disc on k_n = 1e6 N/m overlaps it by 0.16 r, and the next steps push it past
    the engine's overlap guard.  Returns the new Simulation and a dict of the cut (level, particles
    removed, resettling time)."""
    t0 = time.perf_counter()
    W = float(width_m)
    p, rr = np.asarray(sim.positions()), np.asarray(sim.radii())
    r_mean = mat.bed.radius_m
    _, top = surface_height(p, rr, 0.0, W, 2.0 * r_mean)
    level = float(np.nanmin(top))
    disc_top = p[:, 1] + rr
    if mat.shape.kind == "disc":
        keep = disc_top <= level
        centres, bound, angles = p[keep], rr[keep], None
    else:
        owner = np.asarray(sim.clump_of_disc())
        n_c = int(sim.n_clumps)
        k = len(mat.shape.member_rows)
        # a clump stays if all of its members are below the level; its bounding radius for
        # add_particles is scale x extent x radius_m, the scale from its first member's radius
        highest = np.full(n_c, -np.inf)
        np.maximum.at(highest, owner, disc_top)
        keep = highest <= level
        first = rr[np.arange(n_c) * k]
        scale = first / (mat.shape.member_rows[0][2] * r_mean)
        centres = np.asarray(sim.clump_positions())[keep]
        bound = (scale * particle_extent(mat) * r_mean)[keep]
        angles = np.asarray(sim.clump_angles())[keep]
    n_before = int(keep.size)
    new, prep = settled_box(mat, width_m=W, height_m=height_m, seed=seed, gravity_m_s2=gravity_m_s2,
                            positions=centres, radii=bound, angles=angles, law_over=law_over,
                            max_overlap_fraction=PLATEN_OVERLAP_FRACTION, settle=True)
    return new, {"level_m": level, "surface_max_m": float(np.nanmax(top)), "particles_before": n_before,
                 "particles_removed": int(n_before - keep.sum()), "resettle_s": prep["settle_s"],
                 "wall_s": time.perf_counter() - t0}


def confined_compression(mat: MaterialSpec, *, width_m: float, height_m: float, seed: int = 1,
                         stresses_Pa: tuple[float, float] | None = None, n_steps: int = 5,
                         gravity_m_s2: float = G, positions=None, radii=None, law_over: dict | None = None,
                         sim=None, every: int = 8, flush: bool = True) -> dict:
    """Load a box bed in stress steps and fit the constrained modulus (module docstring).  ``sim``: an
    already settled box bed from :func:`.density.settled_box` (the density test's); otherwise one is
    built (``positions``/``radii`` place the discs as given, e.g. a lattice).  A settled bed is first
    struck off flush (:func:`strike_off`; ``flush=False``: it has been already)."""
    from scipy.stats import linregress

    t0 = time.perf_counter()
    W = float(width_m)
    s0, s1 = stresses_Pa or mat.tests.compression_stresses_Pa
    prep = {}
    if sim is None:
        sim, prep = settled_box(mat, width_m=W, height_m=height_m, seed=seed, gravity_m_s2=gravity_m_s2,
                                positions=positions, radii=radii, law_over=law_over)
    if flush and positions is None:
        # a placed lattice (the closed-form tests) is flat already; a settled bed is struck off
        sim, prep["strike_off"] = strike_off(sim, mat, width_m=W, height_m=height_m, seed=seed,
                                             gravity_m_s2=gravity_m_s2, law_over=law_over)
    # a bonded material is the bank: cemented where its settled grains touch (the density is the
    # settled bed's, measured before)
    bonds_made = sim.bond_contacts() if sim.law.bonds and sim.bond_count() == 0 else 0
    p, rr = np.asarray(sim.positions()), np.asarray(sim.radii())
    y_top = float(np.max(p[:, 1] + rr))
    k_n = (law_over or {}).get("k_n", mat.contact.k_n_N_m)
    servo = Servo(sim, -float(rr.max()), W + float(rr.max()), y_top + 1e-9, k_est_N_m=k_n * W / y_top,
                  gain=0.1, v_max_m_s=0.05)
    levels = np.linspace(s0, s1, n_steps + 1)
    rows = []
    for sk in levels:
        ke = 1e-4 * (sk * 2.0 * float(rr.mean())) ** 2 / (2.0 * k_n)   # 1e-4 of a contact's elastic energy, J
        hold = servo_to(sim, servo, sk * W, every=every, tol=0.01, n_ok=40, ke_per_disc_J=ke, max_s=6.0)
        rows.append({"sigma_target_Pa": float(sk), "sigma_Pa": hold["force_N"] / W, "platen_y_m": servo.y,
                     "hold_s": hold["time_s"]})
    y0 = rows[0]["platen_y_m"]
    sig = np.array([r["sigma_Pa"] for r in rows])
    eps = np.array([(y0 - r["platen_y_m"]) / y0 for r in rows])
    fit = linregress(eps, sig)
    tangent = np.diff(sig) / np.diff(eps)
    return {"modulus_Pa": float(fit.slope), "modulus_se_Pa": float(fit.stderr), "r2": float(fit.rvalue ** 2),
            "tangent_moduli_Pa": tangent.tolist(), "sigma_Pa": sig.tolist(), "strain": eps.tolist(),
            "platen_floor_m": y0, "steps": rows, "n_discs": int(sim.n_discs), "seed": seed, "prep": prep,
            "bonds_made": int(bonds_made), "bonds_left": int(sim.bond_count()),
            "dt_s": sim.dt, "simulated_s": float(sim.time), "wall_s": time.perf_counter() - t0}
