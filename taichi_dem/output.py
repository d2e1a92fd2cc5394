"""ParaView output: disc positions, radii, velocities, spins and contact force magnitudes as VTK
unstructured-grid point data (pyevtk)."""
from __future__ import annotations

import os
import tempfile

import numpy as np


def write_vtk(sim, path) -> str:
    """Write ``path`` (.vtu is appended by pyevtk if absent) atomically; returns the file name."""
    from pyevtk.hl import pointsToVTK

    x = sim.positions()
    v = sim.velocities()
    data = dict(radius_m=np.ascontiguousarray(sim.radii()),
                vx_m_s=np.ascontiguousarray(v[:, 0]), vy_m_s=np.ascontiguousarray(v[:, 1]),
                omega_rad_s=np.ascontiguousarray(sim.spins()),
                contact_force_N=np.ascontiguousarray(sim.contact_force_magnitudes()))
    path = os.fspath(path)
    if path.endswith(".vtu"):
        path = path[:-4]
    folder = os.path.dirname(os.path.abspath(path))
    tmpdir = tempfile.mkdtemp(dir=folder, prefix=".tmp_vtk_")
    try:
        base = os.path.join(tmpdir, "out")
        z = np.zeros(x.shape[0])
        written = pointsToVTK(base, np.ascontiguousarray(x[:, 0]), np.ascontiguousarray(x[:, 1]), z, data=data)
        final = path + ".vtu"
        os.replace(written, final)
    finally:
        for f in os.listdir(tmpdir):
            os.remove(os.path.join(tmpdir, f))
        os.rmdir(tmpdir)
    return final
