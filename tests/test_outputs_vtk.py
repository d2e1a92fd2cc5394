"""VTK snapshots (the one writer, taichi_dem.output, called by coupling.io.vtk) round trip: the .vtu
is parsed back by the VTK XML format rules, not by pyevtk; the contact field is what its name says."""
import xml.etree.ElementTree as ET

from pathlib import Path

import numpy as np
import pytest

from coupling.io.vtk import VTK_FIELDS, write_series, write_snapshot

_DTYPES = {"Float64": "f8", "Float32": "f4", "Int32": "i4", "Int64": "i8", "UInt8": "u1", "UInt64": "u8"}


def read_vtu(path):
    """Minimal reader for an UnstructuredGrid with raw appended data (VTK XML file format):
    each array sits at its ``offset`` after the '_' that opens AppendedData, preceded by its byte
    count as the file's header_type."""
    raw = path.read_bytes()
    cut = raw.index(b"<AppendedData")
    root = ET.fromstring(raw[:cut] + b"</VTKFile>")
    order = "<" if root.get("byte_order") == "LittleEndian" else ">"
    head = np.dtype(order + _DTYPES[root.get("header_type", "UInt32")])
    start = raw.index(b"_", cut) + 1
    piece = root.find("UnstructuredGrid/Piece")
    arrays = {}
    for parent in ("Points", "PointData", "Cells"):
        for da in piece.find(parent):
            off = start + int(da.get("offset"))
            nbytes = int(np.frombuffer(raw, head, 1, off)[0])
            dt = np.dtype(order + _DTYPES[da.get("type")])
            a = np.frombuffer(raw, dt, nbytes // dt.itemsize, off + head.itemsize)
            ncomp = int(da.get("NumberOfComponents", "1"))
            arrays[da.get("Name")] = a.reshape(-1, ncomp) if ncomp > 1 else a
    return int(piece.get("NumberOfPoints")), int(piece.get("NumberOfCells")), arrays


def test_snapshot_round_trip(tmp_path):
    rng = np.random.default_rng(7)
    n = 257
    pos = rng.uniform(-5.0, 5.0, size=(n, 2))
    rad = rng.uniform(0.02, 0.08, size=n)
    vel = rng.normal(size=(n, 2))
    fc = rng.uniform(0.0, 1e4, size=n)
    w = rng.normal(size=n)
    out = write_snapshot(tmp_path / "vtk" / "snap_000001", pos, rad, vel, w, fc)
    assert out == tmp_path / "vtk" / "snap_000001.vtu"
    npts, ncells, a = read_vtu(out)
    assert npts == n and ncells == n  # one vertex cell per disc
    np.testing.assert_array_equal(a["points"][:, :2], pos)
    np.testing.assert_array_equal(a["points"][:, 2], 0.0)  # 2-D, padded to z = 0
    np.testing.assert_array_equal(a["radius_m"], rad)
    np.testing.assert_array_equal(a["velocity_m_s"][:, :2], vel)
    np.testing.assert_array_equal(a["velocity_m_s"][:, 2], 0.0)
    np.testing.assert_allclose(a["speed_m_s"], np.sqrt(vel[:, 0] ** 2 + vel[:, 1] ** 2), rtol=1e-15)
    np.testing.assert_array_equal(a["omega_rad_s"], w)
    np.testing.assert_array_equal(a["contact_normal_force_sum_N"], fc)
    assert set(a) == {"points", "connectivity", "offsets", "types", *VTK_FIELDS}
    np.testing.assert_array_equal(a["types"], 1)  # VTK_VERTEX
    np.testing.assert_array_equal(a["offsets"], np.arange(1, n + 1))
    assert sorted(p.name for p in out.parent.iterdir()) == ["snap_000001.vtu"]  # no temp left


def test_bad_snapshot_raises_and_writes_nothing(tmp_path):
    pos = np.zeros((3, 2))
    pos[1, 0] = np.nan
    with pytest.raises(ValueError, match="positions.*index 1"):
        write_snapshot(tmp_path / "s.vtu", pos, np.ones(3), np.zeros((3, 2)), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="radii"):
        write_snapshot(tmp_path / "s.vtu", np.zeros((3, 2)), np.ones(2), np.zeros((3, 2)), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="radii"):
        write_snapshot(tmp_path / "s.vtu", np.zeros((3, 2)), np.zeros(3), np.zeros((3, 2)), np.zeros(3), np.zeros(3))
    assert list(tmp_path.iterdir()) == []


def test_series_lists_times_and_relative_files(tmp_path):
    vtk = tmp_path / "vtk"
    files = []
    for k in range(3):
        files.append(write_snapshot(vtk / f"s{k}", np.full((2, 2), float(k)), np.ones(2), np.zeros((2, 2)), np.zeros(2), np.zeros(2)))
    pvd = write_series(tmp_path / "bed.pvd", [(0.1 * k, f) for k, f in enumerate(files)])
    root = ET.parse(pvd).getroot()
    assert root.get("type") == "Collection"
    ds = root.findall("Collection/DataSet")
    assert [float(d.get("timestep")) for d in ds] == pytest.approx([0.0, 0.1, 0.2])
    assert [d.get("file") for d in ds] == ["vtk/s0.vtu", "vtk/s1.vtu", "vtk/s2.vtu"]
    for d in ds:  # every listed file resolves from the .pvd folder
        assert (pvd.parent / d.get("file")).exists()
    with pytest.raises(ValueError, match=r"entries\[1\].t_s"):
        write_series(tmp_path / "bad.pvd", [(0.2, files[0]), (0.1, files[1])])
    assert not (tmp_path / "bad.pvd").exists()


def test_contact_field_is_the_sum_of_normal_force_magnitudes(taichi_runtime, tmp_path):
    """Two equal discs stacked on a floor, at rest: the top one presses on the bottom one with its
    weight m g, the floor carries 2 m g. The bottom disc's net contact force is m g (up), but its
    field is |F_n| summed over its two contacts, m g + 2 m g = 3 m g; the top disc's is m g."""
    td = taichi_runtime
    r, rho, thick, g = 0.01, 2000.0, 0.1, 9.81
    m = rho * np.pi * r * r * thick                    # a disc is a cylinder of the DEM thickness
    law = td.LinearSpringDashpot(k_n=1e6, restitution=0.3, friction=0.5)
    sim = td.Simulation(law=law, thickness_m=thick, gravity=(0.0, -g), domain=((-0.1, -0.1), (0.1, 0.2)))
    sim.add_discs(x=[[0.0, r], [0.0, 3.0 * r]], radius=[r, r], density=rho)
    sim.add_segment((-0.1, 0.0), (0.1, 0.0))
    td.settle(sim, ke_per_disc_J=1e-12, max_time_s=2.0)
    f = td.write_vtk(sim, tmp_path / "stack")
    _, _, a = read_vtu(Path(f))
    np.testing.assert_allclose(a["contact_normal_force_sum_N"], [3 * m * g, m * g], rtol=2e-3)
