"""`formation run`'s orchestration: the two processes' log files are closed however a run
ends, by the run itself rather than by the garbage collector (which warns of each file it
has to close: ResourceWarning "unclosed file")."""

import gc
import socket
import warnings

import pytest

from sitl.mission import load_mission
from sitl.runs import RunError, run_mission

from helpers import short_mission

pytestmark = pytest.mark.sitl


def unclosed_files(run) -> list[str]:
    """The ResourceWarnings for files left open by ``run()``, after a collection."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResourceWarning)
        try:
            run()
        finally:
            gc.collect()
    return [str(w.message) for w in caught if issubclass(w.category, ResourceWarning) and ".log" in str(w.message)]


def test_a_finished_run_closes_its_log_files(tmp_path):
    mission = load_mission(short_mission(tmp_path, "paper_example", 2.0))
    out = tmp_path / "run"
    assert unclosed_files(lambda: run_mission(mission, out, rerun=False)) == []
    assert (out / "bridge.log").exists() and (out / "guidance.log").exists()


def test_a_run_whose_bridge_cannot_start_closes_its_log_files(tmp_path):
    mission = load_mission(short_mission(tmp_path, "paper_example", 2.0))
    out = tmp_path / "run"

    def run() -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
            taken.bind(("127.0.0.1", 0))
            with pytest.raises(RunError, match="before binding"):
                run_mission(mission, out, port=taken.getsockname()[1], rerun=False)

    assert unclosed_files(run) == []
    assert "Address already in use" in (out / "bridge.log").read_text()
