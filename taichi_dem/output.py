"""ParaView output: the one VTK writer of the project (``coupling.io.vtk`` calls it too).

A snapshot is an XML UnstructuredGrid (``.vtu``) of vertex cells, one per disc, written with
pyevtk (binary, appended raw data). The DEM is 2-D: discs lie in the x-y plane and are padded to
z = 0; vectors get a zero z component. Point data (``VTK_FIELDS``), SI units:

- ``radius_m``                     disc radius, m
- ``velocity_m_s``                 centre velocity (vx, vy, 0), m/s
- ``speed_m_s``                    |v|, m/s
- ``omega_rad_s``                  spin about z (counter-clockwise positive), rad/s
- ``contact_normal_force_sum_N``   the sum over the disc's contacts (discs and walls) of the normal
                                   force magnitudes |F_n| in the last step, N: a force-chain
                                   measure, not the magnitude of the net contact force (a disc
                                   squeezed equally from two sides has a large sum and a zero net
                                   force). For the whole out-of-plane thickness of the DEM.

In ParaView, a "Glyph" filter with a sphere source scaled by ``radius_m`` draws the discs.

The file is written to a hidden temporary name beside the target (created with the umask's
ordinary-file mode) and renamed into place, so a snapshot is never half-written.
"""
from __future__ import annotations

import os
import secrets
from pathlib import Path

import numpy as np

__all__ = ["VTK_FIELDS", "write_discs_vtu", "write_vtk"]

VTK_FIELDS = ("radius_m", "velocity_m_s", "speed_m_s", "omega_rad_s", "contact_normal_force_sum_N")


def _checked(name: str, a, shape: tuple) -> np.ndarray:
    """Finite float64 of the given shape (None entries match anything), else ValueError."""
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim != len(shape) or any(w is not None and s != w for s, w in zip(arr.shape, shape)):
        raise ValueError(f"{name}: expected shape {shape} (one row per disc), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero((~np.isfinite(arr.reshape(arr.shape[0], -1))).any(axis=1))[0])
        raise ValueError(f"{name}: non-finite value at disc index {bad}")
    return np.ascontiguousarray(arr)


def write_discs_vtu(path, positions, radii, velocities, spins, contact_normal_force_sum_N) -> Path:
    """Write one snapshot (``VTK_FIELDS``) to ``path`` (``.vtu`` added if absent), atomically.

    positions (N, 2) m, radii (N,) m (> 0), velocities (N, 2) m/s, spins (N,) rad/s,
    contact_normal_force_sum_N (N,) N. Returns the final path."""
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ValueError(f"positions: expected shape (N, 2), got {pos.shape}")
    n = pos.shape[0]
    pos = _checked("positions", pos, (n, 2))
    rad = _checked("radii", radii, (n,))
    vel = _checked("velocities", velocities, (n, 2))
    data = {"radius_m": rad,
            "velocity_m_s": (np.ascontiguousarray(vel[:, 0]), np.ascontiguousarray(vel[:, 1]), np.zeros(n)),
            "speed_m_s": np.hypot(vel[:, 0], vel[:, 1]),
            "omega_rad_s": _checked("spins", spins, (n,)),
            "contact_normal_force_sum_N": _checked("contact_normal_force_sum_N", contact_normal_force_sum_N, (n,))}
    if np.any(rad <= 0.0):
        raise ValueError(f"radii: every radius must be > 0 m, min is {rad.min()!r}")
    final = Path(path)
    if final.suffix != ".vtu":
        final = final.with_name(final.name + ".vtu")
    final.parent.mkdir(parents=True, exist_ok=True)
    from pyevtk.hl import pointsToVTK  # imported here: only runs that write VTK need it

    # pyevtk appends ".vtu" to the name it is given and opens it with open(): the umask's mode
    stem = final.with_name(f".{final.name}.{os.getpid()}-{secrets.token_hex(4)}")
    written = None
    try:
        written = pointsToVTK(str(stem), np.ascontiguousarray(pos[:, 0]), np.ascontiguousarray(pos[:, 1]),
                              np.zeros(n), data=data)
        os.replace(written, final)
    except BaseException:
        for leftover in (written, str(stem) + ".vtu"):
            if leftover and os.path.exists(leftover):
                os.unlink(leftover)
        raise
    return final


def write_vtk(sim, path) -> str:
    """Write the state of ``sim`` to ``path`` (.vtu appended if absent), atomically; returns the
    file name."""
    return str(write_discs_vtu(path, sim.positions(), sim.radii(), sim.velocities(), sim.spins(),
                               sim.contact_force_magnitudes()))
