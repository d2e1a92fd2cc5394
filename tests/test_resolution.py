"""The blade-resolution study's analysis (issue 18's first measurement, coupling.studies.resolution):
on a stand-in cut whose force follows a known power law in the radius plus bed-to-bed scatter, the
per-radius means and t intervals, the change to the next finer radius and the departure from the
Richardson limit come out as the closed form says."""
import numpy as np
import pytest

from coupling.studies import resolution


def test_the_ladder_reports_means_changes_and_the_limit(monkeypatch):
    import coupling.studies.validation.cutting as cutting

    f = lambda r: 100.0 + 5.0e3 * r ** 1.0        # noqa: E731  N/m; the limit as r -> 0 is 100
    scatter = {5: -1.0, 6: 0.0, 7: 1.0}              # the same symmetric scatter at every radius

    def bed(ctx, radius_m, length_m, fill_height_m, seed):
        return {"r": radius_m, "seed": seed, "n_discs": int(1e-3 / radius_m ** 2)}

    monkeypatch.setattr(cutting, "settled_bed", bed)
    walls = []

    def cut(b, d, v, travel, zone_m, wall_k_n_N_m=None):
        walls.append((b["r"], wall_k_n_N_m))
        return {"travel": b, "force": None}

    monkeypatch.setattr(cutting, "blade_cut", cut)
    monkeypatch.setattr(cutting, "steady_force", lambda b, _f, d: f(b["r"]) + scatter[b["seed"]])
    out = resolution.blade_ladder((0.008, 0.004, 0.002), (0.06,), (5, 6, 7), log=lambda s: None)
    rows = out["depths"]["0.06"]["rows"]
    assert [r["depth_in_diameters"] for r in rows] == pytest.approx([3.75, 7.5, 15.0])
    for r in rows:
        assert r["mean"] == pytest.approx(f(r["disc_radius_m"]))
        assert r["n"] == 3 and r["ci95"][0] < r["mean"] < r["ci95"][1]
    assert rows[0]["change_to_finer"] == pytest.approx((f(0.008) - f(0.004)) / f(0.004))
    rich = out["depths"]["0.06"]["richardson"]
    assert rich["order_p"] == pytest.approx(1.0) and rich["extrapolated"] == pytest.approx(100.0)
    assert rows[-1]["departure_from_limit"] == pytest.approx((f(0.002) - 100.0) / 100.0)
    # the blade's contact law: the material's k_n per contact at every radius (None: its own law),
    # or a stiffness per unit blade length, k_n r / r_ref, equal to it at the middle radius
    assert {k for _, k in walls} == {None} and {r["blade_k_n_N_m"] for r in rows} == {cutting.BED_MATERIAL.k_n_N_m}
    walls.clear()
    out = resolution.blade_ladder((0.008, 0.004, 0.002), (0.06,), (5, 6, 7), log=lambda s: None,
                                  blade_law="per_length")
    k0 = cutting.BED_MATERIAL.k_n_N_m
    assert out["reference_radius_m"] == 0.004 and out["blade_law"] == "per_length"
    got = sorted(set(walls))
    assert [r for r, _ in got] == [0.002, 0.004, 0.008]
    assert [k for _, k in got] == pytest.approx([0.5 * k0, k0, 2.0 * k0])
    with pytest.raises(ValueError, match="blade law"):
        resolution.blade_k_n_N_m("per_area", 0.004, 0.004)


def test_the_runs_error_band_is_the_blade_studys_measurement():
    """coupling.core.resolution_rule.BLADE_EXCESS repeats the committed studies' excesses
    (docs/img/resolution_blade*.json): the first study's departures from its Richardson limits,
    both studies' departures at 0.06 m from their finest mean and the 0.09 m study's from its finest;
    the band narrows as the cut deepens."""
    import json
    from pathlib import Path

    from coupling.core.resolution_rule import BLADE_EXCESS, RESOLVED_DEPTH_IN_DIAMETERS, error_band

    img = Path(__file__).resolve().parents[1] / "docs" / "img"
    first = json.loads((img / "resolution_blade.json").read_text())
    rule = json.loads((img / "resolution_blade_rule.json").read_text())
    measured = [(row["depth_in_diameters"], row["departure_from_limit"])
                for block in first["depths"].values() for row in block["rows"]]
    rows = first["depths"]["0.06"]["rows"] + rule["depths"]["0.06"]["rows"]
    finest = min(rows, key=lambda x: x["disc_radius_m"])
    measured += [(x["depth_in_diameters"], (x["mean"] - finest["mean"]) / finest["mean"]) for x in rows
                 if x is not finest]
    deep = json.loads((img / "resolution_blade_rule15.json").read_text())["depths"]["0.09"]["rows"]
    finest = min(deep, key=lambda x: x["disc_radius_m"])
    measured += [(x["depth_in_diameters"], (x["mean"] - finest["mean"]) / finest["mean"]) for x in deep
                 if x is not finest]
    flat = lambda pairs: [v for pair in sorted(pairs) for v in pair]     # noqa: E731
    assert flat(BLADE_EXCESS) == pytest.approx(flat(measured), abs=5e-4)
    for x, e in measured:                      # each measurement lies in the band at its depth
        lo, hi = error_band(x)
        assert lo - 5e-4 <= e <= hi + 5e-4
    tops = [error_band(x)[1] for x in (2.0, 4.0, 8.0, 16.0, 30.0)]
    assert all(a >= b for a, b in zip(tops, tops[1:]))
    assert 0.05 < error_band(RESOLVED_DEPTH_IN_DIAMETERS)[1] < 0.15
    assert error_band(0.0) is None


def test_a_cut_under_the_rule_warns_with_the_key_and_the_measured_band():
    from coupling.core.resolution_rule import error_band, resolution_warning

    w = resolution_warning(0.3, 5.0)
    lo, hi = error_band(5.0)
    assert w.startswith("bed.disc_radius_m: the teeth cut 0.30 m deep, 5.0 disc diameters (< 15)")
    assert f"{100 * lo:+.0f} to {100 * hi:+.0f} %" in w and lo > 0.1
    assert resolution_warning(0.5, 16.0) is None and resolution_warning(None, None) is None
    assert resolution_warning(0.47, 12.0) is not None       # the shipped bench's cut warns
    assert resolution_warning(0.0, 0.0) is None            # no cut, nothing to say
