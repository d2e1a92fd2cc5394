"""Replicates: one case run on N beds from independent seeds, in parallel on Dask, and the
ensemble's means and confidence intervals (``run.replicates: N`` or ``--replicates N`` of
``python -m coupling.run``; :func:`coupling.run.main` hands a run with N > 1 to :func:`run_replicates`).

Seeds. Replicate k (``replicate_000``, ``replicate_001``, ...) runs with ``run.seed`` = the first
32-bit word of ``numpy.random.SeedSequence(run.seed, spawn_key=(k,)).generate_state(1)`` with its
top bit cleared (``run.seed`` allows 0 .. 2^31 - 1); these are the children
``SeedSequence(run.seed).spawn(N)`` gives, whose streams NumPy documents as independent.  A seed
equal to an earlier replicate's is skipped for the next child, so no two replicates share a bed.
Replicate k's seed depends on ``run.seed`` and k only: a larger N keeps the first replicates.
The seed is the only random input of a run (the bed's lattice jitter and radii,
:func:`coupling.core.bed_generation.lattice`); it is part of the bed's cache key, so each
replicate settles its own bed.

Runs. Each replicate is a child ``python -m coupling.run CONFIG --out OUT/replicate_NNN --quiet
--set ... --set run.seed=S --set run.replicates=1 --set run.cpu_threads=T`` (the same ``--set``
overrides as the parent), submitted as one Dask task with :func:`coupling.studies.sweep.run_one`,
the sweeps' task: a ``LocalCluster`` of ``--workers`` single-threaded worker processes (default:
as many as there are replicates to run, at most the machine's cores), each run's CPU threads
capped at cores // workers (``run.cpu_threads`` when the config sets it), or an existing cluster
with ``--scheduler tcp://host:8786`` (docs/SWEEPS.md).  Its console output goes to
``OUT/replicate_logs/replicate_NNN.log``.

Folder rules (:mod:`coupling.io.run_folder`): the parent ``OUT`` is locked for the ensemble, and a
folder holding an earlier run (single or ensemble) is refused unless ``--resume`` or
``--overwrite``.  ``--resume`` keeps every replicate whose ``summary.json`` says ``status: ok``,
resumes a killed one from its checkpoint (or reruns it when it has none) and reruns a failed one;
it refuses a parent whose ``replicates.json`` was written for another case (physics digest).

Outputs in ``OUT``: ``replicates.json`` (written first: the case, its digest, every replicate's
seed), ``replicate_NNN/`` (normal run folders), ``ensemble.json``, ``ensemble_timeseries.csv`` and
``ensemble_plots/<column>.png`` (mean, band, each replicate), all written atomically.  A failed
replicate is listed by name with its error under ``failed`` in ``ensemble.json`` and left out of
every statistic.  Exit status: 0 every replicate ok; 1 some failed (the ensemble is made of the
rest) or their time grids differ; 2 bad configuration, command line or folder (nothing written);
130 / 143 stopped (the replicates that finished stand; ``--resume`` runs the rest).
"""
from __future__ import annotations

import logging
import math
import os
import sys
import time
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from coupling.core.config import ConfigError, physics_digest
from coupling.io.files import atomic_write_json, atomic_write_text, read_csv
from coupling.io.run_folder import REPLICATE_DIR, RUN_OUTPUTS, RunFolder, earlier_run, remove_outputs
from coupling.studies.ensemble_plot import plot_bands
from coupling.studies.ensemble_stats import LEVEL, METHOD, ensemble_scalars, ensemble_timeseries
from coupling.studies.procs import is_complete, read_summary
from coupling.studies.study_config import DEFAULT_RUN_COMMAND, EXIT_BAD_CONFIG

log = logging.getLogger("coupling.run")

MANIFEST = "replicates.json"
SEED_DERIVATION = ("seed of replicate k: numpy.random.SeedSequence(run.seed, spawn_key=(k,))"
                   ".generate_state(1)[0] & 0x7fffffff (the children of SeedSequence(run.seed).spawn(N)), "
                   "the next child taken where a seed repeats an earlier replicate's")
# ensemble.json keys beside the per-scalar statistics (no summary.json scalar has these names)
META_KEYS = ("method", "level", "replicates", "failed", "seeds", "seed_derivation", "base_seed",
             "reused", "ensemble_timeseries", "ensemble_plots", "ensemble_wall_time_s")


def replicate_name(k: int) -> str:
    return f"replicate_{k:03d}"


def replicate_seeds(seed: int, n: int) -> list[int]:
    """The seeds of replicates 0 .. n-1 (module docstring); distinct, in 0 .. 2^31 - 1."""
    seeds: list[int] = []
    child = 0
    while len(seeds) < n:
        word = int(np.random.SeedSequence(int(seed), spawn_key=(child,)).generate_state(1, np.uint32)[0])
        child += 1
        s = word & 0x7FFFFFFF
        if s not in seeds:
            seeds.append(s)
    return seeds


