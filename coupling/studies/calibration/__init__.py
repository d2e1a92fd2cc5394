"""Soil calibration tests behind ``python -m coupling.calibrate`` (issue 15, item 3).

One module per test, each a function of a :class:`coupling.core.material.MaterialSpec` over the public
``taichi_dem`` API that returns a plain dict of numbers (and the arrays its figure needs):

- :mod:`.scene`: shared scene pieces (rough floor, polydisperse fill, flank fits, inertial number);
- :mod:`.repose`: angle of repose, poured heap and lifted cylinder, both flanks fitted;
- :mod:`.shear`: the direct shear box and the Mohr-Coulomb fit;
- :mod:`.compression`: confined (oedometric) compression, the constrained modulus;
- :mod:`.density`: bulk density of a settled bed;
- :mod:`.plots`: one figure per test; :mod:`.run`: the whole calibration and ``calibration.json``.

2-D convention: discs are cylinders 1 m thick, so forces are per metre of depth and a stress is a
force per metre divided by a length [Pa]; a 2-D bulk density is the mass of the discs per unit
volume of that 1 m thick slab, phi_2D rho_s (phi_2D the area fraction).
"""
