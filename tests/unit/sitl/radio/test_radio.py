"""The radio (sitl/radio/radio.py, docs/links-and-faults.md): how its settings resolve,
its seeded draws, and what a bridge's client hears through it: losses at the rate asked
for, delays of exactly the quantised number of ticks, reordering by jitter, the same
bytes from the same seed, and no change at all on a perfect link."""

import math

import numpy as np
import pytest
from scripted import change_speed, fly_scripted, roll_target

from aircraft import Unicycle
from contract import Direction, LinkLayer, LinkModel, LinkQuality, LinkSettings, envelope_for, parse_link_text
from contract.wire import LOCKSTEP_COMPONENT_ID, LOCKSTEP_SYSTEM_ID, mavlink
from sitl.bridge import BridgeConfig
from sitl.radio import LinkCounts, Radio, Verdict
from sitl.records import ARRAY_FIELDS, load_truth

C172 = envelope_for("c172p")
HZ = 20.0
TICK_S = 1.0 / HZ


def never_blocked(index, direction, time_s):
    return False


def fleet(n=2):
    return [Unicycle(f"u{i}", -40.0 * i, 25.0 * i, 0.1, 40.0, 300.0, C172, 1 / 120) for i in range(n)]


def config(tmp_path=None, duration_s=3.0, **kwargs):
    settings = {"guidance_hz": HZ, "telemetry_hz": HZ, "bind_port": 0, "startup_timeout_s": 10.0,
                "lockstep_timeout_s": 10.0, "start_modes": ("GUIDED",) * 2, "out_dir": tmp_path, **kwargs}
    return BridgeConfig(duration_s=duration_s, **settings)


def uniform(loss=None, latency_s=None, jitter_s=None, seed=1, **layers):
    return LinkModel(LinkLayer(LinkSettings(loss, latency_s, jitter_s), **layers), seed=seed)


def steer(time_s, view):
    return [roll_target(s, 0.2 * math.sin(0.5 * time_s)) for s in (1, 2)]


def bursts(client):
    """Per lockstep tick k, the messages heard after the TIMESYNC of tick k - 1 up to the
    TIMESYNC of tick k: the burst of tick k (and any reply sent after tick k - 1's answer)."""
    out, current = [], []
    for message in client.messages:
        if (message.get_type() == "TIMESYNC" and message.tc1 == 0
                and (message.get_srcSystem(), message.get_srcComponent()) == (LOCKSTEP_SYSTEM_ID,
                                                                              LOCKSTEP_COMPONENT_ID)):
            out.append(current)
            current = []
        else:
            current.append(message)
    return out


# ---- settings ----------------------------------------------------------------------


def test_layers_resolve_from_the_base_up_to_the_vehicles_direction():
    model = LinkModel(
        LinkLayer(LinkSettings(0.1, 0.2, 0.05), uplink=LinkSettings(latency_s=0.3)),
        vehicles=(("b", LinkLayer(LinkSettings(loss=0.4), downlink=LinkSettings(jitter_s=0.0))),),
    )
    assert model.quality("a", Direction.UPLINK) == LinkQuality(0.1, 0.3, 0.05)
    assert model.quality("a", Direction.DOWNLINK) == LinkQuality(0.1, 0.2, 0.05)
    assert model.quality("b", Direction.UPLINK) == LinkQuality(0.4, 0.3, 0.05)
    assert model.quality("b", Direction.DOWNLINK) == LinkQuality(0.4, 0.2, 0.0)
    assert LinkModel().perfect_for(["a", "b"]) and not model.perfect_for(["a"])


def test_the_command_line_replaces_the_base_values_only():
    model = LinkModel(LinkLayer(LinkSettings(0.1, 0.2), uplink=LinkSettings(loss=0.0)), seed=3)
    settings, seed = parse_link_text("loss=0.2,latency_s=0.5")
    changed = model.with_base(settings, seed)
    assert changed.quality("a", Direction.DOWNLINK) == LinkQuality(0.2, 0.5, 0.0)
    assert changed.quality("a", Direction.UPLINK) == LinkQuality(0.0, 0.5, 0.0)  # the mission's override stays
    assert changed.seed == 3
    assert model.with_base(*parse_link_text("jitter_s=0.1,seed=9")).seed == 9


@pytest.mark.parametrize("text", ["loss", "loss=0.2,loss=0.3", "delay=1", "loss=x", "seed=1.5", "seed=-1",
                                  "loss=1.5", "latency_s=-0.1", "jitter_s=nan", ""])
def test_bad_link_text_is_refused_with_what_was_expected(text):
    with pytest.raises(ValueError, match=r"expected|must be"):
        parse_link_text(text)


