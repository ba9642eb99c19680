"""A ground station for end-to-end tests: a second MAVLink peer that switches aircraft's
flight modes at given simulation times (SET_MODE, which ArduPlane takes from anyone:
``GCS_MAVLINK::handle_set_mode``), and the bridge and the guidance flown in threads."""

from __future__ import annotations

import json
import socket
import threading
from pathlib import Path

from contract.wire import Mode, encoder, mavlink
from guidance.guide import GuidanceClient
from sitl.bridge import Bridge, BridgeConfig
from sitl.records import Truth, load_truth
from sitl.runs import build_vehicles

GROUND_STATION_SYSTEM_ID = 255


class GroundStation:
    """Bridge observer: at each (time s, system id, mode) of ``switches`` it sends SET_MODE
    to that system from its own socket, as a ground station would."""

    def __init__(self, switches: list[tuple[float, int, Mode]]) -> None:
        self.switches = sorted(switches, key=lambda s: s[0])
        self.port: int | None = None
        self.sent: list[tuple[float, int, str]] = []
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._mav = encoder(GROUND_STATION_SYSTEM_ID, mavlink.MAV_COMP_ID_MISSIONPLANNER)

    def on_tick(self, time_s, states, failsafe) -> None:
        while self.switches and self.switches[0][0] <= time_s + 1e-9 and self.port is not None:
            _, system, mode = self.switches.pop(0)
            message = self._mav.set_mode_encode(system, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, int(mode))
            self._sock.sendto(message.pack(self._mav), ("127.0.0.1", self.port))
            self.sent.append((time_s, system, mode.name))

    def on_event(self, time_s, vehicle, kind, text) -> None:
        pass

    def close(self) -> None:
        self._sock.close()


def fly_with_ground_station(mission, out: Path, switches: list[tuple[float, int, Mode]]) -> tuple[Truth, dict]:
    """Fly ``mission`` (bridge and guidance in this process) while a ground station makes
    ``switches``; returns the truth and guidance.json."""
    config = BridgeConfig(duration_s=mission.duration_s, guidance_hz=mission.rates.guidance_hz,
                          telemetry_hz=mission.rates.telemetry_hz, bind_port=0, out_dir=out,
                          lockstep_timeout_s=5.0)
    station = GroundStation(switches)
    bridge = Bridge(build_vehicles(mission), config, [station])
    station.port = bridge.port
    thread = threading.Thread(target=bridge.run)
    thread.start()
    try:
        GuidanceClient(mission, f"udpout:127.0.0.1:{bridge.port}", out_dir=out).run()
    finally:
        thread.join()
    return load_truth(out / "truth.npz"), json.loads((out / "guidance.json").read_text())
