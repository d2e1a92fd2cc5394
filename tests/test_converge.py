"""Convergence with the disc radius over replicate ensembles (issue 16, Build item 3):
Richardson's estimate against a closed form, the finest-pair verdict against known differences
(Welch's test, scipy), the command on a stand-in ``coupling.run`` (resume, outputs), bad input."""
import json
import math
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml

from coupling.studies.convergence_stats import finest_pair, richardson
from coupling.studies.converge import main

REPO = Path(__file__).resolve().parents[1]


def test_richardson_recovers_the_limit_and_order_of_a_power_law():
    # f(r) = f_inf + C r^p: three radii at ratio 2 give p and f_inf exactly (to rounding)
    f = lambda r: 10.0 + 3.0e3 * r ** 1.5          # noqa: E731
    radii = [0.04, 0.02, 0.01]
    est = richardson(radii, [f(r) for r in radii])
    assert est["order_p"] == pytest.approx(1.5, rel=1e-9)
    assert est["extrapolated"] == pytest.approx(10.0, rel=1e-9)
    # with four radii it uses the three finest
    assert richardson([0.08] + radii, [f(0.08)] + [f(r) for r in radii])["extrapolated"] == pytest.approx(10.0)


@pytest.mark.parametrize("means, words", [
    ([1.0, 2.0, 1.5], "monotonically"),                # up then down
    ([1.0, 1.5, 2.5], "does not shrink"),              # diverging
    ([1.0, 1.0, 1.0], "monotonically"),                # no change at all
])
def test_richardson_refuses_what_it_cannot_extrapolate(means, words):
    assert words in richardson([0.04, 0.02, 0.01], means)["reason"]
    assert "ratios" in richardson([0.04, 0.02, 0.015], [1.0, 1.5, 1.7])["reason"]


def _ens(mean, std, n):
    from coupling.studies.ensemble_stats import t_interval

    # an ensemble with exactly this mean and sample std: mean +- std * z, z of zero mean and unit std
    z = np.linspace(-1.0, 1.0, n)
    z = (z - z.mean()) / z.std(ddof=1)
    return {"q": t_interval(mean + std * z)}


def test_finest_pair_flags_a_real_difference_and_not_noise():
    rows = lambda a, b: [{"disc_radius_m": 0.02, "ensemble": a}, {"disc_radius_m": 0.01, "ensemble": b}]  # noqa: E731
    same = finest_pair(rows(_ens(100.0, 5.0, 6), _ens(101.0, 5.0, 6)), "q", rel_tol=0.10)
    assert same["within_tolerance"] and not same["significant"] and same["ci_overlap"]
    assert same["verdict"].startswith("converged")
    far = finest_pair(rows(_ens(100.0, 1.0, 6), _ens(150.0, 1.0, 6)), "q", rel_tol=0.10)
    assert far["significant"] and not far["ci_overlap"] and far["verdict"].startswith("not converged")
    # a large change buried in noise: outside the tolerance but not significant
    noisy = finest_pair(rows(_ens(100.0, 60.0, 3), _ens(130.0, 60.0, 3)), "q", rel_tol=0.10)
    assert not noisy["within_tolerance"] and not noisy["significant"]
    assert noisy["verdict"].startswith("not shown converged")
    # no spread at all (e.g. an empty bucket in every replicate): equal means agree
    zero = finest_pair(rows(_ens(0.0, 0.0, 3), _ens(0.0, 0.0, 3)), "q")
    assert zero["relative_change"] == 0.0 and zero["welch_p"] == 1.0 and zero["verdict"].startswith("converged")
    # Welch's p against scipy on the samples themselves
    from scipy.stats import ttest_ind

    a = 100.0 + 1.0 * np.array([-1.0, 0.0, 1.0])
    b = 103.0 + 2.0 * np.array([-1.0, 0.0, 1.0])
    from coupling.studies.ensemble_stats import t_interval
    got = finest_pair(rows({"q": t_interval(a)}, {"q": t_interval(b)}), "q")
    assert got["welch_p"] == pytest.approx(ttest_ind(b, a, equal_var=False).pvalue, rel=1e-9)


# ------------------------------------------------------------------ the command on a stand-in run
FAKE = textwrap.dedent('''
    import json, sys
    from pathlib import Path
    a = sys.argv[1:]
    out = Path(a[a.index("--out") + 1]); n = int(a[a.index("--replicates") + 1])
    sets = dict(a[i + 1].split("=", 1) for i, x in enumerate(a) if x == "--set")
    r = float(sets["bed.disc_radius_m"])
    with open(Path(sys.argv[0]).with_suffix(".calls"), "a") as fh:
        fh.write(f"{r} {'--resume' in a}\\n")
    out.mkdir(parents=True, exist_ok=True)
    (out / "replicates.json").write_text(json.dumps({"physics_digest": None}))
    m = 10.0 + 3.0e3 * r ** 1.5          # a power law in r: the Richardson limit is 10
    ens = {"replicates": [f"replicate_{k:03d}" for k in range(n)], "failed": {},
           "n_discs": {"mean": 1.0 / r ** 2, "n": n},
           "mean_cutting_resistance_N": {"mean": m, "std": 0.01 * m, "sem": 0.01 * m / n ** 0.5,
                                         "ci95": [0.98 * m, 1.02 * m], "n": n}}
    (out / "ensemble.json").write_text(json.dumps(ens))
''')