def _set_pairs(sets: list[str]) -> list[tuple[str, str]]:
    """``["k=v", ...]`` -> ``[(k, "v"), ...]``: the text is passed on as it was given (read as YAML)."""
    out = []
    for item in sets:
        key, _, value = item.partition("=")
        out.append((key.strip(), value))
    return out


def _check_folder(out: Path, resume: bool, overwrite: bool, digest: str) -> list[str]:
    """ConfigError when ``out`` may not take this ensemble; returns the earlier outputs there."""
    old = earlier_run(out)
    if resume:
        single = [name for name in old if name in RUN_OUTPUTS]
        if single:
            raise ConfigError([f"--out {out}: holds a single run ({', '.join(single)}), not replicates; "
                               "give --overwrite to replace it, or another --out"])
        manifest = _read_json(out / MANIFEST)
        if manifest is not None and manifest.get("physics_digest") != digest:
            raise ConfigError([f"--resume: the replicates in {out} were made for another case (physics "
                               f"digest {manifest.get('physics_digest')}, this one {digest}: run.seed or a "
                               "physics key differs); give --overwrite to replace them, or another --out"])
    elif old and not overwrite:
        raise ConfigError([f"--out {out}: holds an earlier run ({', '.join(old[:8])}); give --resume to "
                           "continue it, --overwrite to replace it, or another --out"])
    return old


