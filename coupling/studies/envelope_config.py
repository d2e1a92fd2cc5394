"""The ``envelope:`` section of a sweep YAML: the operating-envelope study (docs/SWEEPS.md, "The
operating-envelope study"). Its axes are two design factors of a factorial design (the winch commands
of the dig phase, say), its target a fill factor at 1, 2 or 3 bucket lengths of drag, its limits peak
rope and boom-foot forces in SI units. :func:`check_envelope` refuses a bad section with the key path
(exit status 2 of ``coupling.sweep``; nothing is written)."""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, Literal, Sequence

from pydantic import Field

from coupling.studies.study_config import ConfigError, StudyModel, format_value

__all__ = ["LIMITS", "SI_SUFFIXES", "EnvelopeSpec", "check_envelope", "check_limits"]

# limit key -> the cell quantity it bounds (coupling.studies.envelope.QUANTITIES), an upper bound
LIMITS = {
    "max_hoist_tension_N": "peak_hoist_tension_N",
    "max_drag_tension_N": "peak_drag_tension_N",
    "max_boom_foot_force_N": "peak_boom_foot_force_N",
}
# unit suffixes of SI key names (a coherent SI unit, no prefix): a limit key must end in one
SI_SUFFIXES = ("_N", "_Nm", "_Pa", "_J", "_W", "_m", "_s", "_kg", "_m_s", "_rad")


class EnvelopeSpec(StudyModel):
    """``envelope:`` of a sweep YAML (see the module docstring and docs/SWEEPS.md)."""
    x: str = Field(min_length=1, description="design factor along the maps' x axis")
    y: str = Field(min_length=1, description="design factor along the maps' y axis")
    fill_target: float = Field(gt=0.0, le=3.0, strict=False,
                               description="fill factor (bucket's bank volume / rated capacity) to reach")
    fill_at: Literal[1, 2, 3, "final"] = Field(
        2, description="bucket lengths of drag the fill is judged at (its fill_factor_at_N_bucket_length(s)); "
                       "a run that did not drag that far is judged on its final fill; 'final': always the final fill")
    limits: dict[str, Any] = Field(default_factory=dict,
                                   description="upper limits in SI units: " + ", ".join(LIMITS))
    level: float = Field(0.95, gt=0.0, lt=1.0, description="confidence level of the intervals")
    bootstrap_resamples: int = Field(2000, ge=100, le=100000,
                                     description="bootstrap resamples of the replicates for the choice's uncertainty")
    bootstrap_seed: int = Field(0, ge=0, description="seed of the bootstrap's numpy Generator")


def check_limits(limits: dict[str, Any], where: str = "envelope.limits") -> dict[str, float]:
    """The limits as floats; ConfigError naming ``envelope.limits.<key>`` for a key without an SI
    unit suffix (``max_drag_tension_kN``), a limit this study does not know, or a value that is not
    a finite number >= 0."""
    out = {}
    for key, value in limits.items():
        k = f"{where}.{key}"
        if not any(key.endswith(s) for s in SI_SUFFIXES):
            stem = re.sub(r"_[^_]*$", "", key)
            hint = next((f"; give {name} (newtons)" for name in LIMITS if name.startswith(stem + "_")), "")
            raise ConfigError(f"{k}: limits are in SI units, the key's last part naming it (a key ending "
                              f"{', '.join(SI_SUFFIXES)}); {key.rsplit('_', 1)[-1]!r} is not one{hint}")
        if key not in LIMITS:
            raise ConfigError(f"{k}: unknown limit (allowed: {', '.join(LIMITS)})")
        if isinstance(value, str):   # PyYAML reads 1.0e6 (no sign in the exponent) as text
            try:
                value = float(value)
            except ValueError:
                pass
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{k}: must be a number in newtons, got {value!r}")
        if value < 0:
            raise ConfigError(f"{k}: must be >= 0 (an upper limit on a force magnitude), got {value!r}")
        out[key] = float(value)
    return out


def check_envelope(path: Path, cfg, keys: Sequence[str], points: Sequence, base_raw: dict,
                   base: Path) -> None:
    """ConfigError (``{path}: key.path: why``) for an envelope section that cannot be run: an axis
    that is not a design factor, a design that is not a factorial grid, a bad limit, or a design
    point whose coupled config ``coupling.run`` would refuse (a factor naming an unknown key, a
    level out of range): each point's config is validated here, before anything is written."""
    from coupling.core.config import load_config
    from coupling.studies.sweep_design import list_item_overrides

    env = cfg.envelope
    if cfg.design.kind != "factorial":
        raise ConfigError(f"{path}: design.kind: the envelope maps a grid: needs factorial, "
                          f"got {cfg.design.kind}")
    for axis in ("x", "y"):
        key = getattr(env, axis)
        if key not in keys:
            raise ConfigError(f"{path}: envelope.{axis}: {key!r} is not a design factor "
                              f"(design.factors: {', '.join(keys)})")
    if env.x == env.y:
        raise ConfigError(f"{path}: envelope.y: the same factor as envelope.x ({env.x!r})")
    try:
        check_limits(env.limits)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc.errors[0]}") from None
    for p in points:
        sets = [f"{k}={format_value(v)}" for k, v in
                list_item_overrides(base_raw, list(cfg.set.items()) + list(p.levels))]
        try:
            load_config(base, sets)
        except ConfigError as exc:
            levels = ", ".join(f"{k}={format_value(v)}" for k, v in p.levels)
            raise ConfigError(f"{path}: design.factors: the design point {levels} is refused by the "
                              f"coupled run's config ({base}): " + "; ".join(exc.errors)) from None
