"""``python -m coupling.run CONFIG [--out DIR] [--set key.path=value ...] [--quiet] [--gif] [--resume [--checkpoint NAME] | --overwrite] [--replicates N [--workers W | --scheduler tcp://HOST:8786]]``

The coupled dig: the front end (``mechanism``) moves the bucket through the settled DEM bed
(``taichi_dem``) every substep and takes the bucket wrench back (see :mod:`coupling.core.loop`;
the run itself is :class:`coupling.core.session.CoupledSession`).

Exit status: 0 done (or ``--resume`` of a run that is already complete: nothing touched); 1 the
run failed (a ``summary.json`` with ``status`` "failed" says why); 2 bad configuration, command
line or run folder (nothing written; the message names the key, or the folder and why); 130 / 143
stopped by SIGINT / SIGTERM (a checkpoint at the last finished output row; ``--resume`` continues).
``main(argv) -> int`` is the same programmatically.

``run.replicates`` N > 1 (``--replicates N``) runs the case on N beds from independent seeds in
parallel and writes their ensemble statistics: :mod:`coupling.studies.replicates`.

Folder rules (:mod:`coupling.io.run_folder`): a run locks its ``--out`` (a second run into it exits 2
naming the holder's PID); a folder holding an earlier run is refused unless ``--resume``
(continue from its checkpoint) or ``--overwrite`` (its outputs removed first, once set-up has
succeeded).

Run folder (``--out``, default ``runs/<config name>``): ``config.resolved.yaml``,
``bed_initial.npz``, ``timeseries.csv``, PNG plots, ``cutting.gif`` and its frames ``gif_frames/``
(``--gif``; redraw with ``python -m coupling.gif RUN_DIR``), ``vtk/``, ``checkpoint/`` and,
written last, ``summary.json``.
"""
from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from coupling.core.config import ConfigError, interval_warnings, load_config, mechanism_dict, physics_digest
from coupling.core.world import front_end_model
from coupling.core.outputs import RunOutputs
from coupling.core.schedule import check_schedule
from coupling.core.session import CoupledSession
from coupling.core.stop import StopOnSignal
from coupling.io import checkpoint as ckpt
from coupling.io.run_folder import RunFolder, earlier_run, read_summary

log = logging.getLogger("coupling.run")

EXIT_CONFIG = 2          # bad configuration, command line or run folder: nothing written


class _ArgError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):           # exit status 2 through main's return, not SystemExit
        raise _ArgError(message)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m coupling.run", description=__doc__.splitlines()[2])
    p.add_argument("config", help="coupled-run YAML (e.g. configs/bench.yaml)")
    p.add_argument("--out", help="run folder (default runs/<config name>)")
    p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override one config value (repeatable)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, warnings only")
    p.add_argument("--gif", action="store_true", help="write cutting.gif (same as output.gif=true)")
    p.add_argument("--resume", action="store_true", help="continue from the run folder's checkpoint")
    p.add_argument("--checkpoint", metavar="NAME",
                   help="with --resume: the checkpoint to continue from (a ckpt-* folder in "
                        "OUT/checkpoint; default the latest)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the earlier run in --out (its outputs are removed first)")
    p.add_argument("--replicates", type=int, metavar="N",
                   help="run the case on N beds from independent seeds, in parallel, and write the "
                        "ensemble's means and CIs (same as --set run.replicates=N)")
    p.add_argument("--workers", type=int, metavar="W",
                   help="with replicates: local Dask worker processes (default: the replicates to "
                        "run, at most the cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="with replicates: a running Dask scheduler, e.g. tcp://host:8786 "
                        "(default: a local cluster)")
    return p


def main(argv: list[str] | None = None) -> int:
    t_start = time.perf_counter()
    try:
        args = _parser().parse_args(argv)
        if args.resume and args.overwrite:
            raise _ArgError("--resume continues the run in --out, --overwrite replaces it: give one")
        if args.checkpoint and not args.resume:
            raise _ArgError("--checkpoint names the checkpoint to --resume from: give --resume too")
        if args.workers is not None and args.workers < 1:
            raise _ArgError(f"--workers: must be >= 1, got {args.workers}")
    except _ArgError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    _setup_logging(args.quiet)
    with StopOnSignal() as stop:
        try:
            return _main(args, stop, t_start)
        except KeyboardInterrupt:
            log.warning("stopped by %s before the run started; nothing written", stop.name)
            return stop.exit_code


def _load(args):
    """Config, its folder, the mechanism model and its raw mapping; ConfigError names the key."""
    sets = (list(args.set) + (["output.gif=true"] if args.gif else [])
            + ([f"run.replicates={args.replicates}"] if args.replicates is not None else []))
    cfg, cfg_dir = load_config(args.config, sets)
    mech_raw = mechanism_dict(cfg, cfg_dir)
    model = front_end_model(cfg, mech_raw)
    check_schedule(cfg, model)
    return cfg, cfg_dir, model, mech_raw


def _main(args, stop: StopOnSignal, t_start: float) -> int:
    try:
        cfg, cfg_dir, model, mech_raw = _load(args)
        for line in interval_warnings(cfg):
            log.warning(line)
        if cfg.run.replicates > 1:
            if args.checkpoint:
                raise ConfigError(["--checkpoint: a checkpoint of one run; with run.replicates > 1, "
                                   "--resume resumes each replicate from its latest"])
            from coupling.studies.replicates import run_replicates   # Dask only where it is used
            return run_replicates(args, cfg, stop)
        if args.workers is not None or args.scheduler:
            raise ConfigError(["--workers / --scheduler: they run replicates; give run.replicates > 1 "
                               "(--replicates N)"])
        out = Path(args.out) if args.out else Path("runs") / cfg.run.name
        if args.resume:
            done = read_summary(out)
            if done is not None and done.get("status") == "ok":
                print(f"{out}: the run is complete ({done.get('simulated_time_s')} s simulated); "
                      "nothing to resume, nothing changed", file=sys.stderr)
                return 0
        folder = RunFolder.open(out)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    outputs = RunOutputs(out, overwrite=args.overwrite)
    try:
        resume_from = None
        if args.resume:
            resume_from = ckpt.resume_point(out / "checkpoint", physics_digest(cfg), args.checkpoint)
        else:
            old = earlier_run(out)
            if old and not args.overwrite:
                raise ConfigError([f"--out {out}: holds an earlier run ({', '.join(old)}); give --resume "
                                   "to continue it, --overwrite to replace it, or another --out"])
        session = CoupledSession(cfg, cfg_dir, model, mech_raw, outputs, quiet=args.quiet,
                                 t_start=t_start, stop=stop)
        return session.execute(resume_from)
    except ConfigError as exc:                    # found at set-up, before anything was written
        print(f"error: {exc}", file=sys.stderr)
        folder.discard()
        return EXIT_CONFIG
    except KeyboardInterrupt:
        if not outputs.wrote:
            folder.discard()
        raise
    finally:
        folder.release()


def _setup_logging(quiet: bool) -> None:
    root = logging.getLogger("coupling")
    if not root.handlers:
        h = logging.StreamHandler(sys.stderr)
        h.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        root.addHandler(h)
    root.setLevel(logging.WARNING if quiet else logging.INFO)


if __name__ == "__main__":
    sys.exit(main())
