"""Config: typed and frozen, errors name the key path and the allowed range, --set overrides,
and a bad config on the command line exits 2 without writing anything."""
from pathlib import Path

import pytest
import yaml

from coupling.core.config import ConfigError, apply_overrides, load_config, mechanism_dict, parse_set, resolved_dict, validate
from coupling.run import main

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def _errors(raw):
    with pytest.raises(ConfigError) as exc:
        validate(raw)
    return exc.value.errors


def test_out_of_range_names_key_path_and_range():
    (msg,) = _errors({"bed": {"disc_radius_m": -0.01}})
    assert msg.startswith("bed.disc_radius_m:")
    assert "0.001 <= value <= 0.5" in msg
    (msg,) = _errors({"coupling": {"exchange_every": 0}})
    assert msg.startswith("coupling.exchange_every:") and "1 <= value <= 1000" in msg


def test_unknown_keys_are_errors_listing_the_allowed_ones():
    (msg,) = _errors({"bed": {"disc_radius": 0.05}})
    assert msg.startswith("bed.disc_radius: unknown key") and "disc_radius_m" in msg
    (msg,) = _errors({"beds": {}})
    assert msg.startswith("beds: unknown key") and "bed" in msg
    assert len(_errors({"bed": {"foo": 1}, "dem": {"friction": 5.0}})) == 2


def test_config_is_frozen_and_typed():
    cfg = validate({"run": {"duration_s": "0.5"}})
    assert cfg.run.duration_s == 0.5
    with pytest.raises(Exception):
        cfg.run.duration_s = 1.0                      # frozen
    (msg,) = _errors({"run": {"duration_s": 0.1, "output_interval_s": 0.5}})
    assert "run.output_interval_s" in msg


def test_set_overrides_are_parsed_as_yaml_and_validated(tmp_path):
    over = parse_set(["run.duration_s=0.25", "output.gif=true", "mechanism.overrides.initial.theta5_deg=50"])
    raw = apply_overrides({"run": {"duration_s": 1.0}}, over)
    cfg = validate(raw)
    assert cfg.run.duration_s == 0.25 and cfg.output.gif is True
    assert cfg.mechanism.overrides == {"initial.theta5_deg": 50}
    with pytest.raises(ConfigError, match="expected key.path=value"):
        parse_set(["run.duration_s"])
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"run": {"duration_s": 1.0}}))
    with pytest.raises(ConfigError, match=r"bed\.depth_m"):
        load_config(path, ["bed.depth_m=-3"])
    cfg, _ = load_config(path, ["bed.depth_m=1.5"])
    assert cfg.bed.depth_m == 1.5 and cfg.run.name == "c"


def test_mechanism_overrides_and_drive_reach_the_mechanism_config():
    cfg = validate({"mechanism": {"config": "marion7620.yaml",
                                  "overrides": {"integration.method": "projection",
                                                "prescribed": {"alpha5_rad_s2": 0.0}}},
                    "drive": {"drag_speed_m_s": 0.9, "hoist_speed_m_s": 0.3}})
    d = mechanism_dict(cfg, CONFIGS)
    base = yaml.safe_load((CONFIGS / "marion7620.yaml").read_text())
    assert d["integration"]["method"] == "projection"
    assert d["prescribed"]["alpha5_rad_s2"] == 0.0
    assert d["prescribed"]["hoist_accel_m_s2"] == base["prescribed"]["hoist_accel_m_s2"]
    assert d["initial"]["drag_speed_m_s"] == -0.9          # haul-in shortens the drag rope
    assert d["initial"]["hoist_speed_m_s"] == 0.3
    with pytest.raises(ConfigError, match="mechanism.config"):
        mechanism_dict(validate({"mechanism": {"config": "nope.yaml"}}), CONFIGS)


def test_resolved_config_validates_to_the_same_values():
    cfg, d = load_config(CONFIGS / "smoke.yaml")
    again = validate(resolved_dict(cfg, d))
    assert again.model_dump() == {**cfg.model_dump(),
                                  "mechanism": {**cfg.model_dump()["mechanism"],
                                                "config": str((CONFIGS / "marion7620.yaml").resolve())}}


@pytest.mark.parametrize("sets,key", [(["bed.disc_radius_m=7"], "bed.disc_radius_m"),
                                      (["dem.bogus=1"], "dem.bogus"),
                                      (["mechanism.overrides.geometry.boom_length_m=-5"], "boom_length_m")])
def test_cli_bad_config_exits_2_and_writes_nothing(tmp_path, capsys, sets, key):
    out = tmp_path / "run"
    argv = [str(CONFIGS / "smoke.yaml"), "--out", str(out), "--quiet"]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert key in err
    assert not out.exists()


def test_cli_usage_errors_exit_2(tmp_path, capsys):
    assert main([]) == 2
    assert main([str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main([str(CONFIGS / "smoke.yaml"), "--out", str(tmp_path / "o"), "--resume"]) == 2
    assert not (tmp_path / "o").exists()
