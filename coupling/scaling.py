"""Particle-count scaling study: ``python -m coupling.scaling configs/scaling.yaml``.

The command line of :mod:`coupling.studies.scaling` (``python -m coupling.scaling``)."""
import sys

from coupling.studies.scaling import main

if __name__ == "__main__":
    sys.exit(main())
