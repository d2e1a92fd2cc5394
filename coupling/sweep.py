"""Parameter sweeps on Dask: ``python -m coupling.sweep configs/sweep.yaml``.

A sweep YAML names a base config of the coupled run, a design (a full factorial of key-path
levels, or a Latin-hypercube sample of ranges) and the responses, dotted key paths into each
run's ``summary.json``. Every design point is one coupled run, submitted as one Dask task; the
task starts ``python -m coupling.run BASE --set key=level ... --out RUN_DIR --quiet`` as a child
process. A child process per run (rather than a Taichi runtime inside the worker) gives each run
its own Taichi runtime, whatever arch or precision its config asks for, and contains a crash, an
out-of-memory kill or a hang to that one run.

With no ``--scheduler`` a ``LocalCluster`` of ``--workers`` single-threaded worker processes is
started, and each run's CPU threads (Taichi's ``cpu_max_num_threads``, via the environment and,
when ``threads_key`` is set, ``--set``) are capped at ``max(1, cores // workers)`` so that the
runs do not oversubscribe the cores. With ``--scheduler tcp://host:8786`` the runs go to an
existing cluster; each worker caps a run's threads at its machine's cores divided by the task
slots the cluster has on that machine. See docs/SWEEPS.md.

Outputs in ``--out DIR`` (default ``runs/<config name>``): ``runs/<run_id>/`` (one run folder
each, as ``coupling.run`` writes it), ``logs/<run_id>.log``, ``sweep.csv`` (one row per run,
rewritten atomically after every finished run) and ``sweep.png`` (main effects per response).

Run ids are a hash of the factor levels, so they are the same on every rerun: a run whose folder
already holds a complete ``summary.json`` is not run again. A failed run is retried once
(``retries``), then recorded with its error; it never stops the others.
"""
from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import logging
import math
import os
import socket
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Sequence

from distributed.diagnostics.plugin import WorkerPlugin
from pydantic import Field, model_validator

from .scaling import (DEFAULT_RUN_COMMAND, EXIT_BAD_CONFIG, ConfigError, Scalar, SetValue, _Frozen,
                      atomic_write_csv, child_env, expand_command, failure_reason,
                      is_complete, kill_live_children, lookup, parse_study, read_summary,
                      run_child, set_args, _stop_on_sigterm)

DEFAULT_RESPONSES = (
    "fill_time_s", "final_payload_kg", "specific_energy_kWh_per_bcm",
    "peaks.drag_tension_N.value", "peaks.hoist_tension_N.value",
)
STATUS_COLUMNS = ("status", "error", "wall_time_s", "attempts", "run_dir")


# ----------------------------------------------------------------------------------------------
# Config and design
# ----------------------------------------------------------------------------------------------

class DesignSpec(_Frozen):
    """``kind: factorial`` with ``factors: {key.path: [levels]}``, or ``kind: latin_hypercube``
    with ``ranges: {key.path: [low, high]}``, ``count`` and ``seed``."""
    kind: Literal["factorial", "latin_hypercube"]
    factors: dict[str, list[Scalar]] | None = None
    ranges: dict[str, tuple[float, float]] | None = None
    count: int | None = Field(None, ge=1, le=100000)
    seed: int | None = Field(None, ge=0)

    @model_validator(mode="after")
    def _check(self):
        if self.kind == "factorial":
            if not self.factors:
                raise ValueError("design.factors: a factorial design needs at least one factor "
                                 "as key.path: [level, ...]")
            if self.ranges is not None or self.count is not None or self.seed is not None:
                raise ValueError("design: ranges, count and seed belong to kind: latin_hypercube")
            for key, levels in self.factors.items():
                if not levels:
                    raise ValueError(f"design.factors.{key}: needs at least one level")
                if len({json.dumps(v) for v in levels}) != len(levels):
                    raise ValueError(f"design.factors.{key}: levels must be distinct, got {levels}")
        else:
            if not self.ranges:
                raise ValueError("design.ranges: a latin_hypercube design needs at least one "
                                 "range as key.path: [low, high]")
            if self.factors is not None:
                raise ValueError("design.factors belongs to kind: factorial")
            if self.count is None or self.seed is None:
                raise ValueError("design: latin_hypercube needs count (>= 1) and seed (>= 0)")
            for key, (lo, hi) in self.ranges.items():
                if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                    raise ValueError(f"design.ranges.{key}: need finite low < high, got [{lo}, {hi}]")
        return self


