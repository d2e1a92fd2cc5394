"""State and the Stepper: one call advances the front end by dt under a bucket wrench.

The Stepper holds the model (never mutated) and the solver's workspace; the state is a separate,
frozen `FrontEndState`; a step is a function of the two and the inputs: the load (`Wrench`), dt and
the prescribed accelerations (r4'', r6'', alpha5), by default the model's (config `prescribed`).
`row = step(state, wrench, dt)[1]` describes the state *passed in* (time t_s) under the wrench held over
the step: positions, rates, accelerations and every joint force. The returned state is at t_s + dt.

Integrators (config `integration.method`):
- `projection` (default; coupled runs): the independent coordinates (rope lengths in motor mode,
  theta5 when free) advance by semi-implicit Euler (prescribed ones exactly, constant acceleration);
  theta4, theta6 are then solved from the closure Eqs. 3-4 by Newton and omega4, omega6 from Eq. 5, so
  positions and velocities satisfy the loop to `closure_tol_m`.
- `rk45` (the paper): scipy's RK45 integrates the angles and angular rates with accelerations from
  Eq. 6 (and the Newton-Euler solve where accelerations are unknown); the closure error then drifts,
  as in the paper's Fig. 4.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from scipy.integrate import solve_ivp

from . import kinematics as kin
from .dynamics import F16X, F16Y, F34X, F34Y, F54X, F54Y, F65X, F65Y, Q5, NewtonEulerSystem, boom_statics
from .motors import Setpoints, Winch
from .rigid import ZERO_WRENCH, Pose, Wrench, rotate

_cos, _sin = math.cos, math.sin
_new_pose = tuple.__new__      # Pose from a 6-tuple without NamedTuple.__new__'s Python frame


@dataclass(frozen=True, slots=True)
class FrontEndState:
    """Evolving state (SI, radians). r5 is constant (rigid rigging)."""

    t_s: float
    r4_m: float
    r5_m: float
    r6_m: float
    r4_dot_m_s: float
    r6_dot_m_s: float
    theta4_rad: float
    theta5_rad: float
    theta6_rad: float
    omega4_rad_s: float
    omega5_rad_s: float
    omega6_rad_s: float
    step: int = 0

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "FrontEndState":
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"FrontEndState.from_dict: unknown keys {sorted(unknown)}")
        return cls(**{k: (int(v) if k == "step" else float(v)) for k, v in d.items()})

    def q(self):
        return (self.r4_m, self.r6_m, self.r4_dot_m_s, self.r6_dot_m_s, self.theta4_rad,
                self.theta5_rad, self.theta6_rad, self.omega4_rad_s, self.omega5_rad_s, self.omega6_rad_s)


BucketPose = Pose       # the former name of the bucket pose type, kept so old scripts run


COLUMNS = [
    "t_s", "r4_m", "r5_m", "r6_m", "r4_dot_m_s", "r6_dot_m_s", "r4_ddot_m_s2", "r6_ddot_m_s2",
    "theta4_rad", "theta5_rad", "theta6_rad", "omega4_rad_s", "omega5_rad_s", "omega6_rad_s",
    "alpha4_rad_s2", "alpha5_rad_s2", "alpha6_rad_s2", "closure_error_m",
    "bucket_x_m", "bucket_y_m", "bucket_angle_rad", "bucket_vx_m_s", "bucket_vy_m_s",
    "load_fx_N", "load_fy_N", "load_moment_Nm",
    "hoist_tension_N", "drag_tension_N", "hoist_rope_speed_m_s", "drag_rope_speed_m_s",
    "F12x_N", "F12y_N", "F32x_N", "F32y_N", "pendant_x_N", "pendant_y_N", "pendant_tension_N",
    "F34x_N", "F34y_N", "F54x_N", "F54y_N", "F56x_N", "F56y_N", "F16x_N", "F16y_N",
    "hold_torque_Nm", "hoist_power_W", "drag_power_W", "hold_power_W", "load_power_W",
    "hoist_command", "drag_command", "hoist_motor_force_N", "drag_motor_force_N",
]
FORCE_COLUMNS = [c for c in COLUMNS if c.endswith("_N") or c.endswith("_Nm")]



class Stepper:
    """Advances a FrontEndState. Built once per model; holds the sparse Newton-Euler pattern.

    The prescribed accelerations (r4'', r6'' in m/s^2, alpha5 in rad/s^2; each used where it is
    not an unknown of the dynamics) are an input of :meth:`step`, :meth:`advance` and
    :meth:`evaluate`: ``accelerations=None`` takes the model's, :attr:`prescribed_accelerations`."""

    def __init__(self, model):
        self.model = model
        cfg = model.cfg
        self.free = cfg.rigging.theta5_mode == "free"
        self.motors = cfg.mode == "motors"
        self.ne = NewtonEulerSystem(model, self.free, self.motors, cfg.integration.linear_solver)
        self.cx = model.boom_point_m[0] - model.fairlead_m[0]
        self.cy = model.boom_point_m[1] - model.fairlead_m[1]
        self.tol = cfg.integration.closure_tol_m
        if self.motors:
            self.hoist = Winch.from_cfg("hoist", cfg.motors.hoist)
            self.drag = Winch.from_cfg("drag", cfg.motors.drag)
            self.setpoints = Setpoints(cfg.motors.setpoints)
        p = cfg.prescribed
        self.prescribed_accelerations = (p.hoist_accel_m_s2, p.drag_accel_m_s2, p.alpha5_rad_s2)
        # constants read every step, looked up once (the model is frozen)
        # fairlead F (m), bucket origin in the R5 frame (m), bucket angle - theta5 (rad): bucket_pose
        self._pose_constants = (*model.fairlead_m, *cfg.bucket.origin_local_m, model.bucket_angle_offset_rad)
        self._projection = cfg.integration.method != "rk45"

    # ------------------------------------------------------------------ state
    def state_at(self, r4, r6, th5, r4d=0.0, r6d=0.0, om5=0.0, t=0.0, th4=None, th6=None):
        """A loop-closed state at the given independent coordinates and rates."""
        m = self.model
        if th4 is None:
            th4, th6 = kin.initial_angles(m, r4, r6, th5)
        else:
            th4, th6, _, _ = kin.solve_closure(self.cx, self.cy, m.sheave_radius_m, r4, m.r5_m, r6, th5,
                                               th4, th6, self.tol)
        om4, om6 = kin.velocities(m.sheave_radius_m, r4, m.r5_m, r6, th4, th5, th6, r4d, 0.0, r6d, om5)
        return FrontEndState(t, r4, m.r5_m, r6, r4d, r6d, th4, th5, th6, om4, om5, om6)

    def initial_state(self) -> FrontEndState:
        ini = self.model.cfg.initial
        th5 = math.radians(ini.theta5_deg)
        if ini.rest_equilibrium and self.free:
            th5 = self.hanging_theta5(ini.hoist_length_m, ini.drag_length_m, th5)
        return self.state_at(ini.hoist_length_m, ini.drag_length_m, th5,
                             ini.hoist_speed_m_s, ini.drag_speed_m_s, ini.omega5_rad_s)

    def hanging_theta5(self, r4, r6, guess):
        """theta5 at which the rigging hangs at rest without load (alpha5 = 0 with theta5 free)."""
        ne = self.ne if self.free and not self.motors else NewtonEulerSystem(self.model, True, False)

        def al5(th5):
            s = self.state_at(r4, r6, th5)
            _, acc = ne.solve(s.q(), (0.0, 0.0, 0.0), ZERO_WRENCH)
            return acc["alpha5"]

        # scan outward from the guess for a stable root (alpha5 going from + to - with theta5)
        from scipy.optimize import brentq
        h = 0.05
        for k in range(1, 64):
            for a in (guess + (k - 1) * h, guess - k * h):
                b = a + h
                try:
                    fa, fb = al5(a), al5(b)
                except (ValueError, RuntimeError):
                    continue
                if fa > 0.0 >= fb:
                    return brentq(al5, a, b, xtol=1e-14)
        raise ValueError("no hanging equilibrium of theta5 found near initial.theta5_deg")

    def bucket_pose(self, state: FrontEndState) -> Pose:
        """The bucket frame (fixed to R5) in the world frame.  Drag hitch D = F + r6 e6 and its
        velocity r6' e6 + r6 omega6 n6 (m, m/s); the bucket origin D + R(theta5) origin_local moves
        with v_D + omega5 k x (origin - D); its angle is theta5 + the bucket's angle offset."""
        fx, fy, u, w, offset = self._pose_constants
        th5, om5, th6 = state.theta5_rad, state.omega5_rad_s, state.theta6_rad
        r6, r6d, om6 = state.r6_m, state.r6_dot_m_s, state.omega6_rad_s
        c6, s6 = _cos(th6), _sin(th6)
        dx, dy = fx + r6 * c6, fy + r6 * s6
        vdx = r6d * c6 - r6 * om6 * s6
        vdy = r6d * s6 + r6 * om6 * c6
        ox, oy = rotate(u, w, _cos(th5), _sin(th5))
        return _new_pose(Pose, (dx + ox, dy + oy, th5 + offset, vdx - om5 * oy, vdy + om5 * ox, om5))

    # ------------------------------------------------------------------ dynamics
    def _motor_forces(self, state):
        if not self.motors:
            return (0.0, 0.0), (0.0, 0.0)
        uh, ud = self.setpoints(state.t_s)
        vin_h = -(state.r4_dot_m_s - self.model.sheave_radius_m * state.omega4_rad_s)
        vin_d = -state.r6_dot_m_s
        return (self.hoist.force(uh, vin_h), self.drag.force(ud, vin_d)), (uh, ud)

    def solve_dynamics(self, state, wrench, accelerations=None):
        """Newton-Euler solve at a state: (x, acc, motor_forces, commands)."""
        known = self.prescribed_accelerations if accelerations is None else accelerations
        mf, cmd = self._motor_forces(state)
        x, acc = self.ne.solve(state.q(), known, wrench, mf)
        return x, acc, mf, cmd

    def evaluate(self, state, wrench=ZERO_WRENCH, accelerations=None) -> dict:
        """Every timeseries column at `state` under `wrench` (no advance)."""
        x, acc, mf, cmd = self.solve_dynamics(state, wrench, accelerations)
        return self._row(state, wrench, x, acc, mf, cmd)

    def _row(self, s, wrench, x, acc, mf, cmd):
        m = self.model
        x = x.tolist()
        acc = {k: float(v) for k, v in acc.items()}
        r3 = m.sheave_radius_m
        c4, s4 = _cos(s.theta4_rad), _sin(s.theta4_rad)
        c6, s6 = _cos(s.theta6_rad), _sin(s.theta6_rad)
        F34 = (x[F34X], x[F34Y])
        Th = -(F34[0] * c4 + F34[1] * s4)
        Td = -(x[F16X] * c6 + x[F16Y] * s6)
        F12, F32, P, p = boom_statics(m, F34, Th)
        _, _, err = kin.closure_error(self.cx, self.cy, r3, s.r4_m, s.r5_m, s.r6_m,
                                      s.theta4_rad, s.theta5_rad, s.theta6_rad)
        pose = self.bucket_pose(s)
        tau = 0.0 if self.free else x[Q5]
        if self.free:
            tau_damp = -m.cfg.rigging.damping_Nm_s_rad * s.omega5_rad_s
        else:
            tau_damp = 0.0
        vT = s.r4_dot_m_s - r3 * s.omega4_rad_s      # pay-out speed at the sheave (m/s)
        Mo = wrench.moment_about(pose.x_m, pose.y_m)
        qx, qy = wrench.about_m
        vq = (pose.vx_m_s - pose.omega_rad_s * (qy - pose.y_m), pose.vy_m_s + pose.omega_rad_s * (qx - pose.x_m))
        load_power = wrench.fx_N * vq[0] + wrench.fy_N * vq[1] + wrench.moment_Nm * pose.omega_rad_s
        return {
            "t_s": s.t_s, "r4_m": s.r4_m, "r5_m": s.r5_m, "r6_m": s.r6_m,
            "r4_dot_m_s": s.r4_dot_m_s, "r6_dot_m_s": s.r6_dot_m_s,
            "r4_ddot_m_s2": acc["r4dd"], "r6_ddot_m_s2": acc["r6dd"],
            "theta4_rad": s.theta4_rad, "theta5_rad": s.theta5_rad, "theta6_rad": s.theta6_rad,
            "omega4_rad_s": s.omega4_rad_s, "omega5_rad_s": s.omega5_rad_s, "omega6_rad_s": s.omega6_rad_s,
            "alpha4_rad_s2": acc["alpha4"], "alpha5_rad_s2": acc["alpha5"], "alpha6_rad_s2": acc["alpha6"],
            "closure_error_m": err,
            "bucket_x_m": pose.x_m, "bucket_y_m": pose.y_m, "bucket_angle_rad": pose.angle_rad,
            "bucket_vx_m_s": pose.vx_m_s, "bucket_vy_m_s": pose.vy_m_s,
            "load_fx_N": wrench.fx_N, "load_fy_N": wrench.fy_N, "load_moment_Nm": Mo,
            "hoist_tension_N": Th, "drag_tension_N": Td,
            "hoist_rope_speed_m_s": vT, "drag_rope_speed_m_s": s.r6_dot_m_s,
            "F12x_N": F12[0], "F12y_N": F12[1], "F32x_N": F32[0], "F32y_N": F32[1],
            "pendant_x_N": P[0], "pendant_y_N": P[1], "pendant_tension_N": p,
            "F34x_N": F34[0], "F34y_N": F34[1], "F54x_N": x[F54X], "F54y_N": x[F54Y],
            "F56x_N": -x[F65X], "F56y_N": -x[F65Y], "F16x_N": x[F16X], "F16y_N": x[F16Y],
            "hold_torque_Nm": tau + tau_damp,
            "hoist_power_W": -Th * vT, "drag_power_W": -Td * s.r6_dot_m_s,
            "hold_power_W": (tau + tau_damp) * s.omega5_rad_s, "load_power_W": load_power,
            "hoist_command": cmd[0], "drag_command": cmd[1],
            "hoist_motor_force_N": mf[0], "drag_motor_force_N": mf[1],
        }

    # ------------------------------------------------------------------ integration
    def step(self, state: FrontEndState, wrench: Wrench = ZERO_WRENCH, dt_s: float | None = None,
             accelerations=None):
        """Advance by dt_s (default: config integration.dt_s) under `wrench`, with the prescribed
        accelerations (r4'', r6'', alpha5) = `accelerations` (None: the model's).
        Returns (new_state, row_at_old_state)."""
        dt = self.model.cfg.integration.dt_s if dt_s is None else float(dt_s)
        if not dt > 0:
            raise ValueError(f"dt_s must be > 0 (got {dt_s})")
        known = self.prescribed_accelerations if accelerations is None else accelerations
        x, acc, mf, cmd = self.solve_dynamics(state, wrench, known)
        row = self._row(state, wrench, x, acc, mf, cmd)
        if self._projection:
            new = self._step_projection(state, acc, dt)
        else:
            new = self._step_rk45(state, wrench, dt, known)
        return new, row

    def advance(self, state: FrontEndState, wrench: Wrench, dt_s: float, accelerations=None):
        """:meth:`step` without the row: ``(new_state, hoist_power_W, drag_power_W)``, the same
        numbers as ``step``'s state and row columns bit for bit (same solve, same formulas), for the
        coupled loop, which needs only the winch powers every substep (the full row is evaluated
        at output times).  Winch power = tension x haul-in speed (module docstring of dynamics):
        P_h = -T_h v_T, T_h = -F34 . e4, v_T = r4' - r3 omega4; P_d = -T_d r6', T_d = -F16 . e6 (W)."""
        dt = float(dt_s)
        if not dt > 0:
            raise ValueError(f"dt_s must be > 0 (got {dt_s})")
        known = self.prescribed_accelerations if accelerations is None else accelerations
        mf, _ = self._motor_forces(state)
        x, acc = self.ne.solve(state.q(), known, wrench, mf)
        th4, th6 = state.theta4_rad, state.theta6_rad
        Th = -(float(x[F34X]) * _cos(th4) + float(x[F34Y]) * _sin(th4))
        Td = -(float(x[F16X]) * _cos(th6) + float(x[F16Y]) * _sin(th6))
        vT = state.r4_dot_m_s - self.model.sheave_radius_m * state.omega4_rad_s
        if self._projection:
            new = self._step_projection(state, acc, dt)
        else:
            new = self._step_rk45(state, wrench, dt, known)
        return new, -Th * vT, -Td * state.r6_dot_m_s

    def _step_projection(self, s, acc, dt):
        m = self.model
        r4dd, r6dd, al5 = acc["r4dd"], acc["r6dd"], acc["alpha5"]
        if self.motors:   # semi-implicit Euler on the drum-driven lengths
            r4d = s.r4_dot_m_s + r4dd * dt
            r6d = s.r6_dot_m_s + r6dd * dt
            r4 = s.r4_m + r4d * dt
            r6 = s.r6_m + r6d * dt
        else:             # constant prescribed acceleration: exact
            r4 = s.r4_m + s.r4_dot_m_s * dt + 0.5 * r4dd * dt * dt
            r6 = s.r6_m + s.r6_dot_m_s * dt + 0.5 * r6dd * dt * dt
            r4d = s.r4_dot_m_s + r4dd * dt
            r6d = s.r6_dot_m_s + r6dd * dt
        if self.free:
            om5 = s.omega5_rad_s + al5 * dt
            th5 = s.theta5_rad + om5 * dt
        else:
            th5 = s.theta5_rad + s.omega5_rad_s * dt + 0.5 * al5 * dt * dt
            om5 = s.omega5_rad_s + al5 * dt
        r3, r5 = m.sheave_radius_m, m.r5_m
        th4g = s.theta4_rad + s.omega4_rad_s * dt
        th6g = s.theta6_rad + s.omega6_rad_s * dt
        try:
            th4, th6, _, _ = kin.solve_closure(self.cx, self.cy, r3, r4, r5, r6, th5, th4g, th6g, self.tol)
        except RuntimeError as exc:
            raise RuntimeError(f"front end at t = {s.t_s + dt:.4f} s (r4 = {r4:.3f} m, r6 = {r6:.3f} m, "
                               f"theta5 = {th5:.3f} rad): {exc}") from None
        om4, om6 = kin.velocities(r3, r4, r5, r6, th4, th5, th6, r4d, 0.0, r6d, om5)
        return FrontEndState(s.t_s + dt, r4, r5, r6, r4d, r6d, th4, th5, th6, om4, om5, om6, s.step + 1)

    def _rhs(self, wrench, known):
        m = self.model
        r3, r5 = m.sheave_radius_m, m.r5_m
        needs_ne = self.free or self.motors
        r4dd_k, r6dd_k, al5_k = known

        def f(t, y):
            r4, r6, r4d, r6d, th4, th5, th6, om4, om5, om6 = y
            if needs_ne:
                st = FrontEndState(t, r4, r5, r6, r4d, r6d, th4, th5, th6, om4, om5, om6)
                _, acc, _, _ = self.solve_dynamics(st, wrench, known)
                r4dd, r6dd, al5, al4, al6 = acc["r4dd"], acc["r6dd"], acc["alpha5"], acc["alpha4"], acc["alpha6"]
            else:
                r4dd, r6dd, al5 = r4dd_k, r6dd_k, al5_k
                al4, al6 = kin.accelerations(r3, r4, r5, r6, th4, th5, th6, r4d, 0.0, r6d, om4, om5, om6,
                                             r4dd, 0.0, r6dd, al5)
            return [r4d, r6d, r4dd, r6dd, om4, om5, om6, al4, al5, al6]

        return f

    def _step_rk45(self, s, wrench, dt, known):
        ic = self.model.cfg.integration
        sol = solve_ivp(self._rhs(wrench, known), (s.t_s, s.t_s + dt), list(s.q()), method="RK45",
                        rtol=ic.rtol, atol=ic.atol)
        if not sol.success:
            raise RuntimeError(f"RK45 failed at t = {s.t_s:.4f} s: {sol.message}")
        r4, r6, r4d, r6d, th4, th5, th6, om4, om5, om6 = sol.y[:, -1]
        return FrontEndState(s.t_s + dt, float(r4), s.r5_m, float(r6), float(r4d), float(r6d), float(th4),
                             float(th5), float(th6), float(om4), float(om5), float(om6), s.step + 1)
