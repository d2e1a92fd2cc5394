"""One figure per calibration test, drawn from the dicts the tests return (matplotlib, Agg)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from coupling.studies.validation import plotting


def _discs(ax, pos, rad, colour="tab:brown"):
    from matplotlib.collections import EllipseCollection

    ax.add_collection(EllipseCollection(2 * rad, 2 * rad, np.zeros_like(rad), units="xy", offsets=pos,
                                        offset_transform=ax.transData, facecolors=colour, edgecolors="none"))
    ax.set_aspect("equal")


def repose_figure(heaps: dict, path: Path) -> str:
    """Each heap with its surface bins and the two flank lines."""
    fig, ax = plotting.new(len(heaps), 1, size=(9, 2.8 * len(heaps)))
    for a, (name, h) in zip(ax[:, 0], heaps.items()):
        _discs(a, h["pos"], h["rad"])
        a.plot(h["xc"], h["top"], ".", ms=2, c="0.4")
        for side in ("left", "right"):
            f = h["fit"][side]
            if np.isfinite(f["angle_deg"]):
                xs = np.array(f["x_range_m"])
                a.plot(xs, f["slope"] * xs + f["intercept_m"], "k-", lw=1.5)
        ok = np.isfinite(h["top"])
        a.set_xlim(float(h["xc"][ok].min()) - 0.02, float(h["xc"][ok].max()) + 0.02)
        a.set_ylim(-0.01, 1.3 * h["height_m"])
        a.set_title(f"{name}: left {h['left_deg']:.1f} deg, right {h['right_deg']:.1f} deg, "
                    f"mean {h['mean_deg']:.1f} deg ({h['n_discs']} discs, seed {h['seed']})", fontsize=9)
    return plotting.save(fig, path)


def shear_figure(series: dict, path: Path) -> str:
    """Shear stress against travel for every normal stress; the Mohr-Coulomb lines."""
    fig, ax = plotting.new(1, 2, size=(11, 4))
    for run in series["runs"]:
        ax[0, 0].plot(run["x_m"] * 1e3, run["tau_Pa"] / 1e3, lw=0.6,
                      label=f"sigma_n = {run['sigma_target_Pa'] / 1e3:.3g} kPa")
    ax[0, 0].set_xlabel("travel of the lower half [mm]")
    ax[0, 0].set_ylabel("shear stress [kPa]")
    ax[0, 0].legend(fontsize=8)
    a = ax[0, 1]
    smax = max(series["peak"]["sigma_Pa"] + series["residual"]["sigma_Pa"]) * 1.1
    s = np.linspace(0.0, smax, 20)
    for key, mark in (("peak", "o"), ("residual", "s")):
        f = series[key]
        a.plot(np.array(f["sigma_Pa"]) / 1e3, np.array(f["tau_Pa"]) / 1e3, mark, label=key)
        a.plot(s / 1e3, (f["cohesion_Pa"] + f["slope"] * s) / 1e3, "-",
               label=f"{key}: phi = {f['friction_angle_deg']:.1f} +- {f['friction_angle_se_deg']:.1f} deg, "
                     f"c = {f['cohesion_Pa']:.0f} +- {f['cohesion_se_Pa']:.0f} Pa")
    a.set_xlabel("normal stress [kPa]")
    a.set_ylabel("shear stress [kPa]")
    a.legend(fontsize=7)
    return plotting.save(fig, path)


def compression_figure(comp: dict, path: Path) -> str:
    fig, ax = plotting.new(size=(6, 4))
    e, s = np.array(comp["strain"]), np.array(comp["sigma_Pa"])
    ax[0, 0].plot(e * 1e3, s / 1e3, "o-")
    ee = np.linspace(e.min(), e.max(), 10)
    ax[0, 0].plot(ee * 1e3, (s.mean() + comp["modulus_Pa"] * (ee - e.mean())) / 1e3, "k--",
                  label=f"M = {comp['modulus_Pa'] / 1e6:.3g} +- {comp['modulus_se_Pa'] / 1e6:.2g} MPa")
    ax[0, 0].set_xlabel("strain [1e-3]")
    ax[0, 0].set_ylabel("vertical stress [kPa]")
    ax[0, 0].legend(fontsize=8)
    return plotting.save(fig, path)


def density_figure(pos, rad, dens: dict, path: Path) -> str:
    return plotting.packing_figure(pos, rad, dens["window_m"],
                                   f"settled bed: area fraction {dens['area_fraction']:.3f}, "
                                   f"bulk density {dens['bulk_density_kg_m3']:.0f} kg/m^3", path, size=(6, 4.5))


def search_figure(result: dict, path: Path) -> str:
    """The calibration search: per fitted target, every trial's measured value against each searched
    parameter (design points, each verification bed and its mean, the target band)."""
    names = list(result["parameters"])
    keys = list(result["fit"])
    fig, ax = plotting.new(len(keys), len(names), size=(3.6 * len(names), 2.6 * len(keys)))
    trials = result["trials"]
    for i, key in enumerate(keys):
        t = result["targets"][key]
        for j, name in enumerate(names):
            a = ax[i, j]
            for role, style in (("design", dict(c="0.5", marker="o", ls="none", ms=4)),):
                xs = [r["params"][name] for r in trials if r["role"] == role]
                ys = [r["measured"][key] for r in trials if r["role"] == role]
                a.plot(xs, ys, label="design trials", **style)
            for rnd in result["rounds"]:
                v = rnd["verified"][key]
                if v["mean"] is None:
                    continue
                col = "tab:red" if rnd["round"] == result.get("chosen_round") else "tab:orange"
                vals = [x for x in v["values"] if x is not None and np.isfinite(x)]
                a.plot([rnd["params"][name]] * len(vals), vals, "s", mfc="none", c=col, ms=4)
                a.plot([rnd["params"][name]], [v["mean"]], "s", c=col, ms=6,
                       label=f"verified beds and mean, round {rnd['round']}"
                             + (" (chosen)" if rnd["round"] == result.get("chosen_round") else ""))
            a.axhspan(t["value"] - t["tolerance"], t["value"] + t["tolerance"], color="tab:green", alpha=0.15,
                      label="target +- tolerance")
            a.set_xlabel(name)
            if j == 0:
                a.set_ylabel(key)
            if i == 0 and j == 0:
                a.legend(fontsize=7)
    return plotting.save(fig, path)
