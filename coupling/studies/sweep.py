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
(``retries``), then recorded with its error; it never stops the others.  A run refused for its
configuration (exit status 2) is recorded at once, not retried.  SIGINT or SIGTERM stops the
sweep (exit status 130 / 143): ``sweep.csv`` is written with every run that finished, the others
``pending``, and the same command runs them.

The design and its config are :mod:`coupling.studies.sweep_design`, the main-effects figure
:mod:`coupling.studies.sweep_plot`, the child process of one run :mod:`coupling.studies.procs`.
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import socket
import sys
import time
import uuid
from pathlib import Path
from typing import Any, Sequence

from distributed.diagnostics.plugin import WorkerPlugin

from coupling.io.files import atomic_write_csv
from coupling.io.run_folder import earlier_run
from coupling.core.stop import StopOnSignal
from coupling.studies.procs import (child_env, expand_command, failure_reason, is_complete,
                                    kill_live_children, read_summary, run_child)
from coupling.studies.study_config import EXIT_BAD_CONFIG, ConfigError, lookup, set_args
from coupling.studies.sweep_design import Point, Sweep, load_sweep
from coupling.studies.sweep_plot import plot_main_effects

STATUS_COLUMNS = ("status", "error", "wall_time_s", "attempts", "run_dir")


# ----------------------------------------------------------------------------------------------
# One run (executed on a Dask worker)
# ----------------------------------------------------------------------------------------------

def available_cores() -> int:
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
    return max(1, available_cores() // max(1, slots))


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
    elif earlier_run(run_dir):
        argv.append("--overwrite")  # a failed earlier attempt: its files go, nothing mixes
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
    # exit status 2: the point's configuration is refused; running it again cannot help
    return {"status": status, "error": error, "wall_time_s": round(res.wall_time_s, 3),
            "summary": summary, "ran": True, "host": socket.gethostname(), "threads": threads,
            "config_error": res.returncode == EXIT_BAD_CONFIG}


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


def start_client(scheduler: str | None, workers: int):
    """(client, cluster): a client of the scheduler at ``scheduler``, or of a new ``LocalCluster``
    of ``workers`` single-threaded worker processes (then ``cluster``, else None; close both).
    ConfigError when the scheduler cannot be reached."""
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


def slots_by_host(client) -> dict[str, int]:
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
    client, cluster = start_client(scheduler, n_workers) if todo else (None, None)
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)  # only once the cluster is there
    flush()
    if not quiet:
        print(f"{len(sweep.points)} runs in the design, {len(sweep.points) - len(todo)} already "
              f"complete, {len(todo)} to run", file=sys.stderr)
    if todo:
        try:
            from distributed import as_completed

            if scheduler is None and threads_per_run is None:
                threads_per_run = max(1, available_cores() // n_workers)
            client.register_plugin(KillRunsOnClose())
            slots = slots_by_host(client)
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
                if result["status"] != "ok" and attempt <= cfg.retries and not result.get("config_error"):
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
        except KeyboardInterrupt:
            # sweep.csv true to what finished: a run may have ended after the last result was taken
            for p, attempt in pending.values():
                done = read_summary(out_dir / "runs" / p.run_id)
                if is_complete(done):
                    rows[p.run_id] = make_row(sweep, p, {"status": "ok", "error": "", "summary": done,
                                                         "wall_time_s": done.get("wall_time_s")},
                                              attempt, out_dir)
                else:
                    rows[p.run_id]["error"] = "interrupted: runs on the next invocation"
            flush()
            raise
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    ordered = [rows[p.run_id] for p in sweep.points]
    plot_main_effects(sweep, ordered, out_dir / "sweep.png")
    return ordered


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
    with StopOnSignal() as stop:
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
        except KeyboardInterrupt:
            print(f"stopped by {stop.name}: {out / 'sweep.csv'} holds the runs that finished; the same "
                  "command runs the rest", file=sys.stderr)
            return stop.exit_code
        bad = [r["run_id"] for r in rows if r["status"] != "ok"]
        if not args.quiet:
            print(f"wrote {out / 'sweep.csv'} and {out / 'sweep.png'} in {time.perf_counter() - t0:.1f} s"
                  + (f"; {len(bad)} runs not ok: {', '.join(bad)}" if bad else ""), file=sys.stderr)
        return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
