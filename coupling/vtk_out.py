"""VTK snapshots of the disc bed for ParaView.

A snapshot is an XML UnstructuredGrid (``.vtu``) of vertex cells, one per disc, written with
pyevtk (binary, appended raw data). The DEM is 2-D: discs lie in the world x-y plane (x toward
the bucket, y up) and are padded to z = 0; vectors get a zero z component. Point data, SI units:

- ``radius_m``        disc radius, m
- ``velocity_m_s``    disc centre velocity (vx, vy, 0), m/s
- ``speed_m_s``       |v|, m/s
- ``contact_force_N`` magnitude of the summed contact force on the disc, N (for the whole
                      out-of-plane thickness of the DEM, see ``taichi_dem``)

In ParaView, a "Glyph" filter with a sphere source scaled by ``radius_m`` draws the discs.

Every file is written to a temporary name in the target folder and moved into place with
``os.replace``, so a run that dies never leaves a half-written snapshot or series.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Iterable, Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = ["write_snapshot", "write_series"]


def _as_points(name: str, a, n: int | None, width: int | None) -> np.ndarray:
    """Validate one input array: finite float64, shape (n,) or (n, width)."""
    arr = np.asarray(a, dtype=np.float64)
    want = (n,) if width is None else (n, width)
    if arr.ndim != len(want) or (width is not None and arr.shape[1] != width) or (
        n is not None and arr.shape[0] != n
    ):
        shape = "(N,)" if width is None else f"(N, {width})"
        raise ValueError(f"{name}: expected shape {shape} with N = {n}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero((~np.isfinite(arr.reshape(arr.shape[0], -1))).any(axis=1))[0])
        raise ValueError(f"{name}: non-finite value at disc index {bad}")
    return arr


def write_snapshot(
    path: str | os.PathLike,
    positions: np.ndarray,
    radii: np.ndarray,
    velocities: np.ndarray,
    contact_force: np.ndarray,
) -> Path:
    """Write one bed snapshot as a ParaView-readable ``.vtu`` file, atomically.

    positions (N, 2) m, radii (N,) m, velocities (N, 2) m/s, contact_force (N,) N (magnitude).
    ``path`` may end in ``.vtu`` or have no suffix (``.vtu`` is added). Returns the final path.
    """
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ValueError(f"positions: expected shape (N, 2), got {pos.shape}")
    n = pos.shape[0]
    pos = _as_points("positions", pos, n, 2)
    rad = _as_points("radii", radii, n, None)
    vel = _as_points("velocities", velocities, n, 2)
    fc = _as_points("contact_force", contact_force, n, None)
    if np.any(rad <= 0.0):
        raise ValueError(f"radii: every radius must be > 0 m, min is {rad.min()!r}")

    final = Path(path)
    if final.suffix != ".vtu":
        final = final.with_name(final.name + ".vtu")
    final.parent.mkdir(parents=True, exist_ok=True)

    from pyevtk.hl import pointsToVTK  # imported here: only runs that write VTK need it

    c = np.ascontiguousarray
    zeros = np.zeros(n)
    vx, vy = c(vel[:, 0]), c(vel[:, 1])
    data = {
        "radius_m": c(rad),
        "speed_m_s": np.hypot(vx, vy),
        "contact_force_N": c(fc),
        "velocity_m_s": (vx, vy, zeros.copy()),
    }
    # pyevtk appends ".vtu" itself, so give it a temporary stem in the target folder.
    fd, tmp_name = tempfile.mkstemp(prefix=f".{final.stem}.", suffix=".part", dir=final.parent)
    os.close(fd)
    os.unlink(tmp_name)
    written = None
    try:
        written = pointsToVTK(tmp_name, c(pos[:, 0]), c(pos[:, 1]), zeros, data=data)
        os.replace(written, final)
    finally:
        for leftover in (tmp_name, written):
            if leftover and os.path.exists(leftover):
                os.unlink(leftover)
    return final


def _atomic_write_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_series(
    pvd_path: str | os.PathLike, entries: Iterable[Sequence]
) -> Path:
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
    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
        "  <Collection>",
    ]
    last_t = -np.inf
    for i, entry in enumerate(entries):
        try:
            t_s, file = entry
        except (TypeError, ValueError):
            raise ValueError(f"entries[{i}]: expected a (t_s, file) pair, got {entry!r}") from None
        t = float(t_s)
        if not np.isfinite(t) or t < last_t:
            raise ValueError(
                f"entries[{i}].t_s: times must be finite and non-decreasing, got {t!r} after {last_t!r}"
            )
        last_t = t
        f = Path(file)
        if not f.is_absolute():
            # a bare name beside the .pvd is taken as relative to it, else relative to the cwd
            f = base / f if (base / f).exists() else Path.cwd() / f
        f = f.resolve()
        try:
            rel = f.relative_to(base).as_posix()
        except ValueError:
            rel = f.as_posix()
        lines.append(
            f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(rel)}/>'
        )
    lines += ["  </Collection>", "</VTKFile>", ""]
    _atomic_write_text(pvd, "\n".join(lines))
    return pvd