@pytest.mark.parametrize(("kwargs", "match"), [({"loss": 1.01}, "loss must be in"), ({"loss": -0.1}, "loss"),
                                               ({"latency_s": -1.0}, "latency_s must be >= 0"),
                                               ({"jitter_s": math.inf}, "finite"), ({"loss": True}, "finite")])
def test_link_settings_refuse_out_of_range_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LinkSettings(**kwargs)


# ---- draws -------------------------------------------------------------------------


def test_the_loss_fraction_matches_the_probability():
    n, loss = 20_000, 0.2
    radio = Radio(uniform(loss), ["a"], never_blocked, LinkCounts())
    lost = sum(radio.judge(0, Direction.DOWNLINK, 0.0)[0] is Verdict.LOST for _ in range(n))
    # binomial: mean n p, standard deviation sqrt(n p (1 - p)) = 57; 5 sigma is met by any honest draw
    assert abs(lost - n * loss) < 5 * math.sqrt(n * loss * (1 - loss))
    assert radio.counts.totals["downlink"] == {"packets": n, "lost": lost, "blocked": 0, "delayed": 0}


def test_each_vehicle_and_direction_draws_its_own_stream():
    def verdicts(names, index, direction):
        radio = Radio(uniform(0.5), names, never_blocked, LinkCounts())
        return [radio.judge(index, direction, 0.0)[0] for _ in range(200)]

    alone = verdicts(["a"], 0, Direction.UPLINK)
    assert verdicts(["a", "b"], 0, Direction.UPLINK) == alone  # adding a vehicle changes nothing of a's
    assert verdicts(["b", "a"], 1, Direction.UPLINK) == alone  # nor does its system id
    assert verdicts(["a"], 0, Direction.DOWNLINK) != alone
    assert verdicts(["b"], 0, Direction.UPLINK) != alone


def test_jitter_reorders_packets_and_delays_stay_within_latency_plus_jitter():
    radio = Radio(uniform(latency_s=0.1, jitter_s=0.3), ["a"], never_blocked, LinkCounts())
    for k in range(40):
        assert not radio.send(0, k * TICK_S, bytes([k]))
    out = [packet[0] for _, packet in radio.due_packets(10.0)]
    assert sorted(out) == list(range(40)) and out != sorted(out)
    radio = Radio(uniform(latency_s=0.1, jitter_s=0.3), ["a"], never_blocked, LinkCounts())
    dues = [radio.judge(0, Direction.DOWNLINK, 1.0)[1] for _ in range(500)]
    assert min(dues) >= 1.1 and max(dues) <= 1.4 and max(dues) - min(dues) > 0.25


def test_a_message_to_every_system_is_heard_by_each_radio_on_its_own():
    model = LinkModel(vehicles=(("b", LinkLayer(LinkSettings(latency_s=0.1))),))
    radio = Radio(model, ["a", "b"], never_blocked, LinkCounts())
    message = change_speed(0, 35.0)  # target_system 0: every system
    now = radio.receive(message, ("127.0.0.1", 1), 1.0, hosted=2)
    assert [m.target_system for m in now] == [1]
    assert radio.due_messages(1.05) == []
    (held, address), = radio.due_messages(1.1)
    assert held.target_system == 2 and address == ("127.0.0.1", 1)
    assert held.get_msgbuf() == message.get_msgbuf()  # the bytes as received
    heartbeat = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
    assert radio.receive(heartbeat, None, 1.0, hosted=2) == [heartbeat]  # names no system: not modelled


# ---- through a bridge --------------------------------------------------------------


@pytest.mark.sitl
@pytest.mark.parametrize(("latency_s", "ticks"), [(0.2, 4), (0.17, 4), (0.05, 1)])
def test_downlink_latency_delays_telemetry_by_the_quantised_ticks(latency_s, ticks):
    link = uniform(latency_s=latency_s, uplink=LinkSettings(latency_s=0.0))
    result, client = fly_scripted(fleet(), config(duration_s=2.0, link=link), steer)
    heard = bursts(client)
    for k, burst in enumerate(heard):
        stamps = [m.time_boot_ms for m in burst if m.get_type() == "LOCAL_POSITION_NED" and m.get_srcSystem() == 1]
        # ceil(latency / tick) ticks late: the first burst at or after t + latency
        assert stamps == ([] if k < ticks else [round((k - ticks) * TICK_S * 1000)]), k
    assert result.counters.link.totals["downlink"]["delayed"] > 0
    assert result.counters.link.totals["uplink"]["delayed"] == 0


