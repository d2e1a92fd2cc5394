"""The operating-envelope study (issue 16): ``python -m coupling.sweep configs/envelope_smoke.yaml``.

The recommendation on synthetic cells (closed form: the cheapest feasible cell; a tighter limit
moves it; nothing feasible gives null with a reason; the Student-t interval and the bootstrap of the
choice), key paths into the schedule's list of phases, bad envelope sections refused with exit
status 2 naming the key and nothing written, and ONE real run of configs/envelope_smoke.yaml (2x2 x 2
replicates of the tiny physical dig): envelope.json, the recommendation changing with the rope limit
(the report rewritten from the cached runs), and envelope.html rendered by a real headless browser
(Debian's chromium; .ci/run installs it) with every image loaded.
"""
from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats

from coupling.studies import envelope as ev
from coupling.studies import sweep as sw
from coupling.studies.envelope_config import check_limits
from coupling.studies.study_config import ConfigError
from coupling.studies.sweep_design import list_item_overrides

REPO = Path(__file__).resolve().parents[1]
SMOKE = REPO / "configs" / "envelope_smoke.yaml"


# ----------------------------------------------------------------------------------------------
# The recommendation on synthetic cells
# ----------------------------------------------------------------------------------------------

def _cell(name, energy, fill, drag_N, hoist_N=5e5, boom_N=2e6):
    """A cell of three replicates: each quantity's values given as a list (or one value x3)."""
    def rep(v):
        return [float(x) for x in v] if isinstance(v, (list, tuple)) else [float(v)] * 3

    return {"run_id": name, "settings": {"drag": name[0], "hoist": name[1]},
            "samples": {"specific_energy_kWh_per_bcm": rep(energy), "fill_factor_judged": rep(fill),
                        "peak_drag_tension_N": rep(drag_N), "peak_hoist_tension_N": rep(hoist_N),
                        "peak_boom_foot_force_N": rep(boom_N)}}


CELLS = [
    _cell("aa", energy=[0.9, 1.0, 1.1], fill=[0.3, 0.32, 0.34], drag_N=[4e5, 4.1e5, 4.2e5]),  # underfilled
    _cell("ab", energy=[1.9, 2.0, 2.1], fill=[0.6, 0.62, 0.64], drag_N=[8e5, 8.1e5, 8.2e5]),  # cheapest feasible
    _cell("ba", energy=[2.9, 3.0, 3.1], fill=[0.7, 0.72, 0.74], drag_N=[6e5, 6.1e5, 6.2e5]),
    _cell("bb", energy=[3.9, 4.0, 4.1], fill=[0.8, 0.82, 0.84], drag_N=[5e5, 5.1e5, 5.2e5]),
]
LIMITS = {"max_drag_tension_N": 9e5, "max_hoist_tension_N": 1e6, "max_boom_foot_force_N": 3e6}


def test_recommend_cheapest_feasible_cell():
    res = ev.recommend(CELLS, 0.5, LIMITS, resamples=500, seed=1)
    rec = res["recommended"]
    assert rec["run_id"] == "ab" and rec["settings"] == {"drag": "a", "hoist": "b"}
    assert res["reason"] is None
    by_id = {c["run_id"]: c for c in res["cells"]}
    assert not by_id["aa"]["feasible"] and not by_id["aa"]["checks"]["fill_target"]
    assert all(by_id[k]["feasible"] for k in ("ab", "ba", "bb"))
    # the replicates are far apart from cell to cell: every resample chooses the same cell
    assert rec["chosen_fraction"] == 1.0 and rec["alternatives"] == []
    assert by_id["ab"]["chosen_fraction"] == 1.0 and by_id["aa"]["feasible_fraction"] == 0.0
    # the interval: Student-t, mean +- t(0.975, n - 1) s / sqrt(n)
    e = rec["specific_energy_kWh_per_bcm"]
    half = stats.t.ppf(0.975, 2) * np.std([1.9, 2.0, 2.1], ddof=1) / math.sqrt(3)
    assert e["mean"] == pytest.approx(2.0) and e["n"] == 3
    assert e["ci_lo"] == pytest.approx(2.0 - half) and e["ci_hi"] == pytest.approx(2.0 + half)
    assert rec["margins"]["max_drag_tension_N"]["within_at_ci_hi"] is True
    assert "recommended" in rec["statement"] and "100%" in rec["statement"]


