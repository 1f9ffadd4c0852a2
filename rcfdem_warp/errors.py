"""Exceptions that rcfdem_warp raises for user errors and failed runs."""


class ConfigError(ValueError):
    """Bad user input: names the parameter, the value given and what is allowed."""


def require(condition: bool, parameter: str, value, allowed: str) -> None:
    """Raise a ConfigError unless ``condition`` holds."""
    if not condition:
        raise ConfigError(f"{parameter} = {value!r} is not allowed: {allowed}")


class SimulationError(RuntimeError):
    """A run that went wrong (NaN, divergence, failed solve); the last good state was written."""