def _config(tmp_path, **over):
    fake = tmp_path / "fake_run.py"
    fake.write_text(FAKE)
    cfg = {"base_config": str(REPO / "configs" / "smoke.yaml"), "radii_m": [0.01, 0.04, 0.02],
           "replicates": 3, "duration_s": 0.1, "quantities": ["mean_cutting_resistance_N"],
           "run_command": [sys.executable, str(fake)], **over}
    path = tmp_path / "converge.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path, fake.with_suffix(".calls")


def test_converge_runs_each_radius_once_and_reports_the_ladder(tmp_path):
    path, calls = _config(tmp_path)
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--quiet"]) == 0
    res = json.loads((out / "converge.json").read_text())
    assert res["radii_m"] == [0.04, 0.02, 0.01]                      # coarsest first
    q = res["quantities"]["mean_cutting_resistance_N"]
    assert q["richardson"]["extrapolated"] == pytest.approx(10.0, rel=1e-9)
    assert [p["n"] for p in q["per_radius"]] == [3, 3, 3]
    assert q["finest_pair"]["fine_radius_m"] == 0.01 and q["finest_pair"]["welch_p"] is not None
    head = (out / "converge.csv").read_text().splitlines()[0].split(",")
    assert head[:3] == ["disc_radius_m", "n_discs", "replicates_ok"]
    assert {"mean_cutting_resistance_N_mean", "mean_cutting_resistance_N_ci95_lo",
            "mean_cutting_resistance_N_ci95_hi", "mean_cutting_resistance_N_n"} <= set(head)
    assert (out / "converge.png").stat().st_size > 1000
    assert len(calls.read_text().splitlines()) == 3
    # rerun: every ensemble is complete, nothing runs again
    assert main([str(path), "--out", str(out), "--quiet"]) == 0
    assert len(calls.read_text().splitlines()) == 3
    # a radius whose ensemble lost a replicate is resumed, the others are not touched
    ens_path = out / "r_20mm" / "ensemble.json"
    ens = json.loads(ens_path.read_text())
    ens["failed"] = {"replicate_002": "killed"}
    ens_path.write_text(json.dumps(ens))
    assert main([str(path), "--out", str(out), "--quiet"]) == 0
    lines = calls.read_text().splitlines()
    assert len(lines) == 4 and lines[-1] == "0.02 True"


@pytest.mark.parametrize("over, key", [
    (dict(radii_m=[0.02, 0.01]), "radii_m"),
    (dict(replicates=1), "replicates"),
    (dict(level=1.5), "level"),
    (dict(set={"bed.disc_radius_m": 0.1}), "set.bed.disc_radius_m"),
    (dict(set={"dem.friction": -1.0}), "dem.friction"),                 # the run's own config refuses it
])
def test_bad_input_exits_2_with_the_key_and_writes_nothing(tmp_path, capsys, over, key):
    path, calls = _config(tmp_path, **over)
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--quiet"]) == 2
    assert key in capsys.readouterr().err
    assert not out.exists() and not calls.exists()


def test_the_shipped_ladder_has_three_radii_at_ratio_two_and_replicates():
    from coupling.studies.converge import ConvergeConfig
    from coupling.studies.study_config import parse_study

    cfg, base = parse_study(REPO / "configs" / "converge.yaml", ConvergeConfig, "convergence")
    r = sorted(cfg.radii_m, reverse=True)
    assert len(r) >= 3 and cfg.replicates >= 3 and base.is_file()
    assert all(math.isclose(a / b, 2.0) for a, b in zip(r, r[1:]))
    parse_study(REPO / "configs" / "converge_smoke.yaml", ConvergeConfig, "convergence")


def test_the_validation_cases_read_the_ladder(tmp_path, taichi_runtime):
    """coupling.validate's ensemble-ladder cases measure the finest pair of a converge.json."""
    from coupling.studies.validate import main as validate

    path, _ = _config(tmp_path)
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--quiet"]) == 0
    rep = tmp_path / "report"
    validate(["--quick", "--out", str(rep), "--cases", "convergence.ensemble",
              "--converge-json", str(out / "converge.json")])
    cases = {c["id"]: c for c in json.loads((rep / "validation" / "results.json").read_text())["cases"]}
    f = lambda r: 10.0 + 3.0e3 * r ** 1.5          # noqa: E731  (the stand-in's means)
    assert cases["convergence.ensemble_change"]["measured"] == pytest.approx(abs(f(0.01) - f(0.02)) / f(0.01))
    assert cases["convergence.ensemble_change"]["status"] == "fail"          # 0.31 > 0.10
    assert cases["convergence.ensemble_agreement"]["measured"] < 0.05        # 1 % spread: significant
    text = (rep / "VALIDATION.md").read_text()            # the ladder as a table, every radius with its interval
    row = next(ln for ln in text.splitlines() if ln.startswith("| `mean_cutting_resistance_N` |"))
    assert row.count("[") == 3 and row.count("(3)") == 3 and "+42.2 %" in row.split("|")[-3]
    assert "Richardson" in cases["convergence.ensemble_change"]["note"]
