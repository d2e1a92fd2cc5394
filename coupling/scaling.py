"""Particle-count scaling study: ``python -m coupling.scaling configs/scaling.yaml``.

The same cut is run at a ladder of disc radii, each rung for the same short window of simulated
time, each rung in a fresh process (``python -m coupling.run BASE --set ... --out DIR --quiet``) so
that one Taichi runtime's memory never carries into the next and a rung that dies (out of memory,
diverged, timed out) is recorded with its error while the others still run.

Outputs in ``--out DIR`` (default ``runs/<config name>``):

- ``scaling.csv``: one row per rung, :data:`CSV_COLUMNS`;
- ``scaling.png``: cost per substep against disc count (log-log, with an O(N) reference line) and
  the cutting resistance against disc radius;
- ``summary.json``: the fitted cost exponent and the disc-count range it was fitted over;
- ``rungs/<name>/``: each rung's run folder as ``coupling.run`` writes it, ``logs/<name>.log`` its
  console output.

The helpers :func:`run_child`, :func:`read_summary`, :func:`lookup` and :func:`format_value` are
shared with :mod:`coupling.sweep`.
"""
from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .recorder import atomic_write_text

# scaling.csv, in this order; units in the names (MiB = 2**20 bytes, B = bytes).
CSV_COLUMNS = (
    "rung", "n_discs", "disc_radius_m", "dt_s", "substeps", "simulated_time_s",
    "dem_ms_per_substep", "coupled_ms_per_substep", "particle_steps_per_s",
    "coupling_overhead_fraction", "loop_cpu_per_wall", "jit_compile_s", "wall_time_s", "peak_rss_MiB",
    "rss_per_disc_B",
    "mean_cutting_resistance_N", "peak_cutting_resistance_N", "final_payload_kg", "status", "error",
)
# Columns copied as they are from the rung's summary.json (ARCHITECTURE.md, section "coupling").
_SUMMARY_COLUMNS = (
    "n_discs", "disc_radius_m", "dt_s", "substeps", "simulated_time_s", "dem_ms_per_substep",
    "coupled_ms_per_substep", "particle_steps_per_s", "coupling_overhead_fraction",
    "loop_cpu_per_wall", "jit_compile_s", "mean_cutting_resistance_N", "peak_cutting_resistance_N", "final_payload_kg",
)
DEFAULT_RUN_COMMAND = ("{python}", "-m", "coupling.run")
EXIT_BAD_CONFIG = 2
_MiB = 2.0 ** 20

Scalar = bool | int | float | str
SetValue = bool | int | float | str | None   # None is passed as YAML null ("off")


class ConfigError(ValueError):
    """A study config that cannot be used; the message names the key path and the allowed values."""


# ----------------------------------------------------------------------------------------------
# Shared helpers: dotted key paths, value formatting, atomic writes, one child run
# ----------------------------------------------------------------------------------------------

def lookup(mapping: Any, key_path: str) -> Any:
    """The value at dotted ``key_path`` (``peaks.drag_tension_N.value``) or None when absent."""
    node = mapping
    for part in key_path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def format_value(value: Any) -> str:
    """A config value as text for ``--set key=value`` (read back as YAML by ``coupling.run``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (int, str)):
        return str(value)
    if value is None:
        return "null"
    return json.dumps(value)  # lists and mappings in JSON, which is YAML flow style


def set_args(overrides: Sequence[tuple[str, Any]]) -> list[str]:
    """``[--set, k=v, ...]`` in the given order (a later override of the same key wins)."""
    out: list[str] = []
    for key, value in overrides:
        out += ["--set", f"{key}={format_value(value)}"]
    return out


def expand_command(command: Sequence[str]) -> list[str]:
    """The run command with ``{python}`` replaced by this interpreter."""
    return [part.replace("{python}", sys.executable) for part in command]


def atomic_write_csv(path: Path, columns: Sequence[str], rows: Sequence[dict]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in columns})
    atomic_write_text(path, buf.getvalue())


def atomic_write_json(path: Path, data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def read_summary(run_dir: Path) -> dict | None:
    """The run's ``summary.json`` as a dict, or None when it is missing or unreadable.

    ``coupling.run`` writes it last and atomically, so a folder holding a readable one is a
    complete run (ARCHITECTURE.md, section "coupling").
    """
    try:
        with open(Path(run_dir) / "summary.json", encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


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


def format_validation_error(err: ValidationError, prefix: str = "") -> str:
    """Pydantic's errors as ``key.path: message`` lines."""
    lines = []
    for e in err.errors():
        path = ".".join(str(p) for p in e["loc"]) or "(top level)"
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
        lines.append(f"{prefix}{path}: {msg} (got {e.get('input')!r})" if e["type"] != "missing"
                     else f"{prefix}{path}: required key missing")
    return "\n".join(lines)


