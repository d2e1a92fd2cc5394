"""The mechanism's one atomic file writer (the package imports nothing of `coupling`).

`atomic_path(path)` yields a temporary name beside `path`, already created empty, exclusively, with
`os.open(..., 0o666)`: the kernel applies the umask as it does to an ordinary `open()` (0644 under
umask 022; `tempfile.mkstemp` would give 0600 whatever the umask).  The caller writes to it (open it,
or hand it to a library such as matplotlib); on a clean exit it is renamed over `path` (`os.replace`,
atomic on POSIX within one file system), so a reader sees the old file or the new one, never half of
one; on an error it is removed and `path` is left as it was.  Temporary names are hidden and carry
the writer's PID: `.{name}.{pid}-{token}.tmp{suffix}`.
"""
from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path
from typing import Iterator


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Temporary path beside `path` (same suffix, for writers that go by the extension), renamed
    onto `path` when the block ends without an error; missing parent folders are created."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp{path.suffix}")
    os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
