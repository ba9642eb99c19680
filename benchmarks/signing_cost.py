"""The cost of MAVLink 2 signing (docs/security.md): per packet, signing and verifying,
and the bridge's lockstep ticks per wall second with and without a key.

Per packet: :class:`contract.wire.signing.Signer` signing an ATTITUDE (28-byte payload) and a
LOCAL_POSITION_NED, :class:`~contract.wire.signing.Verifier` checking them, and pymavlink's own
signed ``pack`` of the same message for comparison; the median over repeats of the mean
over a batch, in microseconds. Bridge: 3 unicycles, lockstep, against a scripted client
in a thread (signing its packets when the bridge has a key), 60 simulated seconds, the
median of repeats. Prints one JSON object.

    PYTHONPATH=. python benchmarks/signing_cost.py [--repeats 5] [--sim-s 60]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

from aircraft import Unicycle
from contract import envelope_for
from contract.wire import Signer, Verifier, encoder, key_from_passphrase, mavlink, pack, wall_stamp
from sitl.bridge import Bridge, BridgeConfig

# The scripted client is test support code (tests/support), shared with these benchmarks.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "support"))

from scripted import GUIDED, ClientView, ScriptedClient, change_speed, roll_target, set_mode

KEY = key_from_passphrase("benchmark-passphrase")
BATCH = 2000
N_VEHICLES = 3


def _per_call_us(work: Callable[[], Any], repeats: int) -> float:
    """Median over ``repeats`` of the mean wall time of one call in a batch of BATCH, us."""
    means = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(BATCH):
            work()
        means.append((time.perf_counter() - start) / BATCH * 1e6)
    return statistics.median(means)


def packet_costs(repeats: int) -> dict[str, float]:
    """Per-packet costs, us."""
    mav = encoder(1)
    attitude = mavlink.MAVLink_attitude_message(1000, 0.1, 0.2, 0.3, 0.01, 0.02, 0.03)
    position = mavlink.MAVLink_local_position_ned_message(1000, 10.0, 20.0, -300.0, 40.0, 1.0, 0.0)
    messages = {"attitude": attitude, "local_position_ned": position}
    signer = Signer(KEY)
    costs: dict[str, float] = {}
    for name, message in messages.items():
        packet = pack(mav, message)
        costs[f"pack_{name}_us"] = _per_call_us(partial(pack, mav, message), repeats)
        costs[f"sign_{name}_us"] = _per_call_us(partial(signer.sign, packet), repeats)
        stream = [signer.sign(packet) for _ in range(BATCH * repeats)]
        verifier = Verifier(KEY)
        frames = iter(stream)  # each checked once: a repeated one would be a replay
        costs[f"verify_{name}_us"] = _per_call_us(lambda: verifier.check_packet(next(frames)), repeats)  # noqa: B023
        assert verifier.accepted == BATCH * repeats
    signing_mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    signing_mav.signing.secret_key = KEY
    signing_mav.signing.sign_outgoing = True
    signing_mav.signing.timestamp = wall_stamp()
    costs["pymavlink_signed_pack_attitude_us"] = _per_call_us(lambda: attitude.pack(signing_mav), repeats)
    return costs


class _SignedClient(ScriptedClient):
    def __init__(self, port: int, script: Any) -> None:
        super().__init__(port, script, keep=False)
        self._signer = Signer(KEY)

    def encode(self, message: mavlink.MAVLink_message) -> bytes:
        return self._signer.sign(super().encode(message))


def _commands(time_s: float, view: ClientView) -> list[mavlink.MAVLink_message]:
    systems = range(1, N_VEHICLES + 1)
    first = [set_mode(s, GUIDED) for s in systems] if view.tick == 1 else []
    return first + [m for s in systems for m in (roll_target(s, 0.05 * s), change_speed(s, 42.0))]


def bridge_ticks_per_s(signed: bool, sim_s: float) -> tuple[float, int]:
    """Lockstep ticks per wall second of one run, and the packets the bridge signed."""
    fleet = [Unicycle(f"u{i}", north_m=-50.0 * i, east_m=30.0 * i, airspeed_mps=40.0, altitude_m=300.0,
                      envelope=envelope_for("c172p"), physics_dt_s=1 / 120) for i in range(N_VEHICLES)]
    bridge = Bridge(fleet, BridgeConfig(duration_s=sim_s, bind_port=0), signing_key=KEY if signed else None)
    client = _SignedClient(bridge.port, _commands) if signed else ScriptedClient(bridge.port, _commands, keep=False)
    client.start()
    try:
        result = bridge.run()
    finally:
        bridge.close()
    client.join()
    return result.ticks / result.wall_time_s, result.counters.packets_signed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--sim-s", type=float, default=60.0)
    args = parser.parse_args()
    out: dict[str, Any] = {"batch": BATCH, "repeats": args.repeats, **packet_costs(args.repeats)}
    runs: dict[bool, list[float]] = {False: [], True: []}
    signed_packets = 0
    for _ in range(args.repeats):
        for signed in (False, True):  # alternated, so machine noise hits both alike
            rate, count = bridge_ticks_per_s(signed, args.sim_s)
            runs[signed].append(rate)
            signed_packets = max(signed_packets, count)
    out["bridge_ticks_per_s_unsigned"] = statistics.median(runs[False])
    out["bridge_ticks_per_s_signed"] = statistics.median(runs[True])
    out["bridge_packets_signed_per_tick"] = signed_packets / (args.sim_s * 20.0)
    out["bridge_signed_over_unsigned"] = out["bridge_ticks_per_s_signed"] / out["bridge_ticks_per_s_unsigned"]
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
