"""The rules of a run folder (``--out``): one run at a time, and never two runs' files mixed.

- **Lock.** A run holds ``.run.lock`` in its folder for as long as it runs: an exclusive
  ``flock`` on that file, which holds the run's PID, host and start time.  The kernel drops the
  ``flock`` when the process ends, however it ends, so a lock file left by a killed run (a PID
  that is no longer running) is stale: the next run takes it over and says so.  A second run
  into a folder whose lock is held exits 2 naming the holder's PID.  The lock file is removed
  when the run ends.
- **An earlier run.** A folder holding any of a run's outputs (:data:`RUN_OUTPUTS`, or an ensemble's:
  :data:`ENSEMBLE_OUTPUTS` and ``replicate_NNN/``) is refused
  unless ``--resume`` (continue it from its checkpoint) or ``--overwrite`` (remove those outputs
  first, once the new run has set up, so nothing of the old run is left beside the new one).
  Files that are not a run's outputs are never touched.
- **Writable.** The folder is created (with its missing parents) and the lock written before any
  work; a path that cannot be created or written is refused with exit 2 and the reason.  A run
  refused for its configuration after that removes its lock and the folders it created.
"""
from __future__ import annotations

import errno
import json
import fcntl
import logging
import os
import re
import shutil
import socket
import time
from pathlib import Path

from coupling.core.config import ConfigError

log = logging.getLogger("coupling.run")

LOCK_NAME = ".run.lock"
# everything coupling.run writes into its folder (files and folders); --overwrite removes these
RUN_OUTPUTS = ("summary.json", "timeseries.csv", "config.resolved.yaml", "mechanism.resolved.yaml",
               "bed_initial.npz", "cutting.gif", "checkpoint", "vtk", "plots", "gif_spool", "gif_frames")
# what an ensemble of replicates (coupling.studies.replicates) writes into its parent folder, besides
# its replicate_NNN/ run folders; a folder holding either kind is an earlier run for both kinds
ENSEMBLE_OUTPUTS = ("replicates.json", "ensemble.json", "ensemble_timeseries.csv", "ensemble_plots",
                    "replicate_logs")
REPLICATE_DIR = re.compile(r"replicate_[0-9]{3,}")


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists on this host (signal 0 reaches it or is refused)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:            # exists, owned by someone else
        return True
    return True


def read_lock(path: str | os.PathLike) -> dict:
    """``{"pid": int | None, "host": str, "since": str}`` from a lock file ('' fields if unreadable)."""
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace").split()
    except OSError:
        text = []
    pid = int(text[0]) if text and text[0].isdigit() else None
    return {"pid": pid, "host": text[1] if len(text) > 1 else "",
            "since": " ".join(text[2:]) if len(text) > 2 else ""}


def earlier_run(folder: str | os.PathLike) -> list[str]:
    """The run outputs present in ``folder``: a single run's (:data:`RUN_OUTPUTS`) and an
    ensemble's (:data:`ENSEMBLE_OUTPUTS`, ``replicate_NNN/``); empty: no earlier run there."""
    folder = Path(folder)
    found = [name for name in RUN_OUTPUTS + ENSEMBLE_OUTPUTS if (folder / name).exists()]
    if folder.is_dir():
        found += sorted(p.name for p in folder.iterdir()
                        if REPLICATE_DIR.fullmatch(p.name) and p.is_dir() and not p.is_symlink())
    return found


def remove_outputs(folder: str | os.PathLike) -> list[str]:
    """Remove every run output in ``folder`` (``--overwrite``); returns what was removed."""
    gone = []
    for name in earlier_run(folder):
        p = Path(folder) / name
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()
        gone.append(name)
    return gone


def _reason(exc: OSError) -> str:
    return exc.strerror or errno.errorcode.get(exc.errno or 0, str(exc))


class RunFolder:
    """``--out`` created if needed and locked for this process; :meth:`release` unlocks it,
    :meth:`discard` also removes what :meth:`open` created (a run refused at set-up)."""

    def __init__(self, path: Path, fd: int, created: list[Path]):
        self.path, self._fd, self._created = path, fd, created
        self.lock_path = path / LOCK_NAME

    @classmethod
    def open(cls, path: str | os.PathLike) -> "RunFolder":
        path = Path(path)
        if path.exists() and not path.is_dir():
            raise ConfigError([f"--out {path}: exists and is not a folder"])
        created = []
        p = path.absolute()
        missing = []
        while not p.exists() and p != p.parent:
            missing.append(p)
            p = p.parent
        for d in reversed(missing):
            try:
                os.mkdir(d, 0o777)
            except FileExistsError:
                continue
            except OSError as exc:
                for c in reversed(created):
                    _rmdir_quietly(c)
                raise ConfigError([f"--out {path}: cannot create the folder {d} ({_reason(exc)})"]) from None
            created.append(d)
        try:
            fd = _lock(path / LOCK_NAME)
        except OSError as exc:
            for c in reversed(created):
                _rmdir_quietly(c)
            raise ConfigError([f"--out {path}: cannot write in this folder ({_reason(exc)})"]) from None
        except ConfigError:
            for c in reversed(created):
                _rmdir_quietly(c)
            raise
        return cls(path, fd, created)

    def release(self) -> None:
        """Remove the lock file and drop the lock (idempotent)."""
        if self._fd is None:
            return
        try:
            if os.path.exists(self.lock_path) and os.stat(self.lock_path).st_ino == os.fstat(self._fd).st_ino:
                os.unlink(self.lock_path)
        except OSError:
            pass
        os.close(self._fd)
        self._fd = None

    def discard(self) -> None:
        """Release, then remove the folders :meth:`open` created if they are empty again."""
        self.release()
        for d in reversed(self._created):
            _rmdir_quietly(d)


def _rmdir_quietly(d: Path) -> None:
    try:
        os.rmdir(d)
    except OSError:
        pass


def _lock(path: Path) -> int:
    """Take the exclusive lock ``path``; returns its descriptor. ConfigError if another process
    holds it; OSError if the file cannot be created."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            h = read_lock(path)
            who = f"PID {h['pid']}" if h["pid"] is not None else "another process"
            where = f" on {h['host']}" if h["host"] and h["host"] != socket.gethostname() else ""
            since = f" since {h['since']}" if h["since"] else ""
            raise ConfigError([f"--out {path.parent}: in use by the run with {who}{where}{since} "
                               f"(lock file {path}); wait for it to end or choose another --out"]) from None
        except BaseException:
            os.close(fd)
            raise
        # the holder we waited on may have removed the file meanwhile: lock the file that is there
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if not same:
            os.close(fd)
            continue
        old = read_lock(path)
        if old["pid"] is not None and old["pid"] != os.getpid():
            state = "not running" if not pid_alive(old["pid"]) else "no longer holding it"
            log.warning("run folder %s: stale lock of PID %d (%s) taken over", path.parent, old["pid"], state)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()} {socket.gethostname()} "
                      f"{time.strftime('%Y-%m-%dT%H:%M:%S%z')}\n".encode(), 0)
        return fd


def read_summary(run_dir) -> dict | None:
    """``run_dir/summary.json`` as a dict; None when it is missing, or unreadable (logged with its
    path: the run then counts as unfinished).  ``coupling.run`` writes it last and atomically, so a
    folder holding a readable one is a complete run."""
    p = Path(run_dir) / "summary.json"
    if not p.is_file():
        return None
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        log.warning("%s is unreadable (%s); the run counts as unfinished", p, exc)
        return None
    return data if isinstance(data, dict) else None