def load_yaml_mapping(path: Path) -> dict:
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of keys")
    return data


def resolve_beside(path_text: str, config_path: Path) -> Path:
    """A path from a study YAML: absolute, or relative to the folder of that YAML file."""
    p = Path(path_text).expanduser()
    return p if p.is_absolute() else (Path(config_path).parent / p)


def parse_study(path: Path, model: type[BaseModel], what: str):
    """Read a study YAML (scaling or sweep) into ``model`` and find its ``base_config``.

    Returns ``(cfg, base_path)``; :class:`ConfigError` names the bad key or the missing file."""
    raw = load_yaml_mapping(path)
    try:
        cfg = model.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(f"{path}:\n" + format_validation_error(exc, prefix="  ")) from None
    base = resolve_beside(cfg.base_config, path)
    if not base.is_file():
        raise ConfigError(f"{path}: base_config: file {str(base)!r} not found "
                          f"(paths are relative to the folder of the {what} YAML)")
    return cfg, base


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


# ----------------------------------------------------------------------------------------------
# Study config
# ----------------------------------------------------------------------------------------------

class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ConfigKeys(_Frozen):
    """Key paths, in the coupled run's config, of the values the study sets per rung."""
    disc_radius: str = Field("bed.disc_radius_m", min_length=1)
    duration: str = Field("run.duration_s", min_length=1)
    arch: str | None = Field("run.arch", min_length=1)


class RungSpec(_Frozen):
    """One rung of an explicit ladder."""
    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    disc_radius_m: float = Field(gt=0.0)
    set: dict[str, SetValue] = Field(default_factory=dict)
    timeout_s: float | None = Field(None, gt=0.0)


class Ladder(_Frozen):
    """Either ``halvings`` (radius halved that many times from the base radius) or ``rungs``."""
    halvings: int | None = Field(None, ge=0, le=8)
    base_disc_radius_m: float | None = Field(None, gt=0.0)
    rungs: tuple[RungSpec, ...] | None = None

    @model_validator(mode="after")
    def _one_kind(self):
        if (self.halvings is None) == (self.rungs is None):
            raise ValueError("give exactly one of ladder.halvings (0..8) or ladder.rungs (a list)")
        if self.rungs is not None:
            if not self.rungs:
                raise ValueError("ladder.rungs must hold at least one rung")
            names = [r.name for r in self.rungs]
            if len(set(names)) != len(names):
                raise ValueError(f"ladder.rungs names must be unique, got {names}")
        return self


class ScalingConfig(_Frozen):
    base_config: str = Field(min_length=1)
    run_command: tuple[str, ...] = Field(DEFAULT_RUN_COMMAND, min_length=1)
    keys: ConfigKeys = ConfigKeys()
    duration_s: float = Field(gt=0.0)
    timeout_s: float = Field(3600.0, gt=0.0)
    arch: str | None = None
    set: dict[str, SetValue] = Field(default_factory=dict)
    ladder: Ladder
    fit_min_n_discs: int = Field(0, ge=0)


@dataclass(frozen=True)
class Rung:
    name: str
    disc_radius_m: float
    overrides: tuple[tuple[str, Any], ...]
    timeout_s: float


@dataclass(frozen=True)
class Study:
    """A parsed scaling config with its paths resolved and its ladder expanded."""
    config_path: Path
    base_config: Path
    run_command: tuple[str, ...]
    rungs: tuple[Rung, ...]
    arch: str | None
    fit_min_n_discs: int


