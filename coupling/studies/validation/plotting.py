"""Figure helpers (matplotlib, Agg backend: no display needed)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from coupling.io.files import atomic_savefig  # noqa: E402


def new(nrows: int = 1, ncols: int = 1, size=(6.4, 4.0), **kw):
    fig, ax = plt.subplots(nrows, ncols, figsize=size, squeeze=False, **kw)
    return fig, ax


def save(fig, path: Path) -> str:
    """Save atomically (``coupling.io.files``) and close; returns the path as str."""
    fig.tight_layout()
    try:
        atomic_savefig(fig, path, dpi=110)
    finally:
        plt.close(fig)
    return str(path)


def packing_figure(pos, rad, box, title: str, path: Path, size=(8, 3), marker_size: float = 1.0) -> str:
    """Disc centres with the rectangle ``box = (x0, x1, y0, y1)`` [m] in which the area fraction
    was measured; saved to ``path``."""
    from matplotlib.patches import Rectangle

    fig, ax = new(size=size)
    ax[0, 0].scatter(pos[:, 0], pos[:, 1], s=marker_size, c="tab:brown")
    ax[0, 0].add_patch(Rectangle((box[0], box[2]), box[1] - box[0], box[3] - box[2], fill=False, ec="k"))
    ax[0, 0].set_aspect("equal")
    ax[0, 0].set_title(title, fontsize=9)
    return save(fig, path)
