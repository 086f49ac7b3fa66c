"""The config, by concern: its schema (:mod:`~transfer.config.schema`: the typed tree Hydra composes, registered as
``base_config``, and the messages for a key it does not know), the pipeline's rules about it
(:mod:`~transfer.config.rules`: the files a job names exist), and its resolution into the pipeline's typed inputs
(:mod:`~transfer.config.resolve`: :func:`transfer_inputs`, :func:`adviser_plan`, :func:`calibration_defaults`,
:func:`objective_node`).  Below this package nothing reads a
composed config."""
from transfer.config.resolve import adviser_plan, calibration_defaults, objective_node, transfer_inputs
from transfer.config.rules import check_inputs
from transfer.config.schema import (
                                    AdviserConfig,
                                    Config,
                                    ConfigError,
                                    ControlConfig,
                                    EvaluationConfig,
                                    ExperimentConfig,
                                    FeatureDefaults,
                                    PathsConfig,
                                    PlotConfig,
                                    PulsesConfig,
                                    QuestionConfig,
                                    ReflexConfig,
                                    TopologyConfig,
                                    TrackingConfig,
                                    TransferConfig,
                                    check_schema,
                                    key_message,
                                    register,
                                    schema_node,
                                    unknown_key_message,
)

__all__ = ["Config", "PathsConfig", "ExperimentConfig", "QuestionConfig", "AdviserConfig", "TransferConfig",
           "FeatureDefaults", "TopologyConfig", "TrackingConfig", "EvaluationConfig", "PulsesConfig", "PlotConfig",
           "ReflexConfig", "ControlConfig", "register", "check_schema", "check_inputs", "ConfigError",
           "unknown_key_message", "key_message", "schema_node", "transfer_inputs", "adviser_plan",
           "calibration_defaults", "objective_node"]
