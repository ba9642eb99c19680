"""rerun-sdk, the one module of the project that imports it: the logging API, the
blueprint API and the .rrd reader, each loaded when first asked for rather than when this
module is imported. Importing rerun takes about 0.4 s, which a bridge that records nothing
never pays and a logger pays on its setup thread while the aircraft trim
(:class:`sitl.viewer.logger.RerunLogger`)."""

from __future__ import annotations

import importlib
from functools import cache
from types import ModuleType
from typing import Any


@cache
def load_rerun() -> ModuleType:
    """The ``rerun`` module (its logging API: archetypes, recording streams, sinks)."""
    return importlib.import_module("rerun")


@cache
def load_blueprint() -> ModuleType:
    """The ``rerun.blueprint`` module (views and layouts)."""
    return importlib.import_module("rerun.blueprint")


def rrd_reader(path: str) -> Any:
    """A ``rerun.chunk.RrdReader`` of the .rrd file at ``path``."""
    return importlib.import_module("rerun.chunk").RrdReader(path)
