"""Errors of the experiment layer (command line, sweeps, reports)."""


class ExperimentError(ValueError):
    """Base of every error raised by the experiment layer."""


class ConfigError(ExperimentError):
    """A sweep or experiment config is invalid."""
