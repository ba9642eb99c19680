"""MAVLink 2 signing on the guidance's links (docs/security.md): a signed link passes on
only genuine, verified telemetry (never a spoofed or replayed position) and signs what it
sends; a plan without a key signs nothing."""

import select
import socket

from contract.wire import Signer, encoder, key_from_passphrase, mavlink, pack, wall_stamp
from guidance.guide import PymavlinkLink, open_link, plan_connections

from helpers import pymavlink_receiver

KEY = key_from_passphrase("test-passphrase-0123")
OTHER_KEY = key_from_passphrase("another-passphrase-99")


def _position(system_id, x_m, stamp, key=KEY):
    """A LOCAL_POSITION_NED from ``system_id``, signed with ``key`` at ``stamp`` (None: unsigned)."""
    packet = pack(encoder(system_id), mavlink.MAVLink_local_position_ned_message(1000, x_m, 0.0, -300.0, 40.0, 0, 0))
    return packet if stamp is None else Signer(key, now=lambda: stamp).sign(packet)


def _spoofing_round(send, receive):
    """Send a genuine, a spoofed (unsigned), a forged and a replayed LOCAL_POSITION_NED; what came through."""
    now = wall_stamp()
    genuine = _position(1, 10.0, now)
    for data in (genuine, _position(1, 666.0, None), _position(1, 667.0, now + 5, OTHER_KEY), genuine):
        send(data)
    return receive()


def test_a_signed_udp_link_passes_on_only_the_genuine_position_and_signs_what_it_sends():
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    listener.settimeout(2.0)
    [spec] = plan_connections([f"udpout:127.0.0.1:{listener.getsockname()[1]}"], ["a"], KEY).links
    link = open_link(spec, 250, 191)
    try:
        link.send(mavlink.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3).pack(encoder(250, 191)))
        data, address = listener.recvfrom(65535)
        [heartbeat] = pymavlink_receiver(KEY, timestamp=wall_stamp()).parse_buffer(data)
        assert heartbeat.get_signed() and heartbeat.get_srcSystem() == 250

        def receive():
            messages: list = []
            for _ in range(20):
                link.wait(0.1)
                messages += link.receive()
            return messages

        messages = _spoofing_round(lambda d: listener.sendto(d, address), receive)
        assert [(m.get_type(), m.x) for m in messages] == [("LOCAL_POSITION_NED", 10.0)]
        assert link.signing_dropped == {"unsigned": 1, "bad_signature": 1, "replayed": 1, "garbage": 0}
    finally:
        link.close()
        listener.close()


def test_a_signed_pymavlink_link_passes_on_only_the_genuine_position():
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    server.settimeout(5.0)
    [spec] = plan_connections([f"tcp:127.0.0.1:{server.getsockname()[1]}"], ["a"], KEY).links
    link = open_link(spec, 250, 191)
    try:
        assert isinstance(link, PymavlinkLink)
        connection, _ = server.accept()

        def receive():
            messages: list = []
            for _ in range(20):
                select.select([link], [], [], 0.1)
                messages += link.receive()
            return messages

        messages = _spoofing_round(connection.sendall, receive)
        assert [(m.get_type(), m.x) for m in messages] == [("LOCAL_POSITION_NED", 10.0)]
        assert link.signing_dropped == {"unsigned": 1, "bad_signature": 1, "replayed": 1, "garbage": 0}
        connection.close()
    finally:
        link.close()
        server.close()


def test_a_plan_without_a_key_signs_nothing():
    [spec] = plan_connections(["udpout:127.0.0.1:14560"], ["a"]).links
    assert spec.signing_key is None
    link = open_link(spec, 250, 191)
    try:
        assert link.signing_dropped == {}
    finally:
        link.close()
