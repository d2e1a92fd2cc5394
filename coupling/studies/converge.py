"""``python -m coupling.converge CONFIG [--out DIR] [--workers W] [--quiet]``: convergence with the
disc radius, honestly (issue 16, Build item 3): the same case at three or more radii, each as an
ensemble of replicate beds (``coupling.run --replicates N``, :mod:`coupling.studies.replicates`),
and for each quantity the ensemble means with their t intervals per radius, whether the finest two
agree (Welch's test at the stated level, and the relative change against a tolerance) and a
Richardson estimate where the trend is monotone (:mod:`coupling.studies.convergence_stats`).

Config (YAML, keys in SI units): ``base_config`` (a coupled-run YAML, relative to this file),
``radii_m`` (three or more, coarsest first after sorting), ``replicates`` (>= 2), ``duration_s``,
``set`` (overrides for every run), ``quantities`` (``summary.json`` scalars, ``peaks.<col>.value``
for a peak), ``level`` (0.95), ``rel_tol`` (0.10), ``workers`` (Dask workers per ensemble),
``timeout_s`` (per radius), ``run_command``.

Outputs in ``--out`` (default ``runs/<config name>``): ``r_<radius in mm>mm/`` (one ensemble folder
per radius as ``coupling.run --replicates`` writes it), ``logs/``, ``converge.csv`` (per radius: each
quantity's mean, interval and n), ``converge.json`` (the same, plus the finest-pair verdict and the
Richardson estimate per quantity) and ``converge.png``.  A radius whose ensemble is complete (every
replicate ok, the same case) is not run again; a partial one is resumed.  Exit status: 0 every
ensemble complete, 1 some replicate failed (the statistics use the rest), 2 bad configuration
(nothing written), 130 / 143 stopped.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pydantic import Field, model_validator

from coupling.core.config import ConfigError, load_config, physics_digest
from coupling.io.files import atomic_write_csv, atomic_write_json
from coupling.studies.convergence_stats import LEVEL, finest_pair, richardson
from coupling.studies.procs import child_env, expand_command, run_child
from coupling.studies.study_config import (DEFAULT_RUN_COMMAND, EXIT_BAD_CONFIG, SetValue, StudyModel,
                                           format_value, parse_study, set_args)

QUANTITIES = ("mean_cutting_resistance_N", "final_payload_kg", "peaks.drag_tension_N.value",
              "peaks.hoist_tension_N.value")


class ConvergeConfig(StudyModel):
    base_config: str = Field(min_length=1)
    radii_m: tuple[float, ...] = Field(min_length=3, description="three or more disc radii, m")
    replicates: int = Field(ge=2, le=1000, description="replicate beds per radius")
    duration_s: float = Field(gt=0.0, description="simulated time of every run, s")
    set: dict[str, SetValue] = Field(default_factory=dict)
    quantities: tuple[str, ...] = Field(QUANTITIES, min_length=1)
    level: float = Field(LEVEL, gt=0.0, lt=1.0)
    rel_tol: float = Field(0.10, gt=0.0, lt=10.0)
    workers: int | None = Field(None, ge=1, le=1024)
    timeout_s: float = Field(36000.0, gt=0.0)
    run_command: tuple[str, ...] = Field(DEFAULT_RUN_COMMAND, min_length=1)

    @model_validator(mode="after")
    def _radii(self):
        if any(r <= 0 for r in self.radii_m) or len(set(self.radii_m)) != len(self.radii_m):
            raise ValueError("radii_m: distinct positive radii")
        for k in ("bed.disc_radius_m", "run.duration_s", "run.replicates", "run.seed"):
            if k in self.set:
                raise ValueError(f"set.{k}: the study sets it (radii_m, duration_s, replicates, the seeds)")
        return self


def folder_name(r_m: float) -> str:
    return f"r_{1e3 * r_m:g}mm"


def _overrides(cfg: ConvergeConfig, r_m: float) -> list[tuple[str, object]]:
    return [*cfg.set.items(), ("bed.disc_radius_m", r_m), ("run.duration_s", cfg.duration_s)]


def _complete(folder: Path, n: int, digest: str) -> dict | None:
    """The radius's ensemble.json when it holds n ok replicates of this case, else None."""
    try:
        ens = json.loads((folder / "ensemble.json").read_text())
        man = json.loads((folder / "replicates.json").read_text())
    except (OSError, ValueError):
        return None
    if man.get("physics_digest") not in (None, digest) or ens.get("failed") or len(ens.get("replicates", [])) < n:
        return None
    return ens


