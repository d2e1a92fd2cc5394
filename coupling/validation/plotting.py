"""Figure helpers (matplotlib, Agg backend: no display needed)."""
from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def new(nrows: int = 1, ncols: int = 1, size=(6.4, 4.0), **kw):
    fig, ax = plt.subplots(nrows, ncols, figsize=size, squeeze=False, **kw)
    return fig, ax


def save(fig, path: Path) -> str:
    """Save atomically (temp file then os.replace) and close; returns the path as str."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.tight_layout()
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return str(path)
