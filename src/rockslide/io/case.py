"""Case files: a command's options in one TOML file, the command line overriding it.

A case file has tables that group the options of one command (``simulate``,
``map``, ``fragility``, ``spectrum``); each key is an option's name without
the dashes (``record-dt`` or ``record_dt``).  The tables are free in name
(``[model]``, ``[excitation]``, ``[run]``, ``[output]`` read well); ``set``
is a table of model parameters (``[model.set]``, as ``--set NAME=VALUE``).
Paths (``record``, ``vertical``, ``records``, ``out``, ``plot``,
``animate``) are taken relative to the case file.  An unknown key, or a
value of the wrong type, is an error naming the key and what is allowed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import ParameterError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

PATH_KEYS = {"record", "vertical", "records", "out", "plot", "animate"}


def _options(sub: argparse.ArgumentParser) -> dict:
    """The subcommand's options by destination name."""
    return {a.dest: a for a in sub._actions if a.option_strings and a.dest not in ("help", "config")}


def _flatten(table: dict, where: str, out: dict) -> None:
    for k, v in table.items():
        name = k.replace("-", "_")
        if name == "set":
            if not isinstance(v, dict):
                raise ParameterError(f"{where}set", v, "a table of model parameters, e.g. [model.set] b = 0.25")
            out["settings"] = (f"{where}set", [(p, val) for p, val in v.items()])
        elif isinstance(v, dict):
            _flatten(v, f"{where}{k}.", out)
        else:
            if name in out:
                raise ParameterError(f"{where}{k}", v, "each option once in a case file")
            out[name] = (f"{where}{k}", v)


def _convert(key: str, value, action: argparse.Action, base: Path):
    dest = action.dest
    if dest == "settings":
        return value
    if isinstance(action, argparse._StoreTrueAction):
        if not isinstance(value, bool):
            raise ParameterError(key, value, "true or false")
        return value
    if action.nargs == "+":
        vals = value if isinstance(value, list) else [value]
        if not all(isinstance(v, str) for v in vals):
            raise ParameterError(key, value, "a list of paths")
        return [str(base / v) if dest in PATH_KEYS else v for v in vals]
    if dest in ("pga", "scale") and action.type is not None and getattr(action.type, "__name__", "") == "conv" and isinstance(value, list):
        if not value or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0 for v in value):
            raise ParameterError(key, value, "a list of positive numbers")
        return [float(v) for v in value]
    if action.choices is not None:
        if value not in action.choices:
            raise ParameterError(key, value, "one of " + ", ".join(map(str, action.choices)))
        return value
    if action.type is int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise ParameterError(key, value, "a whole number")
        return value
    if action.type is not None:  # a number option
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(key, value, "a number")
        conv = action.type
        assert callable(conv)  # the number options' converters
        try:
            return conv(str(value))
        except (argparse.ArgumentTypeError, ValueError) as exc:
            raise ParameterError(key, value, f"a valid value ({exc})") from None
    if not isinstance(value, str):
        raise ParameterError(key, value, "a string")
    return str(base / value) if dest in PATH_KEYS else value


def load_case(path, sub: argparse.ArgumentParser) -> dict:
    """Option values (by destination) of a case file for the subcommand ``sub``."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ParameterError("--config", str(path), "an existing TOML case file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError("--config", str(path), f"a readable TOML case file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"--config {path}", str(exc), "valid TOML") from None
    flat: dict = {}
    _flatten(data, "", flat)
    options = _options(sub)
    out = {}
    for name, (key, value) in flat.items():
        if name not in options:
            allowed = ", ".join(sorted(d.replace("_", "-") for d in options if d != "settings")) + ", set"
            raise ParameterError(f"{path.name}: {key}", value, f"a key of this command: {allowed}")
        out[name] = _convert(key, value, options[name], path.parent)
    return out
