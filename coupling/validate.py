"""``python -m coupling.validate [--quick] [--out DIR]``: run every validation case and regenerate

The command line of :mod:`coupling.studies.validate` (``python -m coupling.validate``)."""
import sys

from coupling.studies.validate import main

if __name__ == "__main__":
    sys.exit(main())
