"""Vector-loop kinematics of the front end (Demirel and Frimpong, Eqs. 2-6, 10). Pure functions on floats.

Loop (Eq. 2): R1 + R2 + R3 + R4 - R5 - R6 = 0, with R3 = r3 e(theta4 + pi/2) the sheave radius to the
tangent point, so with C = R1 + R2 = B - F (boom point minus fairlead):
    E(theta4, theta6) = C + r3 n4 + r4 e4 - r5 e5 - r6 e6            (Eq. 10; Eqs. 3-4 are E = 0)
where e_i = (cos theta_i, sin theta_i), n_i = (-sin theta_i, cos theta_i) = de_i/dtheta_i.

Velocity (Eq. 5), from dE/dt = 0:  J [omega4, omega6]^T = -r4' e4 + r5' e5 + r5 omega5 n5 + r6' e6,
    J = [ r4 n4 - r3 e4 | -r6 n6 ]   (the printed matrix of Eq. 5, columns for omega4 and omega6).
Acceleration (Eq. 6, re-derived here from d2E/dt2 = 0; the printed Eq. 6 drops the dot on r6 in the
Coriolis term 2 r6' omega6 and its row layout is garbled):
    J [alpha4, alpha6]^T = -r4'' e4 - 2 r4' omega4 n4 + r4 omega4^2 e4 + r3 omega4^2 n4
                           + r5'' e5 + 2 r5' omega5 n5 + r5 alpha5 n5 - r5 omega5^2 e5
                           + r6'' e6 + 2 r6' omega6 n6 - r6 omega6^2 e6
All lengths in m, angles in rad, rates in rad/s and rad/s^2.
"""
from __future__ import annotations

import math

_cos, _sin = math.cos, math.sin


def closure_error(cx, cy, r3, r4, r5, r6, th4, th5, th6):
    """Eq. 10: the loop residual vector (m) and its norm |E| (m)."""
    c4, s4, c5, s5, c6, s6 = _cos(th4), _sin(th4), _cos(th5), _sin(th5), _cos(th6), _sin(th6)
    ex = cx - r3 * s4 + r4 * c4 - r5 * c5 - r6 * c6
    ey = cy + r3 * c4 + r4 * s4 - r5 * s5 - r6 * s6
    return ex, ey, math.hypot(ex, ey)


def solve_closure(cx, cy, r3, r4, r5, r6, th5, th4, th6, tol=1e-11, max_iter=30):
    """Newton on Eqs. 3-4 for (theta4, theta6) from a nearby guess. Jacobian = J of Eq. 5.
    Returns (theta4, theta6, |E|, iterations); raises RuntimeError if it does not converge."""
    c5, s5 = _cos(th5), _sin(th5)
    for it in range(max_iter):
        c4, s4, c6, s6 = _cos(th4), _sin(th4), _cos(th6), _sin(th6)
        ex = cx - r3 * s4 + r4 * c4 - r5 * c5 - r6 * c6
        ey = cy + r3 * c4 + r4 * s4 - r5 * s5 - r6 * s6
        err = math.hypot(ex, ey)
        if err <= tol:
            return th4, th6, err, it
        # J columns: dE/dtheta4 = r4 n4 - r3 e4, dE/dtheta6 = -r6 n6
        a11, a21 = -r4 * s4 - r3 * c4, r4 * c4 - r3 * s4
        a12, a22 = r6 * s6, -r6 * c6
        det = a11 * a22 - a12 * a21
        if abs(det) < 1e-12 * (r4 + r3) * r6:
            raise RuntimeError("loop closure: singular Jacobian (hoist and drag ropes aligned)")
        d4 = (-ex * a22 + ey * a12) / det
        d6 = (-ey * a11 + ex * a21) / det
        th4 += d4
        th6 += d6
    raise RuntimeError(f"loop closure did not converge (|E| = {err:.3e} m)")


def closure_reachable(model, r4, r6, th5):
    """Whether the loop can close: the hoist hitch H lies on a circle of radius rho = sqrt(r3^2 + r4^2)
    about the boom point B and on a circle of radius r6 about F + R5.  Returns (ok, message)."""
    rho = math.hypot(model.sheave_radius_m, r4)
    bx, by = model.boom_point_m
    fx, fy = model.fairlead_m
    qx, qy = fx + model.r5_m * _cos(th5), fy + model.r5_m * _sin(th5)
    d = math.hypot(bx - qx, by - qy)
    if d > rho + r6:
        return False, (f"ropes too short to close the loop: hoist reach {rho:.3f} m + drag {r6:.3f} m "
                       f"< {d:.3f} m between boom point and fairlead+rigging")
    if d < abs(rho - r6):
        return False, (f"loop cannot close: |hoist reach {rho:.3f} m - drag {r6:.3f} m| > {d:.3f} m")
    return True, ""


