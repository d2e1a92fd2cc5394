"""Whole-state checkpoints, written atomically, and the resume that continues from them.

A checkpoint is a folder ``checkpoint/ckpt-<substep>/`` holding

- ``dem.sim``: the DEM (``sim.save``: discs, bucket body pose, tangential contact history),
- ``state.json``: the exchange loop (counters, energies, last row/wrench), the mechanism state
  (``FrontEndState.to_dict``), the recorder rows, the output position, the seed (the only random
  draws are the cached bed's) and the digest of the physics part of the config.

It is built in a temporary folder and renamed into place; ``checkpoint/latest`` (a one-line
text file, itself replaced atomically) then names it, and older checkpoints are removed.  A
crash at any point leaves either the old or the new checkpoint complete.
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

from .recorder import atomic_write_text

LATEST = "latest"


class CheckpointError(RuntimeError):
    pass


def save(root: str | Path, substep: int, sim, state: dict) -> Path:
    """Write one checkpoint under ``root``; returns its folder."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    name = f"ckpt-{int(substep):012d}"
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}-", dir=root))
    try:
        sim.save(str(tmp / "dem.sim"))
        text = json.dumps(state, allow_nan=True)
        with open(tmp / "state.json", "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        final = root / name
        if final.exists():
            shutil.rmtree(final)
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    atomic_write_text(root / LATEST, name + "\n")
    for old in root.glob("ckpt-*"):
        if old.name != name:
            shutil.rmtree(old, ignore_errors=True)
    return final


def latest(root: str | Path) -> Path | None:
    """The folder of the newest complete checkpoint, or None."""
    root = Path(root)
    p = root / LATEST
    if not p.is_file():
        return None
    folder = root / p.read_text().strip()
    if not (folder / "state.json").is_file():
        return None
    return folder


def load_state(folder: str | Path) -> dict:
    return json.loads((Path(folder) / "state.json").read_text())


def dem_path(folder: str | Path) -> str:
    return str(Path(folder) / "dem.sim")