def test_recommend_tighter_rope_limit_moves_the_choice():
    tight = dict(LIMITS, max_drag_tension_N=7e5)      # "ab" pulls 8.1e5 N on its drag rope
    assert ev.recommend(CELLS, 0.5, tight, resamples=200)["recommended"]["run_id"] == "ba"
    tighter = dict(LIMITS, max_drag_tension_N=5.5e5)   # only "bb" (and the underfilled "aa") below
    assert ev.recommend(CELLS, 0.5, tighter, resamples=200)["recommended"]["run_id"] == "bb"
    # a higher fill target: only the fuller cells
    assert ev.recommend(CELLS, 0.75, LIMITS, resamples=200)["recommended"]["run_id"] == "bb"


def test_recommend_nothing_feasible_gives_null_with_reason():
    res = ev.recommend(CELLS, 0.5, dict(LIMITS, max_drag_tension_N=1e5), resamples=200)
    assert res["recommended"] is None
    assert "no cell meets" in res["reason"] and "4 above max_drag_tension_N" in res["reason"]
    assert "1 below the fill target 0.5" in res["reason"]
    assert res["no_feasible_fraction"] == 1.0
    # no payload anywhere: energy undefined (NaN), nothing feasible
    empty = [_cell("aa", energy=math.nan, fill=0.0, drag_N=1e5)]
    res = ev.recommend(empty, 0.01, LIMITS, resamples=100)
    assert res["recommended"] is None and "without payload" in res["reason"]
    assert ev.recommend([], 0.5, LIMITS, resamples=100)["reason"] == "no cell has a finished run"


def test_recommend_bootstrap_splits_close_cells():
    # two cells whose energy intervals overlap: the bootstrap chooses each in part, reproducibly
    close = [_cell("aa", energy=[1.0, 2.0, 3.0], fill=0.9, drag_N=1e5),
             _cell("ab", energy=[1.5, 2.1, 2.7], fill=0.9, drag_N=1e5)]
    res = ev.recommend(close, 0.5, LIMITS, resamples=2000, seed=3)
    again = ev.recommend(close, 0.5, LIMITS, resamples=2000, seed=3)
    assert res == again
    frac = {c["run_id"]: c["chosen_fraction"] for c in res["cells"]}
    assert 0.2 < frac["aa"] < 0.8 and frac["aa"] + frac["ab"] == pytest.approx(1.0)
    rec = res["recommended"]
    assert rec["run_id"] == "aa"                 # equal means 2.0 and 2.1: the lower one
    assert rec["chosen_fraction"] == frac["aa"]
    assert rec["alternatives"][0]["run_id"] == "ab"
    assert sum(rec["settings_chosen_fraction"]["hoist"].values()) == pytest.approx(1.0)


def test_replicate_values_fill_rule_and_boom_bound():
    s = {"fill_factor": 0.4, "fill_factor_at_2_bucket_lengths": None, "specific_energy_kWh_per_bcm": 0.1,
         "fill_time_s": 2.0, "final_payload_kg": 10.0,
         "peaks": {"hoist_tension_N": {"value": 2e5}, "drag_tension_N": {"value": -3e5},
                   "F12x_N": {"value": 3e6}, "F12y_N": {"value": -4e6}}}
    v = ev.replicate_values(s, 2)
    assert v["fill_factor_judged"] == 0.4 and v["fill_judged_on_final"] == 1.0  # not dragged 2 lengths
    assert v["peak_drag_tension_N"] == 3e5 and v["peak_boom_foot_force_N"] == pytest.approx(5e6)
    v = ev.replicate_values(dict(s, fill_factor_at_2_bucket_lengths=0.7), 2)
    assert v["fill_factor_judged"] == 0.7 and v["fill_judged_on_final"] == 0.0
    assert ev.replicate_values(dict(s, fill_factor_at_2_bucket_lengths=0.7), "final")["fill_factor_judged"] == 0.4


