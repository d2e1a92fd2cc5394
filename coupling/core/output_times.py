"""When a coupled run writes its output rows, VTK snapshots, GIF frames and checkpoints.

Not to be confused with :class:`coupling.core.schedule.OperatingSchedule` (the operating cycle's
rope-rate phases): this is output timing only, in whole DEM substeps.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coupling.core.config import ConfigError, CouplingConfig


@dataclass(frozen=True)
class OutputTimes:
    """Output rows in whole substeps.  Row n (1-based) ends at substep ``row_end(n)`` =
    round(n I / dt), the last row at round(duration / dt): each row is within half a substep of
    n x ``run.output_interval_s`` (I) and the run ends within half a substep of ``run.duration_s``.
    Where I / dt is not a whole number the rows hold floor or ceil of it substeps."""
    ends: np.ndarray            # substep at the end of each row, (n_rows,) int64
    dt_s: float
    rows_per_vtk: int | None    # a VTK snapshot every this many rows (None: none)
    rows_per_gif: int | None    # a GIF frame every this many rows, from the first (None: none)
    rows_per_ckpt: int | None   # a checkpoint every this many rows (None: none)

    @property
    def n_rows(self) -> int:
        return len(self.ends)

    @property
    def total_substeps(self) -> int:
        return int(self.ends[-1])

    def row_end(self, n: int) -> int:
        """Substeps done at the end of row n (n = 0: the start)."""
        return int(self.ends[n - 1]) if n > 0 else 0

    def row_substeps(self, i: int) -> int:
        """Substeps in row i (0-based: the row from row_end(i) to row_end(i + 1))."""
        return self.row_end(i + 1) - self.row_end(i)

    def row_time_s(self, n: int) -> float:
        """Simulated time at the end of row n, s (n = 0: the start)."""
        return self.row_end(n) * self.dt_s

    def vtk_due(self, n: int) -> bool:
        return bool(self.rows_per_vtk) and n % self.rows_per_vtk == 0

    def gif_due(self, n: int) -> bool:
        return bool(self.rows_per_gif) and (n - 1) % self.rows_per_gif == 0

    def checkpoint_due(self, n: int) -> bool:
        """A periodic checkpoint after row n (never after the last: the run is then complete)."""
        return bool(self.rows_per_ckpt) and n % self.rows_per_ckpt == 0 and n < self.n_rows


def make_output_times(cfg: CouplingConfig, dt_s: float) -> OutputTimes:
    """The output rows at substep ``dt_s``; ConfigError if ``coupling.exchange_every`` does not
    divide every row's substeps or a row would hold none."""
    I, D, k = cfg.run.output_interval_s, cfg.run.duration_s, cfg.coupling.exchange_every
    n_rows = max(1, int(round(D / I)))       # a whole number (config validation)
    ends = np.rint(np.arange(1, n_rows + 1) * I / dt_s).astype(np.int64)
    ends[-1] = int(round(D / dt_s))
    counts = np.diff(ends, prepend=0)
    per_row = I / dt_s
    if counts.min() < 1:
        raise ConfigError([f"run.output_interval_s: {I} s is shorter than the DEM substep "
                           f"({dt_s:.4g} s, dem.dt_s / dem.dt_fraction)"])
    if k > 1 and np.any(counts % k):
        lo, hi = int(counts.min()), int(counts.max())
        held = f"{lo}" if lo == hi else f"{lo} to {hi}"
        raise ConfigError([f"coupling.exchange_every: {k} does not divide the substeps per output row "
                           f"({held}: run.output_interval_s {I} s / dt {dt_s:.6g} s = {per_row:.4f}); "
                           "choose a divisor of it, or set dem.dt_s so that run.output_interval_s / "
                           "dem.dt_s is a whole multiple of coupling.exchange_every"])

    def every(interval):
        return None if interval is None else max(1, int(round(interval / I)))

    gif = every(cfg.output.gif_every_s) if cfg.output.gif else None
    return OutputTimes(ends, float(dt_s), every(cfg.output.vtk_interval_s), gif,
                       every(cfg.checkpoint.interval_s))
