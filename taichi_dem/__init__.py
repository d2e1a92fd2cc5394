"""taichi_dem: a 2-D disc DEM engine in Taichi kernels.

2-D convention: every disc is a cylinder of out-of-plane thickness ``thickness_m`` (one value per
Simulation), so masses are rho pi r^2 thickness [kg] and every force, stiffness and wrench is for
that whole thickness, in newtons.  SI units throughout; world frame x to the right, y up.

    import taichi_dem as td
    td.init(arch="cpu", precision="f64")
    law = td.LinearSpringDashpot(k_n=1e6, restitution=0.5, friction=0.5, k_t_ratio=2/7)
    sim = td.Simulation(law=law, gravity=(0.0, -9.81), thickness_m=1.0, dt=None)
    sim.add_discs(x=..., radius=..., density=...)
    wall = sim.add_segment((0, 0), (1, 0))
    body = sim.add_body(vertices=..., segments=..., tags=...)
    sim.step(100); wall.force(); body.wrench(about=(0, 0))

Nothing here touches Taichi at import; :func:`init` starts the runtime once per process.
"""
from .runtime import current, init, thread_pinning
from .params import (BRIDGE_DECAY, LinearSpringDashpot, bridge_energy_J, bridge_force_N, contact_duration,
                     damping_ratio_clipped, damping_ratio_unclipped, restitution_clipped)
from .simulation import DEMError, Simulation
from .bodies import Body, Wall, Wrench
from .prep import fill_region, hex_lattice, settle
from .output import write_vtk
from .clumps import clump_geometry

__all__ = ["init", "current", "thread_pinning", "LinearSpringDashpot", "Simulation", "DEMError", "Body", "Wall",
           "Wrench", "fill_region", "hex_lattice", "settle", "write_vtk", "contact_duration",
           "damping_ratio_clipped", "damping_ratio_unclipped", "restitution_clipped", "clump_geometry",
           "BRIDGE_DECAY", "bridge_force_N", "bridge_energy_J"]
