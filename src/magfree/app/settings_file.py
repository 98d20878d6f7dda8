"""``--settings FILE``: the :class:`magfree.Settings` tree from a TOML file.

The keys mirror the tree: top-level keys are the fields of ``Settings``, the tables ``[fusion]``
and ``[axes]`` those of ``Settings.fusion`` (:class:`magfree.FusionSettings`) and
``Settings.axes`` (:class:`magfree.AxisSettings`)::

    heading_drift = 0.05

    [axes]
    max_hinge_residual_deg = 10

Keys left out keep their defaults; a whole number given for a field in floating point (``10``
for ``10.0``) is taken as that number. An unknown key, a value of the wrong type or one the
settings refuse ends in one line naming the file and the key. ``check_units`` is not a key of the
file: on the command line the unit check is ``--no-unit-check``, which the readers obey too.
"""

from __future__ import annotations

import dataclasses
import re
import sys
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, as the package tomli (a dependency there)
    import tomli as tomllib

from ..settings import Settings

_TABLES = ("fusion", "axes")  # the nested settings, as TOML tables
# fields the command line sets by an option of its own, which the file readers obey as well
_OPTIONS = {"check_units": "--no-unit-check"}
# the settings' own refusals, "Settings.heading_drift: must be ...": field and reason
_REFUSAL = re.compile(r"^(?:\w+\.)?(\w+): (.*)$", re.S)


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
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a valid TOML settings file (not UTF-8 text)") from None
    default = Settings()
    nested = {}
    for table in _TABLES:
        if table in data:
            values = data.pop(table)
            if not isinstance(values, dict):
                raise ValueError(f"{path}: '{table}' must be a table ([{table}]), not a value")
            nested[table] = _build(getattr(default, table), values, f"{table}.", path)
    return _build(default, data, "", path, nested)


def file_gives(path: Path, key: str) -> bool:
    """Whether the settings file ``path`` (already read by :func:`load_settings`) gives the
    top-level ``key`` itself, even at its default value."""
    with open(path, "rb") as f:
        return key in tomllib.load(f)


def _build(default: Any, values: dict, prefix: str, path: Path, nested: dict | None = None) -> Any:
    """``default`` (a settings dataclass) with ``values`` (keys with ``prefix`` in messages)."""
    fields = {f.name: f for f in dataclasses.fields(default) if f.name not in _TABLES}
    given = {}
    for key, value in values.items():
        if not prefix and key in _OPTIONS:
            raise ValueError(
                f"{path}: '{key}' is not a settings-file key: give {_OPTIONS[key]} on the "
                "command line"
            )
        if key not in fields:
            known = ", ".join(prefix + name for name in fields if prefix or name not in _OPTIONS)
            hint = f"; tables: {', '.join(f'[{t}]' for t in _TABLES)}" if not prefix else ""
            raise ValueError(f"{path}: unknown key '{prefix}{key}' (known: {known}{hint})")
        given[key] = _checked(fields[key], value, prefix + key, path)
    try:
        return dataclasses.replace(default, **given, **(nested or {}))
    except (ValueError, TypeError) as exc:
        m = _REFUSAL.match(str(exc))
        if m is not None and m.group(1) in fields:  # the key as the file spells it
            raise ValueError(f"{path}: '{prefix}{m.group(1)}' {m.group(2)}") from None
        raise ValueError(f"{path}: {exc}") from None


def _checked(field: dataclasses.Field, value: object, key: str, path: Path) -> object:
    """``value`` for ``field``, refused when its type does not fit (``bool`` is not a number
    here); a whole number for a float field becomes that float."""
    kind = field.type if isinstance(field.type, str) else getattr(field.type, "__name__", "")
    ok = {
        "bool": isinstance(value, bool),
        "int": isinstance(value, int) and not isinstance(value, bool),
        "float": isinstance(value, (int, float)) and not isinstance(value, bool),
    }.get(kind, True)
    if not ok:
        what = {"bool": "true or false", "int": "an integer", "float": "a number"}[kind]
        raise ValueError(f"{path}: '{key}' must be {what}, got {value!r}")
    return float(value) if kind == "float" else value
