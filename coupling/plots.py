"""``python -m coupling.plots RUN_DIR [--out DIR]``: redraw a finished run's figures (the command
line of ``coupling.io.plots``; the figures are drawn by ``coupling.io.figures``)."""
import sys

from coupling.io.plots import main

if __name__ == "__main__":
    sys.exit(main())
