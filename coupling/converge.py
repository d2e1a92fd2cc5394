"""Convergence with the disc radius over replicate ensembles: ``python -m coupling.converge configs/converge.yaml``.

The command line of :mod:`coupling.studies.converge` (``python -m coupling.converge``)."""
import sys

from coupling.studies.converge import main

if __name__ == "__main__":
    sys.exit(main())
