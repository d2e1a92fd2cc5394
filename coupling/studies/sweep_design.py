"""The sweep's config and design: ``SweepConfig`` (the sweep YAML), the design points of a full
factorial or a Latin-hypercube sample, their stable run ids, and the replicates of each point with
their seeds (:mod:`coupling.studies.sweep_replicates`; docs/SWEEPS.md)."""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Sequence

from pydantic import Field, model_validator

from coupling.core.config import RunSection
from coupling.studies.study_config import (DEFAULT_RUN_COMMAND, ConfigError, Scalar, SetValue, StudyModel,
                                           load_yaml_mapping, lookup, parse_study)
from coupling.studies.envelope_config import EnvelopeSpec, check_envelope
from coupling.studies.sweep_replicates import stat_columns, sweep_seeds

DEFAULT_RESPONSES = (
    "fill_time_s", "final_payload_kg", "specific_energy_kWh_per_bcm",
    "peaks.drag_tension_N.value", "peaks.hoist_tension_N.value",
)
REPLICATE_COLUMNS = ("replicates", "failed_replicates")
STATUS_COLUMNS = ("status", "error", "wall_time_s", "attempts", "run_dir")


def csv_columns(factor_keys: Sequence[str], responses: Sequence[str]) -> list[str]:
    """The header of sweep.csv: run id, factors, responses (the mean over a point's replicates),
    each response's statistics (``<r>_std, <r>_ci95_lo, <r>_ci95_hi, <r>_n``), replicates, status."""
    return ["run_id", *factor_keys, *responses, *stat_columns(responses), *REPLICATE_COLUMNS,
            *STATUS_COLUMNS]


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
    # None: run.replicates of the base config (or of ``set``), else 1; strict: 2.0 or "2" is refused
    replicates: int | None = Field(None, ge=1, le=1000, strict=True,
                                   description="coupled runs per design point, each from its own seed")
    significance_level: float = Field(0.05, gt=0.0, lt=1.0, strict=True,
                                      description="level of the Welch t-tests between neighbouring points")
    # the operating-envelope study (coupling.studies.envelope): its axes, fill target and limits
    envelope: EnvelopeSpec | None = None


@dataclass(frozen=True)
class Point:
    """One design point: its stable id, its factor levels in design order and, with replicates,
    the base seed and the seed of each replicate (empty with one run per point)."""
    run_id: str
    levels: tuple[tuple[str, Any], ...]
    base_seed: int | None = None
    seeds: tuple[int, ...] = ()


@dataclass(frozen=True)
class Sweep:
    config_path: Path
    base_config: Path
    config: SweepConfig
    factor_keys: tuple[str, ...]
    points: tuple[Point, ...]
    replicates: int = 1          # runs per design point (the sweep's or the base config's)
    base_raw: dict = field(default_factory=dict, compare=False, repr=False)  # the base config's YAML


# ----------------------------------------------------------------------------------------------
# Key paths into lists (schedule.phases.1.drag_command)
# ----------------------------------------------------------------------------------------------

def _walk_set(doc: dict, parts: list[str], value: Any) -> tuple[str, ...] | None:
    """Set ``parts`` in ``doc`` (missing mappings are created, as ``coupling.run --set`` does);
    a part after a list is an item index.  Returns the path of the outermost list crossed, or
    None; ValueError names the list when an index is not one of its items."""
    node: Any = doc
    crossed = None
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            if not (part.isdigit() and int(part) < len(node)):
                raise ValueError(f"{'.'.join(parts[:i])} is a list of {len(node)} items: a key path "
                                 f"into it needs an item index 0..{len(node) - 1}, got {part!r}")
            crossed = crossed or tuple(parts[:i])
            if last:
                node[int(part)] = copy.deepcopy(value)
            elif not isinstance(node[int(part)], (dict, list)):
                node[int(part)] = {}
            node = node[int(part)]
            continue
        if last:
            node[part] = copy.deepcopy(value)
        else:
            if not isinstance(node.get(part), (dict, list)):
                node[part] = {}
            node = node[part]
    return crossed


def _get(doc: Any, parts: Sequence[str]) -> Any:
    node = doc
    for part in parts:
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            return None
    return node


def list_item_overrides(base_raw: dict, overrides: Sequence[tuple[str, Any]]) -> list[tuple[str, Any]]:
    """The ``--set`` overrides of one run with key paths through a list of the base config
    (``schedule.phases.1.drag_command``: item 1 of ``schedule.phases``) turned into one override of
    the whole list (``schedule.phases=[...]``, the base config's list with those items changed),
    after the other overrides; ``coupling.run --set`` itself creates mappings for path parts and
    cannot index a list.  Overrides through no list are passed on unchanged, in order;
    ``mechanism.overrides.*`` keys are the mechanism's dotted keys and are never split.
    ValueError (``key: why``) for an item index the list does not have."""
    doc = copy.deepcopy(base_raw)
    plain: list[tuple[str, Any]] = []
    lists: dict[tuple[str, ...], None] = {}
    for key, value in overrides:
        parts = key.split(".")
        if parts[:2] == ["mechanism", "overrides"]:
            plain.append((key, value))
            continue
        try:
            crossed = _walk_set(doc, parts, value)
        except ValueError as exc:
            raise ValueError(f"{key}: {exc}") from None
        if crossed is None:
            plain.append((key, value))
        else:
            lists[crossed] = None
    return plain + [(".".join(p), _get(doc, p)) for p in lists if _get(doc, p) is not None]


