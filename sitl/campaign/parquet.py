"""pyarrow, the one module of the project that imports it (the ``campaign`` extra):
a campaign's rows written as a Parquet table."""

from __future__ import annotations

from pathlib import Path
from typing import Any

try:
    import pyarrow as pa
    import pyarrow.parquet as pq
except ImportError:  # told when a table is written; Ray, missing too, is told first
    pa = pq = None

PYARROW_MISSING = "formation campaign needs pyarrow: pip install 'formation[campaign]'"


def write_parquet(path: Path, names: list[str], rows: list[dict[str, Any]]) -> None:
    """``rows`` as a table of columns ``names`` at ``path``; a column mixing kinds of value
    (a grid of numbers and text) is kept as text. RuntimeError without pyarrow."""
    if pa is None:
        raise RuntimeError(PYARROW_MISSING)
    arrays = []
    for name in names:
        values = [r.get(name) for r in rows]
        try:
            arrays.append(pa.array(values))
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            arrays.append(pa.array([None if v is None else str(v) for v in values]))
    pq.write_table(pa.Table.from_arrays(arrays, names=names), path)
