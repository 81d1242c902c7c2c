"""Typed configuration (pydantic): the system of the paper's Table SystemParameters and the
named scenarios (``system``), HAPPO / C-HAPPO training and the method presets
(``training``); YAML in, YAML out."""

from swarm_isac.config.system import (
    DEFAULT_SCENARIO,
    ConfigError,
    ScenarioName,
    SystemConfig,
    Vec3,
    build_config,
    db_to_linear,
    dbm_to_watt,
    default_uav_positions,
    format_validation_error,
    linear_to_db,
    load_config,
    load_scenario,
    parse_override,
    parse_sets,
    read_config_file,
    scenario_names,
)
from swarm_isac.config.training import (
    METHODS,
    Method,
    MethodFlags,
    TrainingConfig,
    build_training_config,
)

__all__ = [
    "DEFAULT_SCENARIO",
    "METHODS",
    "ConfigError",
    "Method",
    "MethodFlags",
    "ScenarioName",
    "SystemConfig",
    "TrainingConfig",
    "Vec3",
    "build_config",
    "build_training_config",
    "db_to_linear",
    "dbm_to_watt",
    "default_uav_positions",
    "format_validation_error",
    "linear_to_db",
    "load_config",
    "load_scenario",
    "parse_override",
    "parse_sets",
    "read_config_file",
    "scenario_names",
]
