"""Typed values out of nested TOML tables, collecting every problem instead of stopping
at the first.

Each method returns a usable value even when the file is wrong (NaN, an empty string,
the default) so that reading goes on and the whole file is reported at once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any


def join(path: str, key: str) -> str:
    """The key path ``path.key`` (``key`` alone at the top level)."""
    return f"{path}.{key}" if path else key


def type_name(value: Any) -> str:
    """How a TOML value's type reads in a message: "a string", "an array", ..."""
    names = {
        bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "an array", dict: "a table",
    }
    return names.get(type(value), type(value).__name__)


class Reader:
    """Reads typed values out of nested TOML tables; ``problems`` holds (key path, message)."""

    def __init__(self) -> None:
        self.problems: list[tuple[str, str]] = []

    def problem(self, key: str, why: str) -> None:
        """Record that the value at key path ``key`` is wrong, and why."""
        self.problems.append((key, why))

    def table(self, data: dict, key: str, path: str, required: bool = False) -> dict:
        """The sub-table ``data[key]``; empty when missing or not a table."""
        if key not in data:
            if required:
                self.problem(join(path, key), "missing table")
            return {}
        value = data[key]
        if not isinstance(value, dict):
            self.problem(join(path, key), f"expected a table, got {type_name(value)}")
            return {}
        return value

    def section(self, data: dict, key: str, allowed: set[str], required: bool = False) -> dict:
        """A top-level table whose keys must all be in ``allowed``."""
        value = self.table(data, key, "", required=required)
        self.unknown(value, allowed, key)
        return value

    def unknown(self, data: dict, allowed: set[str], path: str) -> None:
        """Report every key of ``data`` not in ``allowed``."""
        for key in data:
            if key not in allowed:
                self.problem(join(path, key), f"unknown key (expected one of: {', '.join(sorted(allowed))})")

    def number(
        self,
        data: dict,
        key: str,
        path: str,
        default: float | None = None,
        positive: bool = False,
        non_negative: bool = False,
    ) -> float:
        """A finite number (int or float); ``default`` None makes it required; NaN when wrong."""
        full = join(path, key)
        if key not in data:
            if default is None:
                self.problem(full, "missing key (expected a number)")
                return math.nan
            return default
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.problem(full, f"expected a number, got {type_name(value)}")
            return math.nan
        value = float(value)
        if not math.isfinite(value):
            self.problem(full, f"expected a finite number, got {value}")
        elif positive and value <= 0:
            self.problem(full, f"expected a positive number, got {value:g}")
        elif non_negative and value < 0:
            self.problem(full, f"expected a non-negative number, got {value:g}")
        return value

    def integer(self, data: dict, key: str, path: str, default: int, low: int, high: int) -> int:
        """A whole number in [low, high]; ``default`` when missing or wrong."""
        if key not in data:
            return default
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, int):
            self.problem(join(path, key), f"expected an integer, got {type_name(value)}")
            return default
        if not low <= value <= high:
            self.problem(join(path, key), f"expected an integer in [{low}, {high}], got {value}")
            return default
        return value

    def string(
        self, data: dict, key: str, path: str, default: str | None = None, choices: Sequence[str] | None = None
    ) -> str:
        """A string, one of ``choices`` when given; ``default`` None makes it required."""
        full = join(path, key)
        if key not in data:
            if default is None:
                self.problem(full, "missing key (expected a string)")
                return ""
            return default
        value = data[key]
        if not isinstance(value, str):
            self.problem(full, f"expected a string, got {type_name(value)}")
            return default or ""
        if choices is not None and value not in choices:
            self.problem(full, f"expected one of {', '.join(repr(c) for c in choices)}, got {value!r}")
        return value

    def boolean(self, data: dict, key: str, path: str, default: bool) -> bool:
        """true or false; ``default`` when missing or wrong."""
        if key not in data:
            return default
        value = data[key]
        if not isinstance(value, bool):
            self.problem(join(path, key), f"expected true or false, got {type_name(value)}")
            return default
        return value

    def angle(self, data: dict, stem: str, path: str, default: float | None = None) -> float:
        """``stem_deg`` or ``stem_rad`` (exactly one), in radians."""
        has_deg, has_rad = f"{stem}_deg" in data, f"{stem}_rad" in data
        if has_deg and has_rad:
            self.problem(join(path, f"{stem}_deg"), f"give {stem}_deg or {stem}_rad, not both")
        if has_rad:
            return self.number(data, f"{stem}_rad", path)
        if has_deg:
            return math.radians(self.number(data, f"{stem}_deg", path))
        if default is None:
            self.problem(join(path, f"{stem}_deg"), f"missing key (expected {stem}_deg or {stem}_rad, a number)")
            return math.nan
        return default

    def pair(self, data: dict, key: str, path: str, shape: str = "[forward_m, right_m]") -> tuple[float, float] | None:
        """Two finite numbers ``shape`` names, m; None when missing or wrong."""
        full = join(path, key)
        if key not in data:
            self.problem(full, f"missing key (expected {shape})")
            return None
        value = data[key]
        if (
            not isinstance(value, list)
            or len(value) != 2
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)
        ):
            self.problem(full, f"expected two numbers {shape}, got {value!r}")
            return None
        if not all(math.isfinite(float(x)) for x in value):
            self.problem(full, f"expected finite numbers, got {value!r}")
            return None
        return float(value[0]), float(value[1])

    def endpoint(self, text: Any, key: str) -> tuple[str, int] | None:
        """A UDP endpoint 'HOST:PORT' as (host, port); None when malformed."""
        if not isinstance(text, str) or text.count(":") != 1:
            self.problem(key, f"expected 'HOST:PORT', got {text!r}")
            return None
        host, port_text = text.split(":")
        if not port_text.isdigit() or not 0 <= int(port_text) <= 65535 or not host:
            self.problem(key, f"expected 'HOST:PORT' with a port 0-65535, got {text!r}")
            return None
        return host, int(port_text)