class SweepConfig(_Frozen):
    base_config: str = Field(min_length=1)
    run_command: tuple[str, ...] = Field(DEFAULT_RUN_COMMAND, min_length=1)
    design: DesignSpec
    responses: tuple[str, ...] = Field(DEFAULT_RESPONSES, min_length=1)
    set: dict[str, SetValue] = Field(default_factory=dict)
    timeout_s: float = Field(3600.0, gt=0.0)
    retries: int = Field(1, ge=0, le=5)
    workers: int = Field(2, ge=1, le=1024)
    threads_key: str | None = Field("run.cpu_threads", min_length=1)


@dataclass(frozen=True)
class Point:
    """One design point: its stable id and its factor levels in design order."""
    run_id: str
    levels: tuple[tuple[str, Any], ...]


@dataclass(frozen=True)
class Sweep:
    config_path: Path
    base_config: Path
    config: SweepConfig
    factor_keys: tuple[str, ...]
    points: tuple[Point, ...]


def run_id(levels: Sequence[tuple[str, Any]]) -> str:
    """Stable id of a design point: a hash of its factor levels (order of keys does not matter)."""
    text = json.dumps(sorted([k, v] for k, v in levels), separators=(",", ":"))
    return "run-" + hashlib.sha1(text.encode("utf-8")).hexdigest()[:10]


def latin_hypercube(ranges: dict[str, tuple[float, float]], count: int, seed: int) -> list[dict]:
    """``count`` points of a Latin-hypercube sample (McKay, Beckman & Conover 1979) of ``ranges``,
    from ``scipy.stats.qmc.LatinHypercube``; values rounded to 6 significant digits."""
    from scipy.stats import qmc

    try:
        sampler = qmc.LatinHypercube(d=len(ranges), rng=seed)
    except TypeError:  # scipy < 1.15
        sampler = qmc.LatinHypercube(d=len(ranges), seed=seed)
    unit = sampler.random(count)
    lo = [r[0] for r in ranges.values()]
    hi = [r[1] for r in ranges.values()]
    scaled = qmc.scale(unit, lo, hi)
    return [{k: float(f"{v:.6g}") for k, v in zip(ranges, row)} for row in scaled]


def design_points(design: DesignSpec) -> tuple[tuple[str, ...], list[Point]]:
    """The factor keys and every design point, in a fixed order."""
    if design.kind == "factorial":
        keys = tuple(design.factors)
        combos = [dict(zip(keys, c)) for c in itertools.product(*design.factors.values())]
    else:
        keys = tuple(design.ranges)
        combos = latin_hypercube(design.ranges, design.count, design.seed)
    points = [Point(run_id(tuple(c.items())), tuple(c.items())) for c in combos]
    ids = [p.run_id for p in points]
    if len(set(ids)) != len(ids):
        raise ConfigError("design: two design points have the same factor levels")
    return keys, points


def load_sweep(path: Path) -> Sweep:
    """Parse and check a sweep YAML; :class:`ConfigError` names the bad key."""
    path = Path(path)
    cfg, base = parse_study(path, SweepConfig, "sweep")
    keys, points = design_points(cfg.design)
    clash = set(keys) & set(cfg.set)
    if clash:
        raise ConfigError(f"{path}: set: {sorted(clash)} are also design factors; give each "
                          "key in one place")
    return Sweep(path, base, cfg, keys, tuple(points))


# ----------------------------------------------------------------------------------------------
# One run (executed on a Dask worker)
# ----------------------------------------------------------------------------------------------

