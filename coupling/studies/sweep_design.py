"""The sweep's config and design: ``SweepConfig`` (the sweep YAML), the design points of a full
factorial or a Latin-hypercube sample, and their stable run ids (docs/SWEEPS.md)."""
from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Sequence

from pydantic import Field, model_validator

from coupling.studies.study_config import (DEFAULT_RUN_COMMAND, ConfigError, Scalar, SetValue, StudyModel,
                                           parse_study)

DEFAULT_RESPONSES = (
    "fill_time_s", "final_payload_kg", "specific_energy_kWh_per_bcm",
    "peaks.drag_tension_N.value", "peaks.hoist_tension_N.value",
)


# ----------------------------------------------------------------------------------------------
# Config and design
# ----------------------------------------------------------------------------------------------

class DesignSpec(StudyModel):
    """``kind: factorial`` with ``factors: {key.path: [levels]}``, or ``kind: latin_hypercube``
    with ``ranges: {key.path: [low, high]}``, ``count`` and ``seed``."""
    kind: Literal["factorial", "latin_hypercube"]
    factors: dict[str, list[Scalar]] | None = None
    ranges: dict[str, tuple[float, float]] | None = None
    count: int | None = Field(None, ge=1, le=100000)
    seed: int | None = Field(None, ge=0)

    @model_validator(mode="after")
    def _check(self):
        if self.kind == "factorial":
            if not self.factors:
                raise ValueError("design.factors: a factorial design needs at least one factor "
                                 "as key.path: [level, ...]")
            if self.ranges is not None or self.count is not None or self.seed is not None:
                raise ValueError("design: ranges, count and seed belong to kind: latin_hypercube")
            for key, levels in self.factors.items():
                if not levels:
                    raise ValueError(f"design.factors.{key}: needs at least one level")
                if len({json.dumps(v) for v in levels}) != len(levels):
                    raise ValueError(f"design.factors.{key}: levels must be distinct, got {levels}")
        else:
            if not self.ranges:
                raise ValueError("design.ranges: a latin_hypercube design needs at least one "
                                 "range as key.path: [low, high]")
            if self.factors is not None:
                raise ValueError("design.factors belongs to kind: factorial")
            if self.count is None or self.seed is None:
                raise ValueError("design: latin_hypercube needs count (>= 1) and seed (>= 0)")
            for key, (lo, hi) in self.ranges.items():
                if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                    raise ValueError(f"design.ranges.{key}: need finite low < high, got [{lo}, {hi}]")
        return self


class SweepConfig(StudyModel):
    base_config: str = Field(min_length=1)
    run_command: tuple[str, ...] = Field(DEFAULT_RUN_COMMAND, min_length=1)
    design: DesignSpec
    responses: tuple[str, ...] = Field(DEFAULT_RESPONSES, min_length=1)
    set: dict[str, SetValue] = Field(default_factory=dict)
    timeout_s: float = Field(3600.0, gt=0.0)
    retries: int = Field(1, ge=0, le=5)
    workers: int = Field(2, ge=1, le=1024)
    threads_key: str | None = Field("run.cpu_threads", min_length=1)


@dataclass(frozen=True)
class Point:
    """One design point: its stable id and its factor levels in design order."""
    run_id: str
    levels: tuple[tuple[str, Any], ...]


@dataclass(frozen=True)
class Sweep:
    config_path: Path
    base_config: Path
    config: SweepConfig
    factor_keys: tuple[str, ...]
    points: tuple[Point, ...]


def run_id(levels: Sequence[tuple[str, Any]]) -> str:
    """Stable id of a design point: a hash of its factor levels (order of keys does not matter)."""
    text = json.dumps(sorted([k, v] for k, v in levels), separators=(",", ":"))
    return "run-" + hashlib.sha1(text.encode("utf-8")).hexdigest()[:10]


def latin_hypercube(ranges: dict[str, tuple[float, float]], count: int, seed: int) -> list[dict]:
    """``count`` points of a Latin-hypercube sample (McKay, Beckman & Conover 1979) of ``ranges``,
    from ``scipy.stats.qmc.LatinHypercube``; values rounded to 6 significant digits."""
    from scipy.stats import qmc

    try:
        sampler = qmc.LatinHypercube(d=len(ranges), rng=seed)
    except TypeError:  # scipy < 1.15
        sampler = qmc.LatinHypercube(d=len(ranges), seed=seed)
    unit = sampler.random(count)
    lo = [r[0] for r in ranges.values()]
    hi = [r[1] for r in ranges.values()]
    scaled = qmc.scale(unit, lo, hi)
    return [{k: float(f"{v:.6g}") for k, v in zip(ranges, row)} for row in scaled]


def design_points(design: DesignSpec) -> tuple[tuple[str, ...], list[Point]]:
    """The factor keys and every design point, in a fixed order."""
    if design.kind == "factorial":
        keys = tuple(design.factors)
        combos = [dict(zip(keys, c)) for c in itertools.product(*design.factors.values())]
    else:
        keys = tuple(design.ranges)
        combos = latin_hypercube(design.ranges, design.count, design.seed)
    points = [Point(run_id(tuple(c.items())), tuple(c.items())) for c in combos]
    ids = [p.run_id for p in points]
    if len(set(ids)) != len(ids):
        raise ConfigError("design: two design points have the same factor levels")
    return keys, points


def load_sweep(path: Path) -> Sweep:
    """Parse and check a sweep YAML; :class:`ConfigError` names the bad key."""
    path = Path(path)
    cfg, base = parse_study(path, SweepConfig, "sweep")
    keys, points = design_points(cfg.design)
    clash = set(keys) & set(cfg.set)
    if clash:
        raise ConfigError(f"{path}: set: {sorted(clash)} are also design factors; give each "
                          "key in one place")
    return Sweep(path, base, cfg, keys, tuple(points))
