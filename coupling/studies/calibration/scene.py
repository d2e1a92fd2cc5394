"""Scene pieces shared by the calibration tests (and by the validation heaps of
:mod:`coupling.studies.validation.granular`), written only against the public ``taichi_dem`` API.

Frames: world x to the right, y up, SI; discs 1 m thick (forces per metre of depth).
"""
from __future__ import annotations

import math

import numpy as np

from coupling.core.material import MaterialSpec


def td():
    import taichi_dem as td_
    return td_


def rough_floor(sim, x0: float, x1: float, r_mean: float) -> None:
    """A sawtooth of static segments (teeth r_mean high, 2 r_mean apart) standing in for the usual
    base layer of glued particles: without it the bottom discs roll away and no heap forms."""
    pitch, h = 2.0 * r_mean, r_mean
    xs = np.arange(x0, x1 + 1e-12, pitch)
    for a, b in zip(xs[:-1], xs[1:]):
        m = 0.5 * (a + b)
        sim.add_segment((float(a), 0.0), (float(m), h))
        sim.add_segment((float(m), h), (float(b), 0.0))


def sawtooth(x0: float, x1: float, pitch: float, height: float) -> np.ndarray:
    """Vertices (N, 2) of a sawtooth polyline along y = 0 from x0 to x1: valleys every ``pitch`` [m],
    tips ``height`` [m] above (below, if negative) them halfway between."""
    n = max(1, int(round((x1 - x0) / pitch)))
    xs = np.linspace(x0, x1, 2 * n + 1)
    ys = np.zeros_like(xs)
    ys[1::2] = height
    return np.c_[xs, ys]


def lift(sim, body, x: float, y_to: float, speed_m_s: float, park_y: float, chunk_s: float = 0.01) -> None:
    """Lift a kinematic ``body`` along +y from y = 0 at ``speed_m_s`` until it passes ``y_to`` [m]
    (pose and velocity set every ``chunk_s``), then park it at ``park_y`` out of reach."""
    y = 0.0
    while y < y_to:
        body.set_pose(x, y, 0.0, vx=0.0, vy=speed_m_s, omega=0.0)
        sim.advance(chunk_s)
        y += speed_m_s * chunk_s
    body.set_pose(x, park_y, 0.0)


def _clump_geometry(mat: MaterialSpec) -> dict:
    """``taichi_dem.clump_geometry`` of the material's template, in units of the particle radius."""
    return td().clump_geometry(np.asarray(mat.shape.member_rows, float))


def particle_extent(mat: MaterialSpec) -> float:
    """Radius of the circle about the particle's centre of mass that holds all of it, in units of the
    particle radius: 1 for a disc; for a clump max |d_k - G| + r_k about the union's area
    centroid G (where ``add_clumps`` places the clump's centre)."""
    return 1.0 if mat.shape.kind == "disc" else _clump_geometry(mat)["extent_m"]


def extent_fill_fraction(mat: MaterialSpec) -> float:
    """The particle's area over that of its bounding circle (:func:`particle_extent`): 1 for a disc,
    A_union / (pi R^2) for a clump (0.63 for two discs of 0.75 r, 0.8 r apart)."""
    if mat.shape.kind == "disc":
        return 1.0
    g = _clump_geometry(mat)
    return g["area_m2"] / (math.pi * g["extent_m"] ** 2)


# A jittered lattice of discs (fill_bed) compacts to about this fraction of its height when settled
# or consolidated: the factor the disc boxes have always been filled with (with the clump correction
# below, the tiny shear box of two-disc clumps at 20 kPa consolidates at 0.150 m of the 0.16 m it aims at).
LATTICE_COMPACTION = 0.72


def lattice_height(mat: MaterialSpec, height_m: float) -> float:
    """Height [m] of the loose lattice that compacts to about ``height_m``: height / (0.72 f), with
    f = :func:`extent_fill_fraction` (the lattice spaces particles by their bounding circles, so a
    clump lattice holds f times the solid per area of a disc lattice)."""
    return float(height_m) / (LATTICE_COMPACTION * extent_fill_fraction(mat))


