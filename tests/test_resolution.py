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
    monkeypatch.setattr(cutting, "blade_cut", lambda b, d, v, travel, zone_m: {"travel": b, "force": None})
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
