"""What the study configs (scaling, sweep) share: their pydantic base, reading the YAML, and the
``--set key=value`` arguments each study passes to its child runs.

A study YAML names a ``base_config`` of the coupled run (a path relative to the study YAML) and the
values it changes per run as dotted key paths (``bed.disc_radius_m``); :func:`set_args` turns those
into ``--set`` arguments that ``coupling.run`` reads back as YAML.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from coupling.core.config import ConfigError, format_validation_error

__all__ = ["DEFAULT_RUN_COMMAND", "EXIT_BAD_CONFIG", "ConfigError", "Scalar", "SetValue", "StudyModel",
           "format_value", "load_yaml_mapping", "lookup", "parse_study", "resolve_beside", "set_args"]

DEFAULT_RUN_COMMAND = ("{python}", "-m", "coupling.run")
EXIT_BAD_CONFIG = 2   # the exit status of coupling.run (and of the studies) for a refused config

Scalar = bool | int | float | str
SetValue = bool | int | float | str | None   # None is passed as YAML null ("off")


class StudyModel(BaseModel):
    """Base of every study config section: unknown keys are errors, parsed values are frozen."""
    model_config = ConfigDict(extra="forbid", frozen=True)


def lookup(mapping: Any, key_path: str) -> Any:
    """The value at dotted ``key_path`` (``peaks.drag_tension_N.value``) or None when absent."""
    node = mapping
    for part in key_path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def format_value(value: Any) -> str:
    """A config value as text for ``--set key=value`` (read back as YAML by ``coupling.run``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (int, str)):
        return str(value)
    if value is None:
        return "null"
    return json.dumps(value)  # lists and mappings in JSON, which is YAML flow style


def set_args(overrides: Sequence[tuple[str, Any]]) -> list[str]:
    """``[--set, k=v, ...]`` in the given order (a later override of the same key wins)."""
    out: list[str] = []
    for key, value in overrides:
        out += ["--set", f"{key}={format_value(value)}"]
    return out


def load_yaml_mapping(path: Path) -> dict:
    """A YAML file whose top level is a mapping; :class:`ConfigError` when unreadable or not one."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of keys")
    return data


def resolve_beside(path_text: str, config_path: Path) -> Path:
    """A path from a study YAML: absolute, or relative to the folder of that YAML file."""
    p = Path(path_text).expanduser()
    return p if p.is_absolute() else (Path(config_path).parent / p)


def parse_study(path: Path, model: type[BaseModel], what: str):
    """Read a study YAML (scaling or sweep) into ``model`` and find its ``base_config``.

    Returns ``(cfg, base_path)``; :class:`ConfigError` names the bad key or the missing file."""
    raw = load_yaml_mapping(path)
    try:
        cfg = model.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, model, prefix=f"{path}: ")) from None
    base = resolve_beside(cfg.base_config, path)
    if not base.is_file():
        raise ConfigError(f"{path}: base_config: file {str(base)!r} not found "
                          f"(paths are relative to the folder of the {what} YAML)")
    return cfg, base