def load_study(path: Path, arch: str | None = None) -> Study:
    """Parse and check ``configs/scaling.yaml``; :class:`ConfigError` names the bad key."""
    path = Path(path)
    cfg, base = parse_study(path, ScalingConfig, "scaling")
    arch = arch if arch is not None else cfg.arch
    if arch is not None and cfg.keys.arch is None:
        raise ConfigError(f"{path}: keys.arch: needed to pass arch={arch!r} to the coupled run")
    common: list[tuple[str, Any]] = list(cfg.set.items())
    common.append((cfg.keys.duration, cfg.duration_s))
    if arch is not None:
        common.append((cfg.keys.arch, arch))

    lad = cfg.ladder
    specs: list[RungSpec]
    if lad.rungs is not None:
        specs = list(lad.rungs)
    else:
        r0 = lad.base_disc_radius_m
        if r0 is None:
            r0 = lookup(load_yaml_mapping(base), cfg.keys.disc_radius)
            if not isinstance(r0, (int, float)) or isinstance(r0, bool) or not r0 > 0:
                raise ConfigError(
                    f"{path}: ladder.base_disc_radius_m: not given and {base} has no positive "
                    f"number at {cfg.keys.disc_radius!r} (got {r0!r}); set it (metres, > 0)")
        # In 2-D the disc count in a fixed bed area goes as 1/r^2: each halving gives ~4x the discs.
        specs = [RungSpec(name=f"rung{k}", disc_radius_m=float(r0) / 2 ** k)
                 for k in range(lad.halvings + 1)]
    rungs = tuple(
        Rung(name=s.name, disc_radius_m=s.disc_radius_m,
             overrides=tuple(common + [(cfg.keys.disc_radius, s.disc_radius_m)] + list(s.set.items())),
             timeout_s=s.timeout_s if s.timeout_s is not None else cfg.timeout_s)
        for s in specs)
    return Study(config_path=path, base_config=base, run_command=cfg.run_command, rungs=rungs,
                 arch=arch, fit_min_n_discs=cfg.fit_min_n_discs)


def select_rungs(rungs: Sequence[Rung], selection: str | None) -> list[Rung]:
    """Rungs picked by ``--rungs``: comma-separated names or 0-based indices (``0,2`` or ``rung1``)."""
    if not selection:
        return list(rungs)
    by_name = {r.name: r for r in rungs}
    picked: list[Rung] = []
    for item in (s.strip() for s in selection.split(",")):
        if not item:
            continue
        if item in by_name:
            rung = by_name[item]
        elif item.isdigit() and int(item) < len(rungs):
            rung = rungs[int(item)]
        else:
            raise ConfigError(f"--rungs: {item!r} is neither a rung name ({', '.join(by_name)}) "
                              f"nor an index 0..{len(rungs) - 1}")
        if rung not in picked:
            picked.append(rung)
    return picked


# ----------------------------------------------------------------------------------------------
# Analysis: power-law fit, memory per disc
# ----------------------------------------------------------------------------------------------

def fit_power_law(n: Sequence[float], cost: Sequence[float]) -> tuple[float, float]:
    """Least squares of log(cost) = log(c) + p log(n); returns (p, c). Needs two distinct n."""
    import numpy as np

    x = np.log(np.asarray(n, dtype=float))
    y = np.log(np.asarray(cost, dtype=float))
    if x.size < 2 or np.ptp(x) == 0.0:
        raise ValueError("a power-law fit needs at least two distinct disc counts")
    p, log_c = np.polyfit(x, y, 1)
    return float(p), float(math.exp(log_c))


def fit_line(x: Sequence[float], y: Sequence[float]) -> tuple[float, float]:
    """Least squares y = a + b x; returns (b, a)."""
    import numpy as np

    xa = np.asarray(x, dtype=float)
    if xa.size < 2 or np.ptp(xa) == 0.0:
        raise ValueError("a line fit needs at least two distinct x")
    b, a = np.polyfit(xa, np.asarray(y, dtype=float), 1)
    return float(b), float(a)


def measure_fixed_rss(arch: str | None, log_path: Path, timeout_s: float = 300.0) -> int | None:
    """Peak RSS (bytes) of a process that imports the coupled run and starts Taichi, then exits.

    This is the fixed cost subtracted from each rung's peak RSS for ``rss_per_disc_B`` (issue 5:
    memory per disc "excluding the Taichi runtime's fixed cost"). None when the probe fails.
    """
    code = ("import taichi_dem as td\n"
            f"td.init({(arch or 'cpu')!r}, 'f64')\n"
            "try:\n    import coupling.run\nexcept ImportError:\n    pass\n"
            "import time\ntime.sleep(0.5)\n")  # stay alive for a few memory polls
    res = run_child([sys.executable, "-c", code], log_path=log_path, timeout_s=timeout_s,
                    env=child_env())
    return res.peak_rss_B if res.returncode == 0 else None


