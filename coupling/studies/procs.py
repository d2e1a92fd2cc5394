"""Child processes of the studies (scaling ladder, sweep): start one run, measure it, end it.

Each study runs ``python -m coupling.run ...`` as a child process in its own process group, so that
one Taichi runtime's memory never carries into the next run and a run that dies (out of memory,
diverged, timed out) is recorded with its error while the others still run.

- :func:`run_child` runs one command, its console output to a log, and returns a
  :class:`ChildResult` (exit status, wall time, peak resident memory of the process tree);
- :func:`is_complete` and :func:`failure_reason` judge the run folder it left (its ``summary.json``
  read by ``coupling.io.run_folder.read_summary``, re-exported here);
- :func:`finite_number` reads a summary value or a CSV cell;
- :func:`child_env` is the environment of a child run (thread caps);
- :func:`kill_live_children` ends every child still running (worker exit).
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from coupling.io.run_folder import read_summary  # noqa: F401  (the studies read run folders through it)


def expand_command(command: Sequence[str]) -> list[str]:
    """The run command with ``{python}`` replaced by this interpreter."""
    return [part.replace("{python}", sys.executable) for part in command]


def finite_number(x: Any) -> float | None:
    """A finite number from a value or a CSV cell (so study figures redraw from their CSV), else None."""
    if isinstance(x, bool) or x is None:
        return None
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def is_complete(summary: dict | None) -> bool:
    """A finished, successful run: a summary whose ``status`` is "ok" (or, from an older writer,
    absent). ``coupling.run`` also writes a summary with status "failed" and an ``error`` when
    a run dies after it started (exit status 1)."""
    return summary is not None and summary.get("status", "ok") == "ok"


def failure_reason(res: "ChildResult", summary: dict | None) -> str:
    """One line: why a run failed, from the child's exit and the failed summary's ``error``."""
    why = res.error()
    if summary is not None and summary.get("error"):
        why = (f"exit status {res.returncode}: " if res.returncode else "") + str(summary["error"])
    elif summary is not None and not is_complete(summary):
        why = why or f"summary.json status {summary.get('status')!r}"
    return why or "exit status 0 but no readable summary.json in the run folder"


@dataclass(frozen=True)
class ChildResult:
    """How one child process ended: exit code (None if killed on timeout), wall time, peak RSS."""
    returncode: int | None
    wall_time_s: float
    peak_rss_B: int | None
    timed_out: bool
    log_tail: str

    def error(self) -> str:
        """Why the child failed, in one line, or '' when it exited 0."""
        tail = self.log_tail.strip().splitlines()
        last = tail[-1].strip() if tail else ""
        if self.timed_out:
            return f"timed out after {self.wall_time_s:.1f} s"
        if self.returncode is not None and self.returncode < 0:
            name = signal.Signals(-self.returncode).name if -self.returncode in signal.valid_signals() else str(-self.returncode)
            hint = " (out of memory?)" if -self.returncode == signal.SIGKILL else ""
            return f"killed by {name}{hint}" + (f": {last}" if last else "")
        if self.returncode:
            return f"exit status {self.returncode}" + (f": {last}" if last else "")
        return ""


def _tail(path: Path, n_bytes: int = 4000) -> str:
    try:
        with open(path, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            fh.seek(max(0, fh.tell() - n_bytes))
            return fh.read().decode("utf-8", "replace")
    except OSError:
        return ""


def _kill_group(pid: int, grace_s: float = 5.0) -> tuple[int, Any]:
    """SIGTERM the child's process group, SIGKILL after ``grace_s``; reap it; (status, rusage)."""
    for sig, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGKILL, None)):
        try:
            os.killpg(pid, sig)
        except ProcessLookupError:
            pass
        deadline = None if wait_s is None else time.monotonic() + wait_s
        while True:
            got, status, rusage = os.wait4(pid, 0 if deadline is None else os.WNOHANG)
            if got:
                return status, rusage
            if time.monotonic() > deadline:
                break
            time.sleep(0.05)
    raise AssertionError("unreachable")


