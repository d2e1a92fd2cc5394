"""``python -m coupling CONFIG ...`` is ``python -m coupling.run CONFIG ...``."""
import sys

from coupling.run import main

sys.exit(main())