def _num(x: Any) -> float | None:
    """A finite number from a value or a CSV cell (so plots redraw from scaling.csv), else None."""
    if isinstance(x, bool) or x is None:
        return None
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def rung_row(rung: Rung, res: ChildResult | None, summary: dict | None,
             fixed_rss_B: int | None) -> dict:
    """One scaling.csv row from a rung's child result and summary.json."""
    row: dict[str, Any] = {c: None for c in CSV_COLUMNS}
    row["rung"] = rung.name
    row["disc_radius_m"] = rung.disc_radius_m
    if summary is not None:
        for c in _SUMMARY_COLUMNS:
            if summary.get(c) is not None:
                row[c] = summary[c]
    row["wall_time_s"] = (summary or {}).get("wall_time_s",
                                             round(res.wall_time_s, 3) if res else None)
    if res is not None and res.peak_rss_B is not None:
        row["peak_rss_MiB"] = round(res.peak_rss_B / _MiB, 3)
        n = _num(row["n_discs"])
        if n and fixed_rss_B is not None:
            row["rss_per_disc_B"] = round((res.peak_rss_B - fixed_rss_B) / n, 2)
    if res is None:
        row["status"], row["error"] = "failed", "not run"
    elif res.returncode == 0 and is_complete(summary):
        row["status"], row["error"] = "ok", ""
    else:
        row["status"] = "timeout" if res.timed_out else "failed"
        row["error"] = failure_reason(res, summary)
    return row


def analyse(rows: Sequence[dict], fit_min_n_discs: int = 0) -> dict:
    """Fitted cost exponents (coupled and DEM alone) and memory slope over the successful rungs."""
    ok = [r for r in rows if r["status"] == "ok" and _num(r.get("n_discs"))
          and (_num(r["n_discs"]) or 0) >= fit_min_n_discs]
    out: dict[str, Any] = {"fit_min_n_discs": fit_min_n_discs}
    for key, col in (("cost_exponent", "coupled_ms_per_substep"),
                     ("dem_cost_exponent", "dem_ms_per_substep")):
        pts = [(_num(r["n_discs"]), _num(r.get(col))) for r in ok]
        pts = [(n, c) for n, c in pts if c is not None and c > 0]
        try:
            p, c = fit_power_law([n for n, _ in pts], [c for _, c in pts])
            out[key], out[f"{key}_prefactor_ms"] = p, c
        except ValueError as exc:
            out[key], out[f"{key}_prefactor_ms"] = None, None
            out[f"{key}_note"] = str(exc)
        if key == "cost_exponent":
            ns = [n for n, _ in pts]
            out["fit_n_discs_min"] = int(min(ns)) if ns else None
            out["fit_n_discs_max"] = int(max(ns)) if ns else None
            out["fit_rungs"] = [r["rung"] for r in ok if _num(r.get(col)) and _num(r[col]) > 0]
    every = [(_num(r["n_discs"]), _num(r.get("coupled_ms_per_substep"))) for r in rows
             if r["status"] == "ok" and _num(r.get("n_discs"))]
    every = [(n, c) for n, c in every if c is not None and c > 0]
    try:  # the same fit over every successful rung, whatever fit_min_n_discs says
        out["cost_exponent_all_rungs"] = fit_power_law([n for n, _ in every], [c for _, c in every])[0]
    except ValueError:
        out["cost_exponent_all_rungs"] = None
    # memory against N over every successful rung (fit_min_n_discs is about timing)
    mem = [(_num(r["n_discs"]), _num(r.get("peak_rss_MiB"))) for r in rows
           if r["status"] == "ok" and _num(r.get("n_discs"))]
    mem = [(n, m) for n, m in mem if m is not None]
    try:
        slope, icpt = fit_line([n for n, _ in mem], [m * _MiB for _, m in mem])
        out["rss_slope_B_per_disc"], out["rss_intercept_MiB"] = slope, icpt / _MiB
    except ValueError:
        out["rss_slope_B_per_disc"], out["rss_intercept_MiB"] = None, None
    return out


# ----------------------------------------------------------------------------------------------
# Plot
# ----------------------------------------------------------------------------------------------

