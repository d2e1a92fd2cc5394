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

Replicates (``replicates: N`` in the sweep YAML, or ``run.replicates`` of the base config): every
design point runs N times from independent seeds (:mod:`coupling.studies.sweep_replicates`), each
replicate one Dask task and one ``coupling.run`` with ``--set run.seed=S --set run.replicates=1``,
into ``runs/<run_id>/replicate_NNN/``; ``sweep.csv`` then holds each response's mean over the
point's ok replicates with its std, Student-t 95 % interval and n, and ``sweep_significance.csv``
Welch's t-test of every difference between neighbouring design points.

Outputs in ``--out DIR`` (default ``runs/<config name>``): ``runs/<run_id>/`` (one run folder
each, as ``coupling.run`` writes it; with replicates, one ``replicate_NNN/`` run folder per
replicate in it), ``logs/<run_id>.log`` (``logs/<run_id>/replicate_NNN.log``), ``sweep.csv`` (one
row per design point, rewritten atomically after every finished run), ``sweep.png`` (main effects
per response, with each point's interval as an error bar when there are replicates) and, with
replicates, ``sweep_significance.csv`` and ``sweep_replicates.json`` (every replicate's seed).

Run ids are a hash of the factor levels, so they are the same on every rerun: a run (a replicate)
whose folder already holds a complete ``summary.json`` (and, with replicates, whose
``config.resolved.yaml`` has its seed) is not run again. A failed run is retried once
(``retries``), then recorded with its error; it never stops the others.  A run refused for its
configuration (exit status 2) is recorded at once, not retried.  SIGINT or SIGTERM stops the
sweep (exit status 130 / 143): ``sweep.csv`` is written with every run that finished, the others
``pending``, and the same command runs them.

With an ``envelope:`` section (the operating-envelope study), ``envelope.json``, its maps and
``envelope.html`` are written after the runs (:mod:`coupling.studies.envelope`).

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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from distributed.diagnostics.plugin import WorkerPlugin

from coupling.io.files import atomic_write_csv, atomic_write_json
from coupling.io.run_folder import REPLICATE_DIR, earlier_run
from coupling.core.stop import StopOnSignal
from coupling.studies.procs import (child_env, expand_command, failure_reason, is_complete,
                                    kill_live_children, read_summary, run_child)
from coupling.studies.study_config import EXIT_BAD_CONFIG, ConfigError, lookup, set_args
from coupling.studies.sweep_design import STATUS_COLUMNS, Point, Sweep, csv_columns, load_sweep, run_overrides
from coupling.studies.sweep_plot import plot_main_effects
from coupling.studies.sweep_replicates import (CELL_OK, SEED_RULE, SIGNIFICANCE_COLUMNS, replicate_name,
                                               response_stats, significance_summary, significance_table)

__all__ = ["STATUS_COLUMNS", "Job", "columns", "main", "make_row", "run_one", "run_sweep"]

SIGNIFICANCE_CSV = "sweep_significance.csv"
SEEDS_JSON = "sweep_replicates.json"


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


def resolved_seed(run_dir: Path) -> int | None:
    """``run.seed`` of the run in ``run_dir`` from its ``config.resolved.yaml``, or None."""
    import yaml

    try:
        data = yaml.safe_load((Path(run_dir) / "config.resolved.yaml").read_text(encoding="utf-8"))
    except (OSError, ValueError, yaml.YAMLError):
        return None
    seed = lookup(data, "run.seed") if isinstance(data, dict) else None
    return seed if isinstance(seed, int) and not isinstance(seed, bool) else None


def other_seed(run_dir: Path, seed: int | None) -> bool:
    """Whether ``run_dir`` holds a run made from another ``run.seed`` than ``seed`` (a replicate
    whose seed rule or base seed has changed since); False when ``seed`` is None or unknown there."""
    if seed is None:
        return False
    old = resolved_seed(run_dir)
    return old is not None and old != seed


def run_one(task: dict) -> dict:
    """Run one coupled run as a child process into ``task['run_dir']``; never raises for a
    failed run. Returns status (ok, failed, timeout), error, wall time, the summary or None.
    ``task['seed']`` (optional): a run there made from another seed is not reused nor resumed."""
    run_dir = Path(task["run_dir"])
    summary = read_summary(run_dir)
    stale = other_seed(run_dir, task.get("seed"))
    if is_complete(summary) and not stale:  # finished meanwhile (another client, an earlier attempt)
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
    if task.get("allow_resume") and not stale and checkpoint.is_dir() and any(checkpoint.iterdir()):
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


@dataclass
class Job:
    """One coupled run of the sweep: design point ``point``'s single run (``name`` None) or its
    replicate ``name`` run from ``seed``; ``result`` is run_one's (None: not finished), ``attempts``
    how many times this invocation started it."""
    point: Point
    name: str | None
    seed: int | None
    run_dir: Path
    log_path: Path
    result: dict | None = None
    attempts: int = 0

    @property
    def label(self) -> str:
        return self.point.run_id + (f"/{self.name}" if self.name else "")


def point_jobs(sweep: Sweep, out_dir: Path) -> dict[str, list[Job]]:
    """``{run_id: [Job, ...]}``: one job per point, or one per replicate of it."""
    out = {}
    for p in sweep.points:
        if sweep.replicates == 1:
            out[p.run_id] = [Job(p, None, None, out_dir / "runs" / p.run_id,
                                 out_dir / "logs" / f"{p.run_id}.log")]
        else:
            names = [replicate_name(k) for k in range(sweep.replicates)]
            out[p.run_id] = [Job(p, name, seed, out_dir / "runs" / p.run_id / name,
                                 out_dir / "logs" / p.run_id / f"{name}.log")
                             for name, seed in zip(names, p.seeds)]
    return out


def finished_result(job: Job) -> dict | None:
    """run_one's result for a job whose folder already holds its complete run, else None."""
    done = read_summary(job.run_dir)
    if is_complete(done) and not other_seed(job.run_dir, job.seed):
        return {"status": "ok", "error": "", "summary": done, "wall_time_s": done.get("wall_time_s")}
    return None


def point_status(jobs: Sequence[Job]) -> str:
    """pending (a run not finished), ok (all ok), partial (some ok), else failed or timeout."""
    if any(j.result is None for j in jobs):
        return "pending"
    bad = [j.result["status"] for j in jobs if j.result["status"] != "ok"]
    if not bad:
        return "ok"
    if len(bad) < len(jobs):
        return "partial"
    return "timeout" if set(bad) == {"timeout"} else "failed"


def make_row(sweep: Sweep, point: Point, jobs: Sequence[Job]) -> dict:
    """One sweep.csv row: run id, factor levels, each response's mean over the point's ok runs and
    its statistics (sweep_replicates.response_stats), replicates, status, error, wall time."""
    row: dict[str, Any] = {"run_id": point.run_id}
    row.update({k: _cell(v) for k, v in point.levels})
    ok = [j for j in jobs if j.result is not None and j.result["status"] == "ok"]
    bad = [j for j in jobs if j.result is not None and j.result["status"] != "ok"]
    missing = []
    for key in sweep.config.responses:
        values = [lookup(j.result.get("summary"), key) for j in ok]
        absent = [j.name or "" for j, v in zip(ok, values) if v is None]
        if absent:
            missing.append(key + (f" ({', '.join(absent)})" if sweep.replicates > 1 else ""))
        st = response_stats(values)
        # one run per point: its value as it is (the column of the sweeps before replicates)
        row[key] = _cell(values[0]) if sweep.replicates == 1 and values else st["mean"]
        row.update({f"{key}_std": st["std"], f"{key}_ci95_lo": st["ci95_lo"],
                    f"{key}_ci95_hi": st["ci95_hi"], f"{key}_n": st["n"]})
    status = point_status(jobs)
    if sweep.replicates == 1:
        errors = [j.result.get("error", "") for j in bad]
    else:
        errors = [f"{j.name}: {j.result['status']}: {j.result.get('error', '')}" for j in bad]
    if missing and ok:
        errors.append("responses not in summary.json: " + ", ".join(missing))
    wall = [j.result.get("wall_time_s") for j in jobs if j.result is not None]
    wall = [float(w) for w in wall if isinstance(w, (int, float))]
    row.update(replicates=sweep.replicates,
               failed_replicates=";".join(j.name for j in bad) if sweep.replicates > 1 else "",
               status=status, error="; ".join(e for e in errors if e),
               wall_time_s=round(sum(wall), 3) if wall else None,
               attempts=sum(j.attempts for j in jobs), run_dir=str(Path("runs") / point.run_id))
    return row


def columns(sweep: Sweep) -> list[str]:
    return csv_columns(sweep.factor_keys, sweep.config.responses)


def point_samples(sweep: Sweep, jobs: dict[str, list[Job]]) -> dict[str, dict[str, list[float]]]:
    """``{run_id: {response: [finite value of each ok replicate]}}`` of the points with a mean."""
    out = {}
    for p in sweep.points:
        js = jobs[p.run_id]
        if point_status(js) not in CELL_OK:
            continue
        ok = [j.result["summary"] for j in js if j.result["status"] == "ok"]
        out[p.run_id] = {k: response_stats([lookup(s, k) for s in ok])["finite"]
                         for k in sweep.config.responses}
    return out


def write_significance(sweep: Sweep, jobs: dict[str, list[Job]], out_dir: Path) -> list[dict]:
    """sweep_significance.csv (replicates > 1): Welch's test of every neighbouring difference."""
    rows = significance_table(sweep.points, sweep.factor_keys, sweep.config.responses,
                              point_samples(sweep, jobs), sweep.config.significance_level)
    atomic_write_csv(out_dir / SIGNIFICANCE_CSV, SIGNIFICANCE_COLUMNS, rows)
    return rows


def write_seeds(sweep: Sweep, out_dir: Path) -> None:
    """sweep_replicates.json: the seed rule and every replicate's seed, per design point."""
    atomic_write_json(out_dir / SEEDS_JSON, {
        "replicates": sweep.replicates, "seed_rule": SEED_RULE,
        "significance_level": sweep.config.significance_level,
        "points": {p.run_id: {"levels": dict(p.levels), "base_seed": p.base_seed,
                              "seeds": {replicate_name(k): s for k, s in enumerate(p.seeds)}}
                   for p in sweep.points}})


def _check_layout(sweep: Sweep, out_dir: Path) -> None:
    """ConfigError when ``out_dir`` holds replicates and this sweep runs one run per point: the
    single runs would go into the same folders and replace them (coupling.run --overwrite)."""
    if sweep.replicates > 1 or not (out_dir / "runs").is_dir():
        return
    held = [p.run_id for p in sweep.points if (out_dir / "runs" / p.run_id).is_dir()
            and any(REPLICATE_DIR.fullmatch(c.name) for c in (out_dir / "runs" / p.run_id).iterdir())]
    if held:
        raise ConfigError(f"--out {out_dir}: runs/{held[0]}/ (and {len(held) - 1} more) hold replicates "
                          "of an earlier sweep, and this one runs one run per design point (replicates: 1): "
                          "give replicates as before, or another --out")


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


def _quiet_distributed_logs() -> None:
    """Raise the ``distributed`` loggers of this process to CRITICAL (run on each worker at close)."""
    logging.getLogger("distributed").setLevel(logging.CRITICAL)


def close_client(client, cluster) -> None:
    """Close a client of :func:`start_client` and its local cluster, if any. The local workers' own
    logs are silenced first: a worker whose heartbeat meets the scheduler going down logs the closed
    stream with its traceback, which is shutdown noise, not an error of the runs (each run's result,
    or its failure, is already recorded)."""
    here = logging.getLogger("distributed")
    level = here.level
    try:
        if client is not None:
            if cluster is not None:
                try:
                    client.run(_quiet_distributed_logs)
                except Exception:               # a worker already gone: nothing left to silence
                    pass
                _quiet_distributed_logs()       # the scheduler and nannies of this process
            client.close()
        if cluster is not None:
            cluster.close()
    finally:
        here.setLevel(level)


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
    """Run every run (design point, or replicate of one) not already complete in ``out_dir``; write
    sweep.csv, sweep.png and, with replicates, sweep_significance.csv and sweep_replicates.json.

    Returns the rows of sweep.csv in design order.
    """
    from tqdm import tqdm

    out_dir = Path(out_dir).resolve()
    _check_layout(sweep, out_dir)
    cfg = sweep.config
    cols = columns(sweep)
    jobs = point_jobs(sweep, out_dir)
    for js in jobs.values():
        for j in js:
            j.result = finished_result(j)   # complete from an earlier invocation: not run again
    rows = {p.run_id: make_row(sweep, p, jobs[p.run_id]) for p in sweep.points}
    # replicate k of every point before replicate k + 1 of any: Dask runs tasks about in the order
    # they are submitted, so a sweep stopped early has its first replicates everywhere
    n_rep = sweep.replicates
    todo = [js[k] for k in range(n_rep) for js in jobs.values() if js[k].result is None]
    n_runs = len(sweep.points) * n_rep

    def flush() -> None:
        atomic_write_csv(out_dir / "sweep.csv", cols, [rows[p.run_id] for p in sweep.points])

    n_workers = workers or cfg.workers
    client, cluster = start_client(scheduler, n_workers) if todo else (None, None)
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)  # only once the cluster is there
    if n_rep > 1:
        write_seeds(sweep, out_dir)
    flush()
    if not quiet:
        what = (f"{len(sweep.points)} design points x {n_rep} replicates = {n_runs} runs" if n_rep > 1
                else f"{len(sweep.points)} runs in the design")
        print(f"{what}, {n_runs - len(todo)} already complete, {len(todo)} to run", file=sys.stderr)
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

            def submit(job: Job, attempt: int):
                p = job.point
                overrides = run_overrides(sweep, p)   # key paths into lists as whole lists
                if job.seed is not None:  # a replicate: its own seed, one run (not an ensemble)
                    overrides += [("run.seed", job.seed), ("run.replicates", 1)]
                task = dict(base, overrides=overrides, run_dir=str(job.run_dir),
                            log_path=str(job.log_path), allow_resume=attempt == 1, seed=job.seed)
                key = (f"coupled-run-{p.run_id}" + (f"-{job.name}" if job.name else "")
                       + f"-attempt{attempt}-{uuid.uuid4().hex[:8]}")
                job.attempts = attempt
                return client.submit(run_one, task, key=key, pure=False)

            pending = {}
            for job in todo:
                pending[submit(job, 1)] = job
            bar = tqdm(total=len(todo), desc="sweep", unit="run", disable=quiet)
            n_failed = 0
            ac = as_completed(list(pending))
            for fut in ac:
                job = pending.pop(fut)
                try:
                    result = fut.result()
                except Exception as exc:  # the worker died or the task could not run
                    result = {"status": "failed", "error": f"{type(exc).__name__}: {exc}",
                              "wall_time_s": None, "summary": None}
                if (result["status"] != "ok" and job.attempts <= cfg.retries
                        and not result.get("config_error")):
                    nxt = submit(job, job.attempts + 1)
                    pending[nxt] = job
                    ac.add(nxt)
                    continue
                job.result = result
                rows[job.point.run_id] = make_row(sweep, job.point, jobs[job.point.run_id])
                flush()
                n_failed += result["status"] != "ok"
                bar.set_postfix(failed=n_failed)
                if not quiet and result["status"] != "ok":
                    bar.write(f"{job.label} {dict(job.point.levels)}: {result['status']}: {result['error']}")
                bar.update(1)
            bar.close()
        except KeyboardInterrupt:
            # sweep.csv true to what finished: a run may have ended after the last result was taken
            for job in pending.values():
                job.result = finished_result(job)
            for p in sweep.points:
                rows[p.run_id] = make_row(sweep, p, jobs[p.run_id])
                if rows[p.run_id]["status"] == "pending":
                    left = sum(j.result is None for j in jobs[p.run_id])
                    note = ("interrupted: runs on the next invocation" if n_rep == 1 else
                            f"interrupted: {left} of {n_rep} replicates run on the next invocation")
                    rows[p.run_id]["error"] = "; ".join(e for e in (rows[p.run_id]["error"], note) if e)
            flush()
            raise
        finally:
            close_client(client, cluster)
    ordered = [rows[p.run_id] for p in sweep.points]
    plot_main_effects(sweep, ordered, out_dir / "sweep.png")
    if n_rep > 1:
        table = write_significance(sweep, jobs, out_dir)
        if not quiet:
            print("\n".join(significance_summary(table, cfg.significance_level)), file=sys.stderr)
    else:
        (out_dir / SIGNIFICANCE_CSV).unlink(missing_ok=True)   # never an earlier sweep's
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
    """CLI entry point: 0 when every run succeeded, 1 when some failed, 2 on a bad config (or an
    --out holding replicates for a sweep of one run per point)."""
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
        except ConfigError as exc:  # the scheduler cannot be reached, or --out holds replicates
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_BAD_CONFIG
        except KeyboardInterrupt:
            print(f"stopped by {stop.name}: {out / 'sweep.csv'} holds the runs that finished; the same "
                  "command runs the rest", file=sys.stderr)
            return stop.exit_code
        bad = [r["run_id"] for r in rows if r["status"] != "ok"]
        if sweep.config.envelope is not None:   # the operating-envelope study: its report
            from coupling.studies.envelope import write_envelope

            write_envelope(sweep, out, quiet=args.quiet)
        if not args.quiet:
            extra = f" and {out / SIGNIFICANCE_CSV}" if sweep.replicates > 1 else ""
            print(f"wrote {out / 'sweep.csv'}, {out / 'sweep.png'}{extra} in {time.perf_counter() - t0:.1f} s"
                  + (f"; {len(bad)} design points not ok: {', '.join(bad)}" if bad else ""), file=sys.stderr)
        return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
