"""Reading a run's .rrd back (rerun-sdk 0.41: ``rerun.chunk.RrdReader``).

For checks and scripts: which entities a recording holds, a scalar series on the
``sim_time`` timeline, and the text-log events. Works on files without a footer too
(a collector that was stopped, a run that was killed), through ``RrdReader.stream()``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sitl.viewer.blueprint import TIMELINE
from sitl.viewer.sdk import rrd_reader


@dataclass(frozen=True)
class Recording:
    """The data chunks of one .rrd recording, by entity path (leading slash dropped)."""

    chunks: dict[str, list[Any]]
    application_ids: tuple[str, ...]
    blueprints: int

    @property
    def entities(self) -> set[str]:
        """Every entity path that holds data."""
        return set(self.chunks)

    def column(self, entity: str, component: str) -> tuple[np.ndarray, list]:
        """(time_s, values) of one component of an entity over sim time, sorted by time;
        ``component`` as the record batch names it, e.g. ``"Arrows2D:origins"``."""
        times, values = [], []
        for chunk in self.chunks.get(entity, []):
            if chunk.is_static:
                continue
            batch = chunk.to_record_batch()
            if component not in batch.schema.names:
                continue
            times.append(np.asarray(batch.column(TIMELINE).cast("int64").to_numpy()) * 1e-9)
            values.extend(batch.column(component).to_pylist())
        time_s = np.concatenate(times) if times else np.zeros(0)
        order = np.argsort(time_s, kind="stable")
        return time_s[order], [values[k] for k in order]

    def scalars(self, entity: str) -> tuple[np.ndarray, np.ndarray]:
        """(time_s, value) of a one-value Scalars entity, sorted by sim time."""
        time_s, rows = self.column(entity, "Scalars:scalars")
        return time_s, np.array([row[0] for row in rows], dtype=float)

    def texts(self, entity: str) -> list[tuple[float, str, str]]:
        """(time_s, level, text) of a TextLog entity, sorted by sim time."""
        time_s, texts = self.column(entity, "TextLog:text")
        _, levels = self.column(entity, "TextLog:level")
        return [(float(t), level[0], text[0]) for t, level, text in zip(time_s, levels, texts, strict=True)]


def read_recording(path: Path) -> Recording:
    """Load the first recording of the .rrd at ``path``."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="RRD file has no footer")  # stopped collectors write none
        reader = rrd_reader(str(path))
        chunks: dict[str, list[Any]] = {}
        for chunk in reader.stream().to_chunks():
            chunks.setdefault(chunk.entity_path.lstrip("/"), []).append(chunk)
        recordings = reader.recordings()
        blueprints = len(reader.blueprints())
    return Recording(chunks, tuple(r.application_id for r in recordings), blueprints)
