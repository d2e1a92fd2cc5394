"""The one home of atomic file writing and CSV reading for the coupling package.

Every writer here writes to a temporary name in the destination folder and renames it over the
destination (``os.replace``, atomic on POSIX within one file system), so a reader — or a run
resumed after a kill — sees either the old file or the new one, never half of one. A writer that
raises removes its temporary file and leaves the destination as it was.

Modes. Temporary files and folders are created with ``os.open(..., 0o666)`` / ``os.mkdir(...,
0o777)``, so the kernel applies the process umask exactly as it does to an ordinary ``open()`` or
``mkdir``: 0644 / 0755 under umask 022, 0640 / 0750 under umask 027. (``tempfile.mkstemp`` and
``mkdtemp`` would give 0600 / 0700 whatever the umask, and a group sharing results could not read
them.) Missing parent folders are created, with the umask mode too.

Temporary names start with a dot and carry the writer's PID: ``.{name}.{pid}-{token}.tmp`` for
files and ``{prefix}{pid}-{token}`` for folders, so an orphan left by a killed process can be
recognised and its owner checked.
"""
from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import secrets
import shutil
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import numpy as np

__all__ = ["atomic_write_text", "atomic_write_bytes", "atomic_write_json", "atomic_savez",
           "atomic_write_csv", "atomic_savefig", "atomic_file", "atomic_path", "make_temp_dir", "publish_dir",
           "read_csv", "temp_name"]


def temp_name(final: str | os.PathLike, suffix: str = ".tmp") -> Path:
    """A fresh hidden name beside ``final``: ``.{final.name}.{pid}-{token}{suffix}``."""
    final = Path(final)
    return final.with_name(f".{final.name}.{os.getpid()}-{secrets.token_hex(4)}{suffix}")


def _create(path: Path) -> int:
    """Create ``path`` exclusively with the umask's ordinary-file mode; returns the descriptor."""
    return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)


def _unlink_quietly(path: Path) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (already created, empty, with the umask mode) for a
    library that insists on writing to a name itself; on a clean exit it replaces ``path``.

    ``suffix`` defaults to ``path``'s own suffix, so a library choosing the format from the
    extension (matplotlib's ``savefig``) or appending one (pyevtk adds ``.vtu``) sees the right one.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_name(path, path.suffix if suffix is None else suffix)
    os.close(_create(tmp))
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        _unlink_quietly(tmp)
        raise


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike, mode: str = "wb", *, fsync: bool = True,
                encoding: str | None = None, newline: str | None = None) -> Iterator[io.IOBase]:
    """Yield a file object open on a temporary name beside ``path``; on a clean exit it is flushed
    (and fsync'ed), closed and renamed over ``path``. ``mode`` is ``"wb"`` or ``"w"``.

    Use it for writers that take a handle (Pillow's ``Image.save(f, format=...)``,
    ``np.savez(f, ...)``, matplotlib's ``savefig(f, format=...)``).
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_file: mode must be 'wb' or 'w', got {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_name(path)
    fd = _create(tmp)
    try:
        if mode == "w":
            f = os.fdopen(fd, "w", encoding=encoding or "utf-8", newline=newline)
        else:
            f = os.fdopen(fd, "wb")
    except BaseException:
        os.close(fd)
        _unlink_quietly(tmp)
        raise
    try:
        with f:
            yield f
            f.flush()
            if fsync:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        _unlink_quietly(tmp)
        raise


def atomic_write_bytes(path: str | os.PathLike, data: bytes, *, fsync: bool = True) -> None:
    with atomic_file(path, "wb", fsync=fsync) as f:
        f.write(data)


def atomic_write_text(path: str | os.PathLike, text: str, *, fsync: bool = True) -> None:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically."""
    with atomic_file(path, "w", fsync=fsync, newline="") as f:
        f.write(text)


def _json_default(o: Any):
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def atomic_write_json(path: str | os.PathLike, obj: Any, *, indent: int | None = 2,
                      allow_nan: bool = True, fsync: bool = True) -> None:
    """``obj`` as JSON (numpy scalars/arrays and paths converted) plus a newline, atomically."""
    text = json.dumps(obj, indent=indent, default=_json_default, allow_nan=allow_nan)
    atomic_write_text(path, text + "\n", fsync=fsync)


def atomic_savez(path: str | os.PathLike, *, compressed: bool = False, fsync: bool = True,
                 **arrays) -> None:
    """``np.savez`` (or ``savez_compressed``) to exactly ``path`` (no ``.npz`` added), atomically."""
    save = np.savez_compressed if compressed else np.savez
    with atomic_file(path, "wb", fsync=fsync) as f:
        save(f, **arrays)


def atomic_write_csv(path: str | os.PathLike, columns: Sequence[str], rows: Sequence[Mapping],
                     *, fsync: bool = True) -> None:
    """Rows (mappings) under a header of ``columns``; a missing or None cell is written empty,
    keys not in ``columns`` are ignored."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in columns})
    atomic_write_text(path, buf.getvalue(), fsync=fsync)


def atomic_savefig(fig, path: str | os.PathLike, **savefig_kw) -> Path:
    """``fig.savefig`` (a matplotlib figure; format from ``path``'s suffix) to ``path`` atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **savefig_kw)
    return path


def make_temp_dir(parent: str | os.PathLike, prefix: str) -> Path:
    """Create and return a fresh folder ``parent/{prefix}{pid}-{token}`` with the umask's folder
    mode (``parent`` and its missing ancestors are created too). Fill it, then ``publish_dir``."""
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    while True:
        tmp = parent / f"{prefix}{os.getpid()}-{secrets.token_hex(4)}"
        try:
            os.mkdir(tmp, 0o777)
            return tmp
        except FileExistsError:
            continue


def publish_dir(tmp: str | os.PathLike, final: str | os.PathLike, *, replace: bool = False) -> bool:
    """Rename the folder ``tmp`` to ``final`` atomically.

    If ``final`` already exists: with ``replace`` it is removed first (not atomic as a pair, but
    ``final`` is never half-filled); without, ``tmp`` is removed and False is returned (another
    process published the same content first). Returns True when ``tmp`` became ``final``.
    """
    tmp, final = Path(tmp), Path(final)
    if replace and final.exists():
        shutil.rmtree(final)
    try:
        os.replace(tmp, final)
    except OSError:
        if not final.is_dir() or replace:
            raise
        shutil.rmtree(tmp, ignore_errors=True)
        return False
    return True


def read_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """A CSV with a header row as ``{column: float array}`` (the one CSV reader of the package).

    A column is numeric when at least one of its non-empty cells parses as a float; in it, an
    empty or unparsable cell becomes NaN. A column whose non-empty cells are all text (a status,
    a phase label) is left out; an all-empty column is all-NaN. Raises ValueError naming the file
    when it has no header row.
    """
    path = Path(path)
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise ValueError(f"{path}: empty file, expected a header row")
    header, body = [h.strip() for h in rows[0]], [r for r in rows[1:] if r]
    cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        vals, text = [], 0
        for r in body:
            cell = r[j].strip() if j < len(r) else ""
            if not cell:
                vals.append(math.nan)
                continue
            try:
                vals.append(float(cell))
            except ValueError:
                vals.append(math.nan)
                text += 1
        nonempty = sum(1 for r in body if j < len(r) and r[j].strip())
        if nonempty and text == nonempty:
            continue
        cols[name] = np.asarray(vals, dtype=float)
    return cols
