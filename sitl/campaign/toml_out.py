"""Mission data written back as TOML, so each run of a campaign flies from a file of its own.

Covers what missions hold: tables, arrays of tables, strings, integers, floats (inf and
nan too), booleans and arrays of those (nested arrays included). ``tomllib.loads`` of the
text gives back the same data (tests/system/test_campaign_run.py checks every shipped mission).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def dumps(data: dict[str, Any]) -> str:
    """The TOML text of ``data`` (a dict of str keys); TypeError for a value TOML cannot hold."""
    lines: list[str] = []
    _table(lines, (), data)
    return "\n".join(lines).lstrip("\n") + "\n"


def write(data: dict[str, Any], path: Path) -> Path:
    """Write ``data`` as TOML to ``path``, whole or not at all (through a temporary file)."""
    partial = path.with_name(path.name + ".partial")
    partial.write_text(dumps(data), encoding="utf-8")
    partial.replace(path)
    return path


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _table(lines: list[str], prefix: tuple[str, ...], data: dict[str, Any]) -> None:
    """Plain keys first, then sub-tables and arrays of tables under their headers."""
    nested = {k: v for k, v in data.items() if isinstance(v, dict) or _is_table_array(v)}
    for key, value in data.items():
        if key not in nested:
            lines.append(f"{_key(key)} = {_value(value)}")
    for key, value in nested.items():
        path = (*prefix, key)
        header = ".".join(_key(k) for k in path)
        if isinstance(value, dict):
            lines += ["", f"[{header}]"]
            _table(lines, path, value)
            continue
        for entry in value:
            lines += ["", f"[[{header}]]"]
            _table(lines, path, entry)


def _key(key: Any) -> str:
    if not isinstance(key, str):
        raise TypeError(f"TOML keys are strings, got {key!r}")
    return key if _BARE_KEY.fullmatch(key) else _string(key)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)  # the shortest text that reads back as the same double
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, (list, tuple)):
        if any(isinstance(v, dict) for v in value):
            raise TypeError("an array mixing tables and values has no TOML form here")
        return "[" + ", ".join(_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {type(value).__name__} {value!r}")


def _string(text: str) -> str:
    out = []
    for ch in text:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:  # TOML allows no raw control characters
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'
