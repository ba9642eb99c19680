"""``--connect``: pymavlink connection strings, one link for all aircraft or one per aircraft,
the fast path for UDP on loopback and pymavlink's transports for the rest."""

import select
import socket

import pytest

from contract.wire import mavlink
from guidance.guide import FastUdpLink, LinkError, LinkSpec, PymavlinkLink, open_link, parse_link, plan_connections
from sitl.cli import main

from helpers import REPO_ROOT

NAMES = ["lead", "left", "right"]
PAPER = str(REPO_ROOT / "missions" / "paper_example.toml")


@pytest.mark.parametrize(("text", "spec"), [
    ("udpout:127.0.0.1:14560", LinkSpec("udpout", host="127.0.0.1", port=14560)),
    ("udpin:0.0.0.0:14550", LinkSpec("udpin", host="0.0.0.0", port=14550)),
    ("udp:localhost:14551", LinkSpec("udp", host="localhost", port=14551)),
    ("tcp:192.0.2.7:5760", LinkSpec("tcp", host="192.0.2.7", port=5760)),
    ("tcpin:127.0.0.1:5762", LinkSpec("tcpin", host="127.0.0.1", port=5762)),
    ("/dev/ttyUSB0,57600", LinkSpec("serial", device="/dev/ttyUSB0", baud=57600)),
    ("COM3,921600", LinkSpec("serial", device="COM3", baud=921600)),
])
def test_connection_strings_read_as_pymavlink_reads_them(text, spec):
    parsed = parse_link(text)
    assert parsed == spec
    assert parsed.shown == text
    assert parsed.url == (spec.device if spec.scheme == "serial" else text)


@pytest.mark.parametrize("text", [
    "udp:127.0.0.1", "udpout:127.0.0.1:0", "udpout:127.0.0.1:70000", "udpout::14550", "ftp:host:21",
    "/dev/ttyUSB0", "/dev/ttyUSB0,fast", "127.0.0.1:14550", "",
])
def test_malformed_strings_are_refused_saying_what_was_expected(text):
    with pytest.raises(ValueError, match="expected"):
        parse_link(text)


def test_only_udp_on_ipv4_loopback_takes_the_fast_path():
    assert parse_link("udpout:127.0.0.1:14560").fast
    assert parse_link("udpin:127.0.0.5:14560").fast  # all of 127/8 is loopback
    assert parse_link("udp:localhost:14560").fast
    assert not parse_link("udpin:0.0.0.0:14550").fast
    assert not parse_link("udpout:192.0.2.7:14550").fast
    assert not parse_link("tcp:127.0.0.1:5760").fast


def test_one_link_for_all_aircraft():
    plan = plan_connections(["udpout:127.0.0.1:14560"], NAMES)
    assert plan.links == (parse_link("udpout:127.0.0.1:14560"),)
    assert plan.link_of == dict.fromkeys(NAMES, 0)


def test_one_link_per_aircraft_and_a_default_for_the_rest():
    plan = plan_connections(["left=tcp:127.0.0.1:5770", "udpout:127.0.0.1:14560", "right=tcp:127.0.0.1:5780"], NAMES)
    assert [plan.links[plan.link_of[n]].shown for n in NAMES] == [
        "udpout:127.0.0.1:14560", "tcp:127.0.0.1:5770", "tcp:127.0.0.1:5780"]
    assert plan.names_on(plan.link_of["lead"]) == ["lead"]


def test_aircraft_given_the_same_string_share_one_link():
    plan = plan_connections(["lead=udpin:127.0.0.1:14551", "left=udpin:127.0.0.1:14551", "right=udpin:127.0.0.1:14552"],
                            NAMES)
    assert len(plan.links) == 2 and plan.link_of["lead"] == plan.link_of["left"] != plan.link_of["right"]


