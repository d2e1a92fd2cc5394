"""Bad input and runaway states give clear errors naming what and where."""
import math

import numpy as np
import pytest


def _law(td, **kw):
    return td.LinearSpringDashpot(k_n=kw.pop("k_n", 1e6), restitution=0.5, friction=0.5, **kw)


def test_unknown_arch_and_precision(taichi_runtime):
    td = taichi_runtime
    with pytest.raises(ValueError, match="unknown arch 'tpu'"):
        td.init(arch="tpu")
    with pytest.raises(ValueError, match="unknown precision"):
        td.init(arch="cpu", precision="f16")


@pytest.mark.parametrize("kw, match", [
    (dict(k_n=-1.0), "k_n"), (dict(restitution=1.5), "restitution"), (dict(friction=-0.1), "friction"),
    (dict(k_t_ratio=0.0), "k_t_ratio"), (dict(rolling_friction=float("nan")), "rolling_friction"),
])
def test_bad_law_parameters(taichi_runtime, kw, match):
    td = taichi_runtime
    base = dict(k_n=1e6, restitution=0.5, friction=0.5)
    base.update(kw)
    with pytest.raises(ValueError, match=match):
        td.LinearSpringDashpot(**base)


def test_negative_radius_and_density(taichi_runtime):
    td = taichi_runtime
    sim = td.Simulation(law=_law(td))
    with pytest.raises(ValueError, match=r"radius\[1\]=-0.01"):
        sim.add_discs(x=[[0, 0], [1, 0]], radius=[0.01, -0.01], density=1000.0)
    with pytest.raises(ValueError, match=r"density\[0\]"):
        sim.add_discs(x=[[0, 0]], radius=[0.01], density=[0.0])
    with pytest.raises(ValueError, match=r"x must have shape"):
        sim.add_discs(x=[[0, 0, 0]], radius=[0.01], density=1.0)
    with pytest.raises(ValueError, match=r"x\[0\] is not finite"):
        sim.add_discs(x=[[np.nan, 0]], radius=[0.01], density=1.0)


def test_overlap_beyond_bound_at_insertion(taichi_runtime):
    td = taichi_runtime
    sim = td.Simulation(law=_law(td), max_overlap_fraction=0.2)
    sim.add_discs(x=[[0, 0], [0.5, 0], [0.515, 0.0]], radius=0.01, density=1000.0)
    with pytest.raises(ValueError, match="discs 1 and 2 overlap"):
        sim.step(1)
    sim2 = td.Simulation(law=_law(td))
    sim2.add_segment((-1, 0), (1, 0))
    sim2.add_discs(x=[[0, 0.001]], radius=0.01, density=1000.0)
    with pytest.raises(ValueError, match="disc 0 overlaps segment 0"):
        sim2.step(1)


def test_unstable_dt_refused_and_auto_dt_is_a_fraction_of_contact_time(taichi_runtime):
    td = taichi_runtime
    law = _law(td)
    sim = td.Simulation(law=law, dt=1e-2)
    sim.add_discs(x=[[0, 0]], radius=0.01, density=1000.0)
    with pytest.raises(ValueError, match="exceeds the stable bound"):
        sim.step(1)
    auto = td.Simulation(law=law)
    auto.add_discs(x=[[0, 0]], radius=0.01, density=1000.0)
    m = 1000 * math.pi * 1e-4
    tc = td.contact_duration(law.k_n, 0.5 * m, law.damping_ratio)
    assert auto.dt == pytest.approx(tc / 25, rel=1e-9)
    assert auto.dt < auto.stable_dt()


def test_pair_at_the_stable_bound_stays_bounded(taichi_runtime):
    # just under the bound an undamped colliding pair neither gains energy nor blows up
    td = taichi_runtime
    law = td.LinearSpringDashpot(k_n=1e6, restitution=1.0, friction=0.0, clip_normal=False)
    probe = td.Simulation(law=law)
    probe.add_discs(x=[[0, 0]], radius=0.01, density=1000.0)
    sim = td.Simulation(law=law, gravity=(0, 0), dt=probe.stable_dt() * 0.99, max_overlap_fraction=0.9,
                        domain=((-0.5, -0.5), (0.5, 0.5)))
    sim.add_discs(x=[[0, 0], [0.0205, 0]], radius=0.01, density=1000.0, v=[[0.1, 0], [-0.1, 0]])
    e0 = sim.kinetic_energy()
    sim.step(300)
    v = sim.velocities()
    assert v[0, 0] < 0 < v[1, 0]                          # they bounced apart
    assert sim.kinetic_energy() == pytest.approx(e0, rel=0.10)   # O((omega dt)^2) at this coarse step


def test_disc_leaving_domain_is_named(taichi_runtime):
    td = taichi_runtime
    sim = td.Simulation(law=_law(td), gravity=(0, 0), domain=((-1, -1), (1, 1)))
    sim.add_discs(x=[[0, 0], [0.5, 0.5]], radius=0.01, density=1000.0, v=[[0, 0], [10.0, 0]])
    with pytest.raises(td.DEMError, match=r"disc 1 at .* left the domain"):
        sim.advance(0.2)


def test_neighbour_capacity_overflow_is_reported(taichi_runtime):
    td = taichi_runtime
    x, r = td.fill_region(0, 0, 0.3, 0.3, 0.01, gap=0.01)
    sim = td.Simulation(law=_law(td), max_neighbours=3)
    sim.add_discs(x=x, radius=r, density=1000.0)
    with pytest.raises(td.DEMError, match="more than max_neighbours=3"):
        sim.step(1)


def test_bad_domain_and_gravity(taichi_runtime):
    td = taichi_runtime
    with pytest.raises(ValueError, match="domain"):
        td.Simulation(law=_law(td), domain=((0, 0), (-1, 1)))
    with pytest.raises(ValueError, match="gravity"):
        td.Simulation(law=_law(td), gravity=(0.0,))
    sim = td.Simulation(law=_law(td), domain=((0, 0), (1, 1)))
    sim.add_discs(x=[[2.0, 0.5]], radius=0.01, density=1.0)
    with pytest.raises(ValueError, match="disc 0 at .* outside the domain"):
        sim.step(1)


def test_cell_capacity_guard_names_the_cell(taichi_runtime):
    # a dense lattice puts about 4 discs in each linked cell (side 2 r_max + skin); a cap of 2 trips
    td = taichi_runtime
    x, r = td.fill_region(0.0, 0.0, 0.3, 0.3, 0.01, seed=1)
    sim = td.Simulation(law=_law(td), gravity=(0.0, 0.0), cell_capacity=2)
    sim.add_discs(x=x, radius=r, density=1000.0)
    with pytest.raises(td.DEMError, match=r"cell \d+ holds [3-9] discs, more than cell_capacity=2"):
        sim.step(1)
    ok = td.Simulation(law=_law(td), gravity=(0.0, 0.0))      # no limit by default
    ok.add_discs(x=x, radius=r, density=1000.0)
    ok.step(1)
