"""The operating-envelope study's figures and page: one map per quantity (``envelope_<quantity>.png``:
the cells of the x-by-y grid coloured by the mean, each annotated with its mean and the half-width of
its interval, the recommended cell outlined, infeasible cells hatched; one panel per combination of
any other factors), and ``envelope.html``, one self-contained page (the maps embedded as base64
``data:`` URIs, a table of every cell with means +- half-widths, the recommended row highlighted).
Matplotlib's object API on the Agg canvas; atomic writes (coupling/io/files.py)."""
from __future__ import annotations

import base64
import html
import itertools
import json
from pathlib import Path
from typing import Any, Mapping

from coupling.io.files import atomic_savefig, atomic_write_text

__all__ = ["map_name", "write_maps", "write_html"]

TABLE_QUANTITIES = ("fill_factor_judged", "fill_factor_at_2_bucket_lengths", "fill_factor_at_3_bucket_lengths",
                    "specific_energy_kWh_per_bcm", "fill_time_s", "peak_hoist_tension_N",
                    "peak_drag_tension_N", "peak_boom_foot_force_N", "final_payload_kg")


def map_name(quantity: str) -> str:
    return f"envelope_{quantity}.png"


def _g(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def _facets(doc: Mapping) -> list[dict]:
    """Every combination of the factors other than x and y ([{}] when there are none)."""
    other = doc["other_factors"]
    return [dict(zip(other, combo)) for combo in itertools.product(*other.values())] or [{}]


def _same(a: Any, b: Any) -> bool:
    return json.dumps(a) == json.dumps(b)


def _cell_at(doc: Mapping, facet: Mapping, xv: Any, yv: Any) -> dict | None:
    x, y = doc["x"]["key"], doc["y"]["key"]
    for c in doc["cells"]:
        s = c["settings"]
        if _same(s[x], xv) and _same(s[y], yv) and all(_same(s[k], v) for k, v in facet.items()):
            return c
    return None


def _draw_map(doc: Mapping, quantity: str, path: Path) -> None:
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    from coupling.studies.envelope import QUANTITIES

    label, unit, _ = QUANTITIES[quantity]
    xs, ys = doc["x"]["levels"], doc["y"]["levels"]
    facets = _facets(doc)
    rec = (doc.get("recommended") or {}).get("run_id")
    fig = Figure(figsize=(max(5.5, 1.4 + 3.8 * len(facets)), 4.2), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(facets), squeeze=False)[0]
    grids = []
    for facet in facets:
        g = np.full((len(ys), len(xs)), np.nan)
        for j, yv in enumerate(ys):
            for i, xv in enumerate(xs):
                c = _cell_at(doc, facet, xv, yv)
                m = c["quantities"][quantity]["mean"] if c else None
                g[j, i] = np.nan if m is None else m
        grids.append(g)
    finite = np.concatenate([g[np.isfinite(g)] for g in grids]) if grids else np.zeros(0)
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if vmax <= vmin:
        vmin, vmax = vmin - 0.5 * (abs(vmin) or 1.0), vmax + 0.5 * (abs(vmax) or 1.0)
    mesh = None
    for ax, facet, g in zip(axes, facets, grids):
        mesh = ax.imshow(np.ma.masked_invalid(g), origin="lower", cmap="viridis", vmin=vmin, vmax=vmax,
                         aspect="auto")
        ax.set_facecolor("0.85")
        for j, yv in enumerate(ys):
            for i, xv in enumerate(xs):
                c = _cell_at(doc, facet, xv, yv)
                st = c["quantities"][quantity] if c else {"mean": None, "half_width": None}
                text = "not\nreached" if st["mean"] is None else (
                    f"{st['mean']:.3g}\n± {st['half_width']:.2g}" if st["half_width"] is not None
                    else f"{st['mean']:.3g}\n(n = 1)")
                dark = st["mean"] is not None and (st["mean"] - vmin) / (vmax - vmin) < 0.5
                ax.text(i, j, text, ha="center", va="center", fontsize=8,
                        color="white" if dark else "black")
                if c and not c["feasible"]:
                    ax.add_patch(Rectangle((i - 0.5, j - 0.5), 1, 1, fill=False, hatch="//",
                                           edgecolor="0.5", linewidth=0))
                if c and c["run_id"] == rec:
                    ax.add_patch(Rectangle((i - 0.47, j - 0.47), 0.94, 0.94, fill=False,
                                           edgecolor="red", linewidth=2.5))
        ax.set_xticks(range(len(xs)), [str(v) for v in xs])
        ax.set_yticks(range(len(ys)), [str(v) for v in ys])
        ax.set_xlabel(doc["x"]["key"], fontsize=8)
        ax.set_ylabel(doc["y"]["key"], fontsize=8)
        if facet:
            ax.set_title(", ".join(f"{k} = {v}" for k, v in facet.items()), fontsize=8)
    fig.colorbar(mesh, ax=list(axes), label=f"{label} [{unit}]" if unit != "-" else label)
    fig.suptitle(f"{label}\nmean over replicates ± half-width of its {doc['level']:.0%} interval\n"
                 "red: recommended; hatched: not feasible", fontsize=9)
    atomic_savefig(fig, path)


def write_maps(doc: Mapping, out_dir: Path) -> dict[str, str]:
    """One PNG per quantity of MAPS in ``out_dir``; ``{quantity: file name}``."""
    from coupling.studies.envelope import MAPS

    out = {}
    for q in MAPS:
        _draw_map(doc, q, Path(out_dir) / map_name(q))
        out[q] = map_name(q)
    return out


def _pm(st: Mapping) -> str:
    if st["mean"] is None:
        return "n/a"
    return _g(st["mean"]) + (f" ± {_g(st['half_width'])}" if st["half_width"] is not None else "")


def write_html(doc: Mapping, path: Path) -> None:
    """``envelope.html``: self-contained (images as data URIs, no external resource). A script sets
    ``data-images-loaded="k/n"`` on <body> once the page has loaded: k of its n images decoded."""
    from coupling.studies.envelope import QUANTITIES

    path = Path(path)
    e = html.escape
    rec = doc.get("recommended")
    factors = [doc["x"]["key"], doc["y"]["key"], *doc["other_factors"]]
    if rec:
        en = rec["specific_energy_kWh_per_bcm"]
        ci = (f"{doc['level']:.0%} interval {_g(en['ci_lo'])} to {_g(en['ci_hi'])} kWh/bcm"
              if en["ci_lo"] is not None else "one replicate: no interval")
        alts = ", ".join(f"{', '.join(f'{k} = {v}' for k, v in a['settings'].items())} "
                         f"({a['chosen_fraction']:.0%})" for a in rec["alternatives"]) or "none"
        margins = "".join(
            f"<li>{e(k)}: limit {_g(m['limit'])} N, mean peak {_g(m['mean'])} N, upper bound of the "
            f"interval {_g(m['ci_hi'])} N</li>" for k, m in rec["margins"].items() if k != "fill_target")
        ft = rec["margins"]["fill_target"]
        head = (f"<section id='recommended'><h2>Recommended operating point</h2>"
                f"<p class='rec'>{e(', '.join(f'{k} = {v}' for k, v in rec['settings'].items()))}</p>"
                f"<p>Energy per bank m³: <b>{_g(en['mean'])} kWh/bcm</b> ({e(ci)}, n = {en['n']}).</p>"
                f"<p>Uncertainty of the choice: chosen in <b id='chosen-fraction'>{rec['chosen_fraction']:.0%}</b> "
                f"of {rec['resamples']} bootstrap resamples of the replicates; other cells chosen: {e(alts)}; "
                f"no cell feasible in {doc['no_feasible_fraction']:.0%}.</p>"
                f"<ul><li>fill target {_g(ft['target'])}: mean fill {_g(ft['mean'])}, lower bound of the "
                f"interval {_g(ft['ci_lo'])}</li>{margins}</ul></section>")
    else:
        head = (f"<section id='recommended'><h2>Recommended operating point</h2>"
                f"<p class='rec'>None: {e(doc['reason'] or '')}</p></section>")
    limits = ", ".join(f"{k} = {_g(v)}" for k, v in doc["limits"].items()) or "none"
    cols = "".join(f"<th>{e(f)}</th>" for f in factors) + "".join(
        f"<th>{e(QUANTITIES[q][0])}" + (f" [{e(QUANTITIES[q][1])}]" if QUANTITIES[q][1] != "-" else "") + "</th>"
        for q in TABLE_QUANTITIES) + "<th>n ok</th><th>feasible (bootstrap)</th><th>chosen</th>"
    rows = []
    for c in doc["cells"]:
        cls = " class='recommended'" if rec and c["run_id"] == rec["run_id"] else ""
        tds = "".join(f"<td>{e(str(c['settings'][f]))}</td>" for f in factors)
        tds += "".join(f"<td>{e(_pm(c['quantities'][q]))}</td>" for q in TABLE_QUANTITIES)
        tds += (f"<td>{c['n_ok']}/{c['replicates'] if 'replicates' in c else c['n_ok']}</td>"
                f"<td>{'yes' if c['feasible'] else 'no'} ({c['feasible_fraction']:.0%})</td>"
                f"<td>{c['chosen_fraction']:.0%}</td>")
        rows.append(f"<tr{cls} data-run-id='{e(c['run_id'])}'>{tds}</tr>")
    figs = []
    for q, name in doc["maps"].items():
        data = base64.b64encode((path.parent / name).read_bytes()).decode("ascii")
        figs.append(f"<figure><img alt='{e(QUANTITIES[q][0])}' src='data:image/png;base64,{data}'>"
                    f"<figcaption>{e(QUANTITIES[q][0])} ({e(name)})</figcaption></figure>")
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>Operating envelope</title>
<style>
body {{ font-family: sans-serif; margin: 1.5em; }}
table {{ border-collapse: collapse; font-size: 0.8em; }}
td, th {{ border: 1px solid #aaa; padding: 0.2em 0.4em; text-align: right; }}
tr.recommended td {{ background: #ffd9d9; font-weight: bold; }}
p.rec {{ font-size: 1.3em; font-weight: bold; }}
figure {{ display: inline-block; margin: 0.5em; }}
img {{ max-width: 100%; }}
</style></head>
<body data-images-loaded="pending">
<h1>Operating envelope</h1>
<p>Study {e(doc['config'])} on {e(doc['base_config'])}; {doc['replicates']} replicate(s) per cell.
Fill target {_g(doc['fill_target'])} at {e(str(doc['fill_at']))} bucket lengths ({e(doc['fill_rule'])}).
Limits: {e(limits)}. Boom-foot force: {e(doc['boom_foot_force_rule'])}.</p>
<p>Rule: {e(doc['recommendation_rule'])}. Uncertainty: {e(doc['uncertainty_rule'])}.</p>
{head}
<h2>Maps</h2>
{''.join(figs)}
<h2>Every cell (mean ± half-width of the {doc['level']:.0%} interval)</h2>
<table><thead><tr>{cols}</tr></thead><tbody>
{''.join(rows)}
</tbody></table>
<script>
window.addEventListener("load", function () {{
  var imgs = document.images, ok = 0;
  for (var i = 0; i < imgs.length; i++) {{ if (imgs[i].complete && imgs[i].naturalWidth > 0) ok++; }}
  document.body.setAttribute("data-images-loaded", ok + "/" + imgs.length);
}});
</script>
</body></html>
"""
    atomic_write_text(path, page)
