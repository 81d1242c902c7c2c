import pytest

from swarm_isac.config import (
    ConfigError,
    SystemConfig,
    build_config,
    load_config,
    load_scenario,
    scenario_names,
)


def test_defaults_are_the_paper_table():
    cfg = SystemConfig()
    assert cfg.n_uavs == 2 and cfg.n_antennas == 64
    assert cfg.uav_positions0.tolist() == [[30, 10, 70], [30, -10, 70]]
    assert cfg.noise_w == pytest.approx(1e-11)
    assert cfg.bs_interference_w == pytest.approx(1e-10)
    assert cfg.beta0_comm == pytest.approx(1e-5)
    assert cfg.gamma_min == pytest.approx(3.1623, rel=1e-4)
    assert cfg.weights.tolist() == pytest.approx([1 / 3] * 3)


@pytest.mark.parametrize(
    ("overrides", "needle"),
    [
        ({"n_uavs": 0}, "n_uavs: Input should be greater than or equal to 1"),
        ({"power_w": 0}, "power_w: Input should be greater than 0"),
        ({"bogus": 1}, "bogus: unknown key"),
        ({"uav_start_positions_m": [[30, 0, 70], [31, 0, 70]]}, ">= min_separation_m = 5.0 m"),
        ({"uav_start_positions_m": [[30, 0, 70]]}, "needs n_uavs = 2 rows"),
        ({"fusion_weights": [0.5, 0.5]}, "fusion_weights: needs n_uavs + 1 = 3"),
        ({"uav_start_positions_m": [[30, 10, 5], [30, -10, 70]]}, "altitude_floor_m"),
    ],
)
def test_invalid_values_name_the_field_and_range(overrides, needle):
    with pytest.raises(ConfigError) as err:
        build_config(overrides=overrides)
    assert needle in str(err.value)


def test_n_uavs_override_generalises_the_start_layout():
    cfg = build_config(overrides={"n_uavs": 5})
    assert cfg.uav_positions0.shape == (5, 3)


def test_yaml_round_trip_and_overrides(tmp_path):
    path = tmp_path / "c.yaml"
    build_config(overrides={"n_uavs": 3, "gamma_min_db": 7.0}).save(path)
    cfg = load_config(path, ["power_w=2.5", "bs_position_m=[1, 2, 3]"])
    assert (cfg.n_uavs, cfg.gamma_min_db, cfg.power_w) == (3, 7.0, 2.5)
    assert cfg.bs_position_m == (1, 2, 3)


def test_bad_yaml_and_bad_set(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("- a list\n")
    with pytest.raises(ConfigError, match="must hold a mapping"):
        load_config(path)
    with pytest.raises(ConfigError, match="expected key=value"):
        load_config(None, ["n_uavs"])
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.yaml")


def test_paper_scenario_is_the_defaults_and_names_every_key():
    """paper.yaml is the paper's table in full: it may not drift from SystemConfig()."""
    paper = load_scenario("paper")
    assert set(paper) == set(SystemConfig.model_fields) - {"scenario"}
    assert build_config(paper) == SystemConfig() == load_config()
    assert SystemConfig().scenario == "paper"


def test_every_scenario_builds_and_records_its_name():
    assert scenario_names() == [
        "any-target", "far-target", "intruders", "paper", "turning-target", "two-targets"
    ]  # fmt: skip
    for name in scenario_names():
        assert load_config(scenario=name).scenario == name


def test_far_target_moves_only_the_target():
    far, paper = load_config(scenario="far-target"), SystemConfig()
    assert far.target_start_position_m == (200.0, 0.0, 80.0)
    differs = {k for k, v in far.model_dump().items() if v != paper.model_dump()[k]}
    assert differs == {"scenario", "target_start_position_m"}


def test_scenario_then_file_then_set(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("gamma_min_db: 7.0\npower_w: 3.0\n")
    cfg = load_config(path, ["target_start_position_m=[150, 0, 80]", "power_w=2.5"], "far-target")
    assert cfg.scenario == "far-target"
    assert cfg.target_start_position_m == (150.0, 0.0, 80.0)
    assert (cfg.gamma_min_db, cfg.power_w) == (7.0, 2.5)
    assert load_config(path).scenario == "paper"


def test_a_saved_config_carries_its_scenario(tmp_path):
    path = tmp_path / "c.yaml"
    load_config(None, ["n_uavs=3"], "far-target").save(path)
    assert path.read_text().startswith("scenario: far-target\n")
    again = load_config(path)
    assert again == load_config(path, scenario="far-target")
    assert (again.scenario, again.n_uavs) == ("far-target", 3)
    assert again.target_start_position_m == (200.0, 0.0, 80.0)
    with pytest.raises(ConfigError, match="'paper' was asked for but .* says 'far-target'"):
        load_config(path, scenario="paper")


def test_unknown_scenario_is_one_line_naming_the_known_ones():
    expected = (
        "scenario: unknown name 'foo' (known: any-target, far-target, intruders, paper, "
        "turning-target, two-targets)"
    )
    for load in (lambda: load_config(scenario="foo"), lambda: build_config({"scenario": "foo"})):
        with pytest.raises(ConfigError) as err:
            load()
        assert str(err.value) == expected
    with pytest.raises(ConfigError, match="choose it with --scenario"):
        load_config(None, ["scenario=far-target"])
