"""Whole-state checkpoints, written atomically, and the resume that continues from them.

A checkpoint is a folder ``checkpoint/ckpt-<substep>/`` holding

- ``dem.sim``: the DEM (``sim.save``: discs, bucket body pose, tangential contact history),
- ``state.json``: the exchange loop (counters, energies, last row/wrench), the mechanism state
  (``FrontEndState.to_dict``), the recorder rows, the output position, the seed (the only random
  draws are the cached bed's) and the digest of the physics part of the config.

It is built in a temporary folder and renamed into place; ``checkpoint/latest`` (a one-line
text file, itself replaced atomically) then names it; the newest two are kept, older ones removed.
A crash at any point leaves either the old or the new checkpoint complete, and a checkpoint that
cannot be read is refused on ``--resume`` naming the file and offering the one before it.
"""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from coupling.io.files import atomic_write_text, make_temp_dir, publish_dir

LATEST = "latest"
KEEP = 2                  # checkpoints kept: the newest and the one before it
STATE_KEYS = ("physics_digest", "row_index", "loop", "recorder")


class CheckpointError(RuntimeError):
    pass


def save(root: str | Path, substep: int, sim, state: dict) -> Path:
    """Write one checkpoint under ``root``; returns its folder."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    name = f"ckpt-{int(substep):012d}"
    tmp = make_temp_dir(root, f".{name}-")
    try:
        sim.save(str(tmp / "dem.sim"))
        text = json.dumps(state, allow_nan=True)
        with open(tmp / "state.json", "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        final = root / name
        publish_dir(tmp, final, replace=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    atomic_write_text(root / LATEST, name + "\n")
    # the newest KEEP stay: if the newest is ever unreadable, the one before it is offered
    for old in sorted(root.glob("ckpt-*"), reverse=True)[KEEP:]:
        shutil.rmtree(old, ignore_errors=True)
    return final


def latest(root: str | Path) -> Path | None:
    """The folder ``latest`` names (else the newest ``ckpt-*`` folder), or None."""
    root = Path(root)
    try:
        folder = root / (root / LATEST).read_text().strip()
        if folder.is_dir() and folder.name.startswith("ckpt-"):
            return folder
    except (OSError, UnicodeDecodeError):
        pass
    found = sorted(c for c in root.glob("ckpt-*") if c.is_dir())
    return found[-1] if found else None


def load_state(folder: str | Path) -> dict:
    """The checkpoint's ``state.json``; CheckpointError naming the file if it cannot be read."""
    path = Path(folder) / "state.json"
    try:
        state = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise CheckpointError(f"{path} is unreadable ({type(exc).__name__}: {exc})") from None
    missing = [k for k in STATE_KEYS if not isinstance(state, dict) or k not in state]
    if missing:
        raise CheckpointError(f"{path} lacks {', '.join(missing)} (not a checkpoint state)")
    return state


def zip_problem(path: str | Path) -> str | None:
    """Why the ``.npz`` / ``.sim`` file (a zip archive) at ``path`` cannot be read, or None: a
    missing file, not a zip (truncated: no central directory), or a member failing its CRC."""
    import zipfile

    path = Path(path)
    try:
        with zipfile.ZipFile(path) as z:
            bad = z.testzip()
    except (OSError, zipfile.BadZipFile, EOFError, ValueError) as exc:
        return f"{path} is unreadable ({type(exc).__name__}: {exc})"
    return f"{path} is damaged (member {bad} fails its CRC)" if bad is not None else None


def problem(folder: str | Path) -> str | None:
    """Why the checkpoint ``folder`` cannot be resumed from (its state or its DEM file), or None."""
    try:
        load_state(folder)
    except CheckpointError as exc:
        return str(exc)
    return zip_problem(Path(folder) / "dem.sim")


def _offer(root: Path, bad: Path) -> str:
    good = [c for c in sorted(root.glob("ckpt-*"), reverse=True) if c != bad and problem(c) is None]
    if not good:
        return "; no other checkpoint in it is readable: start again with --overwrite"
    g = good[0]
    return (f"; the last good checkpoint is {g} (row {load_state(g)['row_index']}): resume from it "
            f"with --resume --checkpoint {g.name}")


def resume_point(root: str | Path, digest: str, name: str | None = None) -> Path:
    """The checkpoint to resume from (``name``, else the latest); ConfigError naming the file
    when it cannot be used, offering the last good one."""
    from coupling.core.config import ConfigError

    root = Path(root)
    if name is not None:
        folder = root / name
        if not folder.is_dir():
            there = ", ".join(c.name for c in sorted(root.glob("ckpt-*"))) or "none"
            raise ConfigError([f"--checkpoint {name}: no such checkpoint in {root} (there: {there})"])
    else:
        folder = latest(root)
        if folder is None:
            raise ConfigError([f"--resume: no checkpoint in {root}"])
    why = problem(folder)
    if why is not None:
        raise ConfigError([f"--resume: {why}{_offer(root, folder)}"])
    if load_state(folder).get("physics_digest") != digest:
        raise ConfigError([f"--resume: the checkpoint in {folder} was made with a different "
                           "configuration (physics sections differ)"])
    return folder


def unreadable(dem_file: Path, exc: BaseException):
    """The ConfigError for a checkpoint DEM file the engine could not load."""
    from coupling.core.config import ConfigError

    folder = Path(dem_file).parent
    return ConfigError([f"--resume: {dem_file} is unreadable ({type(exc).__name__}: {exc})"
                        f"{_offer(folder.parent, folder)}"])


def dem_path(folder: str | Path) -> str:
    return str(Path(folder) / "dem.sim")
