"""Parsing ``KEY=VALUE`` assignments from the command line or files: parsed, never evaluated.

Values are read as JSON (numbers, booleans, lists, strings in quotes); anything JSON
cannot read is kept as a plain string. ``1e-3``, ``[5, 5]``, ``true`` and ``"tsm"`` all
work; ``__import__('os')`` is just a string.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

# Batch runs (Monte Carlo, sweeps): trials per Dask task and Zarr chunk, and the vmap width.
# 64 lanes cost 0.55-0.8x of 16 a trial for the arm, quadrotor, UVMS and formation loops
# (measured on one core); widths >= 4 give bit-identical trials, a width of 1 does not.
DEFAULT_CHUNK = 64
DEFAULT_BATCH = 64


class SettingError(ValueError):
    """A ``KEY=VALUE`` assignment that cannot be read or names an unknown key."""


def parse_value(text: str) -> Any:
    text = text.strip()
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        low = text.lower()
        if low in ("inf", "+inf", "infinity"):
            return float("inf")
        return text


def parse_assignments(items: list[str] | None) -> dict[str, Any]:
    """``["a=1", "b=[1,2]"]`` -> ``{"a": 1, "b": [1, 2]}``; a key given twice is refused."""
    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise SettingError(f"--set expects KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        key = key.strip()
        if not key:
            raise SettingError(f"--set expects KEY=VALUE, got {item!r}")
        if key in out:
            raise SettingError(f"key {key!r} is set twice")
        out[key] = parse_value(value)
    return out


def load_settings_file(path: str | Path) -> dict[str, Any]:
    """Read assignments from a JSON or TOML file (a flat table of KEY = VALUE)."""
    path = Path(path)
    text = path.read_text()
    if path.suffix == ".toml":
        return dict(tomllib.loads(text))
    return dict(json.loads(text))


def check_keys(given: dict[str, Any], valid: list[str], what: str) -> None:
    """Refuse unknown keys, naming the valid choices."""
    unknown = sorted(set(given) - set(valid))
    if unknown:
        raise SettingError(
            f"unknown {what} key(s) {', '.join(unknown)}; valid keys: {', '.join(sorted(valid))}"
        )