def run_converge(config: Path, out: Path, workers: int | None = None, quiet: bool = False) -> int:
    cfg, base = parse_study(config, ConvergeConfig, "convergence")
    radii = sorted(cfg.radii_m, reverse=True)
    digests = {}
    for r in radii:                      # every run's config checked before anything is written
        c, _ = load_config(base, [f"{k}={format_value(v)}" for k, v in _overrides(cfg, r)])
        digests[r] = physics_digest(c)
    out.mkdir(parents=True, exist_ok=True)
    status, rows = 0, []
    for r in radii:
        folder = out / folder_name(r)
        ens = _complete(folder, cfg.replicates, digests[r])
        if ens is None:
            argv = (expand_command(cfg.run_command) + [str(base), "--out", str(folder), "--quiet",
                                                       "--replicates", str(cfg.replicates)]
                    + (["--workers", str(workers or cfg.workers)] if (workers or cfg.workers) else [])
                    + set_args(_overrides(cfg, r)))
            if (folder / "replicates.json").is_file():
                argv.append("--resume")              # a partial ensemble: its finished replicates stand
            if not quiet:
                print(f"converge: r = {r:g} m, {cfg.replicates} replicates -> {folder}", file=sys.stderr)
            res = run_child(argv, log_path=out / "logs" / f"{folder.name}.log", timeout_s=cfg.timeout_s,
                            env=child_env())
            if res.returncode == EXIT_BAD_CONFIG:
                raise ConfigError(f"{config}: the run at r = {r:g} m was refused; see {out / 'logs'}")
            if res.returncode in (130, 143):
                return res.returncode
            try:
                ens = json.loads((folder / "ensemble.json").read_text())
            except (OSError, ValueError):
                ens = {}
            if res.returncode != 0 or ens.get("failed") or not ens:
                status = 1
        rows.append({"disc_radius_m": r, "ensemble": ens})
    _write(out, cfg, rows)
    return status


def _write(out: Path, cfg: ConvergeConfig, rows: list[dict]) -> None:
    radii = [row["disc_radius_m"] for row in rows]
    result = {"radii_m": radii, "replicates": cfg.replicates, "level": cfg.level, "rel_tol": cfg.rel_tol,
              "duration_s": cfg.duration_s, "quantities": {}}
    table = []
    for row in rows:
        ens = row["ensemble"]
        line = {"disc_radius_m": row["disc_radius_m"],
                "n_discs": (ens.get("n_discs") or {}).get("mean"),
                "replicates_ok": len(ens.get("replicates", []))}
        for q in cfg.quantities:
            s = ens.get(q) or {}
            ci = s.get("ci95") or [None, None]
            line.update({f"{q}_mean": s.get("mean"), f"{q}_ci95_lo": ci[0], f"{q}_ci95_hi": ci[1],
                         f"{q}_n": s.get("n", 0)})
        table.append(line)
    for q in cfg.quantities:
        means = [(row["ensemble"].get(q) or {}).get("mean") for row in rows]
        result["quantities"][q] = {
            "per_radius": [{k.removeprefix(q + "_"): v for k, v in line.items() if k.startswith(q + "_")}
                           | {"disc_radius_m": line["disc_radius_m"]} for line in table],
            "finest_pair": finest_pair(rows, q, cfg.level, cfg.rel_tol),
            "richardson": richardson(radii, means)}
    atomic_write_csv(out / "converge.csv", list(table[0]), table)
    atomic_write_json(out / "converge.json", result)
    _plot(out / "converge.png", result)


def _plot(path: Path, result: dict) -> None:
    from matplotlib.figure import Figure

    from coupling.io.files import atomic_savefig

    qs = list(result["quantities"])
    fig = Figure(figsize=(7.0, 2.6 * len(qs)), layout="constrained")
    axes = fig.subplots(len(qs), 1, squeeze=False)[:, 0]
    for ax, q in zip(axes, qs):
        per = result["quantities"][q]["per_radius"]
        r = [p["disc_radius_m"] for p in per]
        m = [p["mean"] if p["mean"] is not None else float("nan") for p in per]
        lo = [p["mean"] - p["ci95_lo"] if p["ci95_lo"] is not None else 0.0 for p in per]
        hi = [p["ci95_hi"] - p["mean"] if p["ci95_hi"] is not None else 0.0 for p in per]
        ax.errorbar(r, m, yerr=[lo, hi], fmt="o-", capsize=4, label=f"mean, {100 * result['level']:.0f} % t interval")
        rich = result["quantities"][q]["richardson"]
        if "extrapolated" in rich:
            ax.axhline(rich["extrapolated"], ls="--", color="0.4",
                       label=f"Richardson limit (p = {rich['order_p']:.2f})")
        ax.set_xscale("log")
        ax.invert_xaxis()
        ax.set_ylabel(q, fontsize=8)
        ax.set_title(result["quantities"][q]["finest_pair"].get("verdict", ""), fontsize=8)
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("disc radius (m)")
    atomic_savefig(fig, path, dpi=110, format="png")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m coupling.converge", description=__doc__.splitlines()[0])
    p.add_argument("config", type=Path)
    p.add_argument("--out", type=Path)
    p.add_argument("--workers", type=int, help="Dask workers per ensemble (default: the config's, else "
                                               "coupling.run's default)")
    p.add_argument("--quiet", action="store_true")
    a = p.parse_args(argv)
    out = a.out or Path("runs") / a.config.stem
    try:
        if a.workers is not None and a.workers < 1:
            raise ConfigError(f"--workers: must be >= 1, got {a.workers}")
        return run_converge(a.config, out, a.workers, a.quiet)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_CONFIG


if __name__ == "__main__":
    sys.exit(main())
