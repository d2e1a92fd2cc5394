"""A finished run folder as the figures read it: time series, summary, resolved configs, the initial
bed (``timeseries.csv``, ``summary.json``, ``config.resolved.yaml``, ``mechanism.resolved.yaml``,
``bed_initial.npz``). A missing or broken optional file is an empty value with a RuntimeWarning, so
that the figures that do not need it are still drawn."""
from __future__ import annotations

import json
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mechanism.model import GRAVITY_M_S2

from coupling.io.files import read_csv

__all__ = ["Bed", "RunData", "load_run", "read_bed", "read_optional_json", "read_optional_yaml",
           "run_gravity_m_s2"]


def read_optional_json(path: Path) -> dict:
    """A JSON file as a dict; {} when absent, {} with a RuntimeWarning when unreadable."""
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except FileNotFoundError:
        return {}
    except (OSError, ValueError) as exc:
        warnings.warn(f"plot_run: cannot read {path.name}: {exc}", RuntimeWarning, stacklevel=3)
        return {}


def read_optional_yaml(path: Path) -> dict:
    """A YAML mapping as a dict; {} when absent, {} with a RuntimeWarning when unreadable."""
    try:
        import yaml

        with open(path, encoding="utf-8") as fh:
            out = yaml.safe_load(fh)
        return out if isinstance(out, dict) else {}
    except FileNotFoundError:
        return {}
    except Exception as exc:  # a broken YAML must not stop the plots
        warnings.warn(f"plot_run: cannot read {path.name}: {exc}", RuntimeWarning, stacklevel=3)
        return {}


@dataclass(frozen=True)
class Bed:
    """The initial DEM bed and the bucket polygon in the bucket frame (from bed_initial.npz)."""

    x_m: np.ndarray  # (N, 2) disc centres, world frame, m
    radius_m: np.ndarray  # (N,) m
    bucket_vertices_m: np.ndarray  # (M, 2) bucket polygon, bucket frame, m
    teeth_vertices_m: np.ndarray  # (K, 2) teeth polygon, bucket frame, m (may be empty)


def read_bed(path: Path) -> Bed | None:
    """The initial bed of ``bed_initial.npz``, or None (warned) when absent or unreadable."""
    if not path.exists():
        return None
    try:
        with np.load(path) as z:
            x = np.asarray(z["x_m"], dtype=float).reshape(-1, 2)
            r = np.asarray(z["radius_m"], dtype=float).reshape(-1)
            v = (
                np.asarray(z["bucket_vertices_m"], dtype=float).reshape(-1, 2)
                if "bucket_vertices_m" in z.files
                else np.zeros((0, 2))
            )
            teeth = (
                np.asarray(z["teeth_vertices_m"], dtype=float).reshape(-1, 2)
                if "teeth_vertices_m" in z.files
                else np.zeros((0, 2))
            )
    except Exception as exc:
        warnings.warn(f"plot_run: cannot read {path.name}: {exc}", RuntimeWarning, stacklevel=3)
        return None
    if len(r) != len(x):
        warnings.warn(
            f"plot_run: {path.name}: x_m has {len(x)} discs but radius_m {len(r)}; bed not drawn",
            RuntimeWarning,
            stacklevel=3,
        )
        return None
    return Bed(x, r, v, teeth)


@dataclass(frozen=True)
class RunData:
    """Everything a figure may draw from: columns, summary, resolved config, bed."""

    columns: dict[str, np.ndarray]
    summary: dict
    config: dict
    bed: Bed | None
    name: str
    gravity_m_s2: float = GRAVITY_M_S2   # g of the run's mechanism model (m/s^2, along -y)


def run_gravity_m_s2(mechanism_config: dict) -> float:
    """g (m/s^2) the run's mechanism model used: the ``gravity_m_s2`` key of its resolved mechanism
    config (``mechanism.resolved.yaml``), else the model's default when the key is absent."""
    g = mechanism_config.get("gravity_m_s2", GRAVITY_M_S2)
    return float(g) if isinstance(g, (int, float)) and not isinstance(g, bool) else GRAVITY_M_S2


def load_run(run_dir: str | os.PathLike) -> RunData:
    """Read a finished run folder (``coupling.io.run_folder``) into a :class:`RunData`."""
    run = Path(run_dir)
    csv_path = run / "timeseries.csv"
    if not csv_path.exists():
        raise FileNotFoundError(f"run_dir: no timeseries.csv in {run}")
    return RunData(
        columns=read_csv(csv_path),
        summary=read_optional_json(run / "summary.json"),
        config=read_optional_yaml(run / "config.resolved.yaml"),
        bed=read_bed(run / "bed_initial.npz"),
        name=run.name,
        gravity_m_s2=run_gravity_m_s2(read_optional_yaml(run / "mechanism.resolved.yaml")),
    )
