"""The records a run leaves in its folder: ``<vehicle>.tlog`` per hosted system (what it
sent and the setpoints sent to it), ``truth.npz`` (:mod:`sitl.records.truth`) and
``bridge.json`` (the :class:`~sitl.records.outcome.BridgeResult`). docs/mavlink.md
describes them."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from sitl.records.outcome import BridgeResult
from sitl.records.tlog import TlogWriter
from sitl.records.truth import TruthRecorder


def check_record_names(names: Sequence[str]) -> None:
    """Raise ValueError unless every vehicle name can name a tlog file."""
    if any("/" in n or "\\" in n or n in (".", "..") for n in names):
        raise ValueError(f"vehicle names name the tlog files, so they can't be paths: {names}")


class RunRecords:
    """Opens the records of a run in ``out_dir`` (made if missing) for vehicles ``names``,
    ``n_ticks`` ticks long. tlogs[i] is vehicle i's; truth is a tick observer to show
    the run to. :meth:`close` closes both; :meth:`write_result` writes bridge.json."""

    def __init__(self, out_dir: Path, names: Sequence[str], n_ticks: int) -> None:
        check_record_names(names)
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.tlogs = [TlogWriter(self.out_dir / f"{name}.tlog") for name in names]
        # One row per tick and one for the final state.
        self.truth = TruthRecorder(self.out_dir / "truth.npz", names, n_ticks + 1)

    def close(self) -> None:
        """Flush and close the tlogs and write truth.npz; closing again does nothing."""
        for tlog in self.tlogs:
            tlog.close()
        self.truth.close()

    def write_result(self, result: BridgeResult) -> Path:
        """Write ``result`` as bridge.json; returns its path."""
        path = self.out_dir / "bridge.json"
        path.write_text(json.dumps(result.to_dict(), indent=2) + "\n")
        return path