def test_limits_need_si_units():
    assert check_limits({"max_drag_tension_N": 1e6, "max_hoist_tension_N": "1.0e6"}) == {
        "max_drag_tension_N": 1e6, "max_hoist_tension_N": 1e6}
    for bad, text in [({"max_drag_tension_kN": 900}, "envelope.limits.max_drag_tension_kN: limits are in SI"),
                      ({"max_drag_tension_N": -1.0}, "envelope.limits.max_drag_tension_N: must be >= 0"),
                      ({"max_drag_tension_N": "900 kN"}, "envelope.limits.max_drag_tension_N: must be a number"),
                      ({"max_swing_torque_Nm": 1.0}, "envelope.limits.max_swing_torque_Nm: unknown limit")]:
        with pytest.raises(ConfigError, match=re.escape(text)):
            check_limits(bad)


def test_list_item_overrides_into_the_phases():
    base = {"schedule": {"phases": [{"name": "lower", "drag_command": 0.1}, {"name": "dig", "drag_command": 0.9}]},
            "run": {"duration_s": 1.0}}
    out = list_item_overrides(base, [("run.duration_s", 3.0), ("schedule.phases.1.drag_command", 0.7),
                                     ("schedule.phases.1.hoist_command", -0.5),
                                     ("mechanism.overrides.a.0", 1)])
    assert out == [("run.duration_s", 3.0), ("mechanism.overrides.a.0", 1),
                   ("schedule.phases", [{"name": "lower", "drag_command": 0.1},
                                        {"name": "dig", "drag_command": 0.7, "hoist_command": -0.5}])]
    assert base["schedule"]["phases"][1]["drag_command"] == 0.9        # the base is not changed
    with pytest.raises(ValueError, match=r"schedule\.phases\.2\.drag_command: schedule\.phases is a list of 2"):
        list_item_overrides(base, [("schedule.phases.2.drag_command", 0.7)])


@pytest.mark.parametrize("name", ["envelope.yaml", "envelope_smoke.yaml"])
def test_shipped_envelopes_load_and_every_point_is_a_valid_run(name):
    # load_sweep validates every design point's coupled config (check_envelope): the shipped studies
    # stay runnable as their base configs change; and the fill is judged where the base schedule lets
    # the bucket fill (its break-out trigger, if any, at or above the fill target)
    from coupling.studies.sweep_design import load_sweep

    sweep = load_sweep(REPO / "configs" / name)
    env = sweep.config.envelope
    assert len(sweep.points) == math.prod(len(v) for v in sweep.config.design.factors.values())
    for ph in sweep.base_raw["schedule"]["phases"]:
        if "start_fill_factor" in ph:
            assert ph["start_fill_factor"] >= env.fill_target


# ----------------------------------------------------------------------------------------------
# Bad input: exit 2 with the key path, nothing written
# ----------------------------------------------------------------------------------------------

def _smoke_raw() -> dict:
    raw = yaml.safe_load(SMOKE.read_text())
    raw["base_config"] = str(REPO / "configs" / raw["base_config"])
    return raw


def _edit(raw, key_path, value):
    node = raw
    *parents, leaf = key_path.split(".")
    for p in parents:
        node = node[p]
    if value is None:
        node.pop(leaf)
    else:
        node[leaf] = value


BAD = [
    ("envelope.x", "drive.drag_speed_m_s", "envelope.x: 'drive.drag_speed_m_s' is not a design factor"),
    ("envelope.limits.max_drag_tension_N", None, None),   # replaced below by a kN key
    ("envelope.limits.max_hoist_tension_N", -5.0, "envelope.limits.max_hoist_tension_N: must be >= 0"),
    ("envelope.fill_target", 0.0, "envelope.fill_target"),
    ("envelope.fill_at", 4, "envelope.fill_at"),
]


