"""Columns recorded at the output interval.

The recorder only collects rows (dicts of floats) in memory; the CSV is rewritten whole and
atomically (``coupling.io.files``) at every checkpoint and at the end, so ``timeseries.csv`` is
never half-written.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable

import numpy as np

from coupling.io.files import atomic_write_text

# columns the coupling adds to the mechanism's own (see docs/COUPLING.md for definitions)
COUPLING_COLUMNS = ("cutting_fx_N", "cutting_fy_N", "bucket_fx_N", "bucket_fy_N", "bucket_moment_Nm",
                    "payload_kg", "fill_m3", "cutting_resistance_N", "cutting_moment_Nm",
                    "payload_discs", "tip_x_m", "tip_y_m", "dem_substep", "max_overlap_ratio")


class Recorder:
    """Rows with a fixed column order: the first row's keys, mechanism columns first."""

    def __init__(self, columns: Iterable[str] | None = None):
        self.columns: list[str] | None = list(columns) if columns is not None else None
        self.rows: list[list[float]] = []

    def append(self, row: dict) -> None:
        if self.columns is None:
            self.columns = list(row)
        missing = [c for c in self.columns if c not in row]
        if missing:
            raise KeyError(f"recorder: row lacks columns {missing}")
        self.rows.append([float(row[c]) for c in self.columns])

    def last_row(self) -> dict:
        """The last row as a dict (column -> float)."""
        return dict(zip(self.columns, self.rows[-1]))

    def __len__(self) -> int:
        return len(self.rows)

    def column(self, name: str) -> np.ndarray:
        i = self.columns.index(name)
        return np.array([r[i] for r in self.rows], dtype=float)

    def as_arrays(self) -> dict[str, np.ndarray]:
        a = np.array(self.rows, dtype=float).reshape(len(self.rows), len(self.columns or []))
        return {c: a[:, i] for i, c in enumerate(self.columns or [])}

    def nonfinite(self) -> list[str]:
        """Columns holding NaN or inf."""
        if not self.rows:
            return []
        a = np.array(self.rows, dtype=float)
        return [c for i, c in enumerate(self.columns) if not np.all(np.isfinite(a[:, i]))]

    def write_csv(self, path: str | Path) -> None:
        """Write all rows (repr precision, so a resumed run compares exactly) atomically."""
        lines = [",".join(self.columns or [])]
        lines += [",".join(repr(v) if math.isfinite(v) else "nan" for v in r) for r in self.rows]
        atomic_write_text(path, "\n".join(lines) + "\n")

    def state_dict(self) -> dict:
        return dict(columns=self.columns, rows=self.rows)

    @classmethod
    def from_state_dict(cls, d: dict) -> "Recorder":
        rec = cls(d["columns"])
        rec.rows = [list(map(float, r)) for r in d["rows"]]
        return rec
