"""Single precision (``td.init(precision="f32")``) in a child process, since a process holds one
Taichi runtime: the same closed forms must hold within the tolerances the f64 tests use."""
import json
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import json, math
    import numpy as np
    import taichi_dem as td

    td.init(arch="cpu", precision="f32")
    out = {}
    # two-disc normal impact: restitution
    e, r, v0 = 0.5, 0.01, 0.5
    law = td.LinearSpringDashpot(k_n=1e5, restitution=e, friction=0.0)
    sim = td.Simulation(law=law, gravity=(0.0, 0.0), thickness_m=0.1, dt_fraction=1 / 400,
                        domain=((-0.2, -0.1), (0.2, 0.1)))
    sim.add_discs(x=[[-r - 1e-4, 0.0], [r + 1e-4, 0.0]], radius=[r, r], density=2000.0,
                  v=[[v0, 0.0], [-v0, 0.0]])
    sim.advance(0.01)
    v = sim.velocities()
    out["restitution"] = float((v[1, 0] - v[0, 0]) / (2 * v0))
    # a settled bed in a box (as tests/test_dem_bed.py): the walls carry the whole weight
    law = td.LinearSpringDashpot(k_n=5e6, restitution=0.4, friction=0.5)
    sim = td.Simulation(law=law, gravity=(0.0, -9.81), thickness_m=0.2)
    x, rr = td.fill_region(0.0, 0.0, 0.8, 0.5, 0.01, radius_max=0.013, n_max=400, seed=0)
    sim.add_discs(x=x, radius=rr, density=2600.0)
    walls = [sim.add_segment((0.0, 0.0), (0.8, 0.0)), sim.add_segment((0.0, 0.0), (0.0, 0.8)),
             sim.add_segment((0.8, 0.0), (0.8, 0.8))]
    sim.settle(ke_per_disc_J=1e-7, max_time_s=5.0)   # f32 positions resolve ~3e-8 m at 0.5 m
    f = sum(w.force() for w in walls)
    out["walls_over_weight"] = float(-f[1] / (sim.masses().sum() * 9.81))
    print(json.dumps(out))
""")


def test_f32_restitution_and_bed_weight(tmp_path):
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert abs(out["restitution"] - 0.5) < 0.005
    assert abs(out["walls_over_weight"] - 1.0) < 0.005