def plot_scaling(rows: Sequence[dict], fit: dict, path: Path) -> None:
    """scaling.png: cost per substep vs disc count (log-log, O(N) line); resistance vs radius."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    ok = [r for r in rows if r["status"] == "ok" and _num(r.get("n_discs"))]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.3))
    for col, label, marker in (("coupled_ms_per_substep", "coupled", "o"),
                               ("dem_ms_per_substep", "DEM alone", "s")):
        pts = sorted((_num(r["n_discs"]), _num(r.get(col))) for r in ok)
        pts = [(n, c) for n, c in pts if c is not None and c > 0]
        if pts:
            ax1.loglog(*zip(*pts), marker=marker, label=label)
    ref = [(_num(r["n_discs"]), _num(r.get("coupled_ms_per_substep")) or _num(r.get("dem_ms_per_substep")))
           for r in ok]
    ref = [(n, c) for n, c in ref if c]
    if ref:
        n = np.array([p[0] for p in ref])
        c = np.array([p[1] for p in ref])
        k = float(np.exp(np.mean(np.log(c) - np.log(n))))  # O(N) line through the points' centre
        grid = np.geomspace(n.min() / 1.5, n.max() * 1.5, 20)
        ax1.loglog(grid, k * grid, "k--", lw=1, label="O(N) reference")
    title = "cost per substep"
    if fit.get("cost_exponent") is not None:
        title += (f": fitted exponent {fit['cost_exponent']:.3f} "
                  f"(N {fit['fit_n_discs_min']:,}..{fit['fit_n_discs_max']:,})")
    elif fit.get("cost_exponent_all_rungs") is not None:
        title += f": exponent over all rungs {fit['cost_exponent_all_rungs']:.3f}"
    ax1.set(xlabel="disc count N", ylabel="wall time per substep [ms]", title=title)
    for r in rows:
        if r["status"] != "ok":
            ax1.annotate(f"{r['rung']}: {r['status']}", xy=(0.02, 0.95 - 0.06 * rows.index(r)),
                         xycoords="axes fraction", fontsize=8, color="tab:red", va="top")
    if ok:
        ax1.legend(loc="lower right", fontsize=8)
    for col, label, marker in (("mean_cutting_resistance_N", "mean", "o"),
                               ("peak_cutting_resistance_N", "peak", "^")):
        pts = sorted((_num(r["disc_radius_m"]), _num(r.get(col))) for r in ok)
        pts = [(x * 1e3, y) for x, y in pts if x is not None and y is not None]
        if pts:
            ax2.plot(*zip(*pts), marker=marker, label=label)
    ax2.set_xscale("log")
    radii_mm = sorted({_num(r["disc_radius_m"]) * 1e3 for r in ok if _num(r["disc_radius_m"])})
    if radii_mm:  # label the rungs' radii themselves, not log-axis decades
        from matplotlib.ticker import NullFormatter

        ax2.set_xticks(radii_mm, [f"{x:g}" for x in radii_mm])
        ax2.xaxis.set_minor_formatter(NullFormatter())
    ax2.set(xlabel="disc radius [mm]", ylabel="cutting resistance [N]",
            title="cutting resistance in the window (does it converge?)")
    if ok:
        ax2.legend(fontsize=8)
    else:
        for ax in (ax1, ax2):
            ax.text(0.5, 0.5, "no successful rung", transform=ax.transAxes, ha="center")
    fig.tight_layout()
    tmp = Path(path).with_name(f".{Path(path).name}.{os.getpid()}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


# ----------------------------------------------------------------------------------------------
# The study
# ----------------------------------------------------------------------------------------------

def run_study(study: Study, out_dir: Path, rungs: Sequence[Rung], *, quiet: bool = False) -> list[dict]:
    """Run ``rungs`` one after the other, each in a fresh process; write csv, png and summary."""
    from tqdm import tqdm

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fixed_rss = measure_fixed_rss(study.arch, out_dir / "logs" / "fixed_cost_probe.log")
    rows: list[dict] = []
    command = expand_command(study.run_command)

    def write_outputs() -> dict:
        fit = analyse(rows, study.fit_min_n_discs)
        atomic_write_csv(out_dir / "scaling.csv", CSV_COLUMNS, rows)
        summary = {
            "base_config": str(study.base_config), "arch": study.arch or "default",
            "n_rungs": len(rows), "n_ok": sum(r["status"] == "ok" for r in rows),
            "n_failed": sum(r["status"] != "ok" for r in rows),
            "rungs": [r["rung"] for r in rows],
            "fixed_rss_MiB": None if fixed_rss is None else round(fixed_rss / _MiB, 3),
            **fit,
        }
        atomic_write_json(out_dir / "summary.json", summary)
        return summary

    overall = tqdm(total=len(rungs), desc="scaling", unit="rung", disable=quiet, position=0)
    try:
        for rung in rungs:
            run_dir = out_dir / "rungs" / rung.name
            stale = run_dir / "summary.json"
            if stale.exists():  # an old result must not pass for this rung's
                stale.unlink()
            argv = command + [str(study.base_config), "--out", str(run_dir), "--quiet"] + set_args(rung.overrides)
            bar = tqdm(total=None, desc=f"{rung.name} r={rung.disc_radius_m:.3g} m", unit="s",
                       bar_format="{desc}: {elapsed} elapsed", disable=quiet, position=1, leave=False)
            last = [0.0]

            def tick(elapsed: float, bar=bar, last=last) -> None:
                if elapsed - last[0] >= 1.0:
                    last[0] = elapsed
                    bar.refresh()

            try:
                res = run_child(argv, log_path=out_dir / "logs" / f"{rung.name}.log",
                                timeout_s=rung.timeout_s, env=child_env(), on_tick=tick)
            except KeyboardInterrupt:  # the child is already ended: keep what was measured
                row = rung_row(rung, None, None, fixed_rss)
                row["status"], row["error"] = "interrupted", "the study was stopped during this rung"
                rows.append(row)
                write_outputs()
                raise
            finally:
                bar.close()
            row = rung_row(rung, res, None if res.timed_out else read_summary(run_dir), fixed_rss)
            rows.append(row)
            write_outputs()
            if not quiet:
                if row["status"] == "ok":
                    msg = (f"{rung.name}: ok, {row['n_discs']} discs, "
                           f"{_num(row['coupled_ms_per_substep']) or float('nan'):.4g} ms/substep "
                           f"coupled, peak RSS {row['peak_rss_MiB']} MiB")
                else:
                    msg = f"{rung.name}: {row['status']}: {row['error']}"
                overall.write(msg, file=sys.stderr)
            overall.update(1)
    finally:
        overall.close()
    summary = write_outputs()
    plot_scaling(rows, summary, out_dir / "scaling.png")
    return rows


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


class _stop_on_sigterm:
    """``with _stop_on_sigterm():`` SIGTERM (kill, a batch system's stop) unwinds like Ctrl-C, so
    the running child's process group is ended too instead of being left without its parent.
    The previous handler is put back on exit (``main`` may be called from a test process)."""

    def __enter__(self):
        import threading

        self.prev = None
        if threading.current_thread() is threading.main_thread():
            self.prev = signal.signal(signal.SIGTERM, _raise_interrupt)
        return self

    def __exit__(self, *exc):
        if self.prev is not None:
            signal.signal(signal.SIGTERM, self.prev)
        return False


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m coupling.scaling",
                                description="Run the coupled cut at a ladder of disc radii.")
    p.add_argument("config", help="scaling YAML, e.g. configs/scaling.yaml")
    p.add_argument("--out", help="output folder (default runs/<config name>)")
    p.add_argument("--rungs", help="comma-separated rung names or 0-based indices (default: all)")
    p.add_argument("--arch", help="Taichi arch passed to every rung (cpu, cuda, vulkan, ...)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point: 0 when every rung succeeded, 1 when some failed, 2 on a bad config."""
    args = build_parser().parse_args(argv)
    with _stop_on_sigterm():
        try:
            study = load_study(Path(args.config), arch=args.arch)
            rungs = select_rungs(study.rungs, args.rungs)
        except ConfigError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_BAD_CONFIG
        out = Path(args.out) if args.out else Path("runs") / Path(args.config).stem
        rows = run_study(study, out, rungs, quiet=args.quiet)
        failed = [r["rung"] for r in rows if r["status"] != "ok"]
        if not args.quiet:
            print(f"wrote {out / 'scaling.csv'}, {out / 'scaling.png'}, {out / 'summary.json'}"
                  + (f"; failed rungs: {', '.join(failed)}" if failed else ""), file=sys.stderr)
        return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
