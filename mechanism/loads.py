"""Loads on the bucket, each a `mechanism.rigid.Wrench` (the type handed to the stepper): the McKyes
fundamental earthmoving equation (pure function, reused by coupling for DEM comparisons), an analytic
cutting-and-filling load for standalone runs, and a CSV time-series load.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from .rigid import Wrench


@dataclass(frozen=True)
class McKyesResult:
    force_N: float        # resultant soil force on the blade, per the whole width
    horizontal_N: float   # F sin(beta + delta): resists the blade's forward motion
    vertical_N: float     # F cos(beta + delta): pulls the blade down into the soil when > 0
    rho_rad: float        # failure-plane angle that minimises F
    N_gamma: float
    N_c: float
    N_q: float
    N_a: float


def _mckyes_factors(beta, rho, phi, delta):
    """McKyes (1985, Soil Cutting and Tillage, ch. 4) / Reece (1964) N-factors for a flat blade."""
    cot = lambda a: math.cos(a) / math.sin(a)
    D = math.cos(beta + delta) + math.sin(beta + delta) * cot(rho + phi)
    ng = (cot(beta) + cot(rho)) / (2.0 * D)
    nc = (1.0 + cot(rho) * cot(rho + phi)) / D
    nq = (cot(beta) + cot(rho)) / D
    na = (1.0 - cot(beta) * cot(rho + phi)) / D
    return D, ng, nc, nq, na


def mckyes_cutting_force(width_m, depth_m, rake_rad, unit_weight_N_m3, cohesion_Pa, adhesion_Pa,
                         surcharge_Pa, phi_rad, delta_rad, rho_rad=None) -> McKyesResult:
    """Fundamental earthmoving equation (McKyes 1985; Reece 1964):
        F = w (gamma d^2 N_gamma + c d N_c + q d N_q + c_a d N_a)     [N]
        D = cos(beta + delta) + sin(beta + delta) cot(rho + phi)
        N_gamma = (cot beta + cot rho) / (2 D),  N_c = (1 + cot rho cot(rho + phi)) / D,
        N_q = (cot beta + cot rho) / D,          N_a = (1 - cot beta cot(rho + phi)) / D,
    w blade width (m), d depth (m), beta rake angle from the horizontal, phi internal friction,
    delta soil-tool friction, gamma soil unit weight (N/m^3), c cohesion, c_a adhesion, q surcharge (Pa).
    The failure-plane angle rho minimises F unless given.  Horizontal F sin(beta+delta),
    vertical F cos(beta+delta)."""
    if width_m < 0 or depth_m < 0:
        raise ValueError("width_m and depth_m must be >= 0")
    if not (0 < rake_rad < math.pi) or not (0 < phi_rad < math.pi / 2) or not (0 <= delta_rad < math.pi / 2):
        raise ValueError("need 0 < rake < pi, 0 < phi < pi/2, 0 <= delta < pi/2 (radians)")

    def force(rho):
        D, ng, nc, nq, na = _mckyes_factors(rake_rad, rho, phi_rad, delta_rad)
        if D <= 0:
            return math.inf
        f = width_m * (unit_weight_N_m3 * depth_m ** 2 * ng + cohesion_Pa * depth_m * nc
                       + surcharge_Pa * depth_m * nq + adhesion_Pa * depth_m * na)
        return f if f >= 0 else math.inf

    if rho_rad is None:
        hi = min(math.pi / 2, math.pi - phi_rad) - 1e-4
        grid = np.linspace(1e-3, hi, 91)
        vals = [force(r) if depth_m > 0 else force_unit(r, rake_rad, phi_rad, delta_rad) for r in grid]
        k = int(np.argmin(vals))
        a, b = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
        obj = force if depth_m > 0 else (lambda r: force_unit(r, rake_rad, phi_rad, delta_rad))
        res = minimize_scalar(obj, bounds=(a, b), method="bounded", options={"xatol": 1e-10})
        rho_rad = float(res.x)
    D, ng, nc, nq, na = _mckyes_factors(rake_rad, rho_rad, phi_rad, delta_rad)
    f = force(rho_rad) if depth_m > 0 else 0.0
    return McKyesResult(f, f * math.sin(rake_rad + delta_rad), f * math.cos(rake_rad + delta_rad),
                        rho_rad, ng, nc, nq, na)


def force_unit(rho, beta, phi, delta):
    """N_gamma alone (used to pick rho at zero depth, where every term vanishes)."""
    D, ng, *_ = _mckyes_factors(beta, rho, phi, delta)
    return ng if D > 0 and ng > 0 else math.inf


def rankine_passive_force(width_m, depth_m, unit_weight_N_m3, phi_rad):
    """Rankine passive thrust on a smooth vertical wall: 0.5 gamma d^2 K_p w,
    K_p = (1 + sin phi) / (1 - sin phi)  [N]."""
    kp = (1 + math.sin(phi_rad)) / (1 - math.sin(phi_rad))
    return 0.5 * unit_weight_N_m3 * depth_m ** 2 * kp * width_m


class AnalyticCuttingLoad:
    """Standalone load: McKyes cutting resistance at the teeth plus the payload weight.

    Depth d = max(0, ground_y - y_teeth). The cutting force opposes the teeth's horizontal motion and
    pulls them down (McKyes vertical component), applied at the teeth. While the teeth are below
    ground and the bucket moves toward the machine, the swept bank volume w d |vx| dt fills the
    bucket up to fill_factor x rated volume; its weight (bank density x g) acts at the bucket COM.
    The depth of cut is capped at max_cut_depth_m; deeper, the bank bears the bucket through a
    spring-dashpot at the teeth (k (d - d_max) - c v_y, upward), standing in for the bucket sole.
    Payload inertia is not modelled (stated in docs/MECHANISM.md)."""

    def __init__(self, model):
        self.model = model
        c = model.cfg.load
        self.c = c
        self.width = model.cfg.bucket.inner_width_m
        self.cap_m3 = model.cfg.bucket.rated_volume_m3 * c.fill_factor
        self.payload_m3 = 0.0
        self.beta = math.radians(c.rake_angle_deg)
        self.phi = math.radians(c.friction_angle_deg)
        self.delta = math.radians(c.soil_tool_friction_deg)

    def wrench(self, teeth_xy, teeth_vx, com_xy, dt, teeth_vy=0.0):
        """Wrench for the coming step; updates the payload volume."""
        c = self.c
        pen = max(0.0, c.ground_y_m - teeth_xy[1])
        depth = min(pen, c.max_cut_depth_m)
        fx = fy = 0.0
        if pen > c.max_cut_depth_m:
            fy += max(0.0, c.bearing_stiffness_N_m * (pen - c.max_cut_depth_m) - c.bearing_damping_N_s_m * teeth_vy)
        if depth > 0.0:
            r = mckyes_cutting_force(self.width, depth, self.beta, c.soil_unit_weight_N_m3,
                                     c.cohesion_Pa, c.adhesion_Pa, c.surcharge_Pa, self.phi, self.delta)
            # resists horizontal motion; tanh regularises the sign at rest (0.05 m/s scale)
            fx = -math.tanh(teeth_vx / 0.05) * r.horizontal_N
            fy -= r.vertical_N
            if teeth_vx < 0:
                self.payload_m3 = min(self.cap_m3, self.payload_m3 + self.width * depth * (-teeth_vx) * dt)
        w = -c.bank_density_kg_m3 * self.payload_m3 * self.model.gravity_m_s2 if c.payload_weight else 0.0
        # move the payload weight from the COM to the teeth point as force + couple
        m = (com_xy[0] - teeth_xy[0]) * w
        return Wrench(fx, fy + w, m, about_m=(float(teeth_xy[0]), float(teeth_xy[1])))


class CsvLoad:
    """Load from a CSV with columns t_s, load_fx_N, load_fy_N, load_moment_Nm (moment about the bucket-
    frame origin), linearly interpolated in time and held at the ends."""

    def __init__(self, path):
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
        need = ("t_s", "load_fx_N", "load_fy_N", "load_moment_Nm")
        if not rows or any(k not in rows[0] for k in need):
            raise ValueError(f"load.csv_path: {path} needs columns {need}")
        self.t = np.array([float(r["t_s"]) for r in rows])
        self.cols = {k: np.array([float(r[k]) for r in rows]) for k in need[1:]}

    def wrench(self, t, origin_xy):
        v = {k: float(np.interp(t, self.t, a)) for k, a in self.cols.items()}
        return Wrench(v["load_fx_N"], v["load_fy_N"], v["load_moment_Nm"],
                      about_m=(float(origin_xy[0]), float(origin_xy[1])))
