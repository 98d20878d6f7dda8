"""``--settings FILE``: the :class:`magfree.Settings` tree from a TOML file.

The keys mirror the tree: top-level keys are the fields of ``Settings``, the tables ``[fusion]``
and ``[axes]`` those of ``Settings.fusion`` (:class:`magfree.FusionSettings`) and
``Settings.axes`` (:class:`magfree.AxisSettings`)::

    heading_drift = 0.05

    [axes]
    max_hinge_residual_deg = 10

Keys left out keep their defaults. An unknown key, a value of the wrong type or one the
settings refuse ends in one line naming the file and the key.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import tomllib

from ..settings import Settings

_TABLES = ("fusion", "axes")  # the nested settings, as TOML tables


def load_settings(path: Path) -> Settings:
    """The settings of the TOML file ``path`` (defaults for the keys it leaves out).

    Raises
    ------
    ValueError
        ``"<path>: ..."``: the file cannot be read or is not TOML, a key is unknown, a value
        has the wrong type or is refused by the settings' own checks.
    """
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the settings file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not a valid TOML settings file ({exc})") from None
    default = Settings()
    nested = {}
    for table in _TABLES:
        if table in data:
            values = data.pop(table)
            if not isinstance(values, dict):
                raise ValueError(f"{path}: '{table}' must be a table ([{table}]), not a value")
            nested[table] = _build(getattr(default, table), values, f"{table}.", path)
    return _build(default, data, "", path, nested)


def _build(default: Any, values: dict, prefix: str, path: Path, nested: dict | None = None) -> Any:
    """``default`` (a settings dataclass) with ``values`` (keys with ``prefix`` in messages)."""
    fields = {f.name: f for f in dataclasses.fields(default) if f.name not in _TABLES}
    for key, value in values.items():
        if key not in fields:
            known = ", ".join(prefix + name for name in fields)
            hint = f"; tables: {', '.join(f'[{t}]' for t in _TABLES)}" if not prefix else ""
            raise ValueError(f"{path}: unknown key '{prefix}{key}' (known: {known}{hint})")
        _check_type(fields[key], value, prefix + key, path)
    try:
        return dataclasses.replace(default, **values, **(nested or {}))
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{path}: {exc}") from None


def _check_type(field: dataclasses.Field, value: object, key: str, path: Path) -> None:
    """Refuse a value whose type does not fit the field (``bool`` is not a number here)."""
    kind = field.type if isinstance(field.type, str) else getattr(field.type, "__name__", "")
    ok = {
        "bool": isinstance(value, bool),
        "int": isinstance(value, int) and not isinstance(value, bool),
        "float": isinstance(value, (int, float)) and not isinstance(value, bool),
    }.get(kind, True)
    if not ok:
        what = {"bool": "true or false", "int": "an integer", "float": "a number"}[kind]
        raise ValueError(f"{path}: '{key}' must be {what}, got {value!r}")
