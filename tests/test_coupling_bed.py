"""The bed generator: the refined (tiled) path for large beds gives a settled, non-overlapping bed
whose floor and walls carry its weight; the cache key follows every parameter and the format."""
import dataclasses

import numpy as np
import pytest

from coupling.core import bed as bedmod
from coupling.core import bed_spec
from coupling.core import observables


def _spec(**kw):
    d = dict(x_min_m=-0.8, x_max_m=0.8, floor_y_m=0.0, fill_height_m=0.4, wall_height_m=0.9,
             radius_m=0.02, radius_spread=0.1, density_kg_m3=2200.0, jitter=0.1, seed=3,
             thickness_m=1.0, k_n_N_m=2e6, restitution=0.3, friction=0.5, k_t_ratio=2 / 7,
             rolling_friction=0.05, dt_s=None, dt_fraction=0.05,
             domain_m=((-3.8, -1.0), (3.8, 2.0)), settle_rms_speed_m_s=0.02, settle_min_s=0.3,
             settle_max_s=3.0, arch="cpu", precision="f64", gravity_m_s2=9.81)
    d.update(kw)
    return bedmod.BedSpec(**d)


def test_key_changes_with_any_parameter_and_the_format(monkeypatch):
    s = _spec()
    assert s.key() == _spec().key()
    assert s.key() != _spec(seed=4).key() and s.key() != _spec(radius_m=0.021).key()
    assert s.key() != _spec(gravity_m_s2=9.80665).key()      # another gravity settles another bed
    k = s.key()
    monkeypatch.setattr(bed_spec, "BED_FORMAT", bed_spec.BED_FORMAT + 1)
    assert s.key() != k


def test_refined_bed_is_settled_and_carries_its_weight(taichi_runtime, tmp_path, monkeypatch):
    # ~380 discs refined from the ~95-disc bed of twice the radius (settled from the lattice)
    td = taichi_runtime
    monkeypatch.setattr(bed_spec, "TILE_MIN_DISCS", 200)
    spec = _spec()
    coarse = bedmod.coarse_spec(spec)
    assert bedmod.tiled(spec) and not bedmod.tiled(coarse)
    assert coarse.radius_m == 2 * spec.radius_m and coarse.key() != spec.key()
    bed = bedmod.get_bed(td, spec, tmp_path)
    assert bed.generated
    assert (tmp_path / coarse.key() / "meta.json").is_file()      # the coarse bed is cached too
    n_coarse = bedmod.get_bed(td, coarse, tmp_path).n_discs
    assert 3.3 * n_coarse < bed.n_discs <= 4 * n_coarse            # 2 x 2, a few seam discs left out
    import json
    meta = json.loads((bed.folder / "meta.json").read_text())
    assert meta["tiled"] is True
    assert meta["rms_speed_m_s"] < spec.settle_rms_speed_m_s
    assert meta["walls_over_weight"] == pytest.approx(1.0, abs=0.01)
    a = bed.arrays()
    x, r = a["x_m"], a["radius_m"]
    assert len(r) == meta["n_discs"] > 300
    # discs fill the whole bed (no empty tile) and stay inside it
    assert np.all(x[:, 0] - r >= spec.x_min_m - 0.05 * spec.radius_m)   # elastic overlap
    assert np.all(x[:, 0] + r <= spec.x_max_m + 0.05 * spec.radius_m)
    counts, _ = np.histogram(x[:, 0], bins=8, range=(spec.x_min_m, spec.x_max_m))
    assert counts.min() > 0.7 * counts.mean()
    walls = np.array(bedmod.bed_walls(spec), dtype=float)
    assert observables.max_overlap_ratio(x, r, walls) < 0.05       # resting contacts only
    # the settled surface is level across the tiles (no steps at the seams)
    assert spec.floor_y_m + 0.3 < bed.surface_y_m < spec.floor_y_m + spec.fill_height_m + 0.05
    # the run can continue it: a few more steps stay at rest
    sim = td.Simulation.load(str(bed.sim_path))
    sim.step(200)
    assert np.sqrt(2 * sim.kinetic_energy() / sim.masses().sum()) < spec.settle_rms_speed_m_s


def test_max_overlap_ratio_chunks_agree(monkeypatch):
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 1, (400, 2))
    r = rng.uniform(0.02, 0.03, 400)
    whole = observables.max_overlap_ratio(x, r, np.zeros((0, 2, 2)))
    monkeypatch.setattr(observables, "OVERLAP_CHUNK", 7)
    assert observables.max_overlap_ratio(x, r, np.zeros((0, 2, 2))) == whole > 0


def test_the_bed_settles_under_the_spec_gravity(taichi_runtime):
    """The DEM bed falls under the mechanism model's g (through BedSpec.gravity_m_s2), not a
    constant of its own: one free disc accelerates at -g."""
    from coupling.core.bed_generation import make_simulation

    td = taichi_runtime
    for g in (9.81, 3.71):
        sim = make_simulation(td, _spec(gravity_m_s2=g))
        sim.add_discs(x=np.array([[0.0, 1.5]]), radius=np.array([0.02]), density=np.array([2200.0]))
        n = 10
        sim.step(n)
        t = n * sim.dt
        assert sim.velocities()[0, 1] == pytest.approx(-g * t, rel=1e-9)      # v = -g t, free fall