def fill_bed(mat: MaterialSpec, xmin: float, ymin: float, xmax: float, ymax: float, seed: int,
             gap: float = 0.02):
    """Centres (N, 2) and bounding radii (N,) [m] of the material's particles, sizes uniform in
    r (1 +- spread), on a jittered hexagonal lattice in the box (``taichi_dem.fill_region``); a
    clump's bounding radius is its size times :func:`particle_extent`."""
    r, s = mat.bed.radius_m * particle_extent(mat), mat.bed.radius_spread
    return td().fill_region(xmin, ymin, xmax, ymax, r * (1.0 - s), radius_max=r * (1.0 + s),
                            jitter=1.0, gap=gap, seed=seed)


def add_particles(sim, mat: MaterialSpec, x, r, seed: int = 0, angle=None) -> None:
    """Add the material's particles at centres x with bounding radii r from :func:`fill_bed`: discs,
    or clumps of the ``shape.members`` template (its offsets times ``shape.spacing``, in units of the particle radius) scaled by
    r / (extent radius_m), at the given angles [rad] or random ones (``seed``), through
    ``Simulation.add_clumps``."""
    rho = mat.contact.solid_density_kg_m3
    if mat.shape.kind == "disc":
        sim.add_discs(x=x, radius=r, density=np.full(len(r), rho))
        return
    r0 = mat.bed.radius_m
    members = np.asarray(mat.shape.member_rows, float) * r0
    if angle is None:
        angle = np.random.default_rng(seed + 7919).uniform(0.0, 2.0 * math.pi, len(r))
    sim.add_clumps(x=x, members=members, density=rho, angle=angle, scale=np.asarray(r) / (particle_extent(mat) * r0))


def fit_flanks(xc: np.ndarray, top: np.ndarray, lo: float = 0.15, hi: float = 0.85,
               base: float = 0.0) -> dict:
    """Straight-line fits to the two flanks of a heap's surface profile ``top(xc)`` [m].

    The peak is the highest bin; the left flank is the bins left of it, the right flank those
    right of it, each kept between ``lo`` and ``hi`` of the heap height above ``base``.  Angle of a
    flank = atan(|slope|) [deg] of a least-squares line (np.polyfit); a flank with fewer than three
    bins in the band gets NaN and a note.  Returns left/right/mean angles, fits, bins used, rms."""
    ok = np.isfinite(top)
    if not ok.any():                     # nothing on the floor (a hopper that jammed at once)
        none = {"angle_deg": float("nan"), "bins": 0, "note": "no disc on the floor"}
        return {"height_m": 0.0, "peak_x_m": float("nan"), "left": dict(none), "right": dict(none),
                "mean_deg": float("nan")}
    h = top - base
    hmax = float(np.nanmax(h[ok]))
    ipk = int(np.nanargmax(np.where(ok, h, -np.inf)))
    band = ok & (h > lo * hmax) & (h < hi * hmax)
    out = {"height_m": hmax, "peak_x_m": float(xc[ipk])}
    angles = []
    for side, sel in (("left", band & (np.arange(len(xc)) < ipk)), ("right", band & (np.arange(len(xc)) > ipk))):
        n = int(sel.sum())
        if n < 3:
            out[side] = {"angle_deg": float("nan"), "bins": n, "note": f"only {n} bins in the band"}
            continue
        c = np.polyfit(xc[sel], top[sel], 1)
        res = top[sel] - np.polyval(c, xc[sel])
        ang = math.degrees(math.atan(abs(c[0])))
        angles.append(ang)
        out[side] = {"angle_deg": ang, "slope": float(c[0]), "intercept_m": float(c[1]), "bins": n,
                     "rms_m": float(np.sqrt(np.mean(res ** 2))), "x_range_m": [float(xc[sel].min()), float(xc[sel].max())]}
    out["mean_deg"] = float(np.mean(angles)) if len(angles) == 2 else float("nan")
    return out