@pytest.mark.parametrize(("texts", "message"), [
    (["wing=udpout:127.0.0.1:1"], "no flown aircraft called 'wing'"),
    (["lead=udpout:127.0.0.1:1"], "no link for left, right"),
    (["udpout:127.0.0.1:1", "udpout:127.0.0.1:2"], "two links for all aircraft"),
    (["lead=udpout:127.0.0.1:1", "lead=udpout:127.0.0.1:2", "udpout:127.0.0.1:3"], "two links for 'lead'"),
    (["left=udpout:127.0.0.1"], "expected udpout:HOST:PORT"),
])
def test_plans_that_leave_an_aircraft_unreachable_or_ambiguous_are_refused(texts, message):
    with pytest.raises(ValueError, match=message):
        plan_connections(texts, NAMES)


def test_udpout_on_loopback_binds_loopback_only_and_reaches_its_peer():
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    peer.settimeout(2.0)
    link = open_link(parse_link(f"udpout:127.0.0.1:{peer.getsockname()[1]}"), 250, 191)
    try:
        assert isinstance(link, FastUdpLink)
        local = socket.socket(fileno=socket.dup(link.fileno()))
        assert local.getsockname()[0] == "127.0.0.1"
        local.close()
        link.send(b"hello")
        data, address = peer.recvfrom(100)
        assert data == b"hello"
        mav = mavlink.MAVLink(None, srcSystem=7, srcComponent=1)
        heartbeat = mavlink.MAVLink_heartbeat_message(1, 3, 0, 15, 4, 3).pack(mav)
        peer.sendto(heartbeat, address)
        assert link.wait(2.0)
        (message,) = link.receive()
        assert message.get_type() == "HEARTBEAT" and message.custom_mode == 15
    finally:
        link.close()
        peer.close()


def test_udpin_answers_whoever_spoke():
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    link = open_link(parse_link(f"udpin:127.0.0.1:{port}"), 250, 191)
    talker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    talker.settimeout(2.0)
    try:
        link.send(b"nobody yet")  # nobody has spoken: dropped
        talker.sendto(mavlink.MAVLink_heartbeat_message(1, 3, 0, 12, 4, 3).pack(mavlink.MAVLink(None, 2, 1)),
                      ("127.0.0.1", port))
        assert isinstance(link, FastUdpLink) and link.wait(2.0)
        assert [m.get_type() for m in link.receive()] == ["HEARTBEAT"]
        link.send(b"answer")
        assert talker.recvfrom(100)[0] == b"answer"
    finally:
        link.close()
        talker.close()


def test_tcp_goes_through_pymavlink():
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    server.settimeout(5.0)
    link = open_link(parse_link(f"tcp:127.0.0.1:{server.getsockname()[1]}"), 250, 191)
    try:
        assert isinstance(link, PymavlinkLink)
        connection, _ = server.accept()
        connection.settimeout(5.0)
        mav = mavlink.MAVLink(None, srcSystem=3, srcComponent=1)
        connection.sendall(mavlink.MAVLink_heartbeat_message(1, 3, 0, 15, 4, 3).pack(mav))
        messages: list = []
        for _ in range(50):
            select.select([link], [], [], 0.1)
            messages += link.receive()
            if messages:
                break
        assert [(m.get_type(), m.get_srcSystem()) for m in messages] == [("HEARTBEAT", 3)]
        link.send(b"\xfd")
        assert connection.recv(10) == b"\xfd"
        connection.close()
    finally:
        link.close()
        server.close()


def test_the_command_line_refuses_a_bad_connect_before_flying(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["guide", PAPER, "--connect", "udp:127.0.0.1"])
    assert exit_info.value.code == 2
    assert "expected" in capsys.readouterr().err
    assert main(["guide", PAPER, "--connect", "wing=udpout:127.0.0.1:9"]) == 2
    assert "no flown aircraft called 'wing'" in capsys.readouterr().err


def test_listening_on_a_port_in_use_says_what_udp_means():
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", 0))
    try:
        with pytest.raises(LinkError, match=r"cannot bind: .*udpout: sends to it"):
            open_link(parse_link(f"udp:127.0.0.1:{taken.getsockname()[1]}"), 250, 191)
    finally:
        taken.close()