def _hwm_B(pid: int) -> int:
    """High-water resident set of ``pid`` in bytes (``VmHWM``), or its current RSS, or 0."""
    try:
        with open(f"/proc/{pid}/status", "rb") as fh:
            for line in fh:
                if line.startswith(b"VmHWM:"):
                    return int(line.split()[1]) * 1024  # reported in kB
    except (OSError, ValueError, IndexError):
        pass
    try:
        import psutil

        return int(psutil.Process(pid).memory_info().rss)
    except Exception:  # gone, or no permission
        return 0


def _tree_rss_B(pid: int) -> int:
    """Sum of :func:`_hwm_B` over ``pid`` and its descendants."""
    total = _hwm_B(pid)
    try:
        import psutil

        for child in psutil.Process(pid).children(recursive=True):
            total += _hwm_B(child.pid)
    except Exception:  # the process ended between two reads
        pass
    return total


_LIVE: set[int] = set()  # process groups of the children run_child is waiting on, this process


def kill_live_children() -> None:
    """Terminate every child :func:`run_child` started and still waits on (worker shutdown)."""
    for pgid in list(_LIVE):
        try:
            os.killpg(pgid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


def run_child(argv: Sequence[str], *, log_path: Path, timeout_s: float | None = None,
              env: dict | None = None, cwd: str | os.PathLike | None = None,
              on_tick: Callable[[float], None] | None = None) -> ChildResult:
    """Run ``argv`` in a new process group, console output to ``log_path``; measure it.

    Peak memory: the child's ``VmHWM`` (the high-water mark of its resident set since its
    ``exec``, from ``/proc/PID/status``), summed over the child and its descendants, polled while
    it runs (every 5-200 ms), so growth in the last poll interval before exit can be missed.
    ``ru_maxrss`` from ``wait4`` is not used: Linux carries the parent's high-water mark into the
    child across fork/vfork and exec, so a small child run from a large parent reports the
    parent's peak; deltas of RUSAGE_CHILDREN keep the maximum over every child so far. Where
    ``/proc`` is absent the current RSS (psutil) is polled instead.

    A child still running after ``timeout_s`` has its whole process group terminated.
    ``on_tick(elapsed_s)`` is called while waiting.
    """
    log_path = Path(log_path)
    log_path.parent.mkdir(parents=True, exist_ok=True)
    timed_out = False
    with open(log_path, "wb") as log:
        t0 = time.perf_counter()
        proc = subprocess.Popen(list(argv), stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=env, cwd=cwd, start_new_session=True)
        pause = 0.005
        peak = 0
        _LIVE.add(proc.pid)
        try:
            while True:
                got, status, rusage = os.wait4(proc.pid, os.WNOHANG)
                if got:
                    break
                peak = max(peak, _tree_rss_B(proc.pid))
                elapsed = time.perf_counter() - t0
                if timeout_s is not None and elapsed > timeout_s:
                    status, rusage = _kill_group(proc.pid)
                    timed_out = True
                    break
                if on_tick is not None:
                    on_tick(elapsed)
                time.sleep(pause)
                pause = min(0.2, pause * 1.5)
        except BaseException:  # Ctrl-C or an error here: never leave the child running
            if proc.returncode is None:
                try:
                    status, rusage = _kill_group(proc.pid, grace_s=2.0)
                except ChildProcessError:
                    pass
            raise
        finally:
            wall = time.perf_counter() - t0
            _LIVE.discard(proc.pid)
        proc.returncode = os.waitstatus_to_exitcode(status)
    return ChildResult(returncode=None if timed_out else proc.returncode, wall_time_s=wall,
                       peak_rss_B=peak or None, timed_out=timed_out, log_tail=_tail(log_path))


def child_env(threads: int | None = None) -> dict:
    """This process's environment for a child run, with its CPU thread count capped when given.

    ``TI_CPU_MAX_NUM_THREADS`` is read by ``ti.init`` (Taichi 1.7 maps every ``TI_<OPTION>``
    environment variable onto the init option) unless the program passes the option itself.
    """
    env = dict(os.environ)
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.setdefault("MPLBACKEND", "Agg")
    if threads is not None:
        for name in ("TI_CPU_MAX_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                     "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
            env[name] = str(int(threads))
    return env



