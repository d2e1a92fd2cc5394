"""``python -m coupling.gif RUN_DIR [--fps N] [--width-px N] [--out PATH]``: redraw a run's
``cutting.gif`` from the frames it saved in ``RUN_DIR/gif_frames/`` (see ``coupling.io.gif``)."""
import sys

from coupling.io.gif import main

if __name__ == "__main__":
    sys.exit(main())
