"""The operating cycle (config section ``schedule``, docs/COUPLING.md): rope-rate setpoints that
take over from the paper front end's constant prescribed accelerations, or the winch commands of
the physical front end (dig, hoist out, carry, dump).

A schedule is a list of phases started in order.  Each phase starts at the first output row at
which its trigger holds (``start_time_s``: the simulated time has reached it; ``start_after_s``:
that long has passed since the previous phase started; ``start_fill_factor``: the payload's bank
volume / struck capacity has reached it; ``start_bucket_x_below_m`` / ``start_bucket_y_above_m``:
the bucket frame's origin has come that near the machine / that high; ``start_hoist_tension_above_N``
/ ``start_drag_tension_above_N``: that rope's tension has reached it) and the previous phase has
started.  From its start the channels it names change linearly from their values at the start to
their targets over ``ramp_s`` and are then held; the channels it does not name are held at their
values at its start.

Channels.  Paper front end (``channels="rates"``): hoist span rate r4', drag rope rate r6',
rigging rate omega5.  Physical front end (``channels="commands"``): the hoist and drag winch
commands (u_hoist, u_drag) in [-1, 1]; the front end evaluates the ramp at every step
(:class:`Ramp`), so commands are exact functions of time, not of rows.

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
from typing import NamedTuple


@dataclass
class _Started:
    t_s: float                 # row time the phase started (s)
    start: tuple[float, ...]   # the channels at its start: (r4', r6', omega5) m/s, m/s, rad/s, or (u_h, u_d)


class Ramp(NamedTuple):
    """Channels changing linearly from ``start`` at ``t0_s`` to ``target`` over ``ramp_s``, then held:
    a phase's rates (paper front end) or winch commands (physical front end)."""
    t0_s: float
    ramp_s: float
    start: tuple[float, ...]
    target: tuple[float, ...]

    def at(self, t_s: float) -> tuple[float, ...]:
        f = (t_s - self.t0_s) / self.ramp_s
        f = 0.0 if f < 0.0 else 1.0 if f > 1.0 else f          # linear ramp, then held
        return tuple(a + f * (b - a) for a, b in zip(self.start, self.target))

    @classmethod
    def held(cls, values, t_s: float = 0.0) -> "Ramp":
        v = tuple(float(x) for x in values)
        return cls(float(t_s), 1.0, v, v)


class TriggerInputs(NamedTuple):
    """What the triggers read at an output row (SI)."""
    t_s: float
    fill_factor: float
    bucket_x_m: float = float("nan")
    bucket_y_m: float = float("nan")
    hoist_tension_N: float = float("nan")
    drag_tension_N: float = float("nan")


