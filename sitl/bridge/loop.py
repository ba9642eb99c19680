"""The SITL bridge: hosts N vehicles, each an ArduPlane in GUIDED, LOITER, CIRCLE or RTL,
and speaks MAVLink for all of them on one UDP port.

Vehicle i is MAVLink system i + 1, component 1 (MAV_COMP_ID_AUTOPILOT1). Every guidance
tick k, at simulation time t_k = k / guidance_hz, the bridge

1. sends the telemetry due at t_k for every system, batched into few datagrams, and in
   lockstep, last, a ``TIMESYNC(tc1=0, ts1=t_k ns)`` from (LOCKSTEP_SYSTEM_ID,
   LOCKSTEP_COMPONENT_ID) = (1, 25): the lockstep tick, which no autopilot sends (its
   own TIMESYNC requests come from component 1);
2. shows the tick to its observers (states at t_k, modes, failsafe flags), while the
   client works on its answer;
3. lets its clock (:mod:`sitl.bridge.clock`) serve incoming datagrams
   (:mod:`sitl.bridge.inbound` acts on each message at once): in lockstep until the
   client's ``TIMESYNC(tc1=ts1=t_k ns)`` answer or a timeout, in real time until the wall
   clock reaches t_{k+1} / speedup;
4. has every autopilot turn its mode and targets into the tick's command
   (:mod:`sitl.arduplane.autopilot`), and notes who flies on its own
   (:mod:`sitl.arduplane.failsafe`);
5. advances every vehicle to t_{k+1}.

After the last tick it sends a last telemetry burst (t = duration) without TIMESYNC and
with a ``mission end`` STATUSTEXT, shows that final state to the observers, and writes
its records (:mod:`sitl.records.records`). With an end mode (the mission's on_end,
``BridgeConfig.end_mode``) the tick at t = duration is shown to the observers as that final
state, and the bridge flies on, tick by tick as before, while the guidance switches every
aircraft to the end mode: until, after a burst, every aircraft is in it (its HEARTBEAT,
sent at once on the change, was in that burst or an earlier one), or for end_window_s at
most. Those ticks are not shown to the observers (the truth record ends at duration, as
without an end mode), no faults start or end in them, and the failsafe is not counted;
the ``mission end`` burst follows them. A TIMESYNC request (tc1 = 0) from anyone else is
answered from system 1's autopilot with tc1 = the simulation time in ns
(``GCS_MAVLINK::handle_timesync``). docs/mavlink.md is the contract.

With a lossy or late link, or a fault that blocks one, every packet a system sends and
every message addressed to one passes through its radio (:mod:`sitl.radio.radio`);
held uplink messages are acted on just before the command step (4) of the tick they are
due at. The lockstep TIMESYNC and its answer, and the last burst, bypass the radios.
Faults (:mod:`sitl.bridge.faults`) start and end at the start of a tick, before its burst.
docs/links-and-faults.md says more.
With a signing key (docs/security.md) every packet sent is signed and every datagram
received passes :class:`~sitl.bridge.sealing.Sealing` first: only signed, verified
packets are acted on (TIMESYNC answers included); the rest are counted in ``ignored``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import replace

from aircraft import Vehicle, VehicleCommand
from contract import coordinated_turn_rate_rps
from contract.wire import (
    LOCKSTEP_COMPONENT_ID,
    LOCKSTEP_SYSTEM_ID,
    Address,
    Mode,
    Peer,
    UdpLink,
    batch_packets,
    decode_datagram,
    encoder,
    framer,
    mavlink,
    mode_named,
    pack,
)
from sitl.arduplane import Change, FailsafeMonitor, HostedSystem, clamp_text, resolve_rates_hz, statustext
from sitl.bridge.clock import Heard, Wait, tick_clock
from sitl.bridge.config import BridgeConfig, check_fleet
from sitl.bridge.control import ControlOwnership
from sitl.bridge.faults import BLOCKS, FaultSchedule, switch_mode
from sitl.bridge.inbound import Inbound, TickTime
from sitl.bridge.inbox import DatagramLink, Inbox, new_parser, parse_robustly
from sitl.bridge.observers import Observers, TickObserver
from sitl.bridge.reports import Reporter
from sitl.bridge.sealing import Sealing
from sitl.radio import Radio
from sitl.records import BridgeCounters, BridgeResult, RunRecords, tlog_timestamp_us

_TIMESYNC = framer("TIMESYNC")


def display_request(request: VehicleCommand) -> VehicleCommand:
    """``request`` as observers see it: a bank command with its coordinated turn rate."""
    if request.bank_rad is None:
        return request
    return replace(request, turn_rate_rps=coordinated_turn_rate_rps(request.airspeed_mps, request.bank_rad))


class Bridge:
    """Hosts ``vehicles`` (already built and trimmed) over MAVLink; see the module docstring.

    The socket is bound here, so :attr:`port` is known before :meth:`run`. The bridge
    never closes the vehicles; it closes its observers at the end of the run.
    signing_key: the 32-byte MAVLink signing key (None: nothing signed, nothing checked).
    link: the endpoint to speak through instead of a UDP socket on the config's bind address
    and outputs (an in-process run's memory pipe, :mod:`contract.wire.memory`); closed by the run.
    """

    def __init__(
        self, vehicles: Sequence[Vehicle], config: BridgeConfig, observers: Sequence[TickObserver] = (),
        signing_key: bytes | None = None, link: DatagramLink | None = None,
    ) -> None:
        check_fleet(vehicles, config)
        self.config = config
        rates_hz = resolve_rates_hz(config.telemetry_hz, dict(config.message_rates_hz))
        modes = [mode_named(m) for m in config.start_modes] or [Mode.LOITER] * len(vehicles)
        self._systems = [HostedSystem(i, v, config, rates_hz, modes[i]) for i, v in enumerate(vehicles)]
        self._observers = Observers(observers)
        self._reporter = Reporter(self._observers)
        self.events = self._reporter.events
        self.counters = BridgeCounters()
        names = [s.name for s in self._systems]
        self._faults = FaultSchedule(config.faults, names)
        radio_needed = not config.link.perfect_for(names) or any(f.kind in BLOCKS for f in config.faults)
        # no radio at all on a perfect link: the run's bytes stay those of a bridge without one
        self._radio = Radio(config.link, names, self._faults.blocked, self.counters.link) if radio_needed else None
        self._failsafe = FailsafeMonitor([not s.autopilot.commanded(0.0) for s in self._systems])
        self._control = ControlOwnership(self._failsafe.all_active)
        self._clock = tick_clock(
            config.clock, config.tick_s, config.speedup, config.lockstep_timeout_s, config.startup_timeout_s
        )
        self._lockstep = encoder(LOCKSTEP_SYSTEM_ID, LOCKSTEP_COMPONENT_ID)
        self._records: RunRecords | None = None
        self._tick = TickTime()
        self._last_burst: list[bytes] = []
        self._outbox: dict[Address, list[bytes]] = {}  # replies to a datagram, sent when it is handled
        self._stop = threading.Event()
        self._closed = False
        if link is None:
            link = UdpLink(config.bind_host, config.bind_port, config.outputs, peer_state=new_parser)
        self._link: DatagramLink = link
        self._inbox = Inbox(self._link, self._handle_datagram, self._stop)
        self._sealing = None if signing_key is None else Sealing(signing_key, self._tick, self._reporter)
        self._inbound = Inbound(
            self._systems, self.counters, self._control, self._reporter, self._reply, self._stream_reply, self._tick
        )
        self.port: int = self._link.port

    def stop(self) -> None:
        """Ask :meth:`run` (in another thread) to finish after the current tick."""
        self._stop.set()

    # ---- the run -------------------------------------------------------------------

    def run(self) -> BridgeResult:
        """Fly until duration_s (or stop()); closes the socket and writes the records."""
        if self._closed:
            raise RuntimeError("a bridge runs once")
        config = self.config
        if config.out_dir is not None:
            self._records = RunRecords(config.out_dir, [s.name for s in self._systems], config.n_ticks)
            for system, tlog in zip(self._systems, self._records.tlogs, strict=True):
                system.tlog = tlog
            self._observers.watch(self._records.truth)
        wall_start_s = time.monotonic()
        self._clock.start(wall_start_s)
        end_ticks = 0
        try:
            ticks = self._fly_ticks()
            past = config.end_mode is not None and ticks == config.n_ticks
            if past:
                end_ticks = self._fly_end(ticks)
            self._end(ticks + end_ticks, observe=not past)
        finally:
            wall_time_s = time.monotonic() - wall_start_s
            self._close()
        result = BridgeResult(
            sim_time_s=self._tick.time_s,
            wall_time_s=wall_time_s,
            ticks=ticks,
            counters=self.counters,
            failsafe_s={s.name: self._failsafe.seconds[s.index] for s in self._systems},
            failsafe_entries={s.name: self._failsafe.entries[s.index] for s in self._systems},
            events=list(self.events),
            final_modes={s.name: s.mode.name for s in self._systems},
            end_s=end_ticks / config.guidance_hz,
        )
        if self._records is not None:
            self._records.write_result(result)
        return result

    def _fly_ticks(self) -> int:
        """Every tick of the run, until stop(); returns how many were flown."""
        config = self.config
        clock = self._clock
        for k in range(config.n_ticks):
            if self._stop.is_set():
                return k
            self._begin_tick(k / config.guidance_hz)
            self._faults.step(self._tick.time_s, self._systems, self._switch_mode, self._reporter.record)
            self._send_burst(k, timesync=clock.sends_timesync)
            self._observe()  # after the burst: recorders work while the client computes
            self._waited(clock.serve(k, self._inbox))
            self._deliver_held()
            self._command()
            self._advance(config.tick_s)
        return config.n_ticks

    def _fly_end(self, ticks: int) -> int:
        """The ticks flown past the mission, from tick ``ticks`` (t = duration, shown to the
        observers as the final state), for the guidance's switch to the end mode; returns
        how many were flown to the end (module docstring)."""
        config = self.config
        end_mode = mode_named(config.end_mode) if config.end_mode is not None else None
        window = int(round(config.end_window_s * config.guidance_hz))
        for j in range(window):
            if self._stop.is_set():
                return j
            k = ticks + j
            self._begin_tick(k / config.guidance_hz)
            self._send_burst(k, timesync=self._clock.sends_timesync)
            if j == 0:
                self._observe()
            if all(s.mode is end_mode for s in self._systems):
                return j  # this burst carried what shows it
            self._waited(self._clock.serve(k, self._inbox))
            self._deliver_held()
            self._command(failsafe=False)
            self._advance(config.tick_s, failsafe=False)
        return window

    def _end(self, ticks: int, observe: bool = True) -> None:
        """The last burst, at the time reached after ``ticks`` ticks; shown to the observers
        unless the end's first tick already was (``observe`` False)."""
        self._begin_tick(ticks / self.config.guidance_hz)
        for system in self._systems:
            system.pending.append(statustext(mavlink.MAV_SEVERITY_INFO, "mission end"))
        self._send_burst(ticks, timesync=False, on_air=False)  # so a client hears the end
        if observe:
            self._observe()
        self._reporter.record(self._tick.time_s, None, "mission_end", f"mission end at {self._tick.time_s:.3f} s")

    def _close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.counters.datagrams_sent = self._link.datagrams_sent
        self.counters.send_errors = self._link.send_errors
        if self._radio is not None:
            self.counters.link_in_flight_at_end = self._radio.in_flight
        if self._sealing is not None:
            self._sealing.count(self.counters)
        self._link.close()
        if self._records is not None:
            self._records.close()
        self._observers.close()

    def close(self) -> None:
        """Release the socket of a bridge that will not run."""
        self._close()

    def _begin_tick(self, time_s: float) -> None:
        tick = self._tick
        tick.time_s = time_s
        tick.tick_ns = int(round(time_s * 1e9))
        tick.stamp_us = tlog_timestamp_us(self.config.start_unix_s, time_s)

    def _observe(self) -> None:
        time_s = self._tick.time_s
        systems = self._systems
        if self._observers.wants_commands:
            self._observers.on_commands(time_s, tuple(display_request(s.request) for s in systems))
        if self._observers.wants_modes:
            self._observers.on_modes(time_s, tuple(int(s.mode) for s in systems))
        # observers may keep the tuples; the flags list changes every tick
        self._observers.on_tick(time_s, tuple(s.state for s in systems), tuple(self._failsafe.active))

    def _send_burst(self, tick: int, timesync: bool, on_air: bool = True) -> None:
        """Held packets now due, then the tick's telemetry of every system and its pending
        texts through its radio (``on_air``), then the TIMESYNC."""
        packets: list[bytes] = self._released()
        by_type = self.counters.telemetry_sent_by_type
        time_s, stamp_us = self._tick.time_s, self._tick.stamp_us
        for system in self._systems:
            due = system.schedule.due(tick)
            own = system.packets(due, time_s)
            for name in due:
                by_type[name] = by_type.get(name, 0) + 1
            self.counters.telemetry_sent += len(own)
            if system.tlog is not None:
                system.tlog.write_many(stamp_us, own)
            if system.pending:
                own.extend(self._packed(system, m) for m in system.pending)
                system.pending.clear()
            packets.extend(self._on_air(system, own) if on_air else own)
        if timesync:
            # Last of the burst: a client answers once it has the whole tick.
            tick_packet = _TIMESYNC.frame(self._lockstep, 0, self._tick.tick_ns)
            packets.append(self._record(self._systems[LOCKSTEP_SYSTEM_ID - 1], "TIMESYNC", tick_packet))
        self._last_burst = batch_packets(packets if self._sealing is None else self._sealing.sealed(packets))
        self._link.send(self._last_burst)

    def _packed(self, system: HostedSystem, message: mavlink.MAVLink_message) -> bytes:
        """Pack a message that is not a telemetry stream, count it and log it."""
        return self._record(system, message.get_type(), pack(system.mav, message))

    def _record(self, system: HostedSystem, kind: str, packet: bytes) -> bytes:
        by_type = self.counters.telemetry_sent_by_type
        by_type[kind] = by_type.get(kind, 0) + 1
        self.counters.telemetry_sent += 1
        if system.tlog is not None:
            system.tlog.write(self._tick.stamp_us, packet)
        return packet

    def _reply(self, system: HostedSystem, messages: Sequence[mavlink.MAVLink_message], address: Address) -> None:
        packets = [self._packed(system, m) for m in messages]
        self._outbox.setdefault(address, []).extend(self._on_air(system, packets, address))

    def _stream_reply(self, system: HostedSystem, names: Sequence[str], address: Address) -> None:
        packets = [self._record(system, name, p)
                   for name, p in zip(names, system.packets(list(names), self._tick.time_s), strict=True)]
        self._outbox.setdefault(address, []).extend(self._on_air(system, packets, address))

    # ---- the radio and the faults ----------------------------------------------------

    def _on_air(self, system: HostedSystem, packets: list[bytes], address: Address | None = None) -> list[bytes]:
        """Of ``system``'s packets to ``address`` (None: every peer), those its radio sends now."""
        radio = self._radio
        if radio is None:
            return packets
        return [p for p in packets if radio.send(system.index, self._tick.time_s, p, address)]

    def _released(self) -> list[bytes]:
        """Held downlink packets due now for every peer; those due for one peer are sent to it."""
        if self._radio is None:
            return []
        everyone: list[bytes] = []
        for address, packet in self._radio.due_packets(self._tick.time_s):
            (everyone if address is None else self._outbox.setdefault(address, [])).append(packet)
        self._flush_replies()
        return everyone

    def _deliver_held(self) -> None:
        """Uplink messages due by this tick's command step, in due order."""
        if self._radio is None:
            return
        for message, address in self._radio.due_messages(self._tick.time_s):
            self._inbound.handle(message, address)
        if self._outbox:
            self._flush_replies()

    def _switch_mode(self, system: HostedSystem, name: str) -> None:
        switch_mode(system, name, self._tick.time_s, self.counters, self._reporter)

    def _flush_replies(self) -> None:
        """Send what answers the datagram just handled, a datagram or few per peer."""
        for address, packets in self._outbox.items():
            sealed = packets if self._sealing is None else self._sealing.sealed(packets)
            self._link.send(batch_packets(sealed), to=[address])
        self._outbox.clear()

    def _waited(self, wait: Wait) -> None:
        """Count and report how the clock's wait went."""
        if wait.unwaited:
            self.counters.lockstep_unwaited += 1
        if wait.missed is not None:
            self.counters.lockstep_timeouts += 1
            self._reporter.report(self._tick.time_s, None, wait.missed.value,
                                  f"no lockstep answer within {wait.timeout_s:g} s wall", rate_limited=True)

    def _command(self, failsafe: bool = True) -> None:
        """Every autopilot's command for the tick; who flies a forced attitude now (not
        counted with ``failsafe`` False: the ticks past the mission)."""
        time_s, tick_s = self._tick.time_s, self.config.tick_s
        for system in self._systems:
            flown = system.fly(time_s, tick_s)
            if flown.clamped:
                self._reporter.report(time_s, system, "clamp", clamp_text(system.request, flown),
                                      rate_limited=True, statustext=False)
        if not failsafe:
            return
        changes = self._failsafe.update([s.autopilot.commanded(time_s) for s in self._systems])
        for index, change in changes:
            system = self._systems[index]
            if change is Change.ENTERED:
                text = f"no attitude target for GUIDED_TIMEOUT: {system.mode.name} flies on its own"
            else:
                text = "attitude targets flown again"
            self._reporter.record(time_s, system, change.value, text)

    def _advance(self, tick_s: float, failsafe: bool = True) -> None:
        for system in self._systems:
            system.advance(tick_s)
        if failsafe:
            self._failsafe.advanced(tick_s)

    # ---- incoming ------------------------------------------------------------------

    def _handle_datagram(self, data: bytes, peer: Peer) -> Heard:
        """Handle every message of one datagram; what it held for the clock."""
        self.counters.datagrams_received += 1
        if self._sealing is not None:
            data = self._sealing.verified(data, peer.address)
            if not data:  # nothing signed and verified in it: nothing acted on, and no telemetry for a stranger
                if peer.datagrams == 1:
                    self._link.forget(peer.address)
                return Heard.NOTHING
        if peer.datagrams == 1:
            # A peer that just spoke missed this tick's burst (and its TIMESYNC): send it now,
            # so a client may start after the bridge, or join a run.
            self._link.send(self._last_burst, to=[peer.address])
        messages = decode_datagram(data)
        if messages is None:  # not plain MAVLink 2 frames without strings
            messages = parse_robustly(data, peer, self.counters)
        heard = Heard.NOTHING
        for message in messages:
            if message.get_type() == "TIMESYNC":
                heard = max(heard, self._on_timesync(message, peer.address))
            elif self._radio is None:
                self._inbound.handle(message, peer.address)
            else:
                for heard_now in self._radio.receive(message, peer.address, self._tick.time_s, len(self._systems)):
                    self._inbound.handle(heard_now, peer.address)
        if self._outbox:
            self._flush_replies()
        return heard

    def _on_timesync(self, message: mavlink.MAVLink_message, address: Address) -> Heard:
        tick_ns = self._tick.tick_ns
        if message.tc1 == tick_ns and message.ts1 == tick_ns and self._control.may_clock(address):
            self._control.claim_clock(address)  # the clock, not control: no aircraft is steered by it
            self.counters.lockstep_answers += 1
            return Heard.ANSWER
        if message.tc1 != 0 and message.tc1 == message.ts1 and self._control.clock == address:
            return Heard.LATE_ANSWER  # the client is alive: wait for it again from the next tick
        if message.tc1 == 0:  # a time-sync request: answered as ArduPilot does, with our clock
            self._reply(self._systems[0], [mavlink.MAVLink_timesync_message(max(1, tick_ns), message.ts1)], address)
        return Heard.NOTHING

