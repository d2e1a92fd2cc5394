"""Figures of a finished coupled run, in the manner of the paper's Figures 4 and 6-13.

Reads only what the run wrote (``timeseries.csv``, ``summary.json``, ``config.resolved.yaml``,
``mechanism.resolved.yaml``, ``bed_initial.npz``), so the plots can be redrawn at any time:

    python -m coupling.plots RUN_DIR [--out DIR]

Figures (PNG, in ``RUN_DIR/plots`` unless told otherwise); "paper" names the seed paper's figure
each one imitates (Demirel and Frimpong, "Dragline dynamic modelling for efficient excavation"):

- ``kinematics.png``                   rope lengths r4-r6, angles theta4-theta6, rates omega4, omega6
- ``fig04_closure_error.png``          loop-closure error |E| (paper Eq. 10, Fig. 4)
- ``fig06_angular_accelerations.png``  alpha4, alpha6 (paper Fig. 6)
- ``fig07_bucket_trajectory.png``      bucket path (paper Fig. 7)
- ``fig07_bucket_trajectory_bed.png``  the same path over the initial DEM bed, with the bucket
                                       outline at a few instants (coupling only)
- ``fig08_rope_rates.png``             alpha4 and the rope speeds dr4/dt, dr6/dt (paper Fig. 8)
- ``fig09_cutting_resistance.png``     teeth force and whole-bucket wrench from the DEM (Fig. 9)
- ``fig10_rope_forces.png``            drag and hoist tensions, with the payload weight (Fig. 10)
- ``fig11_boom_forces.png``            boom foot F12, sheave F32, pendant (paper Fig. 11)
- ``fig12_hoist_rope_forces.png``      hoist rope F34 at the sheave, F54 at the rigging (Fig. 12)
- ``fig13_drag_rope_forces.png``       drag rope F56 at the rigging, F16 at the fairlead (Fig. 13)
- ``fig14_payload_fill.png``           payload mass and fill volume (coupling only)
- ``winch_power.png``                  hoist and drag winch power
- ``physical_dig.png``                 physical front end: pitch, tensions with the slack spans
                                       shaded, winch speeds, motor forces, operating phases

A run of the physical front end (``summary.json`` ``front_end.formulation`` "physical") has no
vector-loop columns: the paper-model figures (kinematics, closure error, alpha4/alpha6, rope rates,
F54) are not drawn for it, without a warning.

The file names are those of ``mechanism.plots``, so a front-end-only run and a coupled run share
them. The mechanism-only figures are drawn by ``mechanism.plots`` (its public figure functions,
``MECHANISM_FIGURES`` below), so a coupled run and a front-end-only run look alike; this module draws
them itself with ``use_mechanism=False``, or when the mechanism's function fails at run time (with
a ``RuntimeWarning``). A figure whose columns are absent is skipped with a ``RuntimeWarning``; a
missing column never stops the others.
The figures are drawn by :mod:`coupling.io.figures` with the panels of :mod:`coupling.io.panels`,
from the run folder as :mod:`coupling.io.run_data` reads it; this module holds the registry and the
command. Everything is drawn through matplotlib's object API on the Agg canvas (no pyplot).
"""
from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import Callable, Sequence

from mechanism import plots as mech_plots

from coupling.io.figures import (fig04_closure_error, fig06_angular_accelerations, fig07_bucket_trajectory,
                                 fig07_bucket_trajectory_bed, fig08_rope_rates, fig09_cutting_resistance,
                                 fig10_rope_forces, fig11_boom_forces, fig12_hoist_rope_forces,
                                 fig13_drag_rope_forces, fig14_payload_fill, fig_kinematics, fig_physical_dig,
                                 fig_winch_power)
from coupling.io.panels import Columns, MissingColumns
from coupling.io.run_data import RunData, load_run

__all__ = ["plot_run", "main", "FIGURES", "MECHANISM_FIGURES", "PAPER_ONLY", "PHYSICAL_ONLY"]


def _never(c: Columns) -> bool:
    return False


def _always(c: Columns) -> bool:
    return True


def _without_payload(c: Columns) -> bool:
    # with a payload column, Fig. 10 is drawn here with the payload weight m g beside the tensions
    return "payload_kg" not in c