@pytest.mark.sitl
@pytest.mark.parametrize(("latency_s", "ticks"), [(0.0, 0), (0.12, 3), (0.3, 6)])
def test_uplink_latency_acts_on_a_command_at_the_quantised_tick(latency_s, ticks):
    sent_tick = 20

    def script(time_s, view):
        return [change_speed(1, 50.0)] if view.tick == sent_tick + 1 else []

    link = uniform(latency_s=latency_s, downlink=LinkSettings(latency_s=0.0))
    result, client = fly_scripted(fleet(), config(duration_s=2.0, link=link), script)
    heard = bursts(client)
    acked = [k for k, burst in enumerate(heard) if any(m.get_type() == "COMMAND_ACK" for m in burst)]
    # the answer to tick k comes before the burst of tick k + 1 (ScriptedClient counts ticks from 1)
    assert acked == [sent_tick + ticks + 1]
    assert result.counters.link.totals["uplink"]["delayed"] == (1 if ticks else 0)


@pytest.mark.sitl
def test_loss_drops_packets_both_ways_and_the_counters_say_how_many(tmp_path):
    result, client = fly_scripted(fleet(), config(duration_s=5.0, link=uniform(0.3), out_dir=tmp_path), steer)
    counts = result.counters.link
    down, up = counts.totals["downlink"], counts.totals["uplink"]
    for direction in (down, up):
        n = direction["packets"]
        assert abs(direction["lost"] - 0.3 * n) < 5 * math.sqrt(n * 0.3 * 0.7)
    assert up["packets"] == 2 * 100  # every tick's roll target to each of the two systems
    assert result.counters.attitude_targets_received == up["packets"] - up["lost"]
    assert counts.by_vehicle["u0"]["uplink"]["lost"] + counts.by_vehicle["u1"]["uplink"]["lost"] == up["lost"]
    lockstep = [i for i, m in enumerate(client.messages)
                if (m.get_srcSystem(), m.get_srcComponent()) == (LOCKSTEP_SYSTEM_ID, LOCKSTEP_COMPONENT_ID)]
    through_radio = client.messages[:lockstep[-1]]  # the last burst, after the last tick, bypasses it
    assert sum(m.get_srcComponent() == 1 for m in through_radio) == down["packets"] - down["lost"]


@pytest.mark.sitl
def test_the_same_seed_gives_the_same_bytes_and_another_seed_others(tmp_path):
    def heard(seed, name):
        link = uniform(0.2, 0.1, 0.2, seed=seed)
        _, client = fly_scripted(fleet(), config(tmp_path / name, duration_s=3.0, link=link), steer)
        return [bytes(m.get_msgbuf()) for m in client.messages], load_truth(tmp_path / name / "truth.npz")

    (a, truth_a), (b, truth_b), (c, _) = heard(5, "a"), heard(5, "b"), heard(6, "c")
    assert a == b and a != c
    for name in ARRAY_FIELDS:
        assert np.array_equal(getattr(truth_a, name), getattr(truth_b, name), equal_nan=True), name


@pytest.mark.sitl
def test_a_perfect_link_changes_nothing(tmp_path):
    def heard(link, name):
        result, client = fly_scripted(fleet(), config(tmp_path / name, link=link), steer)
        return result, [bytes(m.get_msgbuf()) for m in client.messages]

    (_, a), (seeded, b) = heard(LinkModel(), "plain"), heard(LinkModel(seed=77), "seeded")
    assert a == b
    assert seeded.counters.link.by_vehicle == {}  # nothing went through a radio
    for vehicle in ("u0", "u1"):
        assert (tmp_path / "plain" / f"{vehicle}.tlog").read_bytes() == \
            (tmp_path / "seeded" / f"{vehicle}.tlog").read_bytes()


@pytest.mark.sitl
@pytest.mark.parametrize(("latency_s", "ticks"), [(0.1, 2), (0.25, 5)])
def test_a_reply_is_late_like_the_telemetry(latency_s, ticks):
    sent_tick = 20

    def script(time_s, view):
        return [change_speed(1, 50.0)] if view.tick == sent_tick + 1 else []

    link = uniform(latency_s=latency_s, uplink=LinkSettings(latency_s=0.0))
    _, client = fly_scripted(fleet(), config(duration_s=2.0, link=link), script)
    acked = [k for k, burst in enumerate(bursts(client)) if any(m.get_type() == "COMMAND_ACK" for m in burst)]
    # handled at tick 20, so sent at once it would come before the burst of tick 21; late, it goes
    # to its sender with the burst of the first tick at or after t + latency
    assert acked == [sent_tick + ticks]


@pytest.mark.sitl
def test_jitter_reorders_what_the_client_hears():
    link = uniform(latency_s=0.05, jitter_s=0.3)
    _, client = fly_scripted(fleet(), config(duration_s=3.0, link=link), steer)
    stamps = [m.time_boot_ms for m in client.messages
              if m.get_type() == "LOCAL_POSITION_NED" and m.get_srcSystem() == 1]
    assert stamps != sorted(stamps)
    assert len(set(stamps)) == len(stamps)  # each heard once
    # all sent by 3 s - (latency + jitter) arrived before the run ended at 3 s
    assert set(range(0, 2650 + 1, 50)) <= set(stamps)