def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _threads_here(task: dict) -> int:
    """CPU threads for one run on this machine: fixed by the client, or cores // slots here."""
    if task.get("threads"):
        return int(task["threads"])
    slots = 1
    try:
        from distributed import get_worker

        host = get_worker().address.split("://")[-1].rsplit(":", 1)[0]
        slots = int(task.get("slots_by_host", {}).get(host, 1))
    except (ImportError, ValueError):
        pass
    return max(1, _cores() // max(1, slots))


_ATEXIT = []


def _kill_children_at_exit() -> None:
    """Once per worker process: its coupled runs die with it (each runs in its own session)."""
    if not _ATEXIT:
        import atexit

        atexit.register(kill_live_children)
        _ATEXIT.append(True)


class KillRunsOnClose(WorkerPlugin):
    """Dask worker plugin: a worker that closes (cluster shut down, Ctrl-C of the sweep) ends
    the coupled runs it started instead of leaving them running without a parent."""
    name = "coupling-sweep-kill-runs"

    def setup(self, worker):
        _kill_children_at_exit()

    def teardown(self, worker):
        kill_live_children()


def run_one(task: dict) -> dict:
    """Run one coupled run as a child process into ``task['run_dir']``; never raises for a
    failed run. Returns status (ok, failed, timeout), error, wall time, the summary or None."""
    run_dir = Path(task["run_dir"])
    summary = read_summary(run_dir)
    if is_complete(summary):  # finished meanwhile (another client, an earlier attempt)
        return {"status": "ok", "error": "", "wall_time_s": summary.get("wall_time_s"),
                "summary": summary, "ran": False, "host": socket.gethostname()}
    _kill_children_at_exit()
    threads = _threads_here(task)
    overrides = list(task["overrides"])
    if task.get("threads_key"):
        overrides.append((task["threads_key"], threads))
    # "{python}" is this worker's interpreter: machines of a cluster may have it elsewhere
    argv = expand_command(task["command"]) + [task["base_config"], "--out", str(run_dir), "--quiet"]
    checkpoint = run_dir / "checkpoint"
    if task.get("allow_resume") and checkpoint.is_dir() and any(checkpoint.iterdir()):
        argv.append("--resume")  # a killed earlier attempt left a checkpoint: continue it
    argv += set_args(overrides)
    cwd = task.get("cwd")
    try:
        res = run_child(argv, log_path=Path(task["log_path"]), timeout_s=task["timeout_s"],
                        env=child_env(threads), cwd=cwd if cwd and os.path.isdir(cwd) else None)
    except OSError as exc:  # the command itself could not be started on this worker
        return {"status": "failed", "error": f"cannot start {argv[0]!r}: {exc}",
                "wall_time_s": None, "summary": None, "ran": False, "host": socket.gethostname()}
    summary = None if res.timed_out else read_summary(run_dir)
    if res.returncode == 0 and is_complete(summary):
        status, error = "ok", ""
    else:
        status = "timeout" if res.timed_out else "failed"
        error = failure_reason(res, summary)
        summary = None  # a failed run's partial summary is not a response
    return {"status": status, "error": error, "wall_time_s": round(res.wall_time_s, 3),
            "summary": summary, "ran": True, "host": socket.gethostname(), "threads": threads}


# ----------------------------------------------------------------------------------------------
# The sweep
# ----------------------------------------------------------------------------------------------

def _cell(value: Any) -> Any:
    if isinstance(value, (dict, list)):
        return json.dumps(value)
    return value


def make_row(sweep: Sweep, point: Point, result: dict | None, attempts: int, out_dir: Path) -> dict:
    """One sweep.csv row: run id, factor levels, responses, status, error, wall time."""
    row: dict[str, Any] = {"run_id": point.run_id}
    row.update({k: _cell(v) for k, v in point.levels})
    summary = (result or {}).get("summary")
    missing = []
    for key in sweep.config.responses:
        value = lookup(summary, key) if summary is not None else None
        if summary is not None and value is None:
            missing.append(key)
        row[key] = _cell(value)
    status = (result or {}).get("status", "pending")
    error = (result or {}).get("error", "")
    if status == "ok" and missing:
        error = "responses not in summary.json: " + ", ".join(missing)
    row.update(status=status, error=error, wall_time_s=(result or {}).get("wall_time_s"),
               attempts=attempts, run_dir=str(Path("runs") / point.run_id))
    return row


def columns(sweep: Sweep) -> list[str]:
    return ["run_id", *sweep.factor_keys, *sweep.config.responses, *STATUS_COLUMNS]


def _start_client(scheduler: str | None, workers: int):
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="30s"), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError(f"--scheduler {scheduler}: cannot connect ({type(exc).__name__}: "
                              f"{exc}); start one with `dask scheduler` (docs/SWEEPS.md)") from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _slots_by_host(client) -> dict[str, int]:
    """Task slots (worker threads) the cluster has on each host."""
    slots: dict[str, int] = {}
    for addr, info in client.scheduler_info().get("workers", {}).items():
        host = addr.split("://")[-1].rsplit(":", 1)[0]
        slots[host] = slots.get(host, 0) + int(info.get("nthreads", 1))
    return slots


