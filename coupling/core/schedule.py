"""The operating cycle after the fill: rope-rate setpoints that take over from the mechanism's
constant prescribed accelerations (config section ``schedule``, docs/COUPLING.md).

A schedule is a list of phases started in order.  Each phase starts at the first output row at
which its trigger holds (``start_time_s``: the simulated time has reached it; ``start_after_s``:
that long has passed since the previous phase started; ``start_fill_factor``: the payload's bank
volume / struck capacity has reached it) and the previous phase has started.
From its start the rates it names (hoist span rate r4', drag rope rate r6', rigging rate omega5)
change linearly from their values at the start to their targets over ``ramp_s`` and are then
held; the rates it does not name are held at their values at its start.

The rates are imposed through the prescribed accelerations of the front end (prescribed mode),
an input of every mechanism step (``FrontEnd.accelerations``, passed to ``Stepper.advance``; the
model itself is never changed): once per output row, for the row interval [t, t + h]
(h = output interval in whole substeps),

    a = (v_sched(t + h) - v(t)) / h                  (m/s^2 or rad/s^2; constant over the interval)

with v(t) the state's rate now.  The prescribed integrator advances lengths and rates exactly
under a constant acceleration (r' = r'(t) + a tau, mechanism.stepper), so at every row the rate
equals the scheduled one to rounding: the schedule is followed piecewise linearly at row
resolution.  Before the first phase starts nothing is changed (the mechanism's own
``prescribed`` accelerations apply).

Sign conventions are those of the ``drive`` section: ``hoist_speed_m_s`` = r4' (+ pays out),
``drag_speed_m_s`` = -r6' (+ hauls in), ``rigging_rate_rad_s`` = omega5 (counter-clockwise +).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class _Started:
    t_s: float                 # row time the phase started (s)
    start: tuple[float, float, float]   # (r4', r6', omega5) at its start (m/s, m/s, rad/s)


class OperatingSchedule:
    """Phases from ``cfg.schedule.phases``; :meth:`update` once per output row."""

    def __init__(self, phases, row_dt_s: float):
        if not row_dt_s > 0:
            raise ValueError(f"row_dt_s must be > 0 (got {row_dt_s})")
        self.phases = tuple(phases)
        self.h = float(row_dt_s)
        self.started: list[_Started] = []

    # ---------------------------------------------------------------- queries
    @property
    def active(self) -> int:
        """Number of the phase in force (1-based), 0 before the first."""
        return len(self.started)

    def targets(self, k: int) -> tuple[float | None, float | None, float | None]:
        """(r4', r6', omega5) targets of phase k (0-based) in mechanism rates; None: held."""
        p = self.phases[k]
        return (p.hoist_speed_m_s,
                None if p.drag_speed_m_s is None else -float(p.drag_speed_m_s),
                p.rigging_rate_rad_s)

    def rates_at(self, t_s: float) -> tuple[float, float, float] | None:
        """The scheduled (r4', r6', omega5) at time t_s, or None before the first phase."""
        if not self.started:
            return None
        k = len(self.started) - 1
        st = self.started[k]
        f = min(1.0, max(0.0, (t_s - st.t_s) / float(self.phases[k].ramp_s)))   # linear ramp
        out = []
        for v0, tgt in zip(st.start, self.targets(k)):
            out.append(v0 if tgt is None else v0 + f * (float(tgt) - v0))
        return tuple(out)

    # ---------------------------------------------------------------- per output row
    def update(self, t_s: float, fill_factor: float, rates: tuple[float, float, float]):
        """Start the phases whose triggers hold at this row (in order), then return the prescribed
        accelerations (r4'', r6'', alpha5) for the next row interval, or None while no phase has
        started.  ``rates`` = the state's (r4', r6', omega5) now.  Idempotent for the same inputs
        (a resumed run calls it again at its checkpoint row)."""
        while len(self.started) < len(self.phases):
            p = self.phases[len(self.started)]
            prev_t = self.started[-1].t_s if self.started else 0.0
            go = ((p.start_time_s is not None and t_s >= float(p.start_time_s) - 1e-9)
                  or (p.start_after_s is not None and t_s - prev_t >= float(p.start_after_s) - 1e-9)
                  or (p.start_fill_factor is not None and fill_factor >= float(p.start_fill_factor)))
            if not go:
                break
            # a phase starts from the rates in force now (the previous phase's, as scheduled)
            now = self.rates_at(t_s) or tuple(float(v) for v in rates)
            self.started.append(_Started(float(t_s), tuple(float(v) for v in now)))
        want = self.rates_at(t_s + self.h)
        if want is None:
            return None
        # a = (v_sched(t + h) - v(t)) / h, constant over the row (exact under the prescribed integrator)
        return tuple((w - float(v)) / self.h for w, v in zip(want, rates))

    def summary(self) -> list[dict]:
        """Every phase with its trigger and, once started, its start time (s)."""
        out = []
        for k, p in enumerate(self.phases):
            trig = (f"t >= {p.start_time_s} s" if p.start_time_s is not None else
                    f"{p.start_after_s} s after the previous phase" if p.start_after_s is not None
                    else f"fill factor >= {p.start_fill_factor}")
            out.append(dict(name=p.name, trigger=trig, ramp_s=float(p.ramp_s),
                            start_s=self.started[k].t_s if k < len(self.started) else None))
        return out

    # ---------------------------------------------------------------- checkpoints
    def state_dict(self) -> dict:
        return dict(started=[dict(t_s=s.t_s, start=list(s.start)) for s in self.started])

    def load_state_dict(self, d: dict | None) -> None:
        self.started = [_Started(float(s["t_s"]), tuple(float(v) for v in s["start"]))
                        for s in (d or {}).get("started", [])]


def check_schedule(cfg, model) -> None:
    """The schedule sets prescribed rates: refuse it (ConfigError naming the key) where the
    mechanism ``model`` integrates them instead, or where the rigging hangs free."""
    from coupling.core.config import ConfigError

    phases = cfg.schedule.phases
    if not phases:
        return
    if model.cfg.mode != "prescribed":
        raise ConfigError([f"schedule.phases: rope-rate setpoints act on the prescribed rope motion, but the "
                           f"mechanism's mode is {model.cfg.mode!r} (use mechanism.overrides "
                           "motors.setpoints for winch commands, or mode: prescribed)"])
    free = model.cfg.rigging.theta5_mode == "free"
    for k, ph in enumerate(phases):
        if free and ph.rigging_rate_rad_s is not None:
            raise ConfigError([f"schedule.phases.{k}.rigging_rate_rad_s: the rigging hangs free "
                               "(mechanism rigging.theta5_mode: free); its rate cannot be set"])
