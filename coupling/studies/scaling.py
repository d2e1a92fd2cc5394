"""Particle-count scaling study: ``python -m coupling.scaling configs/scaling.yaml``.

The same cut is run at a ladder of disc radii, each rung for the same short window of simulated
time, each rung in a fresh process (``python -m coupling.run BASE --set ... --out DIR --quiet``,
:func:`coupling.studies.procs.run_child`) so that one Taichi runtime's memory never carries into
the next and a rung that dies (out of memory, diverged, timed out) is recorded with its error while
the others still run.

Outputs in ``--out DIR`` (default ``runs/<config name>``):

- ``scaling.csv``: one row per rung, :data:`CSV_COLUMNS`;
- ``scaling.png``: cost per substep against disc count (log-log, with an O(N) reference line) and
  the cutting resistance against disc radius (:mod:`coupling.studies.scaling_report`);
- ``summary.json``: the fitted cost exponent and the disc-count range it was fitted over;
- ``rungs/<name>/``: each rung's run folder as ``coupling.run`` writes it, ``logs/<name>.log`` its
  console output.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from pydantic import Field, model_validator

from coupling.io.files import atomic_write_csv, atomic_write_json
from coupling.io.run_folder import earlier_run
from coupling.core.stop import StopOnSignal
from coupling.studies.procs import (ChildResult, child_env, expand_command, failure_reason,
                                    is_complete, read_summary, run_child)
from coupling.studies.scaling_report import MiB, analyse, num, plot_scaling
from coupling.studies.study_config import (DEFAULT_RUN_COMMAND, EXIT_BAD_CONFIG, ConfigError, SetValue,
                                           StudyModel, load_yaml_mapping, lookup, parse_study, set_args)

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


# ----------------------------------------------------------------------------------------------
# Study config
# ----------------------------------------------------------------------------------------------

class ConfigKeys(StudyModel):
    """Key paths, in the coupled run's config, of the values the study sets per rung."""
    disc_radius: str = Field("bed.disc_radius_m", min_length=1)
    duration: str = Field("run.duration_s", min_length=1)
    arch: str | None = Field("run.arch", min_length=1)


class RungSpec(StudyModel):
    """One rung of an explicit ladder."""
    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    disc_radius_m: float = Field(gt=0.0)
    set: dict[str, SetValue] = Field(default_factory=dict)
    timeout_s: float | None = Field(None, gt=0.0)


class Ladder(StudyModel):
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


class ScalingConfig(StudyModel):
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


def measure_fixed_rss(arch: str | None, log_path: Path, timeout_s: float = 300.0) -> int | None:
    """Peak RSS (bytes) of a process that imports the coupled run and starts Taichi, then exits.

    This is the fixed cost subtracted from each rung's peak RSS for ``rss_per_disc_B`` (issue 5:
    memory per disc "excluding the Taichi runtime's fixed cost"). None when the probe fails.
    """
    code = ("import taichi_dem as td\n"
            f"td.init({(arch or 'cpu')!r}, 'f64')\n"
            "import coupling.run\n"
            "import time\ntime.sleep(0.5)\n")  # stay alive for a few memory polls
    res = run_child([sys.executable, "-c", code], log_path=log_path, timeout_s=timeout_s,
                    env=child_env())
    return res.peak_rss_B if res.returncode == 0 else None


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
        row["peak_rss_MiB"] = round(res.peak_rss_B / MiB, 3)
        n = num(row["n_discs"])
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
            "fixed_rss_MiB": None if fixed_rss is None else round(fixed_rss / MiB, 3),
            **fit,
        }
        atomic_write_json(out_dir / "summary.json", summary, allow_nan=False)
        return summary

    overall = tqdm(total=len(rungs), desc="scaling", unit="rung", disable=quiet, position=0)
    try:
        for rung in rungs:
            run_dir = out_dir / "rungs" / rung.name
            stale = run_dir / "summary.json"
            if stale.exists():  # an old result must not pass for this rung's
                stale.unlink()
            argv = command + [str(study.base_config), "--out", str(run_dir), "--quiet"] + set_args(rung.overrides)
            if earlier_run(run_dir):
                argv.append("--overwrite")      # the rung's earlier run goes first: nothing mixes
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
                           f"{num(row['coupled_ms_per_substep']) or float('nan'):.4g} ms/substep "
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
    with StopOnSignal() as stop:
        try:
            study = load_study(Path(args.config), arch=args.arch)
            rungs = select_rungs(study.rungs, args.rungs)
        except ConfigError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_BAD_CONFIG
        out = Path(args.out) if args.out else Path("runs") / Path(args.config).stem
        try:
            rows = run_study(study, out, rungs, quiet=args.quiet)
        except KeyboardInterrupt:
            print(f"stopped by {stop.name}: {out / 'scaling.csv'} holds the rungs that finished",
                  file=sys.stderr)
            return stop.exit_code
        failed = [r["rung"] for r in rows if r["status"] != "ok"]
        if not args.quiet:
            print(f"wrote {out / 'scaling.csv'}, {out / 'scaling.png'}, {out / 'summary.json'}"
                  + (f"; failed rungs: {', '.join(failed)}" if failed else ""), file=sys.stderr)
        return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
