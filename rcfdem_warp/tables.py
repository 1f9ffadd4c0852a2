"""TOML tables: the key check and the dataclass built from a table, with errors that name the key."""

from __future__ import annotations

import difflib
from dataclasses import fields

from .errors import ConfigError, show


def check_keys(table, allowed: set[str], where: str) -> None:
    """ConfigError unless ``table`` is a dict whose keys are all in ``allowed`` (with a close match)."""
    if not isinstance(table, dict):
        raise ConfigError(f"{where} = {table!r} is not allowed: a table")
    for key in table:
        if key not in allowed:
            close = difflib.get_close_matches(key, sorted(allowed), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ConfigError(f"{where}.{key} is not a known key{hint}: allowed keys are {sorted(allowed)}")


def dataclass_from(cls, table, where: str, convert: dict | None = None):
    """``cls(**table)`` after the key check; ``convert`` maps keys to functions applied first."""
    check_keys(table, {f.name for f in fields(cls)}, where)
    kwargs = dict(table)
    for k, fn in (convert or {}).items():
        if k in kwargs:
            kwargs[k] = fn(kwargs[k])
    for f in fields(cls):  # a number where the field is a number, named before the dataclass sees it
        ann = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
        if f.name in kwargs and ann.replace(" ", "") in ("float", "int", "float|None", "int|None"):
            v = kwargs[f.name]
            if v is None and "None" in ann:
                continue
            wrong_int = ann.startswith("int") and isinstance(v, float)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or wrong_int:
                what = "an integer" if ann.startswith("int") else "a number"
                raise ConfigError(f"{where}.{f.name} = {show(v)} is not allowed: {what}")
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from None