def initial_angles(model, r4, r6, th5):
    """Closed-form closure (circle intersection) on the hanging branch (H below the B-(F+R5) line),
    then Newton-polished. Returns (theta4, theta6)."""
    ok, msg = closure_reachable(model, r4, r6, th5)
    if not ok:
        raise ValueError(msg)
    r3, r5 = model.sheave_radius_m, model.r5_m
    rho = math.hypot(r3, r4)
    bx, by = model.boom_point_m
    fx, fy = model.fairlead_m
    qx, qy = fx + r5 * _cos(th5), fy + r5 * _sin(th5)
    dx, dy = qx - bx, qy - by
    d = math.hypot(dx, dy)
    a = (rho * rho - r6 * r6 + d * d) / (2 * d)
    h = math.sqrt(max(rho * rho - a * a, 0.0))
    mx, my = bx + a * dx / d, by + a * dy / d
    cands = [(mx + h * dy / d, my - h * dx / d), (mx - h * dy / d, my + h * dx / d)]
    hx, hy = min(cands, key=lambda p: p[1])
    th4 = math.atan2(hy - by, hx - bx) - math.atan2(r3, r4)
    th6 = math.atan2(hy - r5 * _sin(th5) - fy, hx - r5 * _cos(th5) - fx)
    cx, cy = bx - fx, by - fy
    th4, th6, _, _ = solve_closure(cx, cy, r3, r4, r5, r6, th5, th4, th6)
    return th4, th6


def velocities(r3, r4, r5, r6, th4, th5, th6, r4d, r5d, r6d, om5):
    """Eq. 5: (omega4, omega6) in rad/s by Cramer's rule on the 2x2 system."""
    c4, s4, c5, s5, c6, s6 = _cos(th4), _sin(th4), _cos(th5), _sin(th5), _cos(th6), _sin(th6)
    a11, a21 = -r3 * c4 - r4 * s4, -r3 * s4 + r4 * c4
    a12, a22 = r6 * s6, -r6 * c6
    b1 = -r4d * c4 + r5d * c5 - r5 * s5 * om5 + r6d * c6
    b2 = -r4d * s4 + r5d * s5 + r5 * c5 * om5 + r6d * s6
    det = a11 * a22 - a12 * a21
    return (b1 * a22 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det


def accelerations(r3, r4, r5, r6, th4, th5, th6, r4d, r5d, r6d, om4, om5, om6,
                  r4dd, r5dd, r6dd, al5):
    """Eq. 6 as re-derived in the module docstring: (alpha4, alpha6) in rad/s^2."""
    c4, s4, c5, s5, c6, s6 = _cos(th4), _sin(th4), _cos(th5), _sin(th5), _cos(th6), _sin(th6)
    a11, a21 = -r3 * c4 - r4 * s4, -r3 * s4 + r4 * c4
    a12, a22 = r6 * s6, -r6 * c6
    w4s, w5s, w6s = om4 * om4, om5 * om5, om6 * om6
    b1 = (-r4dd * c4 + 2 * r4d * om4 * s4 + r4 * w4s * c4 - r3 * w4s * s4
          + r5dd * c5 - 2 * r5d * om5 * s5 - r5 * al5 * s5 - r5 * w5s * c5
          + r6dd * c6 - 2 * r6d * om6 * s6 - r6 * w6s * c6)
    b2 = (-r4dd * s4 - 2 * r4d * om4 * c4 + r4 * w4s * s4 + r3 * w4s * c4
          + r5dd * s5 + 2 * r5d * om5 * c5 + r5 * al5 * c5 - r5 * w5s * s5
          + r6dd * s6 + 2 * r6d * om6 * c6 - r6 * w6s * s6)
    det = a11 * a22 - a12 * a21
    return (b1 * a22 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det


def accelerations_printed_eq6(r3, r4, r5, r6, th4, th5, th6, r4d, r5d, r6d, om4, om5, om6,
                              r4dd, r5dd, r6dd, al5):
    """Eq. 6 exactly as printed (2 r6 c6 omega6 without the dot on r6): kept only so a test can
    show that the printed form disagrees with finite differences while the derived one agrees."""
    c4, s4, c5, s5, c6, s6 = _cos(th4), _sin(th4), _cos(th5), _sin(th5), _cos(th6), _sin(th6)
    a11, a21 = -r3 * c4 - r4 * s4, -r3 * s4 + r4 * c4
    a12, a22 = r6 * s6, -r6 * c6
    w4s, w5s, w6s = om4 * om4, om5 * om5, om6 * om6
    b1 = (-r3 * s4 * w4s - r4dd * c4 + 2 * r4d * s4 * om4 + r4 * c4 * w4s + r5dd * c5
          - 2 * r5d * s5 * om5 - r5 * c5 * w5s - r5 * s5 * al5 + r6dd * c6
          - 2 * r6d * s6 * om6 - r6 * c6 * w6s)
    b2 = (r3 * c4 * w4s - r4dd * s4 - 2 * r4d * c4 * om4 + r4 * s4 * w4s + r5dd * s5
          + 2 * r5d * c5 * om5 - r5 * s5 * w5s + r5 * c5 * al5 + r6dd * s6
          + 2 * r6 * c6 * om6 - r6 * s6 * w6s)
    det = a11 * a22 - a12 * a21
    return (b1 * a22 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det