def run_overrides(sweep: Sweep, point: Point) -> list[tuple[str, Any]]:
    """The ``--set`` overrides of a run of design point ``point``: the sweep's ``set``, then the
    point's levels, with key paths into lists turned into whole lists (list_item_overrides)."""
    return list_item_overrides(sweep.base_raw, list(sweep.config.set.items()) + list(point.levels))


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


def _run_value(key: str, cfg: SweepConfig, base_raw: dict, base: Path) -> tuple[Any, str | None]:
    """(value, where) of ``key`` for every run: the sweep's ``set``, else the base config; where is
    None when neither gives it."""
    if key in cfg.set:
        return cfg.set[key], f"set.{key}"
    value = lookup(base_raw, key)
    return (value, f"base_config {str(base)!r}: {key}") if value is not None else (None, None)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def replicate_count(path: Path, cfg: SweepConfig, keys: Sequence[str], base_raw: dict, base: Path) -> int:
    """Runs per design point: the sweep's ``replicates``, else ``run.replicates`` of ``set`` or the
    base config, else 1; ConfigError when the two disagree, or run.replicates is a factor."""
    if "run.replicates" in keys:
        raise ConfigError(f"{path}: design: run.replicates cannot be a factor; give the runs per design "
                          "point as the sweep's replicates key")
    run_n, where = _run_value("run.replicates", cfg, base_raw, base)
    if where is not None and not (_is_int(run_n) and 1 <= run_n <= 1000):
        raise ConfigError(f"{path}: {where}: must be an integer, 1 <= value <= 1000 (got {run_n!r})")
    if cfg.replicates is None:
        return run_n if where is not None else 1
    if where is not None and run_n not in (1, cfg.replicates):
        raise ConfigError(f"{path}: replicates: {cfg.replicates}, but {where} is {run_n}; give the "
                          "replicates per design point in one place (the sweep's replicates key, or "
                          "run.replicates of the base config)")
    return cfg.replicates


def _base_seed(path: Path, point: Point, cfg: SweepConfig, base_raw: dict, base: Path) -> int:
    """The run.seed design point ``point`` starts from: its level, the set, the base config or the default."""
    levels = dict(point.levels)
    if "run.seed" in levels:
        seed, where = levels["run.seed"], "design: run.seed"
    else:
        seed, where = _run_value("run.seed", cfg, base_raw, base)
        if where is None:
            return int(RunSection.model_fields["seed"].default)
    if not (_is_int(seed) and 0 <= seed <= 2**31 - 1):
        raise ConfigError(f"{path}: {where}: must be an integer, 0 <= value <= 2147483647 (got {seed!r})")
    return seed


def load_sweep(path: Path) -> Sweep:
    """Parse and check a sweep YAML; :class:`ConfigError` names the bad key."""
    path = Path(path)
    cfg, base = parse_study(path, SweepConfig, "sweep")
    keys, points = design_points(cfg.design)
    clash = set(keys) & set(cfg.set)
    if clash:
        raise ConfigError(f"{path}: set: {sorted(clash)} are also design factors; give each "
                          "key in one place")
    cols = csv_columns(keys, cfg.responses)
    twice = sorted({c for c in cols if cols.count(c) > 1})
    if twice:
        raise ConfigError(f"{path}: responses: {twice} would be two columns of sweep.csv (a response "
                          "repeated, or named like a factor, a status column or another response's "
                          "statistics column)")
    base_raw = load_yaml_mapping(base)
    for p in points:   # a key path into a list must name one of its items
        try:
            list_item_overrides(base_raw, list(cfg.set.items()) + list(p.levels))
        except ValueError as exc:
            key = str(exc).split(":", 1)[0]
            where = "design.factors" if key in keys else "set"
            raise ConfigError(f"{path}: {where}.{exc}") from None
    if cfg.envelope is not None:
        check_envelope(path, cfg, keys, points, base_raw, base)
    n = replicate_count(path, cfg, keys, base_raw, base)
    if n > 1:
        bases = {p.run_id: _base_seed(path, p, cfg, base_raw, base) for p in points}
        seeds = sweep_seeds(bases.items(), n)
        points = [Point(p.run_id, p.levels, bases[p.run_id], tuple(seeds[p.run_id])) for p in points]
    return Sweep(path, base, cfg, keys, tuple(points), n, base_raw)