def _read_json(path: Path) -> dict | None:
    """A JSON mapping from ``path``, or None when absent or unreadable."""
    import json

    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def run_replicates(args, cfg, stop) -> int:
    """Run the ensemble of ``cfg`` (``cfg.run.replicates`` > 1) from the parsed ``coupling.run``
    command line ``args``; ``stop`` is the CLI's signal flag (its ``exit_code``).  Returns the exit
    status (module docstring)."""
    from coupling.studies.sweep import (KillRunsOnClose, available_cores, close_client, run_one, slots_by_host,
                                        start_client)

    t0 = time.perf_counter()
    n = cfg.run.replicates
    out = Path(args.out) if args.out else Path("runs") / cfg.run.name
    names = [replicate_name(k) for k in range(n)]
    seeds = dict(zip(names, replicate_seeds(cfg.run.seed, n)))
    digest = physics_digest(cfg)
    try:
        folder = RunFolder.open(out)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_CONFIG
    client = cluster = None
    try:
        try:
            _check_folder(out, args.resume, args.overwrite, digest)
            todo = [name for name in names
                    if args.overwrite or not is_complete(read_summary(out / name))]
            reused = [name for name in names if name not in todo]
            if args.resume and not todo and (out / "ensemble.json").is_file():
                print(f"{out}: all {n} replicates are complete; nothing to resume, nothing changed",
                      file=sys.stderr)
                folder.release()
                return 0
            workers = args.workers or max(1, min(len(todo), available_cores()))
            if todo:      # before anything is written: a scheduler that cannot be reached exits 2
                client, cluster = start_client(args.scheduler, workers)
        except ConfigError as exc:
            print(f"error: {exc}", file=sys.stderr)
            folder.discard()
            return EXIT_BAD_CONFIG
        if args.overwrite:
            gone = remove_outputs(out)
            if gone:
                log.info("--overwrite: removed the earlier %s from %s", ", ".join(gone[:8]), out)
        extra = [x for x in earlier_run(out) if REPLICATE_DIR.fullmatch(x) and x not in names]
        if extra:
            log.warning("%s: %s left as they are, not in this ensemble of %d", out, ", ".join(extra), n)
        atomic_write_json(out / MANIFEST, {
            "config": str(Path(args.config).resolve()), "set": list(args.set), "physics_digest": digest,
            "base_seed": cfg.run.seed, "replicates": n, "seeds": seeds, "seed_derivation": SEED_DERIVATION})
        errors: dict[str, str] = {}
        if todo:
            if not args.quiet:
                where = f"the cluster at {args.scheduler}" if args.scheduler else f"{workers} local workers"
                print(f"{n} replicates, {len(reused)} already complete, {len(todo)} to run on {where}",
                      file=sys.stderr)
            threads = cfg.run.cpu_threads
            if threads is None and args.scheduler is None:
                threads = max(1, available_cores() // workers)
            client.register_plugin(KillRunsOnClose())
            base = dict(command=list(DEFAULT_RUN_COMMAND), base_config=str(Path(args.config).resolve()),
                        timeout_s=None, threads_key="run.cpu_threads", threads=threads,
                        slots_by_host=slots_by_host(client), cwd=os.getcwd(), allow_resume=True)
            sets = _set_pairs(list(args.set) + (["output.gif=true"] if args.gif else []))
            futures = {}
            for name in todo:
                task = dict(base, run_dir=str((out / name).resolve()),
                            log_path=str((out / "replicate_logs" / f"{name}.log").resolve()),
                            overrides=sets + [("run.seed", seeds[name]), ("run.replicates", 1)])
                key = f"coupled-run-{name}-{uuid.uuid4().hex[:8]}"
                futures[client.submit(run_one, task, key=key, pure=False)] = name
            errors = _collect(futures, quiet=args.quiet)
        return write_ensemble(out, names, seeds, base_seed=cfg.run.seed, reused=reused, errors=errors,
                              plots=cfg.output.plots, t0=t0, quiet=args.quiet)
    except KeyboardInterrupt:
        print(f"stopped by {stop.name}: the replicates that finished stand in {out}; the same command "
              "with --resume runs the rest", file=sys.stderr)
        return stop.exit_code
    finally:
        close_client(client, cluster)
        folder.release()


def _collect(futures: dict, quiet: bool) -> dict[str, str]:
    """Wait for every replicate; ``{name: error}`` of those that failed (said on stderr)."""
    from distributed import as_completed

    errors = {}
    for fut in as_completed(list(futures)):
        name = futures[fut]
        try:
            res = fut.result()
        except Exception as exc:           # the worker died or the task could not run
            res = {"status": "failed", "error": f"{type(exc).__name__}: {exc}", "wall_time_s": None}
        if res["status"] != "ok":
            errors[name] = f"{res['status']}: {res['error']}"
            print(f"{name}: {errors[name]}", file=sys.stderr)
        elif not quiet:
            print(f"{name}: ok in {res.get('wall_time_s')} s", file=sys.stderr)
    return errors


def write_ensemble(out: Path, names: list[str], seeds: dict[str, int], *, base_seed: int,
                   reused: list[str] = (), errors: dict[str, str] | None = None, plots: bool = True,
                   t0: float | None = None, quiet: bool = True) -> int:
    """``ensemble.json``, ``ensemble_timeseries.csv`` and (``plots``) the band figures of the replicate
    folders ``out/<name>`` as they are on disk; a replicate without a complete ``summary.json`` and a
    readable ``timeseries.csv`` is listed under ``failed`` with ``errors[name]`` (the run's error) or
    what is wrong with its folder.  Returns 0, or 1 when a replicate failed or the time grids differ."""
    errors = errors or {}
    t0 = time.perf_counter() if t0 is None else t0
    summaries, series, failed = {}, {}, {}
    for name in names:
        s = read_summary(out / name)
        if not is_complete(s):
            failed[name] = errors.get(name) or (
                f"summary.json status {s.get('status')!r}: {s.get('error', '')}" if s else "no readable summary.json")
            continue
        try:
            series[name] = read_csv(out / name / "timeseries.csv")
        except (OSError, ValueError) as exc:
            failed[name] = f"timeseries.csv unreadable ({exc})"
            continue
        summaries[name] = s
    ensemble: dict[str, Any] = {
        "method": METHOD, "level": LEVEL, "replicates": list(summaries), "failed": failed,
        "seeds": seeds, "seed_derivation": SEED_DERIVATION, "base_seed": base_seed, "reused": list(reused)}
    status = 1 if failed else 0
    drawn: list[str] = []
    if series:
        try:
            # rows within half a substep of n output_interval_s, each bed its own dt (from its discs)
            dts = [float(summaries[n].get("dt_s") or 0.0) for n in summaries]
            band = ensemble_timeseries(series, time_tol_s=max(dts) * (1.0 + 1e-9))
        except ValueError as exc:
            ensemble["ensemble_timeseries"] = f"not written: {exc}"
            (out / "ensemble_timeseries.csv").unlink(missing_ok=True)   # never an earlier ensemble's
            status = 1
        else:
            _write_band_csv(out / "ensemble_timeseries.csv", band)
            ensemble["ensemble_timeseries"] = "ensemble_timeseries.csv"
            if plots:
                drawn = [str(p.relative_to(out)) for p in plot_bands(band, series, out / "ensemble_plots",
                                                                     100.0 * LEVEL)]
    else:
        ensemble["ensemble_timeseries"] = "not written: no replicate completed"
        (out / "ensemble_timeseries.csv").unlink(missing_ok=True)
    ensemble["ensemble_plots"] = drawn
    ensemble["ensemble_wall_time_s"] = time.perf_counter() - t0
    stats = ensemble_scalars(summaries)
    clash = sorted(set(stats) & set(META_KEYS))
    if clash:                      # guard: a summary key must never overwrite the ensemble's own
        raise AssertionError(f"summary.json scalars named like ensemble.json keys: {clash}")
    ensemble.update(stats)
    atomic_write_json(out / "ensemble.json", ensemble, allow_nan=False)
    if failed:
        print(f"{out}: {len(failed)} of {len(names)} replicates failed and are left out: "
              + "; ".join(f"{k}: {v}" for k, v in failed.items()), file=sys.stderr)
    if not quiet:
        print(f"wrote {out / 'ensemble.json'} over {len(summaries)} replicates", file=sys.stderr)
    return status


def _write_band_csv(path: Path, band: dict[str, np.ndarray]) -> None:
    cols = list(band)
    rows = np.column_stack([band[c] for c in cols])
    lines = [",".join(cols)]
    lines += [",".join(repr(float(v)) if math.isfinite(v) else "nan" for v in row) for row in rows]
    atomic_write_text(path, "\n".join(lines) + "\n")
