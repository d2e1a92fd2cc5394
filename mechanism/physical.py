"""The physical front end: the bucket and its rigging as one rigid body hanging on elastic,
tension-only hoist and drag ropes (and an optional dump rope), the ropes reeled by winch drums
driven by the motor registry (`mechanism.motors`).  Issue 14, Build item 1.  It stands beside the
paper's vector-loop model (`mechanism.stepper`), which stays as it is for the paper's reproduction.

Degrees of freedom (world frame of `mechanism`, SI, radians, + CCW):
- the body: its centre of mass C = (x, y) and pitch phi (the angle of the bucket frame); 3 DOF;
- each drum: the free (unstretched) rope length L from the drum to the hitch, reeled at the haul-in
  speed v = -dL/dt (m/s, + = rope wound on), with the drum and motor inertia referred to the rope as
  an equivalent mass M (kg):  M dv/dt = F_motor(u, v) - T   (motors.py's drum law).
The rope spans are massless (their ~10 % of the bucket mass is left out; see docs/MECHANISM.md).

Rope geometry (the geometric length from the drum to the hitch, m):
- hoist: lead + tangent + arc.  The rope comes from the drum (unstretched lead `lead_length_m`, a
  constant) over the point sheave (centre B = boom point, radius r3) and leaves it tangentially at
  T toward the hoist hitch H.  With d = H - B, |d| = D, the tangent length is l = sqrt(D^2 - r3^2)
  and the rope direction theta4 = atan2(d) - atan2(r3, l) (the tangent point on the far side,
  T = B + r3 n4: kinematics.initial_angles' construction); the arc wrapped on the sheave, from the
  lead's tangent point, is r3 * (theta_lead - pi - theta4) (mod 2 pi).  Its gradient with respect
  to H is the unit vector e4 from T to H (d(l - r3 theta4)/dH = (l d^ - r3 psi^)/D = e4), so the
  rope pulls H with -T e4, the same direction the paper's model gives the hoist rope force.
- drag: lead + |D - F|, F the fairlead (a point, as in the paper's model); pulls D with -T g,
  g = (D - F)/|D - F|.
- dump (optional): a tension-only elastic link of unstretched length `length_m` between a lip point
  Lp of the body and the point P = H + a f on the hoist side, a = `hoist_offset_m` above the hoist
  hitch on the line toward the boom point, f = (B - H)/|B - H|.  Simplification (the real dump rope
  runs from the drag chains over a dump block hung from the hoist chains to the bucket arch): the
  block is taken as riding the hoist line at a fixed height above the hitch and the drag-chain end
  is folded into the body, so the link limits how far the lip can drop below the hoist side; it goes
  slack when the drag pull lifts the lip and tight when the bucket tips nose-down.  P moves with H and
  f, so the link is conservative: its length l = |P - Lp| has the gradient w = u - (a / |B - H|)
  (u - (u . f) f) at H and -u at Lp (u = (P - Lp)/l), and it pulls H with -T w and Lp with +T u.
Tensions follow `mechanism.ropes.tension` (tension-only, damped, clipped at zero).

Integration: semi-implicit (symplectic) Euler, v(n+1) = v(n) + a(q(n), v(n)) dt, then
q(n+1) = q(n) + v(n+1) dt, for the body and both drums.  Stable bound (`stable_dt_s`): the highest
axial frequency omega_max^2 <= sum_i k_i lambda_i (the largest eigenvalue of M^-1 K with
K = sum k_i g_i g_i^T is at most sum k_i g_i^T M^-1 g_i), k_i = EA_i / L_min,i and, for a rope
between a drum and a hitch at r from C, lambda = 1/M_drum + 1/m + |r|^2/I (N/m, kg); then
dt <= fraction * W(zeta)/omega_max with W from `ropes.symplectic_euler_limit` (fraction 0.2 by
default, config `stability_fraction`, zeta = omega_max * eta_max / 2).

The energy ledger (state fields, J): motor work on each rope, rope damping dissipation, work done
*by* the external wrench on the body, and the reeling term of `mechanism.ropes`; then over any run
    W_hoist + W_drag = d(KE_body + PE_body + E_ropes + KE_drums) + D - W_external - W_reeling
(`energies`), to O(dt) (the powers are integrated with the velocity average of each step).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple


from .dynamics import boom_statics
from .model import ConfigError, FrontEndModel, read_config_mapping
from .motors import Winch
from .physical_config import PhysicalCfg, validate_physical
from .rigid import ZERO_WRENCH, Pose, Wrench, rotate
from .ropes import dissipation_rate, elastic_energy, reeling_power, tension

_TWO_PI = 2.0 * math.pi
_new_tuple = tuple.__new__     # a NamedTuple from a tuple without NamedTuple.__new__'s Python frame


# --------------------------------------------------------------------------- state
class PhysicalState(NamedTuple):
    """Evolving state (SI, radians); the energy integrals (J) are accumulated by `step`."""

    t_s: float
    com_x_m: float
    com_y_m: float
    pitch_rad: float
    com_vx_m_s: float
    com_vy_m_s: float
    omega_rad_s: float
    hoist_free_m: float          # unstretched rope, drum to hitch
    drag_free_m: float
    hoist_speed_m_s: float       # haul-in positive
    drag_speed_m_s: float
    hoist_motor_work_J: float = 0.0
    drag_motor_work_J: float = 0.0
    damping_J: float = 0.0       # dissipated in the ropes
    external_work_J: float = 0.0  # done by the external wrench on the body
    reeling_J: float = 0.0       # integral of ropes.reeling_power
    n_steps: int = 0
    junction_x_m: float = 0.0    # drag-chain junction J (only with `physical.drag_chain`; else unused, 0)
    junction_y_m: float = 0.0
    junction_vx_m_s: float = 0.0
    junction_vy_m_s: float = 0.0
    spreader_x_m: float = 0.0    # hoist spreader and dump block S (only with `physical.hoist_chain`)
    spreader_y_m: float = 0.0
    spreader_vx_m_s: float = 0.0
    spreader_vy_m_s: float = 0.0

    def to_dict(self) -> dict:
        return dict(self._asdict())

    @classmethod
    def from_dict(cls, d: dict) -> "PhysicalState":
        unknown = set(d) - set(cls._fields)
        if unknown:
            raise ValueError(f"PhysicalState.from_dict: unknown keys {sorted(unknown)}")
        return cls(**{k: (int(v) if k == "n_steps" else float(v)) for k, v in d.items()})


class Powers(NamedTuple):
    """Drive powers (W) over a step: motor force x haul-in speed (the coupling port's pair)."""

    hoist_power_W: float
    drag_power_W: float


PHYSICAL_COLUMNS = [
    "t_s", "bucket_x_m", "bucket_y_m", "bucket_pitch_rad", "bucket_vx_m_s", "bucket_vy_m_s",
    "bucket_omega_rad_s", "com_x_m", "com_y_m", "com_ax_m_s2", "com_ay_m_s2", "alpha_rad_s2",
    "hoist_free_length_m", "drag_free_length_m", "hoist_stretch_m", "drag_stretch_m", "dump_stretch_m",
    "hoist_slack", "drag_slack", "dump_slack", "hoist_tension_N", "drag_tension_N", "dump_tension_N",
    "drag_chain_tension_N", "drag_chain_slack", "junction_x_m", "junction_y_m",
    "hoist_chain_tension_N", "hoist_chain_slack", "spreader_x_m", "spreader_y_m",
    "hoist_winch_speed_m_s", "drag_winch_speed_m_s", "hoist_command", "drag_command",
    "hoist_motor_force_N", "drag_motor_force_N", "hoist_power_W", "drag_power_W",
    "theta4_rad", "theta6_rad", "load_fx_N", "load_fy_N", "load_moment_Nm",
    "F12x_N", "F12y_N", "F32x_N", "F32y_N", "pendant_x_N", "pendant_y_N", "pendant_tension_N",
    "F34x_N", "F34y_N", "F16x_N", "F16y_N",
    "bucket_kinetic_J", "bucket_potential_J", "rope_elastic_J", "drum_kinetic_J",
    "hoist_motor_work_J", "drag_motor_work_J", "rope_damping_J", "external_work_J", "rope_reeling_J",
]


# --------------------------------------------------------------------------- model
def hoist_span(bx, by, r3, theta_lead, hx, hy):
    """Hoist rope from the sheave (centre (bx, by), radius r3) to the hitch (hx, hy), module
    docstring: (tangent + arc length (m), e4x, e4y, theta4 (rad)); e4 = d(length)/dH."""
    dx, dy = hx - bx, hy - by
    d2 = dx * dx + dy * dy
    l2 = d2 - r3 * r3
    if l2 <= 0.0:
        raise RuntimeError("physical: the hoist hitch is inside the point sheave")
    l = math.sqrt(l2)
    ex, ey = (l * dx + r3 * dy) / d2, (l * dy - r3 * dx) / d2     # (l d^ - r3 psi^)/D, unit
    th4 = math.atan2(ey, ex)
    arc = (theta_lead - math.pi - th4) % _TWO_PI
    return l + r3 * arc, ex, ey, th4


def chain_link(chain, nx, ny, nvx, nvy, hx, hy, hvx, hvy):
    """A chain from a rigging node N (position, velocity) to its hitch H on the body, as a
    tension-only link (`ropes.tension`) of the constants `chain` = (EA (N), eta (s), l0 (m), m_node):
    (tension (N), stretch (m), unit vector from H toward N, dissipation rate (W))."""
    EA, eta, l0 = chain[0], chain[1], chain[2]
    ux, uy = nx - hx, ny - hy
    lc = math.sqrt(ux * ux + uy * uy)
    ux, uy = ux / lc, uy / lc
    st = lc - l0
    rate = ux * (nvx - hvx) + uy * (nvy - hvy)
    T = tension(EA, l0, st, rate, eta)
    return T, st, ux, uy, dissipation_rate(EA, l0, st, rate, T)


@dataclass(frozen=True)
class PhysicalModel:
    """Frozen physical front end: `front` (the geometry, boom and pendant of `mechanism.model`) and
    the validated `physical` section, with its constants resolved once."""

    front: FrontEndModel
    cfg: PhysicalCfg
    hoist_winch: Winch
    drag_winch: Winch
    theta_lead_rad: float        # direction the hoist rope leaves the sheave toward the drum (tangent)
    dt_max_s: float              # stable bound for the configured ropes (module docstring)
    omega_max_rad_s: float

    # ------------------------------------------------------------ constants
    @property
    def gravity_m_s2(self) -> float:
        return self.front.gravity_m_s2

    def _k(self):
        """Constants read by every step, as one tuple (the model is frozen: cached)."""
        k = self.__dict__.get("_kc")
        if k is None:
            c, b = self.cfg, self.cfg.body
            cx, cy = b.com_local_m
            dp = c.dump_rope
            k = (b.mass_kg, b.inertia_kg_m2, self.gravity_m_s2,
                 b.hoist_hitch_local_m[0] - cx, b.hoist_hitch_local_m[1] - cy,
                 b.drag_hitch_local_m[0] - cx, b.drag_hitch_local_m[1] - cy,
                 *self.front.boom_point_m, self.front.sheave_radius_m, self.theta_lead_rad,
                 *self.front.fairlead_m,
                 c.hoist_rope.EA_N, c.hoist_rope.damping_time_s, c.hoist_rope.lead_length_m,
                 c.drag_rope.EA_N, c.drag_rope.damping_time_s, c.drag_rope.lead_length_m,
                 c.hoist_winch.equivalent_mass_kg, c.drag_winch.equivalent_mass_kg,
                 None if dp is None else (dp.EA_N, dp.damping_time_s, dp.length_m, dp.hoist_offset_m or 0.0,
                                          dp.lip_local_m[0] - cx, dp.lip_local_m[1] - cy),
                 None if c.drag_chain is None else (c.drag_chain.EA_N, c.drag_chain.damping_time_s,
                                                    c.drag_chain.length_m, c.drag_chain.mass_kg),
                 None if c.hoist_chain is None else (c.hoist_chain.EA_N, c.hoist_chain.damping_time_s,
                                                     c.hoist_chain.length_m, c.hoist_chain.mass_kg))
            object.__setattr__(self, "_kc", k)
        return k

    # ------------------------------------------------------------ kinematics
    def pose(self, state: PhysicalState) -> Pose:
        """The bucket frame's pose (origin, pitch and rates), world frame."""
        cx, cy = self.cfg.body.com_local_m
        c, s = math.cos(state.pitch_rad), math.sin(state.pitch_rad)
        rx, ry = rotate(-cx, -cy, c, s)              # origin - COM, world
        w = state.omega_rad_s
        return Pose(state.com_x_m + rx, state.com_y_m + ry, state.pitch_rad,
                    state.com_vx_m_s - w * ry, state.com_vy_m_s + w * rx, w)

    def world_point(self, state: PhysicalState, local_xy) -> tuple[float, float]:
        """A point given in the bucket frame, in world coordinates (m)."""
        return self.pose(state).to_world(local_xy)

    # ------------------------------------------------------------ forces
    def _forces(self, s: PhysicalState, wrench: Wrench, commands, k=None):
        """Accelerations, tensions and stretches at state s (module docstring); one tuple:
        (ax, ay, alpha, a_hoist_drum, a_drag_drum, F_motor_h, F_motor_d, T_h, T_d, T_dump, s_h, s_d,
        s_dump, e4x, e4y, gx, gy, theta4, M_load_about_C, dissipation, a_Jx, a_Jy, T_drag_chain,
        s_drag_chain, a_Sx, a_Sy, T_hoist_chain, s_hoist_chain)."""
        (m, I, g, hlx, hly, dlx, dly, bx, by, r3, thL, fx, fy, EAh, etah, leadh, EAd, etad, leadd,
         Mh, Md, dump, dchain, hchain) = self._k() if k is None else k
        xc, yc, vx, vy, w = s.com_x_m, s.com_y_m, s.com_vx_m_s, s.com_vy_m_s, s.omega_rad_s
        c, sn = math.cos(s.pitch_rad), math.sin(s.pitch_rad)
        Fx, Fy = wrench.fx_N, wrench.fy_N - m * g           # resultant on the body (N), moment about C
        Mc = wrench.moment_about(xc, yc)
        M = Mc
        diss = 0.0
        # hoist hitch H: offset from C (world) and velocity v_C + w k x r
        rhx, rhy = c * hlx - sn * hly, sn * hlx + c * hly
        hx, hy = xc + rhx, yc + rhy
        vhx, vhy = vx - w * rhy, vy + w * rhx
        # the hoist rope ends at H, or at the spreader S of the hoist chains
        if hchain is None:
            sx, sy, svx, svy = hx, hy, vhx, vhy
        else:
            sx, sy, svx, svy = s.spreader_x_m, s.spreader_y_m, s.spreader_vx_m_s, s.spreader_vy_m_s
        span_h, ex, ey, th4 = hoist_span(bx, by, r3, thL, sx, sy)
        Lh, vwh = s.hoist_free_m, s.hoist_speed_m_s
        sh = leadh + span_h - Lh                                  # stretch (m)
        shd = ex * svx + ey * svy + vwh                           # s' = dL_geo/dt - dL_free/dt
        Th = tension(EAh, Lh, sh, shd, etah)
        diss += dissipation_rate(EAh, Lh, sh, shd, Th)
        # drag hitch D; the drag rope ends at D, or at the junction J of the drag chains
        rdx, rdy = c * dlx - sn * dly, sn * dlx + c * dly
        dx, dy = xc + rdx, yc + rdy
        vdx, vdy = vx - w * rdy, vy + w * rdx
        if dchain is None:
            jx, jy, jvx, jvy = dx, dy, vdx, vdy
        else:
            jx, jy, jvx, jvy = s.junction_x_m, s.junction_y_m, s.junction_vx_m_s, s.junction_vy_m_s
        gx, gy = jx - fx, jy - fy
        span_d = math.sqrt(gx * gx + gy * gy)
        gx, gy = gx / span_d, gy / span_d
        Ld, vwd = s.drag_free_m, s.drag_speed_m_s
        sd = leadd + span_d - Ld
        sdd = gx * jvx + gy * jvy + vwd
        Td = tension(EAd, Ld, sd, sdd, etad)
        diss += dissipation_rate(EAd, Ld, sd, sdd, Td)
        # forces on the nodes (N): the hoist rope pulls S with -T_h e4, the drag rope J with -T_d g
        ajx, ajy, asx, asy = -Td * gx, -Td * gy, -Th * ex, -Th * ey
        Tdc = sdc = Thc = shc = 0.0
        rigid = hchain is None and dchain is None
        if rigid:
            # both ropes on the body: the same sums in the same order as before the rigging nodes,
            # so that runs without chains repeat the earlier version's numbers bit for bit
            Fx = -Th * ex - Td * gx + wrench.fx_N
            Fy = -Th * ey - Td * gy + wrench.fy_N - m * g
            M = Mc - rhx * Th * ey + rhy * Th * ex - rdx * Td * gy + rdy * Td * gx
        elif hchain is None:
            Fx += asx
            Fy += asy
            M += rhx * asy - rhy * asx
        else:
            # hoist chains: a tension-only link S-H; it pulls H toward S with T u, S toward H
            Thc, shc, ux, uy, d_ = chain_link(hchain, sx, sy, svx, svy, hx, hy, vhx, vhy)
            diss += d_
            mS = hchain[3]
            Fx += Thc * ux
            Fy += Thc * uy
            M += rhx * Thc * uy - rhy * Thc * ux
            asx -= Thc * ux
            asy -= Thc * uy + mS * g
        if dchain is None:
            if not rigid:
                Fx += ajx
                Fy += ajy
                M += rdx * ajy - rdy * ajx
        else:
            # drag chains: a tension-only link J-D; it pulls D toward J with T u, J toward D
            Tdc, sdc, ux, uy, d_ = chain_link(dchain, jx, jy, jvx, jvy, dx, dy, vdx, vdy)
            diss += d_
            mJ = dchain[3]
            Fx += Tdc * ux
            Fy += Tdc * uy
            M += rdx * Tdc * uy - rdy * Tdc * ux
            ajx -= Tdc * ux
            ajy -= Tdc * uy + mJ * g
        sp = Tp = 0.0
        if dump is not None:
            # the dump rope: from the lip Lp up to the block P and (with drag chains) on over P to J.
            # P is the spreader S with hoist chains; without them it rides the hoist line a fixed
            # a above H (P = H + a f, f toward the boom point; the simplified link).  Length
            # l = |P - Lp| (+ |P - J|); its gradient is e2 (+ e1) at P, e2 = (P - Lp)/|P - Lp|,
            # e1 = (P - J)/|P - J|, and -e2 at Lp, -e1 at J; P = H + a f carries its share to H by
            # dP/dH = I - q (I - f f^T), q = a/|B - H|.
            EAp, etap, l0, a, llx, lly = dump
            if hchain is None:
                fbx, fby = bx - hx, by - hy
                dbh = math.sqrt(fbx * fbx + fby * fby)
                fbx, fby = fbx / dbh, fby / dbh
                pbx, pby, pvx, pvy = hx + a * fbx, hy + a * fby, vhx, vhy
            else:
                pbx, pby, pvx, pvy = sx, sy, svx, svy
            rlx, rly = c * llx - sn * lly, sn * llx + c * lly
            px, py = pbx - (xc + rlx), pby - (yc + rly)                    # P - Lp
            lp = math.sqrt(px * px + py * py)
            ux2, uy2 = px / lp, py / lp
            spd = 0.0
            gpx, gpy = ux2, uy2                                            # dl/dP
            if dchain is not None:
                qx, qy = pbx - jx, pby - jy                                # P - J
                lj = math.sqrt(qx * qx + qy * qy)
                ux1, uy1 = qx / lj, qy / lj
                lp += lj
                gpx, gpy = gpx + ux1, gpy + uy1
                spd -= ux1 * jvx + uy1 * jvy
            if hchain is None:
                uf, q = gpx * fbx + gpy * fby, a / dbh
                gpx, gpy = gpx - q * (gpx - uf * fbx), gpy - q * (gpy - uf * fby)   # dl/dH
            # stretch rate: dl/dt = dl/dP . v_P - e2 . v_Lp (- e1 . v_J), in the earlier version's order
            spd = gpx * pvx + gpy * pvy - ux2 * (vx - w * rly) - uy2 * (vy + w * rlx) + spd
            sp = lp - l0
            Tp = tension(EAp, l0, sp, spd, etap)
            diss += dissipation_rate(EAp, l0, sp, spd, Tp)
            if Tp > 0.0:
                if hchain is None:
                    Fx += Tp * (ux2 - gpx)
                    Fy += Tp * (uy2 - gpy)
                    M += Tp * (-rhx * gpy + rhy * gpx + rlx * uy2 - rly * ux2)
                else:
                    Fx += Tp * ux2
                    Fy += Tp * uy2
                    M += Tp * (rlx * uy2 - rly * ux2)
                    asx -= Tp * gpx
                    asy -= Tp * gpy
                if dchain is not None:
                    ajx += Tp * ux1
                    ajy += Tp * uy1
        if dchain is not None:
            ajx, ajy = ajx / dchain[3], ajy / dchain[3]
        if hchain is not None:
            asx, asy = asx / hchain[3], asy / hchain[3]
        uh, ud = commands
        Fmh = self.hoist_winch.force(uh, vwh)
        Fmd = self.drag_winch.force(ud, vwd)
        return (Fx / m, Fy / m, M / I, (Fmh - Th) / Mh, (Fmd - Td) / Md, Fmh, Fmd,
                Th, Td, Tp, sh, sd, sp, ex, ey, gx, gy, th4, Mc, diss, ajx, ajy, Tdc, sdc,
                asx, asy, Thc, shc)

    # ------------------------------------------------------------ step
    def step(self, state: PhysicalState, wrench: Wrench, dt_s: float, commands) -> tuple[PhysicalState, Powers]:
        """Advance by dt_s under the wrench (held over the step) and the operator commands
        (u_hoist, u_drag) in [-1, 1]: semi-implicit Euler (module docstring).  Returns the new
        state and the drive powers over the step (motor force x mean haul-in speed, W)."""
        if not 0.0 < dt_s <= self.dt_max_s:
            raise ValueError(f"physical step: dt_s = {dt_s} s outside (0, {self.dt_max_s:.6g}] s, "
                             "the stable bound of physical.hoist_rope / drag_rope (stable_dt_s)")
        uh, ud = commands
        if not (-1.0 <= uh <= 1.0 and -1.0 <= ud <= 1.0):
            raise ValueError(f"physical step: commands {commands!r} outside [-1, 1]")
        (ax, ay, al, adh, add, Fmh, Fmd, _, _, _, sh, sd, _, _, _, _, _, _, Mc, diss, ajx, ajy, _, _,
         asx, asy, _, _) = self._forces(state, wrench, commands)
        if not abs(ax) + abs(ay) + abs(al) < 1e6:           # NaN or a runaway: stop loudly, say where
            raise RuntimeError(f"physical step at t = {state.t_s:.6g} s: body acceleration "
                               f"({ax:.3g}, {ay:.3g}) m/s^2, {al:.3g} rad/s^2 is not finite or runs away")
        s = state
        vx, vy, w = s.com_vx_m_s + ax * dt_s, s.com_vy_m_s + ay * dt_s, s.omega_rad_s + al * dt_s
        vh, vd = s.hoist_speed_m_s + adh * dt_s, s.drag_speed_m_s + add * dt_s
        Lh, Ld = s.hoist_free_m - vh * dt_s, s.drag_free_m - vd * dt_s
        c = self.cfg
        if Lh < c.hoist_rope.min_free_length_m or Ld < c.drag_rope.min_free_length_m:
            key = "hoist_rope" if Lh < c.hoist_rope.min_free_length_m else "drag_rope"
            raise RuntimeError(f"physical step at t = {s.t_s:.6g} s: the {key.split('_')[0]} free "
                               f"length fell below physical.{key}.min_free_length_m (the winch is at "
                               "the end of its travel; the stable dt bound is checked there)")
        # ledger: powers with the step's mean velocities (trapezoid), dissipation at the state passed in
        mh, md = 0.5 * (s.hoist_speed_m_s + vh), 0.5 * (s.drag_speed_m_s + vd)
        ph, pd = Fmh * mh, Fmd * md
        p_ext = (wrench.fx_N * 0.5 * (s.com_vx_m_s + vx) + wrench.fy_N * 0.5 * (s.com_vy_m_s + vy)
                 + Mc * 0.5 * (s.omega_rad_s + w))
        r = c.hoist_rope, c.drag_rope
        p_reel = (reeling_power(r[0].EA_N, s.hoist_free_m, sh, mh)
                  + reeling_power(r[1].EA_N, s.drag_free_m, sd, md))
        new = _new_tuple(PhysicalState, (
            s.t_s + dt_s, s.com_x_m + vx * dt_s, s.com_y_m + vy * dt_s, s.pitch_rad + w * dt_s,
            vx, vy, w, Lh, Ld, vh, vd,
            s.hoist_motor_work_J + ph * dt_s, s.drag_motor_work_J + pd * dt_s,
            s.damping_J + diss * dt_s, s.external_work_J + p_ext * dt_s, s.reeling_J + p_reel * dt_s,
            s.n_steps + 1, *self._node_steps(s, ajx, ajy, asx, asy, dt_s)))
        return new, _new_tuple(Powers, (ph, pd))

    def _node_steps(self, s: PhysicalState, ajx, ajy, asx, asy, dt_s: float):
        """The junction's and the spreader's (x, y, vx, vy) after the step (semi-implicit Euler, as
        the body); a node the rigging does not have stays as it is."""
        c = self.cfg
        j = (s.junction_x_m, s.junction_y_m, s.junction_vx_m_s, s.junction_vy_m_s)
        if c.drag_chain is not None:
            vx, vy = j[2] + ajx * dt_s, j[3] + ajy * dt_s
            j = (j[0] + vx * dt_s, j[1] + vy * dt_s, vx, vy)
        p = (s.spreader_x_m, s.spreader_y_m, s.spreader_vx_m_s, s.spreader_vy_m_s)
        if c.hoist_chain is not None:
            vx, vy = p[2] + asx * dt_s, p[3] + asy * dt_s
            p = (p[0] + vx * dt_s, p[1] + vy * dt_s, vx, vy)
        return (*j, *p)

    # ------------------------------------------------------------ row
    def row(self, state: PhysicalState, wrench: Wrench = ZERO_WRENCH, commands=(0.0, 0.0)) -> dict:
        """Every column of `PHYSICAL_COLUMNS` for the state passed in, under the wrench and the
        commands (accelerations, tensions, motor forces, boom forces, energies)."""
        (ax, ay, al, _, _, Fmh, Fmd, Th, Td, Tp, sh, sd, sp, ex, ey, gx, gy, th4, Mc, _, _, _, Tc, _,
         _, _, Thc, _) = self._forces(state, wrench, commands)
        pose = self.pose(state)
        F34 = (-Th * ex, -Th * ey)                 # sheave on the hoist rope (mechanism.dynamics' sign)
        F12, F32, P, p = boom_statics(self.front, F34, Th)
        e = self.energies(state)
        return {
            "t_s": state.t_s, "bucket_x_m": pose.x_m, "bucket_y_m": pose.y_m,
            "bucket_pitch_rad": state.pitch_rad, "bucket_vx_m_s": pose.vx_m_s,
            "bucket_vy_m_s": pose.vy_m_s, "bucket_omega_rad_s": state.omega_rad_s,
            "com_x_m": state.com_x_m, "com_y_m": state.com_y_m,
            "com_ax_m_s2": ax, "com_ay_m_s2": ay, "alpha_rad_s2": al,
            "hoist_free_length_m": state.hoist_free_m, "drag_free_length_m": state.drag_free_m,
            "hoist_stretch_m": sh, "drag_stretch_m": sd, "dump_stretch_m": sp,
            "hoist_slack": int(Th <= 0.0), "drag_slack": int(Td <= 0.0),
            "dump_slack": int(Tp <= 0.0),
            "hoist_tension_N": Th, "drag_tension_N": Td, "dump_tension_N": Tp,
            "drag_chain_tension_N": Tc, "drag_chain_slack": int(Tc <= 0.0),
            "junction_x_m": state.junction_x_m, "junction_y_m": state.junction_y_m,
            "hoist_chain_tension_N": Thc, "hoist_chain_slack": int(Thc <= 0.0),
            "spreader_x_m": state.spreader_x_m, "spreader_y_m": state.spreader_y_m,
            "hoist_winch_speed_m_s": state.hoist_speed_m_s, "drag_winch_speed_m_s": state.drag_speed_m_s,
            "hoist_command": float(commands[0]), "drag_command": float(commands[1]),
            "hoist_motor_force_N": Fmh, "drag_motor_force_N": Fmd,
            "hoist_power_W": Fmh * state.hoist_speed_m_s, "drag_power_W": Fmd * state.drag_speed_m_s,
            "theta4_rad": th4, "theta6_rad": math.atan2(gy, gx),
            "load_fx_N": wrench.fx_N, "load_fy_N": wrench.fy_N, "load_moment_Nm": Mc,
            "F12x_N": F12[0], "F12y_N": F12[1], "F32x_N": F32[0], "F32y_N": F32[1],
            "pendant_x_N": P[0], "pendant_y_N": P[1], "pendant_tension_N": p,
            "F34x_N": F34[0], "F34y_N": F34[1], "F16x_N": -Td * gx, "F16y_N": -Td * gy,
            "bucket_kinetic_J": e["bucket_kinetic_J"], "bucket_potential_J": e["bucket_potential_J"],
            "rope_elastic_J": e["rope_elastic_J"], "drum_kinetic_J": e["drum_kinetic_J"],
            "hoist_motor_work_J": state.hoist_motor_work_J, "drag_motor_work_J": state.drag_motor_work_J,
            "rope_damping_J": state.damping_J, "external_work_J": state.external_work_J,
            "rope_reeling_J": state.reeling_J,
        }

    def energies(self, state: PhysicalState) -> dict:
        """Stored energies (J): body KE (translation + rotation about C) and PE (m g y_C), with the
        rigging nodes' (m v^2 / 2, m g y of the drag-chain junction and the spreader) where the
        rigging has them; rope strain energy (ropes.elastic_energy, every rope and chain), drum KE
        (M v^2 / 2 each)."""
        c, b = self.cfg, self.cfg.body
        r = self._forces(state, ZERO_WRENCH, (0.0, 0.0))
        sh, sd, sp = r[10], r[11], r[12]
        el = (elastic_energy(c.hoist_rope.EA_N, state.hoist_free_m, sh)
              + elastic_energy(c.drag_rope.EA_N, state.drag_free_m, sd))
        if c.dump_rope is not None:
            el += elastic_energy(c.dump_rope.EA_N, c.dump_rope.length_m, sp)
        v2 = state.com_vx_m_s ** 2 + state.com_vy_m_s ** 2
        ke = 0.5 * b.mass_kg * v2 + 0.5 * b.inertia_kg_m2 * state.omega_rad_s ** 2
        pe = b.mass_kg * self.gravity_m_s2 * state.com_y_m
        ch = c.drag_chain
        if ch is not None:
            el += elastic_energy(ch.EA_N, ch.length_m, r[23])
            ke += 0.5 * ch.mass_kg * (state.junction_vx_m_s ** 2 + state.junction_vy_m_s ** 2)
            pe += ch.mass_kg * self.gravity_m_s2 * state.junction_y_m
        ch = c.hoist_chain
        if ch is not None:
            el += elastic_energy(ch.EA_N, ch.length_m, r[27])
            ke += 0.5 * ch.mass_kg * (state.spreader_vx_m_s ** 2 + state.spreader_vy_m_s ** 2)
            pe += ch.mass_kg * self.gravity_m_s2 * state.spreader_y_m
        return {
            "bucket_kinetic_J": ke,
            "bucket_potential_J": pe,
            "rope_elastic_J": el,
            "drum_kinetic_J": 0.5 * (c.hoist_winch.equivalent_mass_kg * state.hoist_speed_m_s ** 2
                                     + c.drag_winch.equivalent_mass_kg * state.drag_speed_m_s ** 2),
        }

    # ------------------------------------------------------------ statics
    def _static_residual(self, com, phi, wrench):
        """(moment about C (N m), T_hoist, T_drag, T_dump) at rest at pitch phi with the rope
        tensions that balance the forces (free lengths not involved).  With chains this is the
        rigid-rigging estimate (the ropes at the hitches, no chains, no dump rope) that
        `hanging_state` starts its full solve from."""
        (m, I, g, hlx, hly, dlx, dly, bx, by, r3, thL, fx, fy, *_rest, dchain, hchain) = self._k()
        chain = dchain is not None or hchain is not None
        c, sn = math.cos(phi), math.sin(phi)
        rhx, rhy = c * hlx - sn * hly, sn * hlx + c * hly
        rdx, rdy = c * dlx - sn * dly, sn * dlx + c * dly
        _, ex, ey, _ = hoist_span(bx, by, r3, thL, com[0] + rhx, com[1] + rhy)
        gx, gy = com[0] + rdx - fx, com[1] + rdy - fy
        n = math.hypot(gx, gy)
        gx, gy = gx / n, gy / n
        if not chain:
            # weight + load + dump rope at rest: _forces with hoist and drag free lengths so long that
            # both ropes are slack (the dump rope's pull depends on the pose alone)
            far = PhysicalState(0.0, com[0], com[1], phi, 0.0, 0.0, 0.0, 1e12, 1e12, 0.0, 0.0)
            r = self._forces(far, wrench, (0.0, 0.0))
            Fx, Fy, Mr, Tp = r[0] * m, r[1] * m, r[2] * I, r[9]     # weight + load + dump, forces and moment
        else:
            Fx, Fy, Mr, Tp = wrench.fx_N, wrench.fy_N - m * g, wrench.moment_about(com[0], com[1]), 0.0
        det = ex * gy - ey * gx
        Th = (Fx * gy - Fy * gx) / det                      # T_h e + T_d g = (Fx, Fy)
        Td = (ex * Fy - ey * Fx) / det
        mom = Mr - rhx * Th * ey + rhy * Th * ex - rdx * Td * gy + rdy * Td * gx
        return mom, Th, Td, Tp

    def _nodes_at_rest(self, com, phi0, Th0, Td0, wrench, t_s):
        """With chains: (phi, J, S, T_hoist, T_drag) of the body and the rigging nodes all at rest at
        `com` -- the body's forces and moment and each node's forces, as many equations as
        unknowns, solved by scipy.optimize.root from the rigid-rigging estimate (phi0, T's), each
        node one chain length from its hitch along its rope.  A node is parametrised by its chain's
        direction beta and stretch e (in units of l0 W / EA: N = hitch + l0 (1 + e W / EA)(cos beta,
        sin beta)), the tensions by T / W, so that every unknown is of order one."""
        from scipy.optimize import root

        (m, I, g, hlx, hly, dlx, dly, bx, by, r3, thL, fx, fy, *_rest, dump, dchain, hchain) = self._k()
        W, R = m * g, self.cfg.body.bounding_radius_m
        c, sn = math.cos(phi0), math.sin(phi0)
        hx, hy = com[0] + c * hlx - sn * hly, com[1] + sn * hlx + c * hly
        dx, dy = com[0] + c * dlx - sn * dly, com[1] + sn * dlx + c * dly
        z0 = [phi0, Th0 / W, Td0 / W]
        if dchain is not None:
            z0 += [math.atan2(fy - dy, fx - dx), max(Td0, 0.0) / W]
        if hchain is not None:
            z0 += [math.atan2(by - hy, bx - hx), max(Th0, 0.0) / W]

        def nodes(z):
            phi = z[0]
            c_, s_ = math.cos(phi), math.sin(phi)
            out, k = {}, 3
            for name, ch, lx, ly in (("J", dchain, dlx, dly), ("S", hchain, hlx, hly)):
                if ch is None:
                    continue
                beta, e = z[k], z[k + 1]
                k += 2
                l = ch[2] * (1.0 + e * W / ch[0])
                out[name] = (com[0] + c_ * lx - s_ * ly + l * math.cos(beta),
                             com[1] + s_ * lx + c_ * ly + l * math.sin(beta))
            return out

        def resid(z, k=None):
            phi, th, td = z[0], z[1], z[2]
            n = nodes(z)
            jx, jy = n.get("J", (0.0, 0.0))
            sx, sy = n.get("S", (0.0, 0.0))
            st = PhysicalState(t_s, com[0], com[1], phi, 0.0, 0.0, 0.0, 1e12, 1e12, 0.0, 0.0,
                               junction_x_m=jx, junction_y_m=jy, spreader_x_m=sx, spreader_y_m=sy)
            r = self._forces(st, wrench, (0.0, 0.0), k)   # hoist and drag slack there: add T_h, T_d
            ex, ey, gx, gy = r[13], r[14], r[15], r[16]
            Th, Td = th * W, td * W
            Fx, Fy, M = r[0] * m, r[1] * m, r[2] * I
            out = []
            if hchain is None:        # the hoist rope acts on the body at H
                c_, s_ = math.cos(phi), math.sin(phi)
                rhx, rhy = c_ * hlx - s_ * hly, s_ * hlx + c_ * hly
                Fx, Fy, M = Fx - Th * ex, Fy - Th * ey, M - rhx * Th * ey + rhy * Th * ex
            if dchain is None:
                c_, s_ = math.cos(phi), math.sin(phi)
                rdx, rdy = c_ * dlx - s_ * dly, s_ * dlx + c_ * dly
                Fx, Fy, M = Fx - Td * gx, Fy - Td * gy, M - rdx * Td * gy + rdy * Td * gx
            else:
                out += [(r[20] * dchain[3] - Td * gx) / W, (r[21] * dchain[3] - Td * gy) / W]
            if hchain is not None:
                out += [(r[24] * hchain[3] - Th * ex) / W, (r[25] * hchain[3] - Th * ey) / W]
            return [Fx / W, Fy / W, M / (W * R)] + out

        def worst(z, k=None):
            return max(abs(v) for v in resid(z, k))

        def solve(z0, k=None):
            for method in ("hybr", "lm"):       # lm where Powell's hybrid stalls at a slack/taut kink
                sol = root(resid, z0, args=(k,), method=method, options={"xtol": 1e-14})
                if worst(sol.x, k) <= 1e-10 and min(sol.x[1], sol.x[2]) >= 0.0:
                    return sol, True
                z0 = sol.x if worst(sol.x, k) < 1e-2 else z0
            return sol, False

        sol, ok = solve(z0)
        if not ok and dump is not None:
            # continuation in the dump rope's length: from just slack at the estimate down to its own
            kc = self._k()
            i = len(kc) - 3                                # the dump tuple's place in the constants
            n0 = nodes(z0)
            st0 = PhysicalState(t_s, com[0], com[1], phi0, 0.0, 0.0, 0.0, 1e12, 1e12, 0.0, 0.0,
                                junction_x_m=n0.get("J", (0.0, 0.0))[0], junction_y_m=n0.get("J", (0.0, 0.0))[1],
                                spreader_x_m=n0.get("S", (0.0, 0.0))[0], spreader_y_m=n0.get("S", (0.0, 0.0))[1])
            l_geo = self._forces(st0, wrench, (0.0, 0.0))[12] + dump[2]
            z = z0
            for lam in [j / 16 for j in range(17)]:
                l0 = max(l_geo, dump[2]) * (1.0 - lam) + dump[2] * lam
                k = (*kc[:i], (dump[0], dump[1], l0, *dump[3:]), *kc[i + 1:])
                sol, ok = solve(z, k)
                if not ok:
                    break
                z = sol.x
        if not ok and wrench != ZERO_WRENCH:
            # continuation in the load: the rigging hung unloaded, then the wrench in steps
            full, z = wrench, z0
            for lam in (0.0, 0.25, 0.5, 0.75, 1.0):
                wrench = Wrench(lam * full.fx_N, lam * full.fy_N, lam * full.moment_Nm, full.about_m)
                sol, ok = solve(z)
                if not ok:
                    break
                z = sol.x
        if not ok:
            raise ConfigError(f"physical.initial.com_m: the body and its rigging (physical.drag_chain, "
                              f"physical.hoist_chain, physical.dump_rope) cannot hang at rest at "
                              f"{tuple(com)} ({sol.message.strip()})")
        n = nodes(sol.x)
        return (float(sol.x[0]), n.get("J", (0.0, 0.0)), n.get("S", (0.0, 0.0)),
                float(sol.x[1]) * W, float(sol.x[2]) * W)

    def hanging_state(self, com_m=None, wrench: Wrench = ZERO_WRENCH, t_s: float = 0.0) -> PhysicalState:
        """The body at rest at its centre of mass `com_m` (default config `initial.com_m`): the pitch
        solved from the moment balance (stable branch, both tensions >= 0, nearest pitch 0), the rope
        tensions from the force balance, the free lengths set so the ropes carry them
        (T = EA s / L  =>  L = L_geo EA / (EA + T)).  Raises ConfigError when it cannot hang."""
        from scipy.optimize import brentq

        com = tuple(self.cfg.initial.com_m) if com_m is None else (float(com_m[0]), float(com_m[1]))
        n = 720
        phis = [-math.pi + _TWO_PI * i / n for i in range(n + 1)]
        res = [self._static_residual(com, p, wrench) for p in phis]
        roots = []
        for i in range(n):
            (m0, th0, td0, _), (m1, th1, td1, _) = res[i], res[i + 1]
            if m0 > 0.0 >= m1 and min(th0, td0, th1, td1) >= -1e-9 * (abs(th0) + abs(td0) + 1.0):
                roots.append(brentq(lambda p: self._static_residual(com, p, wrench)[0],
                                    phis[i], phis[i + 1], xtol=1e-15, rtol=1e-15, maxiter=200))
        if not roots:
            raise ConfigError(f"physical.initial.com_m: the body cannot hang at rest at {com} "
                              "(no stable pitch with both rope tensions >= 0)")
        phi = min(roots, key=abs)
        _, Th, Td, _ = self._static_residual(com, phi, wrench)
        (jx, jy), (sx, sy) = (0.0, 0.0), (0.0, 0.0)
        if self.cfg.drag_chain is not None or self.cfg.hoist_chain is not None:
            phi, (jx, jy), (sx, sy), Th, Td = self._nodes_at_rest(com, phi, Th, Td, wrench, t_s)
        Th, Td = max(Th, 0.0), max(Td, 0.0)
        base = PhysicalState(t_s, com[0], com[1], phi, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0,
                             junction_x_m=jx, junction_y_m=jy, spreader_x_m=sx, spreader_y_m=sy)
        r = self._forces(base, wrench, (0.0, 0.0))
        c = self.cfg
        Lgh, Lgd = r[10] + 1.0, r[11] + 1.0      # geometric lengths (m): stretch at a 1 m free length + 1 m
        Lh = Lgh * c.hoist_rope.EA_N / (c.hoist_rope.EA_N + Th)
        Ld = Lgd * c.drag_rope.EA_N / (c.drag_rope.EA_N + Td)
        return base._replace(hoist_free_m=Lh, drag_free_m=Ld)

    def initial_state(self) -> PhysicalState:
        """The body hanging at rest at config `physical.initial.com_m` (`hanging_state`)."""
        return self.hanging_state()

    def holding_commands(self, state: PhysicalState) -> tuple[float, float]:
        """The commands (u_hoist, u_drag) at which each drive's force at the state's drum speed equals
        its rope's tension (bisection on the non-decreasing F(u)); raises ValueError if out of reach."""
        r = self._forces(state, ZERO_WRENCH, (0.0, 0.0))
        out = []
        for winch, v, T in ((self.hoist_winch, state.hoist_speed_m_s, r[7]),
                            (self.drag_winch, state.drag_speed_m_s, r[8])):
            lo, hi = -1.0, 1.0
            if not winch.force(lo, v) <= T <= winch.force(hi, v):
                raise ValueError(f"{winch.name}: tension {T:.6g} N is beyond the drive at {v} m/s")
            for _ in range(80):
                mid = 0.5 * (lo + hi)
                if winch.force(mid, v) < T:
                    lo = mid
                else:
                    hi = mid
            out.append(0.5 * (lo + hi))
        return out[0], out[1]

    def rope_points(self, state: PhysicalState) -> dict:
        """The straight spans for drawing, world frame (m): name -> ((x0, y0), (x1, y1)): hoist from
        its tangent point on the sheave, T = E - l e4 (l the tangent length), to its end E (the hitch
        H, or the spreader S and `hoist_chain` on from S to H); drag from the fairlead F to the drag
        hitch D, or to the junction J and `drag_chain` on from J to D; dump (if configured) from the
        block P to the lip point, and `dump_lead` from J to P with drag chains (module docstring).
        A span's slack flag is the row's `<rope>_slack` (`dump_lead`: `dump_slack`)."""
        (_, _, _, hlx, hly, dlx, dly, bx, by, r3, thL, fx, fy, *_rest, dump, dchain, hchain) = self._k()
        c, sn = math.cos(state.pitch_rad), math.sin(state.pitch_rad)
        xc, yc = state.com_x_m, state.com_y_m
        H = (xc + c * hlx - sn * hly, yc + sn * hlx + c * hly)
        D = (xc + c * dlx - sn * dly, yc + sn * dlx + c * dly)
        J = D if dchain is None else (state.junction_x_m, state.junction_y_m)
        S = H if hchain is None else (state.spreader_x_m, state.spreader_y_m)
        _, ex, ey, _ = hoist_span(bx, by, r3, thL, *S)
        l = math.sqrt((S[0] - bx) ** 2 + (S[1] - by) ** 2 - r3 * r3)        # tangent length (m)
        out = {"hoist": ((S[0] - l * ex, S[1] - l * ey), S), "drag": ((fx, fy), J)}
        if hchain is not None:
            out["hoist_chain"] = (S, H)
        if dchain is not None:
            out["drag_chain"] = (J, D)
        if dump is not None:
            a, llx, lly = dump[3], dump[4], dump[5]
            if hchain is None:
                fbx, fby = bx - H[0], by - H[1]
                n = math.hypot(fbx, fby)
                P = (H[0] + a * fbx / n, H[1] + a * fby / n)
            else:
                P = S
            out["dump"] = (P, (xc + c * llx - sn * lly, yc + sn * llx + c * lly))
            if dchain is not None:
                out["dump_lead"] = (J, P)
        return out

    def stable_dt_s(self) -> float:
        """The stable step bound (s) of the module docstring."""
        return self.dt_max_s


def physical_model_from_dict(d: dict) -> PhysicalModel:
    """Validate a mechanism config mapping with a `physical` section; raises ConfigError naming the
    key path (`physical.hoist_rope.EA_N`, ...).  The rest of the mapping is the paper model's config
    (`mechanism.model_from_dict`): its geometry, boom and gravity are shared."""
    front, cfg, dt_max, omega = validate_physical(d)
    # hoist lead: direction from the boom point toward the hoist lead, tangent on the lead side
    bx, by = front.boom_point_m
    lx, ly = front.hoist_lead_m
    r3 = front.sheave_radius_m
    dl = math.hypot(lx - bx, ly - by)
    if dl <= r3:
        raise ConfigError("geometry.hoist_lead_m: inside the point sheave")
    theta_lead = math.atan2(ly - by, lx - bx) + math.atan2(r3, math.sqrt(dl * dl - r3 * r3))
    model = PhysicalModel(front, cfg, Winch.from_cfg("hoist", cfg.hoist_winch),
                          Winch.from_cfg("drag", cfg.drag_winch), theta_lead, dt_max, omega)
    st = model.hanging_state()     # the rigging must hang at physical.initial.com_m (ConfigError if not)
    try:
        model.holding_commands(st)  # and the drives must be able to hold it there
    except ValueError as exc:
        name = str(exc).split(":")[0]
        raise ConfigError(f"physical.{name}_winch.stall_pull_N: the drive cannot hold the bucket hanging at "
                          f"physical.initial.com_m ({exc})") from None
    return model


def load_physical_model(path: str | Path) -> PhysicalModel:
    """Read a YAML mechanism config with a `physical` section (a top-level `mechanism:` key, as in a
    coupled-run config, is accepted)."""
    return physical_model_from_dict(read_config_mapping(path))
