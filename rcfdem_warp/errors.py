"""Exceptions that rcfdem_warp raises for user errors and failed runs."""


class ConfigError(ValueError):
    """Bad user input: names the parameter, the value given and what is allowed."""


def show(value) -> str:
    """A value as the user wrote it: numpy scalars as plain numbers, not ``np.float64(10.0)``."""
    if hasattr(value, "item") and getattr(value, "shape", None) == ():
        value = value.item()
    elif isinstance(value, (tuple, list)):
        return "(" + ", ".join(show(v) for v in value) + ("," if len(value) == 1 else "") + ")"
    return repr(value)


def require(condition: bool, parameter: str, value, allowed: str) -> None:
    """Raise a ConfigError unless ``condition`` holds."""
    if not condition:
        raise ConfigError(f"{parameter} = {show(value)} is not allowed: {allowed}")


class SimulationError(RuntimeError):
    """A run that went wrong (NaN, divergence, failed solve); the last good state was written."""


class Interrupted(KeyboardInterrupt):
    """A signal (SIGINT/SIGTERM) ended a run that a larger job needed whole (a validation case, a
    comparison): the job stops instead of reporting on a partial run. ``signal``: the signal's name."""

    def __init__(self, message: str, signal: str = "SIGINT"):
        super().__init__(message)
        self.signal = signal
