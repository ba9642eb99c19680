"""Live streaming: a run streams to a running viewer over gRPC. The viewer here is the
`rerun` program that ships with rerun-sdk, run headless as a collector on a loopback
port that saves what it receives; the saved file holds every vehicle's truth (Scalars
are float64 like truth.npz, so equal to the bit)."""

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sitl.mission import load_mission
from sitl.records import load_truth
from sitl.runs import run_mission
from sitl.viewer import RerunOutput, read_recording, viewer_listening

from helpers import quick_mission, short_mission

pytestmark = pytest.mark.sitl
START_TIMEOUT_S = 30.0
STOP_TIMEOUT_S = 30.0


def rerun_program() -> Path:
    beside = Path(sys.executable).parent / "rerun"
    if beside.exists():
        return beside
    found = shutil.which("rerun")
    assert found is not None, (
        f"the `rerun` program that comes with rerun-sdk is neither next to {sys.executable} nor on PATH; "
        "install rerun-sdk into this environment"
    )
    return Path(found)


def free_loopback_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def collector(tmp_path):
    """A headless `rerun` on 127.0.0.1 saving to a file; yields (url, saved file, process)."""
    port = free_loopback_port()
    saved = tmp_path / "collected.rrd"
    log = (tmp_path / "collector.log").open("w")
    process = subprocess.Popen(
        [str(rerun_program()), "--bind", "127.0.0.1", "--port", str(port), "--save", str(saved)],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log,
        env={**os.environ, "RERUN_APP_ONLY": "true"},
        # a shell that started this suite in the background ignores SIGINT, and children
        # inherit that: give the collector back its default Ctrl-C
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # noqa: PLW1509 - one call, no lock taken
    )
    url = f"rerun+http://127.0.0.1:{port}/proxy"
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while not viewer_listening(url, timeout_s=0.2):
            assert process.poll() is None, f"the collector exited: {(tmp_path / 'collector.log').read_text()}"
            assert time.monotonic() < deadline, "the collector did not listen in time"
            time.sleep(0.05)
        yield url, saved, process
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        log.close()


def stop(process: subprocess.Popen) -> None:
    """Ctrl-C, as a person stops it; it then writes out what it holds."""
    process.send_signal(signal.SIGINT)
    try:
        process.wait(timeout=STOP_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
        pytest.fail("the collector did not stop on SIGINT")


def test_a_run_streams_to_a_listening_viewer(collector, tmp_path):
    url, saved, process = collector
    mission = load_mission(short_mission(tmp_path, "paper_example", 30.0))
    out = tmp_path / "run"
    run_mission(mission, out, rerun=RerunOutput(connect_url=url))
    assert not (out / "run.rrd").exists()  # only the stream was asked for
    stop(process)

    recording = read_recording(saved)
    truth = load_truth(out / "truth.npz")
    assert recording.application_ids == ("formation",)
    ticks = round(mission.duration_s * mission.rates.guidance_hz) + 1
    for spec in mission.vehicles:
        time_s, airspeed = recording.scalars(f"vehicles/{spec.name}/airspeed_mps/truth")
        assert len(time_s) == ticks and time_s[-1] == pytest.approx(mission.duration_s)
        np.testing.assert_array_equal(airspeed, truth.airspeed_mps[:, truth.vehicle(spec.name)])
        assert f"map/{spec.name}/pose" in recording.entities
    assert recording.blueprints == 1


def test_both_a_file_and_a_viewer(collector, tmp_path):
    url, saved, process = collector
    mission = load_mission(short_mission(tmp_path, "paper_example", 10.0))
    out = tmp_path / "run"
    run_mission(mission, out, rerun=RerunOutput(rrd_path=out / "run.rrd", connect_url=url))
    stop(process)
    streamed, written = read_recording(saved), read_recording(out / "run.rrd")
    for name in ("v0", "v1", "v2"):
        entity = f"vehicles/{name}/airspeed_mps/truth"
        np.testing.assert_array_equal(streamed.scalars(entity)[1], written.scalars(entity)[1])


def test_no_viewer_listening_leaves_the_run_and_its_file_alone(tmp_path):
    """Streaming to a port where nobody listens is skipped, not waited for."""
    url = f"rerun+http://127.0.0.1:{free_loopback_port()}/proxy"
    mission = load_mission(quick_mission(tmp_path, 10.0))
    out = tmp_path / "run"
    summary = run_mission(mission, out, rerun=RerunOutput(rrd_path=out / "run.rrd", connect_url=url)).summary
    assert summary["ok"]
    assert len(read_recording(out / "run.rrd").scalars("vehicles/v1/airspeed_mps/truth")[0]) == 201
    assert "no viewer listening" in (out / "bridge.log").read_text()