@pytest.mark.parametrize("case", range(len(BAD) + 3))
def test_bad_envelope_exits_2_naming_the_key(tmp_path, capsys, case):
    raw = _smoke_raw()
    if case < len(BAD):
        key, value, text = BAD[case]
        _edit(raw, key, value)
        if value is None:   # a limit in kN: the wrong units
            raw["envelope"]["limits"]["max_drag_tension_kN"] = 900
            text = "envelope.limits.max_drag_tension_kN: limits are in SI units"
    elif case == len(BAD):  # an axis (and a factor) naming an unknown key of the coupled config
        f = raw["design"]["factors"]
        f["schedule.phases.1.drag_comand"] = f.pop("schedule.phases.1.drag_command")
        raw["envelope"]["x"] = "schedule.phases.1.drag_comand"
        text = "schedule.phases.1.drag_comand: unknown key"
    elif case == len(BAD) + 1:  # a phase the base config does not have
        f = raw["design"]["factors"]
        f["schedule.phases.5.drag_command"] = f.pop("schedule.phases.1.drag_command")
        raw["envelope"]["x"] = "schedule.phases.5.drag_command"
        text = "design.factors.schedule.phases.5.drag_command: schedule.phases is a list of 2 items"
    else:                   # the envelope maps a grid
        raw["design"] = {"kind": "latin_hypercube", "ranges": {"schedule.phases.1.drag_command": [0.6, 0.9],
                                                               "schedule.phases.1.hoist_command": [-0.8, -0.5]},
                         "count": 4, "seed": 1}
        text = "design.kind: the envelope maps a grid"
    cfg = tmp_path / "envelope_bad.yaml"
    cfg.write_text(yaml.safe_dump(raw, sort_keys=False))
    out = tmp_path / "out"
    assert sw.main([str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert text in err, err
    assert not out.exists()                               # nothing written
    assert ev.main([str(cfg), "--out", str(out), "--quiet"]) == 2 and not out.exists()


# ----------------------------------------------------------------------------------------------
# The real smoke envelope: one run, then its report, the limit and the browser
# ----------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def smoke_envelope(tmp_path_factory):
    """configs/envelope_smoke.yaml run once with the real coupling.run: (out dir, wall seconds)."""
    out = tmp_path_factory.mktemp("envelope_smoke") / "out"
    t0 = time.perf_counter()
    rc = sw.main([str(SMOKE), "--out", str(out), "--workers", "2", "--quiet"])
    wall = time.perf_counter() - t0
    print(f"envelope_smoke: {wall:.0f} s wall")
    assert rc == 0, (out / "sweep.csv").read_text() if (out / "sweep.csv").exists() else rc
    return out, wall


def test_real_envelope_smoke_report(smoke_envelope):
    out, wall = smoke_envelope   # the wall time is printed, not asserted (shared machines; docs/SWEEPS.md)
    doc = json.loads((out / "envelope.json").read_text())
    assert doc["x"]["key"] == "schedule.phases.1.drag_command" and len(doc["cells"]) == 4
    for c in doc["cells"]:
        assert c["status"] == "ok" and c["n_ok"] == 2
        for q in ev.QUANTITIES:
            assert {"mean", "std", "ci_lo", "ci_hi", "half_width", "n"} <= set(c["quantities"][q])
        for q in ("peak_drag_tension_N", "peak_boom_foot_force_N", "fill_factor_judged"):
            st = c["quantities"][q]
            assert st["n"] == 2 and st["ci_lo"] <= st["mean"] <= st["ci_hi"]
        # energy per bank m3 is over the replicates that won a payload (null without one)
        e = c["quantities"]["specific_energy_kWh_per_bcm"]
        assert e["n"] == sum(v is not None for v in e["values"]) and len(e["values"]) == 2
        resolved = yaml.safe_load((out / "runs" / c["run_id"] / "replicate_000" / "config.resolved.yaml").read_text())
        dig = resolved["schedule"]["phases"][1]        # the levels reached the dig phase, the rest kept
        assert dig["name"] == "dig" and dig["drag_command"] == c["settings"]["schedule.phases.1.drag_command"]
        assert dig["hoist_command"] == c["settings"]["schedule.phases.1.hoist_command"]
        assert resolved["schedule"]["phases"][0]["name"] == "lower"
    rec = doc["recommended"]
    assert rec is not None, doc["reason"]
    feasible = [c for c in doc["cells"] if c["feasible"]]
    cheapest = min(feasible, key=lambda c: c["quantities"]["specific_energy_kWh_per_bcm"]["mean"])
    assert rec["run_id"] == cheapest["run_id"]
    assert 0.0 < rec["chosen_fraction"] <= 1.0
    assert rec["specific_energy_kWh_per_bcm"]["n"] >= 1
    for q, name in doc["maps"].items():
        assert (out / name).stat().st_size > 1000, name
    page = (out / "envelope.html").read_text()
    assert "Recommended operating point" in page and "chosen in" in page
    assert page.count("data:image/png;base64,") == len(doc["maps"]) == 8
    assert not re.search(r"""(src|href)=['"](?!data:)""", page)     # self-contained


def test_real_envelope_recommendation_follows_the_rope_limit(smoke_envelope, tmp_path):
    out, _ = smoke_envelope
    doc = json.loads((out / "envelope.json").read_text())
    rec = doc["recommended"]
    cell = next(c for c in doc["cells"] if c["run_id"] == rec["run_id"])
    peak = cell["quantities"]["peak_drag_tension_N"]["mean"]
    raw = _smoke_raw()
    raw["envelope"]["limits"]["max_drag_tension_N"] = float(peak * 0.999)   # just below the chosen cell's
    cfg = tmp_path / "envelope_smoke_tight.yaml"
    cfg.write_text(yaml.safe_dump(raw, sort_keys=False))
    tight_out = tmp_path / "tight"
    shutil.copytree(out, tight_out)
    # the same sweep again: every replicate is complete, nothing runs, the report is rewritten
    assert sw.main([str(cfg), "--out", str(tight_out), "--quiet"]) == 0
    rows = (tight_out / "sweep.csv").read_text()
    assert ",0,runs/" in rows and ",1,runs/" not in rows          # attempts 0: cached
    tight = json.loads((tight_out / "envelope.json").read_text())
    assert tight["limits"]["max_drag_tension_N"] == pytest.approx(peak * 0.999)
    new = tight["recommended"]
    assert new is None or new["run_id"] != rec["run_id"]
    if new is None:
        assert "max_drag_tension_N" in tight["reason"]
    else:
        chosen = next(c for c in tight["cells"] if c["run_id"] == new["run_id"])
        assert chosen["quantities"]["peak_drag_tension_N"]["mean"] <= peak * 0.999
    # the report step alone gives the same
    ev.main([str(cfg), "--out", str(tight_out), "--quiet"])
    assert json.loads((tight_out / "envelope.json").read_text())["recommended"] == new
    # and the original limits give the original choice back
    assert ev.main([str(SMOKE), "--out", str(tight_out), "--quiet"]) == 0
    assert json.loads((tight_out / "envelope.json").read_text())["recommended"]["run_id"] == rec["run_id"]


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.fail("chromium is not installed: the envelope report is checked in a real headless browser; "
                    "install it (apt-get install -y --no-install-recommends chromium; .ci/run does)")
    return exe


def test_real_envelope_html_renders_in_headless_chromium(smoke_envelope, tmp_path):
    from PIL import Image

    out, _ = smoke_envelope
    exe = _chromium()
    page = (out / "envelope.html").resolve().as_uri()
    common = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--no-first-run", "--hide-scrollbars", f"--user-data-dir={tmp_path / 'profile'}",
              "--virtual-time-budget=10000"]
    dom = subprocess.run(common + ["--dump-dom", page], capture_output=True, text=True, timeout=120)
    assert dom.returncode == 0, dom.stderr[-2000:]
    n = json.loads((out / "envelope.json").read_text())["maps"]
    m = re.search(r'<body[^>]*data-images-loaded="([^"]*)"', dom.stdout)
    assert m, dom.stdout[:2000]
    assert m.group(1) == f"{len(n)}/{len(n)}", f"images loaded: {m.group(1)}"   # every <img> decoded
    assert "Recommended operating point" in dom.stdout
    shot = tmp_path / "envelope.png"
    res = subprocess.run(common + [f"--screenshot={shot}", "--window-size=1200,2000", page],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and shot.is_file(), res.stderr[-2000:]
    img = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert img.shape == (2000, 1200)
    assert img.std() > 10 and (img < 128).mean() > 0.01     # not blank: text and maps drawn
