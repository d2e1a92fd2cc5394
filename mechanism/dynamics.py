"""Newton-Euler dynamics of the moving links (hoist rope 4, rigging+bucket 5, drag rope 6) as one sparse
linear system (the paper's simultaneous constraint method, Eq. 7), and the boom statics.

Sign convention: F_ij is the force link i exerts on link j, world frame (x toward the bucket, y up), N.
Link 1 is the ground/house (fairlead), 3 the point sheave, 2 the boom.

Rope model (the paper treats ropes as rigid links; here the rope *material* is followed so that the
power balance is exact).  The hoist rope leaves the sheave at the tangent point T = B + r3 n4 and its
material at distance s from T moves with v(s) = (r4' - r3 omega4) e4 + s omega4 n4 (inextensible,
the tangent point T itself slides at -r3 omega4 e4).  Summing m a over the material in the free span
(mass m4 = lambda4 r4) gives the "centre-of-mass acceleration" of Eq. 9 for a sliding rope:
    A4 = (r4'' - r3 alpha4 - r4 omega4^2 / 2) e4 + ((2 r4' - r3 omega4) omega4 + r4 alpha4 / 2) n4
and the moment of m a about T:
    M4 = m4 [ (2 r4' - r3 omega4) omega4 r4 / 2 + alpha4 r4^2 / 3 ]
(r4^2/3 = Eq. 8: m r^2/12 about the COM plus m (r/2)^2 parallel-axis shift). The drag rope from the
fairlead F (a point) is the same with r3 = 0.  The rigging with the bucket is a rigid body whose COM
acceleration is Eq. 9: A5 = a_D + alpha5 k x rho - omega5^2 rho, rho = COM - D.

Unknowns: F34, F54, F65, F16 (2 each), then tau5 (prescribed theta5: the torque link 1 exerts on link 5
to hold the prescribed angle, a pure couple) or alpha5 (free theta5), then r4'', r6'' in motor mode.
Equations: force x, y and moment for links 4, 5, 6 (9 rows); two drum equations in motor mode.

Winch convention (also in docs/MECHANISM.md): the hoist tension is T_h = -F34 . e4, the rope tension at
the point the rope leaves the frictionless sheave (equal to the tension running back to the drum);
the drag tension T_d = -F16 . e6 at the fairlead.  Winch power = tension x haul-in speed of the rope
material at that point: P_h = T_h (r3 omega4 - r4'), P_d = T_d (-r6').  The transverse part of F34
(the sheave's radial reaction) and of F16 act on material that moves along the rope and do no work.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .kinematics import accelerations
from .rigid import rotate

# unknown indices
F34X, F34Y, F54X, F54Y, F65X, F65Y, F16X, F16Y, Q5 = range(9)   # Q5 = tau5 or alpha5
R4DD, R6DD = 9, 10


class NewtonEulerSystem:
    """Sparse pattern built once for a given mode; `solve` refills the values and solves.

    `solver`: "block" (block elimination on the fixed pattern, :meth:`_eliminate`) or "dense"
    (numpy's dense LU of the same matrix)."""

    SOLVERS = ("block", "dense")

    def __init__(self, model, theta5_free: bool, motors: bool, solver: str = "block"):
        if solver not in self.SOLVERS:
            raise ValueError(f"linear solver must be one of {self.SOLVERS} (got {solver!r})")
        self.model = model
        self.free = theta5_free
        self.motors = motors
        self.solver = solver
        self.n = 11 if motors else 9
        n = self.n
        # z = unknown accelerations: alpha5 (free), r4'', r6'' (motors)
        self.zcols = ([Q5] if theta5_free else []) + ([R4DD, R6DD] if motors else [])
        fixed = [
            (0, F34X), (0, F54X), (1, F34Y), (1, F54Y), (2, F54X), (2, F54Y),
            (3, F65X), (3, F54X), (4, F65Y), (4, F54Y), (5, F65X), (5, F65Y), (5, F54X), (5, F54Y),
            (6, F16X), (6, F65X), (7, F16Y), (7, F65Y), (8, F65X), (8, F65Y),
        ]
        if not theta5_free:
            fixed.append((5, Q5))
        if motors:
            fixed += [(9, F34X), (9, F34Y), (10, F16X), (10, F16Y)]
        dense_z = [(r, c) for c in self.zcols for r in range(n)]
        self.pattern = fixed + dense_z
        rows = np.array([p[0] for p in self.pattern])
        cols = np.array([p[1] for p in self.pattern])
        # CSC built once; `perm` maps pattern order -> CSC data order
        order = np.lexsort((rows, cols))
        self.perm = np.empty(len(order), dtype=np.int64)
        self.perm[order] = np.arange(len(order))
        self.A = sp.csc_matrix((np.ones(len(order)), (rows, cols)), shape=(n, n))
        self.A.sort_indices()
        assert self.A.nnz == len(self.pattern), "duplicate entries in the Newton-Euler pattern"
        self._vals = np.zeros(len(self.pattern))
        self.b = np.zeros(n)
        self.n_fixed = len(fixed)
        self._filled = True                    # A and b hold the last assembled values

    # ------------------------------------------------------------------
    def assemble(self, q, known, wrench, motor_forces=(0.0, 0.0)):
        """Fill A and b (kept as floats for the block elimination; A and b are written on demand).
        q: tuple of positions/rates (`FrontEndState.q`); known: (r4dd, r6dd, alpha5) used where not
        unknown. Returns (zbase, zmap, alpha4_0, alpha6_0), from which `solve` recovers the
        accelerations."""
        m = self.model
        r3, r5 = m.sheave_radius_m, m.r5_m
        g = m.gravity_m_s2
        r4, r6, r4d, r6d, th4, th5, th6, om4, om5, om6 = q
        lam4, lam6 = m.cfg.ropes.hoist_mass_per_m_kg_m, m.cfg.ropes.drag_mass_per_m_kg_m
        m4, m6 = lam4 * r4, lam6 * r6
        bk = m.cfg.bucket
        m5, I5 = bk.mass_kg, bk.inertia_kg_m2
        c4, s4, c5, s5, c6, s6 = math.cos(th4), math.sin(th4), math.cos(th5), math.sin(th5), math.cos(th6), math.sin(th6)
        rhox, rhoy = rotate(*bk.com_local_m, c5, s5)            # COM - D, world (m)
        hx, hy = r5 * c5 - rhox, r5 * s5 - rhoy                 # H - COM (m)
        fx, fy = m.fairlead_m
        dx, dy = fx + r6 * c6, fy + r6 * s6                     # drag hitch D
        px, py = dx + rhox, dy + rhoy                           # link-5 COM
        r4dd_k, r6dd_k, al5_k = known

        Mh = m.cfg.motors.hoist.equivalent_mass_kg if self.motors else 0.0
        Md = m.cfg.motors.drag.equivalent_mass_kg if self.motors else 0.0
        al5 = 0.0 if self.free else al5_k
        r4dd = 0.0 if self.motors else r4dd_k
        r6dd = 0.0 if self.motors else r6dd_k
        # Eq. 6 (derived) at the known part of the accelerations
        al4, al6 = accelerations(r3, r4, r5, r6, th4, th5, th6, r4d, 0.0, r6d, om4, om5, om6,
                                 r4dd, 0.0, r6dd, al5)
        # Eq. 9-type accelerations (material of the rope spans; rigid link 5), module docstring
        w4 = (2 * r4d - r3 * om4) * om4
        a4e = r4dd - r3 * al4 - 0.5 * r4 * om4 * om4
        a4n = w4 + 0.5 * r4 * al4
        a6e = r6dd - 0.5 * r6 * om6 * om6
        a6n = 2 * r6d * om6 + 0.5 * r6 * al6
        aDe, aDn = r6dd - r6 * om6 * om6, 2 * r6d * om6 + r6 * al6
        w5s = om5 * om5
        g0 = [-m4 * (a4e * c4 - a4n * s4), -m4 * (a4e * s4 + a4n * c4),
              -m4 * (w4 * r4 / 2 + al4 * r4 * r4 / 3),
              -m5 * (aDe * c6 - aDn * s6 - al5 * rhoy - w5s * rhox),
              -m5 * (aDe * s6 + aDn * c6 + al5 * rhox - w5s * rhoy),
              (-I5 * al5 if self.free else 0.0),
              -m6 * (a6e * c6 - a6n * s6), -m6 * (a6e * s6 + a6n * c6),
              -m6 * (r6d * om6 * r6 + al6 * r6 * r6 / 3)]
        if self.motors:
            g0 += [-Mh * (r4dd - r3 * al4), -Md * r6dd]
        zcols_vals = []
        zmap = []
        if self.free or self.motors:
            # d(row inertial term)/d(alpha4), /d(alpha6): the rows are affine in the accelerations
            p4 = [-m4 * (-r3 * c4 - 0.5 * r4 * s4), -m4 * (-r3 * s4 + 0.5 * r4 * c4), -m4 * r4 * r4 / 3,
                  0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
            p6 = [0.0, 0.0, 0.0, m5 * r6 * s6, -m5 * r6 * c6, 0.0,
                  m6 * 0.5 * r6 * s6, -m6 * 0.5 * r6 * c6, -m6 * r6 * r6 / 3]
            if self.motors:
                p4 += [Mh * r3, 0.0]
                p6 += [0.0, 0.0]
            # J^-1 (Eq. 5 matrix) maps the right-hand side of Eq. 6 to (alpha4, alpha6)
            j11, j21 = -r3 * c4 - r4 * s4, -r3 * s4 + r4 * c4
            j12, j22 = r6 * s6, -r6 * c6
            det = j11 * j22 - j12 * j21

            def sens(vx, vy):
                return (vx * j22 - j12 * vy) / det, (j11 * vy - j21 * vx) / det

            n = self.n
            if self.free:     # z = alpha5: Eq. 6 rhs gains r5 n5 alpha5
                d4, d6 = sens(-r5 * s5, r5 * c5)
                direct = [0.0, 0.0, 0.0, m5 * rhoy, -m5 * rhox, -I5, 0.0, 0.0, 0.0] + ([0.0, 0.0] if self.motors else [])
                zcols_vals.append([direct[i] + p4[i] * d4 + p6[i] * d6 for i in range(n)])
                zmap.append((0, d4, d6))
            if self.motors:   # z = r4'': rhs gains -e4; z = r6'': rhs gains +e6
                d4, d6 = sens(-c4, -s4)
                direct = [-m4 * c4, -m4 * s4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -Mh, 0.0]
                zcols_vals.append([direct[i] + p4[i] * d4 + p6[i] * d6 for i in range(n)])
                zmap.append((1, d4, d6))
                d4, d6 = sens(c6, s6)
                direct = [0.0, 0.0, 0.0, -m5 * c6, -m5 * s6, 0.0, -m6 * c6, -m6 * s6, 0.0, 0.0, -Md]
                zcols_vals.append([direct[i] + p4[i] * d4 + p6[i] * d6 for i in range(n)])
                zmap.append((2, d4, d6))
        zbase = [al5, r4dd, r6dd]
        al4_0, al6_0 = al4, al6

        # moment of the load about the link-5 COM
        ML = wrench.moment_about(px, py)
        damp = m.cfg.rigging.damping_Nm_s_rad * om5 if self.free else 0.0
        fixed_vals = [
            1.0, 1.0, 1.0, 1.0, -r4 * s4, r4 * c4,
            1.0, -1.0, 1.0, -1.0, rhoy, -rhox, hy, -hx,
            1.0, -1.0, 1.0, -1.0, r6 * s6, -r6 * c6,
        ]
        if not self.free:
            fixed_vals.append(1.0)
        if self.motors:
            fixed_vals += [-c4, -s4, -c6, -s6]
        b = [0.0, m4 * g, 0.5 * r4 * m4 * g * c4, -wrench.fx_N, m5 * g - wrench.fy_N,
             -ML + damp + (I5 * al5_k if not self.free else 0.0), 0.0, m6 * g, 0.5 * r6 * m6 * g * c6]
        if self.motors:
            b += [float(motor_forces[0]), float(motor_forces[1])]
        for i in range(self.n):
            b[i] -= g0[i]
        self._last = (fixed_vals, zcols_vals, b, (c4, s4, c6, s6))
        self._filled = False
        return zbase, zmap, al4_0, al6_0

    def _fill(self):
        """Write the last assembled values into the CSC matrix ``A`` and the vector ``b``."""
        if self._filled:
            return
        fixed_vals, zcols_vals, bl, _ = self._last
        vals = self._vals
        vals[: self.n_fixed] = fixed_vals
        k0 = self.n_fixed
        for col in zcols_vals:
            vals[k0:k0 + self.n] = col
            k0 += self.n
        self.A.data[self.perm] = vals
        self.b[:] = bl
        self._filled = True

    def _eliminate(self):
        """Solve the last assembled system by block elimination on its fixed pattern (floats only,
        no sparse factorisation: ~10x cheaper than SuperLU at this size, the same x to rounding).

        With c = b - Z z (Z: the dense columns of the unknown accelerations z, module docstring):
        rows 3, 4 give F65 = c3,4 + F54; rows 2 and 8 (moments of links 4 and 6) then give F54
        from a 2x2 system; rows 0, 1 give F34 = c0,1 - F54 and rows 6, 7 F16 = c6,7 + F65.  The
        remaining rows (5 with free theta5, 9 and 10 with motors) are linear in z: since the F are
        linear in c, F = F(b) - sum_k z_k F(Z_k), and those rows give an m x m system (m <= 3) for
        z.  With theta5 prescribed, row 5 then gives the holding couple tau5 (its coefficient 1)."""
        fixed_vals, zcols, b, (c4, s4, c6, s6) = self._last
        a2x, a2y = fixed_vals[4], fixed_vals[5]          # row 2: -r4 s4, r4 c4
        rhoy, mrhox, hy, mhx = fixed_vals[10:14]          # row 5: rhoy, -rhox, hy, -hx
        a8x, a8y = fixed_vals[18], fixed_vals[19]        # row 8: r6 s6, -r6 c6
        det = a2x * a8y - a2y * a8x
        if det == 0.0:
            raise np.linalg.LinAlgError("Newton-Euler system singular (rope moment rows dependent)")

        def forces(c):
            d8 = c[8] - a8x * c[3] - a8y * c[4]
            f54x = (c[2] * a8y - a2y * d8) / det
            f54y = (a2x * d8 - a8x * c[2]) / det
            f65x, f65y = c[3] + f54x, c[4] + f54y
            return [c[0] - f54x, c[1] - f54y, f54x, f54y, f65x, f65y, c[6] + f65x, c[7] + f65y]

        def row5(f):
            return rhoy * f[4] + mrhox * f[5] + hy * f[2] + mhx * f[3]

        extra = ([5] if self.free else []) + ([9, 10] if self.motors else [])
        lin = {5: row5, 9: lambda f: -c4 * f[0] - s4 * f[1], 10: lambda f: -c6 * f[6] - s6 * f[7]}
        f = forces(b)
        m = len(zcols)
        z = []
        if m:
            fz = [forces(col) for col in zcols]
            M = [[zcols[k][e] - lin[e](fz[k]) for k in range(m)] for e in extra]
            r = [b[e] - lin[e](f) for e in extra]
            z = _small_solve(M, r)
            for k in range(m):
                fk, zk = fz[k], z[k]
                f = [f[i] - zk * fk[i] for i in range(8)]
        x = f + [0.0] * (self.n - 8)
        for k, col_index in enumerate(self.zcols):
            x[col_index] = z[k]
        if not self.free:                                # row 5 holds tau5 with coefficient 1
            c5 = b[5] - sum(z[k] * zcols[k][5] for k in range(m))
            x[Q5] = c5 - row5(f)
        return np.array(x)

    def solve(self, q, known, wrench, motor_forces=(0.0, 0.0)):
        """Assemble and solve; returns (x, accelerations dict)."""
        zbase, zmap, al4, al6 = self.assemble(q, known, wrench, motor_forces)
        if self.solver == "dense":
            x = self.dense_solve()
        else:                      # "block": elimination on the known pattern
            x = self._eliminate()
        z = list(zbase)
        zi = (Q5, R4DD, R6DD)
        for k, d4, d6 in zmap:
            v = float(x[zi[k]])
            z[k] = v
            al4 += d4 * v
            al6 += d6 * v
        acc = {"alpha5": z[0], "r4dd": z[1], "r6dd": z[2], "alpha4": al4, "alpha6": al6}
        return x, acc

    def dense_solve(self):
        """The same system solved densely (for the sparse == dense test)."""
        self._fill()
        return np.linalg.solve(self.A.toarray(), self.b)

    def superlu_solve(self):
        """The same system solved by SuperLU on the CSC pattern, natural column order (the test's
        cross-check of the block elimination)."""
        self._fill()
        return spla.splu(self.A, permc_spec="NATURAL").solve(self.b)


def _small_solve(M, r):
    """Gaussian elimination with partial pivoting of the m x m system M z = r (m <= 3, floats)."""
    m = len(r)
    M = [list(row) + [r[i]] for i, row in enumerate(M)]
    for c in range(m):
        p = max(range(c, m), key=lambda i: abs(M[i][c]))
        if M[p][c] == 0.0:
            raise np.linalg.LinAlgError("Newton-Euler system singular (acceleration rows)")
        M[c], M[p] = M[p], M[c]
        for i in range(c + 1, m):
            f = M[i][c] / M[c][c]
            for j in range(c, m + 1):
                M[i][j] -= f * M[c][j]
    z = [0.0] * m
    for i in range(m - 1, -1, -1):
        z[i] = (M[i][m] - sum(M[i][j] * z[j] for j in range(i + 1, m))) / M[i][i]
    return z


def boom_statics(model, F34, hoist_tension):
    """Boom (link 2) held statically: F12 + F32 + P + W = 0 and the moment about the boom foot = 0.
    The massless frictionless sheave passes the hoist rope: F32 = -F34 + T_h u_lead, u_lead the unit
    vector from the boom point toward the hoist lead (the rope running back to the drum).
    The pendant pulls the boom along u_p (pendant point -> anchor). Returns (F12, F32, P, p)."""
    bx, by = model.boom_point_m
    lx, ly = model.hoist_lead_m
    L = math.hypot(lx - bx, ly - by)
    ux, uy = (lx - bx) / L, (ly - by) / L
    F32x, F32y = -F34[0] + hoist_tension * ux, -F34[1] + hoist_tension * uy
    fx0, fy0 = model.boom_foot_m
    ppx, ppy = model.pendant_point_m
    ax, ay = model.pendant_anchor_m
    Lp = math.hypot(ax - ppx, ay - ppy)
    upx, upy = (ax - ppx) / Lp, (ay - ppy) / Lp
    cx, cy = model.boom_com_m
    Wy = -model.boom_weight_N
    # moment about the boom foot (N m): (B - foot) x F32 + (C - foot) x W + p (Pp - foot) x u_p = 0
    mom = (bx - fx0) * F32y - (by - fy0) * F32x + (cx - fx0) * Wy
    lever = (ppx - fx0) * upy - (ppy - fy0) * upx
    p = -mom / lever
    Px, Py = p * upx, p * upy
    F12x, F12y = -(F32x + Px), -(F32y + Py + Wy)
    return (F12x, F12y), (F32x, F32y), (Px, Py), p


def energy(model, q):
    """Kinetic and potential energy (J) of the material in the two free rope spans and of link 5,
    and the energy inflow rate (W) carried by rope material entering the spans at T and F:
        flux = lambda4 r4' (v_T^2/2 + g y_T) + lambda6 r6' (r6'^2/2 + g y_F),  v_T = r4' - r3 omega4.
    Balance (open system): P_hoist + P_drag + P_hold + P_load = d(KE + PE)/dt - flux."""
    r4, r6, r4d, r6d, th4, th5, th6, om4, om5, om6 = q
    r3, r5, g = model.sheave_radius_m, model.r5_m, model.gravity_m_s2
    lam4, lam6 = model.cfg.ropes.hoist_mass_per_m_kg_m, model.cfg.ropes.drag_mass_per_m_kg_m
    bx, by = model.boom_point_m
    fx, fy = model.fairlead_m
    c4, s4, c5, s5, c6, s6 = math.cos(th4), math.sin(th4), math.cos(th5), math.sin(th5), math.cos(th6), math.sin(th6)
    vT = r4d - r3 * om4
    ke4 = 0.5 * lam4 * (r4 * vT * vT + om4 * om4 * r4 ** 3 / 3)
    yT = by + r3 * c4
    pe4 = lam4 * r4 * g * (yT + 0.5 * r4 * s4)
    ke6 = 0.5 * lam6 * (r6 * r6d * r6d + om6 * om6 * r6 ** 3 / 3)
    pe6 = lam6 * r6 * g * (fy + 0.5 * r6 * s6)
    bk = model.cfg.bucket
    rhox, rhoy = rotate(*bk.com_local_m, c5, s5)            # COM - D, world (m)
    vDx = r6d * c6 - r6 * om6 * s6
    vDy = r6d * s6 + r6 * om6 * c6
    vPx, vPy = vDx - om5 * rhoy, vDy + om5 * rhox
    ke5 = 0.5 * bk.mass_kg * (vPx * vPx + vPy * vPy) + 0.5 * bk.inertia_kg_m2 * om5 * om5
    pe5 = bk.mass_kg * g * (fy + r6 * s6 + rhoy)
    flux = lam4 * r4d * (0.5 * vT * vT + g * yT) + lam6 * r6d * (0.5 * r6d * r6d + g * fy)
    return ke4 + ke6 + ke5, pe4 + pe6 + pe5, flux
