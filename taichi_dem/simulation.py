"""The public engine class: a Simulation owns the disc, segment and body state and steps it.

Model (law, gravity, thickness, dt, domain) is fixed at construction; the state lives in packed
Taichi ndarrays (layout in :mod:`taichi_dem.layout`), allocated when the first step (or query) needs
them.  Two state buffers are used in turn: a substep reads one and writes the other.

The class is composed of one base per concern, each in its own module:

=====================  ==============================================================
:mod:`.scene`          model, host-side discs, walls and bodies, their validation, dt
:mod:`.arrays`         one allocation and packing of the device arrays, row growth
:mod:`.engine`         step / advance, the rebuild policy, staged body poses; queries
:mod:`.errors`         DEMError and the decoding of the kernels' flags
:mod:`.persistence`    save / load, the lazy reading of a save, format-1 upgrade
=====================  ==============================================================
"""
from __future__ import annotations

from .arrays import Arrays, HEX_DENSITY
from .engine import NO_POSE, Engine, Queries
from .errors import DEMError
from .persistence import FORMAT_VERSION, Persistence
from .scene import Z_MAX, Scene

_NO_POSE = NO_POSE          # the name scripts/profile_cut.py imports

__all__ = ["Simulation", "DEMError", "FORMAT_VERSION", "HEX_DENSITY", "NO_POSE", "Z_MAX"]


class Simulation(Scene, Arrays, Engine, Queries, Persistence):
    """A 2-D disc DEM simulation (see the package docstring for the API).

    ``Simulation(law, gravity=(0, -9.81), thickness_m=1.0, dt=None, *, wall_law=None, domain=None,
    dt_fraction=1/25, skin=None, max_overlap_fraction=0.25, max_neighbours=None,
    max_segments_per_disc=6, cell_capacity=None, track_energy=False, background_damping_per_s=0,
    pair_block=None)``: every argument is validated here (:class:`.scene.Scene`)."""
