"""The benchmark entry point runs on a small bed, and its bed is what it claims: dense and settled."""
import json

import numpy as np


def test_bench_cli_small_bed_is_dense_and_settled(taichi_runtime, tmp_path, capsys):
    from taichi_dem import bench

    out = tmp_path / "b.json"
    assert bench.main(["--sizes", "400", "--steps", "20", "--settle-steps", "1200", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    (row,) = res["rows"]
    assert row["n_discs"] == 400
    assert row["contacts_per_disc"] > 4.0            # touching hexagonal lattice: ~6 inside the bed
    m = bench.DENSITY * np.pi * bench.RADIUS_M ** 2
    assert row["ke_per_disc_J"] < 1e-4 * m * 9.81 * bench.RADIUS_M   # settled: KE << m g r
    assert "contacts/disc" in capsys.readouterr().out


def test_bench_bonded_bed_keeps_its_bonds_at_rest(taichi_runtime, tmp_path):
    # --bond-strength-N bonds the settled bed before timing; a bed at rest breaks none of them
    from taichi_dem import bench

    out = tmp_path / "b.json"
    assert bench.main(["--sizes", "400", "--steps", "20", "--settle-steps", "1200", "--bond-strength-N", "1e4",
                       "--json", str(out)]) == 0
    (row,) = json.loads(out.read_text())["rows"]
    assert row["bonds_made"] > 2.0 * row["n_discs"]      # a touching hexagonal lattice: ~3 pairs per disc
    assert row["bonds_left"] == row["bonds_made"]
