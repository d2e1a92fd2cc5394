"""``python -m coupling.studies.resolution [--out DIR] [--quick]``: how a cut's force depends on the
disc size (issue 18, Build item 1, first measurement): a vertical blade pushed at fixed depth d
through beds of the bench's disc material (:mod:`coupling.studies.validation.cutting`: density
2200 kg/m^3, friction 0.5, rolling friction 0.05, restitution 0.3, k_n 5e5 N/m per metre) as the
mean radius halves, each radius on several independent beds (seeds), so that the radius effect is
told from bed-to-bed scatter.

For each depth: the steady blade force per metre (mean over travel 1.5 d to 3.5 d) per radius, its
mean over the beds with a Student-t interval (:func:`coupling.studies.ensemble_stats.t_interval`),
the relative change from each radius to the next finer one, and where the three finest change
monotonically the Richardson limit (:func:`coupling.studies.convergence_stats.richardson`) and each
radius's departure from it.  Writes ``resolution.json`` and ``resolution.png``.  The depth-to-
diameter ratio d / (2 r) is the abscissa of the rule issue 18 asks for.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from coupling.io.files import atomic_savefig, atomic_write_json
from coupling.studies.convergence_stats import richardson
from coupling.studies.ensemble_stats import t_interval


BLADE_LAWS = ("per_contact", "per_length")


def blade_k_n_N_m(law: str, radius_m: float, reference_radius_m: float) -> float | None:
    """The blade's disc-wall normal stiffness [N/m for the disc thickness] on a bed of ``radius_m``:
    ``per_contact``, the bed material's own k_n whatever the radius (None: the material's law; the
    coarse-graining rule's k_n exponent 0, docs/RESOLUTION.md section 4); ``per_length``, a stiffness
    per unit of blade length k' = k_n / (2 r_ref) [N/m per m] over the contact's share of the blade,
    one diameter: k = k' 2 r = k_n r / r_ref (equal to per_contact at ``reference_radius_m``)."""
    from coupling.studies.validation.cutting import BED_MATERIAL

    if law == "per_contact":
        return None
    if law == "per_length":
        return BED_MATERIAL.k_n_N_m * radius_m / reference_radius_m
    raise ValueError(f"blade law {law!r}: one of {', '.join(BLADE_LAWS)}")


