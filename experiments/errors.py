"""Errors of the experiment layer (command line, sweeps, reports)."""


class ExperimentError(ValueError):
    """Base of every error raised by the experiment layer."""


class ConfigError(ExperimentError):
    """A sweep or experiment config is invalid."""


class ResumableError(ExperimentError):
    """A sweep stopped by a lost machine (scheduler, workers): rerun to resume (exit 1)."""