def inertial_number(shear_rate_1_s: float, d_m: float, rho_kg_m3: float, p_Pa: float) -> float:
    """I = gamma_dot d sqrt(rho_s / p) (GDR MiDi, Eur. Phys. J. E 14, 341, 2004, Sec. 2; da Cruz et
    al., PRE 72, 021309, 2005, Eq. 1): quasi-static for I below about 1e-3."""
    return float(shear_rate_1_s * d_m * math.sqrt(rho_kg_m3 / p_Pa))


class Servo:
    """A kinematic platen (a horizontal segment from x0 to x1 at height y, or with ``teeth_m`` > 0 a
    sawtooth of teeth that high pointing down, so that it grips the sample without wall friction) held at a target force
    along y by a proportional servo: each update moves it by dy = gain (F - F_target) / k_est,
    at most v_max dt_update, with k_est an estimate of the sample's stiffness [N/m] (an
    overestimate keeps it stable: the loop gain is gain x k_true / k_est).  F is the
    force the discs exert on the platen along +y [N per m of depth]."""

    def __init__(self, sim, x0: float, x1: float, y: float, k_est_N_m: float, gain: float = 0.05,
                 v_max_m_s: float = 0.1, teeth_m: float = 0.0):
        if teeth_m > 0.0:                               # a sawtooth face, teeth pointing down
            v = sawtooth(x0, x1, 2.0 * teeth_m, -teeth_m)
        else:
            v = np.array([[x0, 0.0], [x1, 0.0]])
        self.body = sim.add_body(vertices=v, segments=np.c_[np.arange(len(v) - 1), np.arange(1, len(v))],
                                 tags=["platen"] * (len(v) - 1))
        self.y, self.k_est, self.gain, self.v_max = float(y), float(k_est_N_m), float(gain), float(v_max_m_s)
        self.body.set_pose(0.0, self.y, 0.0)

    def force(self) -> np.ndarray:
        return self.body.force()

    def update(self, target_N: float, dt_s: float) -> float:
        """Move toward the target; returns the force error F - F_target before the move [N]."""
        f = float(self.body.force()[1])
        err = f - target_N
        dy = self.gain * err / self.k_est
        lim = self.v_max * dt_s
        dy = min(max(dy, -lim), lim)
        if f == 0.0 and target_N > 0.0:
            # touching nothing (a cohesive fill draws together, away from the platen): close the gap
            # at v_max, not at the gain's pace (gain x target / k_est per update)
            dy = -lim
        self.y += dy
        # the pose moves in small jumps with zero velocity: a velocity would add a dashpot force
        # that flips with the direction of the correction and locks the servo in a two-cycle
        self.body.set_pose(0.0, self.y, 0.0)
        return err


def servo_to(sim, servo: Servo, target_N: float, *, every: int, tol: float = 0.01, n_ok: int = 50,
             ke_per_disc_J: float | None = None, max_s: float = 5.0) -> dict:
    """Run the servo until the platen force stays within ``tol`` x target for ``n_ok`` updates (and,
    if given, the kinetic energy per disc is below ``ke_per_disc_J`` [J]).  RuntimeError after
    ``max_s`` [s].  Returns the time taken [s], the steps and the mean force of the last n_ok updates [N]."""
    h = every * sim.dt
    t, steps, ok, hist = 0.0, 0, 0, []
    while True:
        err = servo.update(target_N, h)
        sim.step(every)
        steps += every
        t += h
        ok = ok + 1 if abs(err) < tol * target_N else 0
        hist.append(err + target_N)
        if ok >= n_ok and (ke_per_disc_J is None or sim.kinetic_energy() / sim.n_discs < ke_per_disc_J):
            return {"time_s": t, "steps": steps, "force_N": float(np.mean(hist[-n_ok:]))}
        if t > max_s:
            raise RuntimeError(f"servo: the platen force did not hold {target_N:.4g} N within {tol:.0%} in "
                               f"{max_s} s (last error {err:.3g} N)")
