"""Parameter sweeps on Dask: ``python -m coupling.sweep configs/sweep.yaml``.

The command line of :mod:`coupling.studies.sweep` (``python -m coupling.sweep``)."""
import sys

from coupling.studies.sweep import main

if __name__ == "__main__":
    sys.exit(main())