# name -> (drawer, whether mechanism.plots may draw it instead, given the columns)
FIGURES: dict[str, tuple[Callable[[RunData, Path], Path], Callable[[Columns], bool]]] = {
    "kinematics": (fig_kinematics, _never),
    "fig04_closure_error": (fig04_closure_error, _always),
    "fig06_angular_accelerations": (fig06_angular_accelerations, _always),
    "fig07_bucket_trajectory": (fig07_bucket_trajectory, _always),
    "fig07_bucket_trajectory_bed": (fig07_bucket_trajectory_bed, _never),
    "fig08_rope_rates": (fig08_rope_rates, _always),
    "fig09_cutting_resistance": (fig09_cutting_resistance, _never),
    "fig10_rope_forces": (fig10_rope_forces, _without_payload),
    "fig11_boom_forces": (fig11_boom_forces, _always),
    "fig12_hoist_rope_forces": (fig12_hoist_rope_forces, _always),
    "fig13_drag_rope_forces": (fig13_drag_rope_forces, _always),
    "fig14_payload_fill": (fig14_payload_fill, _never),
    "winch_power": (fig_winch_power, _never),
    "physical_dig": (fig_physical_dig, _never),
}

# figures of the paper's vector-loop model only (not drawn for a physical front-end run), and of
# the physical front end only (not drawn for a paper-model run)
PAPER_ONLY = ("kinematics", "fig04_closure_error", "fig06_angular_accelerations", "fig08_rope_rates",
              "fig12_hoist_rope_forces")
PHYSICAL_ONLY = ("physical_dig",)


# ---------------------------------------------------------------------------- mechanism.plots
# our figure name -> the mechanism.plots function drawing it (to out_dir/<name>.png); the columns
# each one needs are in mechanism.plots.FIGURES
MECHANISM_FIGURES: dict[str, Callable] = {
    "fig04_closure_error": mech_plots.plot_closure_error,
    "fig06_angular_accelerations": mech_plots.plot_angular_accelerations,
    "fig07_bucket_trajectory": mech_plots.plot_bucket_trajectory,
    "fig08_rope_rates": mech_plots.plot_hoist_accel_and_rope_speeds,
    "fig10_rope_forces": mech_plots.plot_rope_forces,
    "fig11_boom_forces": mech_plots.plot_boom_forces,
    "fig12_hoist_rope_forces": mech_plots.plot_hoist_rope_forces,
    "fig13_drag_rope_forces": mech_plots.plot_drag_rope_forces,
}


def _mechanism_function(name: str, cols: Columns) -> Callable | None:
    """The mechanism.plots function for this figure when its columns are all present, else None."""
    fn = MECHANISM_FIGURES.get(name)
    if fn is None or any(n not in cols for n in ("t_s", *mech_plots.FIGURES[fn])):
        return None
    return fn


# ---------------------------------------------------------------------------- entry points
def plot_run(run_dir: Path, out_dir: Path | None = None, *, use_mechanism: bool = True) -> list[Path]:
    """Draw every figure the run's files allow; return the PNG paths written.

    out_dir defaults to ``run_dir/plots``. Figures whose inputs are missing are skipped with a
    RuntimeWarning. Set use_mechanism=False to draw the mechanism figures here as well.
    """
    run = load_run(run_dir)
    out = Path(out_dir) if out_dir is not None else Path(run_dir) / "plots"
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    physical = (run.summary.get("front_end") or {}).get("formulation") == "physical"
    for name, (drawer, mech_may_draw) in FIGURES.items():
        if name in (PAPER_ONLY if physical else PHYSICAL_ONLY):
            continue
        path = out / f"{name}.png"
        try:
            result = None
            use = use_mechanism and mech_may_draw(run.columns)
            fn = _mechanism_function(name, run.columns) if use else None
            if fn is not None:
                try:
                    result = fn(dict(run.columns), out)
                except Exception as exc:  # fall back to our own drawing
                    warnings.warn(
                        f"plot_run: mechanism.plots.{fn.__name__} failed ({exc!r}); drawing {name} here",
                        RuntimeWarning, stacklevel=2,
                    )
            if result is None:
                result = drawer(run, path)
            written.append(Path(result))
        except MissingColumns as exc:
            warnings.warn(f"plot_run: skipping {name}: missing {exc}", RuntimeWarning, stacklevel=2)
        except Exception as exc:  # a figure that fails must not stop the others
            warnings.warn(f"plot_run: {name} failed: {exc!r}", RuntimeWarning, stacklevel=2)
    return written


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m coupling.plots", description="Redraw the figures of a finished run."
    )
    ap.add_argument("run_dir", type=Path, help="run folder holding timeseries.csv")
    ap.add_argument("--out", type=Path, default=None, help="figure folder (default RUN_DIR/plots)")
    args = ap.parse_args(argv)
    try:
        paths = plot_run(args.run_dir, args.out)
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for p in paths:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
