"""Ray, the one module of the project that imports it (the ``campaign`` extra): whether it
is installed, and Ray ready for a campaign, started on this machine's loopback address or
joined at an existing cluster's.

Ray reads its cluster switch when it is first imported: a Ray started here binds its
servers to the loopback address only, as everything of ours does unless asked (Ray's
servers listen on every interface when its node may be joined by others), so the switch
is off while Ray is imported and Ray's own default is put back for a cluster joined by
address.
"""

from __future__ import annotations

import os
import sys
from types import ModuleType
from typing import Any

#: Ray's switch between a node reachable by others (its default on Linux) and one on the
#: loopback address alone (its default on macOS and Windows).
RAY_CLUSTER_SWITCH = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
RAY_MISSING = "formation campaign needs Ray: pip install 'formation[campaign]'"

_switch = os.environ.get(RAY_CLUSTER_SWITCH)
os.environ[RAY_CLUSTER_SWITCH] = "0"
ray_module: ModuleType | None
try:
    import ray as ray_module
    from ray._private import ray_constants
except ImportError:
    ray_module = None
finally:
    if _switch is None:
        del os.environ[RAY_CLUSTER_SWITCH]
    else:
        os.environ[RAY_CLUSTER_SWITCH] = _switch
#: Whether a Ray node may be joined by others, as Ray decides it without our switch.
_CLUSTER_DEFAULT = (_switch.lower() in ("1", "true") if _switch is not None
                    else sys.platform not in ("darwin", "win32"))


class RayMissingError(RuntimeError):
    """Ray (the ``campaign`` extra) is not importable."""


def ray_for(local: bool) -> Any:
    """Ray, ready for a campaign: ``local``, a Ray started here on the loopback address
    only; else one that joins a cluster by address. RayMissingError without Ray."""
    if ray_module is None:
        raise RayMissingError(RAY_MISSING)
    if local:
        os.environ[RAY_CLUSTER_SWITCH] = "0"  # Ray's own processes read it too
    ray_constants.ENABLE_RAY_CLUSTER = _CLUSTER_DEFAULT and not local
    return ray_module
