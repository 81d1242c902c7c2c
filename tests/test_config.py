import pytest

from swarm_isac.config import ConfigError, SystemConfig, build_config, load_config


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
