"""VTK snapshots of the disc bed and their ParaView series (``vtk/discs_NNNNNN.vtu``,
``vtk/discs.pvd``).

A snapshot is written by the engine's one VTK writer, ``taichi_dem.output.write_discs_vtu``
(fields ``taichi_dem.output.VTK_FIELDS``: ``radius_m``, ``velocity_m_s``, ``speed_m_s``,
``omega_rad_s``, ``contact_normal_force_sum_N``; see its docstring for their meaning). This module
adds the ``.pvd`` collection that lists the snapshots with their simulated times.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable, Sequence
from xml.sax.saxutils import quoteattr

import numpy as np
from taichi_dem.output import VTK_FIELDS, write_discs_vtu

from coupling.io.files import atomic_write_text

__all__ = ["VTK_FIELDS", "write_snapshot", "write_series"]


def write_snapshot(path: str | os.PathLike, positions, radii, velocities, spins,
                   contact_normal_force_sum_N) -> Path:
    """One snapshot at ``path`` (``.vtu`` added if absent), atomically; returns the final path.
    positions (N, 2) m, radii (N,) m, velocities (N, 2) m/s, spins (N,) rad/s,
    contact_normal_force_sum_N (N,) N (``Simulation.contact_force_magnitudes``)."""
    return write_discs_vtu(path, positions, radii, velocities, spins, contact_normal_force_sum_N)


def write_series(pvd_path: str | os.PathLike, entries: Iterable[Sequence]) -> Path:
    """Write a ParaView ``.pvd`` collection listing snapshots with their simulated times.

    entries: (t_s, file) pairs. A relative ``file`` that exists beside the ``.pvd`` is taken as
    relative to it, otherwise relative to the current directory. Files are stored relative to the
    ``.pvd`` folder when they lie under it, so a run folder can be moved. Times must be finite and
    non-decreasing.
    """
    pvd = Path(pvd_path)
    if pvd.suffix != ".pvd":
        raise ValueError(f"pvd_path: must end in .pvd, got {str(pvd)!r}")
    base = pvd.parent.resolve()
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">', "  <Collection>"]
    last_t = -np.inf
    for i, entry in enumerate(entries):
        try:
            t_s, file = entry
        except (TypeError, ValueError):
            raise ValueError(f"entries[{i}]: expected a (t_s, file) pair, got {entry!r}") from None
        t = float(t_s)
        if not np.isfinite(t) or t < last_t:
            raise ValueError(f"entries[{i}].t_s: times must be finite and non-decreasing, got {t!r} "
                             f"after {last_t!r}")
        last_t = t
        f = Path(file)
        if not f.is_absolute():
            f = base / f if (base / f).exists() else Path.cwd() / f
        f = f.resolve()
        try:
            rel = f.relative_to(base).as_posix()
        except ValueError:
            rel = f.as_posix()
        lines.append(f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(rel)}/>')
    lines += ["  </Collection>", "</VTKFile>", ""]
    atomic_write_text(pvd, "\n".join(lines))
    return pvd