class OperatingSchedule:
    """Phases from ``cfg.schedule.phases``; :meth:`update` (rates) or :meth:`start_due` and
    :meth:`ramp` (commands) once per output row."""

    def __init__(self, phases, row_dt_s: float, channels: str = "rates"):
        if not row_dt_s > 0:
            raise ValueError(f"row_dt_s must be > 0 (got {row_dt_s})")
        if channels not in ("rates", "commands"):
            raise ValueError(f"channels: 'rates' or 'commands', got {channels!r}")
        self.phases = tuple(phases)
        self.h = float(row_dt_s)
        self.channels = channels
        self.started: list[_Started] = []

    # ---------------------------------------------------------------- queries
    @property
    def active(self) -> int:
        """Number of the phase in force (1-based), 0 before the first."""
        return len(self.started)

    def targets(self, k: int) -> tuple[float | None, ...]:
        """Targets of phase k (0-based): (r4', r6', omega5) in mechanism rates, or (u_hoist,
        u_drag); None: held."""
        p = self.phases[k]
        if self.channels == "commands":
            return p.hoist_command, p.drag_command
        return (p.hoist_speed_m_s,
                None if p.drag_speed_m_s is None else -float(p.drag_speed_m_s),
                p.rigging_rate_rad_s)

    def rates_at(self, t_s: float) -> tuple[float, ...] | None:
        """The scheduled channels at time t_s, or None before the first phase."""
        r = self.ramp()
        return None if r is None else r.at(t_s)

    def ramp(self) -> Ramp | None:
        """The :class:`Ramp` of the phase in force (channels it does not name held at their values
        at its start), or None before the first phase."""
        if not self.started:
            return None
        k = len(self.started) - 1
        st = self.started[k]
        target = tuple(v0 if tgt is None else float(tgt) for v0, tgt in zip(st.start, self.targets(k)))
        return Ramp(st.t_s, float(self.phases[k].ramp_s), st.start, target)

    # ---------------------------------------------------------------- per output row
    @staticmethod
    def fires(p, inp: TriggerInputs, prev_t_s: float) -> bool:
        """Whether phase ``p``'s trigger holds at the row ``inp`` (the previous phase started at
        ``prev_t_s``; NaN inputs never fire)."""
        key, v = p.trigger
        if key == "start_time_s":
            return inp.t_s >= v - 1e-9
        if key == "start_after_s":
            return inp.t_s - prev_t_s >= v - 1e-9
        if key == "start_fill_factor":
            return inp.fill_factor >= v
        if key == "start_bucket_x_below_m":
            return inp.bucket_x_m <= v
        if key == "start_bucket_y_above_m":
            return inp.bucket_y_m >= v
        if key == "start_hoist_tension_above_N":
            return inp.hoist_tension_N >= v
        return inp.drag_tension_N >= v                    # start_drag_tension_above_N

    def start_due(self, inp: TriggerInputs, now: tuple[float, ...]) -> None:
        """Start the phases whose triggers hold at this row, in order; ``now`` = the channels in
        force (a phase starts from the previous phase's scheduled values, else from ``now``)."""
        while len(self.started) < len(self.phases):
            p = self.phases[len(self.started)]
            prev_t = self.started[-1].t_s if self.started else 0.0
            if not self.fires(p, inp, prev_t):
                break
            start = self.rates_at(inp.t_s) or tuple(float(v) for v in now)
            self.started.append(_Started(float(inp.t_s), tuple(float(v) for v in start)))

    def update(self, t_s, fill_factor: float | None = None, rates=None, **inputs):
        """Rates: start the phases whose triggers hold at this row (in order), then return the
        prescribed accelerations (r4'', r6'', alpha5) for the next row interval, or None while no
        phase has started.  ``rates`` = the state's (r4', r6', omega5) now; ``t_s`` a time (with
        ``fill_factor`` and, as keywords, the other :class:`TriggerInputs`) or a TriggerInputs.
        Idempotent for the same inputs (a resumed run calls it again at its checkpoint row)."""
        inp = t_s if isinstance(t_s, TriggerInputs) else TriggerInputs(float(t_s), float(fill_factor), **inputs)
        self.start_due(inp, rates)
        want = self.rates_at(inp.t_s + self.h)
        if want is None:
            return None
        # a = (v_sched(t + h) - v(t)) / h, constant over the row (exact under the prescribed integrator)
        return tuple((w - float(v)) / self.h for w, v in zip(want, rates))

    def summary(self) -> list[dict]:
        """Every phase with its trigger and, once started, its start time (s)."""
        out = []
        for k, p in enumerate(self.phases):
            key, v = p.trigger
            trig = {"start_time_s": f"t >= {v} s", "start_after_s": f"{v} s after the previous phase",
                    "start_fill_factor": f"fill factor >= {v}",
                    "start_bucket_x_below_m": f"bucket x <= {v} m",
                    "start_bucket_y_above_m": f"bucket y >= {v} m",
                    "start_hoist_tension_above_N": f"hoist tension >= {v} N",
                    "start_drag_tension_above_N": f"drag tension >= {v} N"}[key]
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
    """Refuse (ConfigError naming the key) a schedule the front end ``model`` cannot follow: rope
    rates where the paper model integrates them (motors mode) or for a rigging that hangs free;
    rates on the physical front end, or commands on the paper one; a trigger that can never fire."""
    from coupling.core.config import COMMAND_TARGETS, RATE_TARGETS, ConfigError
    from coupling.core.world import is_physical      # (world imports this module: import here)

    phases = cfg.schedule.phases
    if not phases:
        return
    physical = is_physical(model)
    errors = []
    for k, ph in enumerate(phases):
        key = f"schedule.phases.{k}"
        given = [n for n in (COMMAND_TARGETS if not physical else RATE_TARGETS) if getattr(ph, n) is not None]
        for n in given:
            errors.append(f"{key}.{n}: " + (
                "the physical front end (a `physical` section in the mechanism config) is driven by "
                "winch commands: use hoist_command / drag_command" if physical else
                "winch commands drive the physical front end; this mechanism config has no `physical` "
                "section (the paper model takes hoist_speed_m_s / drag_speed_m_s / rigging_rate_rad_s)"))
        errors += _never_fires(cfg, model, physical, k, ph)
    if errors:
        raise ConfigError(errors)
    if physical:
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


def _never_fires(cfg, model, physical: bool, k: int, ph) -> list[str]:
    """``key: why`` for a trigger that cannot fire in this run: after its end, beyond the machine's
    reach, or above the pull the drive can exert."""
    key, v = ph.trigger
    at = f"schedule.phases.{k}.{key}"
    d = cfg.run.duration_s
    front = model.front if physical else model
    if key in ("start_time_s", "start_after_s") and v > d:
        return [f"{at}: {v} s is after the run's end (run.duration_s = {d} s); the phase can never start"]
    if key == "start_bucket_y_above_m" and v >= front.boom_point_m[1]:
        return [f"{at}: {v} m is above the boom point (y = {front.boom_point_m[1]:.4g} m); the bucket "
                "hangs below it and can never reach it"]
    if key == "start_bucket_x_below_m" and v <= front.fairlead_m[0]:
        return [f"{at}: {v} m is behind the drag fairlead (x = {front.fairlead_m[0]:.4g} m); the bucket "
                "can never be hauled in that far"]
    if key in ("start_hoist_tension_above_N", "start_drag_tension_above_N"):
        if not physical:
            return [f"{at}: a tension trigger needs the physical front end (rigid ropes carry "
                    "whatever the prescribed path demands)"]
        winch = model.hoist_winch if key.startswith("start_hoist") else model.drag_winch
        if v > winch.stall_pull_N:
            return [f"{at}: {v:g} N is above the {winch.name} drive's stall pull "
                    f"({winch.stall_pull_N:g} N, physical.{winch.name}_winch.stall_pull_N): the winch "
                    "stops before its rope reaches it"]
    return []