def run_sweep(sweep: Sweep, out_dir: Path, *, scheduler: str | None = None,
              workers: int | None = None, threads_per_run: int | None = None,
              quiet: bool = False) -> list[dict]:
    """Run every design point not already complete in ``out_dir``; write sweep.csv and sweep.png.

    Returns the rows of sweep.csv in design order.
    """
    from tqdm import tqdm

    out_dir = Path(out_dir).resolve()
    cfg = sweep.config
    cols = columns(sweep)
    rows: dict[str, dict] = {}
    todo: list[Point] = []
    for p in sweep.points:
        done = read_summary(out_dir / "runs" / p.run_id)
        if is_complete(done):  # complete from an earlier invocation: skip it
            rows[p.run_id] = make_row(sweep, p, {"status": "ok", "error": "", "summary": done,
                                                 "wall_time_s": done.get("wall_time_s")}, 0, out_dir)
        else:
            rows[p.run_id] = make_row(sweep, p, None, 0, out_dir)
            todo.append(p)

    def flush() -> None:
        atomic_write_csv(out_dir / "sweep.csv", cols, [rows[p.run_id] for p in sweep.points])

    n_workers = workers or cfg.workers
    client, cluster = _start_client(scheduler, n_workers) if todo else (None, None)
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)  # only once the cluster is there
    flush()
    if not quiet:
        print(f"{len(sweep.points)} runs in the design, {len(sweep.points) - len(todo)} already "
              f"complete, {len(todo)} to run", file=sys.stderr)
    if todo:
        try:
            from distributed import as_completed

            if scheduler is None and threads_per_run is None:
                threads_per_run = max(1, _cores() // n_workers)
            client.register_plugin(KillRunsOnClose())
            slots = _slots_by_host(client)
            base = dict(command=list(cfg.run_command), base_config=str(sweep.base_config.resolve()),
                        timeout_s=cfg.timeout_s, threads_key=cfg.threads_key,
                        threads=threads_per_run, slots_by_host=slots, cwd=os.getcwd())

            def submit(p: Point, attempt: int):
                task = dict(base, overrides=list(cfg.set.items()) + list(p.levels),
                            run_dir=str(out_dir / "runs" / p.run_id),
                            log_path=str(out_dir / "logs" / f"{p.run_id}.log"),
                            allow_resume=attempt == 1)
                key = f"coupled-run-{p.run_id}-attempt{attempt}-{uuid.uuid4().hex[:8]}"
                return client.submit(run_one, task, key=key, pure=False)

            pending = {}
            for p in todo:
                pending[submit(p, 1)] = (p, 1)
            bar = tqdm(total=len(todo), desc="sweep", unit="run", disable=quiet)
            n_failed = 0
            ac = as_completed(list(pending))
            for fut in ac:
                p, attempt = pending.pop(fut)
                try:
                    result = fut.result()
                except Exception as exc:  # the worker died or the task could not run
                    result = {"status": "failed", "error": f"{type(exc).__name__}: {exc}",
                              "wall_time_s": None, "summary": None}
                if result["status"] != "ok" and attempt <= cfg.retries:
                    nxt = submit(p, attempt + 1)
                    pending[nxt] = (p, attempt + 1)
                    ac.add(nxt)
                    continue
                rows[p.run_id] = make_row(sweep, p, result, attempt, out_dir)
                flush()
                n_failed += result["status"] != "ok"
                bar.set_postfix(failed=n_failed)
                if not quiet and result["status"] != "ok":
                    bar.write(f"{p.run_id} {dict(p.levels)}: {result['status']}: {result['error']}")
                bar.update(1)
            bar.close()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    ordered = [rows[p.run_id] for p in sweep.points]
    plot_main_effects(sweep, ordered, out_dir / "sweep.png")
    return ordered


# ----------------------------------------------------------------------------------------------
# Main-effects plot
# ----------------------------------------------------------------------------------------------

def _as_float(x: Any) -> float | None:
    if isinstance(x, bool) or x is None:
        return None
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def main_effects(rows: Sequence[dict], factor: str, response: str,
                 max_levels: int = 8) -> tuple[list[Any], list[float], list[int]]:
    """Mean of ``response`` over the successful runs at each level of ``factor``.

    A factor with more than ``max_levels`` distinct values (a Latin hypercube) is cut into
    ``max(2, min(5, n // 2))`` equal-count bins, each labelled by its mean level.
    Returns (levels, means, counts); levels without a numeric response are left out.
    """
    import numpy as np

    pts = [(r[factor], _as_float(r[response])) for r in rows if r.get("status") == "ok"]
    pts = [(lvl, y) for lvl, y in pts if y is not None]
    if not pts:
        return [], [], []
    distinct = []
    for lvl, _ in pts:
        if lvl not in distinct:
            distinct.append(lvl)
    numeric = all(_as_float(d) is not None for d in distinct)
    if numeric and len(distinct) > max_levels:
        xs = np.array([_as_float(lvl) for lvl, _ in pts])
        ys = np.array([y for _, y in pts])
        order = np.argsort(xs)
        bins = np.array_split(order, max(2, min(5, len(xs) // 2)))
        return ([float(xs[b].mean()) for b in bins], [float(ys[b].mean()) for b in bins],
                [len(b) for b in bins])
    if numeric:
        distinct.sort(key=_as_float)
    means, counts = [], []
    for d in distinct:
        ys = [y for lvl, y in pts if lvl == d]
        means.append(float(np.mean(ys)))
        counts.append(len(ys))
    return distinct, means, counts


def plot_main_effects(sweep: Sweep, rows: Sequence[dict], path: Path) -> None:
    """sweep.png: one panel per (response, factor), mean response at each factor level, with the
    grand mean as a dashed line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    responses, factors = sweep.config.responses, sweep.factor_keys
    # one y scale per response row, so the factors' effects on it compare at a glance
    fig, axes = plt.subplots(len(responses), len(factors), squeeze=False, sharey="row",
                             figsize=(3.2 * len(factors) + 0.8, 2.4 * len(responses) + 0.6))
    ok = [r for r in rows if r.get("status") == "ok"]
    for i, resp in enumerate(responses):
        grand = [_as_float(r[resp]) for r in ok]
        grand = [g for g in grand if g is not None]
        for j, fac in enumerate(factors):
            ax = axes[i][j]
            levels, means, _ = main_effects(rows, fac, resp)
            if levels:
                numeric = all(_as_float(v) is not None for v in levels)
                x = [float(v) for v in levels] if numeric else list(range(len(levels)))
                ax.plot(x, means, "o-")
                if not numeric:
                    ax.set_xticks(x, [str(v) for v in levels])
                ax.axhline(float(np.mean(grand)), color="0.5", ls="--", lw=0.8)
            else:
                ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center")
            if i == len(responses) - 1:
                ax.set_xlabel(fac, fontsize=8)
            if j == 0:
                ax.set_ylabel(resp, fontsize=8)
            ax.tick_params(labelsize=7)
    n_bad = len(rows) - len(ok)
    fig.suptitle(f"main effects: {sweep.config_path.name}, {len(ok)} runs ok"
                 + (f", {n_bad} not ok" if n_bad else ""), fontsize=10)
    fig.tight_layout()
    tmp = Path(path).with_name(f".{Path(path).name}.{os.getpid()}.tmp.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, path)


# ----------------------------------------------------------------------------------------------
# CLI
# ----------------------------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m coupling.sweep",
                                description="Run a factorial or Latin-hypercube sweep of coupled runs on Dask.")
    p.add_argument("config", help="sweep YAML, e.g. configs/sweep.yaml")
    p.add_argument("--out", help="output folder (default runs/<config name>)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler, e.g. tcp://host:8786 "
                                       "(default: start a local cluster)")
    p.add_argument("--workers", type=int, help="local cluster worker processes (default: the "
                                               "YAML's workers, else 2)")
    p.add_argument("--threads-per-run", type=int,
                   help="CPU threads for each run (default: cores // runs at once on a machine)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point: 0 when every run succeeded, 1 when some failed, 2 on a bad config."""
    args = build_parser().parse_args(argv)
    with _stop_on_sigterm():
        try:
            sweep = load_sweep(Path(args.config))
            for name in ("workers", "threads_per_run"):
                v = getattr(args, name)
                if v is not None and v < 1:
                    raise ConfigError(f"--{name.replace('_', '-')}: must be >= 1, got {v}")
        except ConfigError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_BAD_CONFIG
        out = Path(args.out) if args.out else Path("runs") / Path(args.config).stem
        t0 = time.perf_counter()
        try:
            rows = run_sweep(sweep, out, scheduler=args.scheduler, workers=args.workers,
                             threads_per_run=args.threads_per_run, quiet=args.quiet)
        except ConfigError as exc:  # the scheduler cannot be reached
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_BAD_CONFIG
        bad = [r["run_id"] for r in rows if r["status"] != "ok"]
        if not args.quiet:
            print(f"wrote {out / 'sweep.csv'} and {out / 'sweep.png'} in {time.perf_counter() - t0:.1f} s"
                  + (f"; {len(bad)} runs not ok: {', '.join(bad)}" if bad else ""), file=sys.stderr)
        return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
