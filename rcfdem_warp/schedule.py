"""Schedules for callbacks and writers: every N iterations, every T of simulation time, every S of wall time."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import ConfigError, require

KINDS = ("iteration", "time", "wall")


@dataclass(frozen=True, kw_only=True)
class Schedule:
    """When a callback fires."""

    kind: str
    """iteration, time (simulation seconds) or wall (wall-clock seconds)."""
    interval: float
    """Iterations, simulation seconds or wall seconds between firings."""

    def __post_init__(self):
        require(self.kind in KINDS, "schedule kind", self.kind, f"one of {KINDS}")
        require(isinstance(self.interval, (int, float)) and math.isfinite(self.interval) and self.interval > 0,
                f"{self.kind} schedule interval", self.interval, "a positive number")
        if self.kind == "iteration":
            require(float(self.interval).is_integer(), "iteration schedule interval", self.interval,
                    "a whole number of iterations")

    @staticmethod
    def every_iterations(n: int) -> "Schedule":
        return Schedule(kind="iteration", interval=int(n))

    @staticmethod
    def every_time(t: float) -> "Schedule":
        return Schedule(kind="time", interval=float(t))

    @staticmethod
    def every_wall(s: float) -> "Schedule":
        return Schedule(kind="wall", interval=float(s))

    def to_dict(self) -> dict:
        return {self.kind: self.interval}


def schedule_from(value, name: str) -> Schedule | None:
    """A schedule from a TOML value ``{time = 0.5}`` / ``{iteration = 10}`` / ``{wall = 60}``, or None/False."""
    if value is None or value is False:
        return None
    if isinstance(value, Schedule):
        return value
    if isinstance(value, dict) and len(value) == 1:
        (kind, interval), = value.items()
        if kind not in KINDS:
            raise ConfigError(f"{name} = {value!r} is not allowed: one key of {KINDS}, e.g. {{time = 0.5}}")
        return Schedule(kind=kind, interval=interval)
    raise ConfigError(f"{name} = {value!r} is not allowed: a table with one key of {KINDS}, e.g. {{time = 0.5}}")


class ScheduleState:
    """Tracks when a schedule next fires."""

    def __init__(self, schedule: Schedule, t0: float = 0.0, wall0: float = 0.0):
        self.schedule = schedule
        self.next_time = t0 + schedule.interval if schedule.kind == "time" else math.inf
        self.next_wall = wall0 + schedule.interval if schedule.kind == "wall" else math.inf

    def due(self, iteration: int, t: float, wall: float) -> bool:
        s = self.schedule
        if s.kind == "iteration":
            return iteration % int(s.interval) == 0
        if s.kind == "time":
            # fire when t reached the target (the step was shortened to land on it)
            if t >= self.next_time - 1e-9 * max(1.0, abs(self.next_time)):
                while self.next_time <= t + 1e-9 * max(1.0, abs(t)):
                    self.next_time += s.interval
                return True
            return False
        if wall >= self.next_wall:
            self.next_wall = wall + s.interval
            return True
        return False
