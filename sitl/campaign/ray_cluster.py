"""Ray, the one module of the project that loads it (the ``campaign`` extra), when a
campaign first asks for it (:func:`ray_for`) rather than at import: Ray takes about half a
second to import, which ``formation plot`` and the runs a campaign's tasks fly never need.

A Ray started here binds its servers to the loopback address only, as everything of ours
does unless asked (Ray's servers listen on every interface when its node may be joined by
others). Ray reads that switch when it is first imported, and again when its constants are
set, so both are set before a local start.
"""

from __future__ import annotations

import importlib
import os
from typing import Any

#: Ray's switch between a node reachable by others (its default on Linux) and one on the
#: loopback address alone (its default on macOS and Windows).
RAY_CLUSTER_SWITCH = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
RAY_MISSING = "formation campaign needs Ray: pip install 'formation[campaign]'"


class RayMissingError(RuntimeError):
    """Ray (the ``campaign`` extra) is not importable."""


def ray_for(local: bool) -> Any:
    """Ray, imported and ready for a campaign: ``local``, a Ray started here on the
    loopback address only; else one that joins a cluster by address. RayMissingError
    without Ray."""
    if local:
        os.environ[RAY_CLUSTER_SWITCH] = "0"  # read when Ray is first imported ...
    try:
        ray = importlib.import_module("ray")
        constants: Any = importlib.import_module("ray._private.ray_constants")
    except ImportError:
        raise RayMissingError(RAY_MISSING) from None
    if local:
        constants.ENABLE_RAY_CLUSTER = False  # ... and here, when it was imported before
    return ray