def blade_ladder(radii_m, depths_m, seeds, box_m=(0.7, 0.14), speed_m_s=0.2, log=print,
                 blade_law: str = "per_contact", reference_radius_m: float | None = None) -> dict:
    """Steady blade force per metre for every (depth, radius, seed); module docstring.  ``blade_law``
    and ``reference_radius_m`` (default: the middle radius): :func:`blade_k_n_N_m`."""
    from coupling.studies.validation.cutting import BED_MATERIAL, blade_cut, settled_bed, steady_force
    from coupling.studies.validation.runner import Context

    L, H = box_m
    r_ref = float(reference_radius_m if reference_radius_m is not None else sorted(radii_m)[len(radii_m) // 2])
    work = Path(tempfile.mkdtemp(prefix="resolution_"))
    ctx = Context(quick=False, fig_dir=work, work_dir=work, log=log)
    out = {"radii_m": list(radii_m), "depths_m": list(depths_m), "seeds": list(seeds), "box_m": [L, H],
           "speed_m_s": speed_m_s, "blade_law": blade_law, "reference_radius_m": r_ref, "depths": {}}
    for d in depths_m:
        rows = []
        for r in radii_m:
            forces, n_discs = [], None
            k_wall = blade_k_n_N_m(blade_law, r, r_ref)
            for seed in seeds:
                t0 = time.perf_counter()
                bed = settled_bed(ctx, radius_m=r, length_m=L, fill_height_m=H, seed=seed)
                res = blade_cut(bed, d, speed_m_s, 3.6 * d, zone_m=2.0 * d, wall_k_n_N_m=k_wall)
                forces.append(steady_force(res["travel"], res["force"], d))   # N per metre of blade
                n_discs = bed["n_discs"]
                log(f"resolution: d = {d} m, r = {r} m, seed {seed}: {forces[-1]:.1f} N/m "
                    f"({n_discs} discs, {time.perf_counter() - t0:.0f} s)")
            stat = t_interval(forces)
            rows.append({"disc_radius_m": r, "depth_in_diameters": d / (2.0 * r), "n_discs": n_discs,
                         "blade_k_n_N_m": k_wall if k_wall is not None else BED_MATERIAL.k_n_N_m,
                         "forces_N_per_m": forces, **stat})
        for a, b in zip(rows, rows[1:]):          # change to the next finer radius
            a["change_to_finer"] = (a["mean"] - b["mean"]) / b["mean"]
        rich = richardson([x["disc_radius_m"] for x in rows], [x["mean"] for x in rows])
        if "extrapolated" in rich:
            for x in rows:
                x["departure_from_limit"] = (x["mean"] - rich["extrapolated"]) / rich["extrapolated"]
        out["depths"][str(d)] = {"rows": rows, "richardson": rich}
    return out


def plot(result: dict, path: Path) -> Path:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 4.2), layout="constrained")
    ax = fig.subplots()
    for d, block in result["depths"].items():
        rows = block["rows"]
        x = [r["depth_in_diameters"] for r in rows]
        m = np.array([r["mean"] for r in rows])
        lo = np.array([r["ci95"][0] if r["ci95"] else r["mean"] for r in rows])
        hi = np.array([r["ci95"][1] if r["ci95"] else r["mean"] for r in rows])
        ax.errorbar(x, m, yerr=[m - lo, hi - m], fmt="o-", capsize=4, label=f"d = {d} m")
        rich = block["richardson"]
        if "extrapolated" in rich:
            ax.axhline(rich["extrapolated"], ls=":", color=ax.lines[-1].get_color(),
                       label=f"d = {d} m: Richardson limit (p = {rich['order_p']:.2f})")
    ax.set_xscale("log")
    ax.set_xlabel("cut depth / mean disc diameter")
    ax.set_ylabel("steady blade force (N per m)")
    ax.set_title("Blade force at fixed depth as the discs shrink (mean over beds, 95 % t interval)", fontsize=9)
    ax.legend(fontsize=7)
    return atomic_savefig(fig, path, dpi=110, format="png")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m coupling.studies.resolution", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("runs") / "resolution")
    p.add_argument("--quick", action="store_true", help="two radii, two beds, one depth (minutes)")
    p.add_argument("--radii", type=float, nargs="+", metavar="R_M",
                   help="mean disc radii (m), coarse to fine (default 0.008 0.004 0.002)")
    p.add_argument("--depths", type=float, nargs="+", metavar="D_M", help="blade depths (m) (default 0.03 0.06)")
    p.add_argument("--seeds", type=int, nargs="+", help="bed seeds, one bed each (default 5 6 7)")
    p.add_argument("--blade-law", choices=BLADE_LAWS, default="per_contact",
                   help="the blade's disc-wall stiffness: the material's k_n per contact at every radius "
                        "(default), or a stiffness per unit blade length, k_n r / r_ref")
    p.add_argument("--reference-radius", type=float, metavar="R_M",
                   help="--blade-law per_length: the radius at which both laws agree (default: the middle radius)")
    a = p.parse_args(argv)
    if a.quick:
        radii, depths, seeds = (0.008, 0.004), (0.06,), (5, 6)
    else:
        radii, depths, seeds = (0.008, 0.004, 0.002), (0.03, 0.06), (5, 6, 7)
    radii, depths, seeds = tuple(a.radii or radii), tuple(a.depths or depths), tuple(a.seeds or seeds)
    bad = ([f"--radii: {r} m must be in (0, 0.1]" for r in radii if not 0.0 < r <= 0.1]
           + [f"--depths: {d} m must be in (0, 0.1] (the box is 0.14 m deep)" for d in depths if not 0.0 < d <= 0.1]
           + ([f"--seeds: need at least 2 beds per radius for an interval, got {len(seeds)}"] if len(seeds) < 2 else [])
           + ([f"--reference-radius: {a.reference_radius} m must be in (0, 0.1]"]
              if a.reference_radius is not None and not 0.0 < a.reference_radius <= 0.1 else []))
    if bad:
        print("error: " + "; ".join(bad), file=sys.stderr)
        return 2
    import taichi_dem as td

    td.init(arch="cpu", precision="f64")
    res = blade_ladder(radii, depths, seeds, blade_law=a.blade_law, reference_radius_m=a.reference_radius)
    a.out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(a.out / "resolution.json", res)
    plot(res, a.out / "resolution.png")
    print(f"wrote {a.out / 'resolution.json'}, {a.out / 'resolution.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
