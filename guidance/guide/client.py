"""The guidance process: a MAVLink client with one agent per follower.

For each aircraft it runs a session with the autopilot (:mod:`guidance.guide.autopilot`:
heartbeat, parameters, streams, GUIDED), reads its LOCAL_POSITION_NED, ATTITUDE, VFR_HUD
and WIND (:mod:`guidance.guide.telemetry`: the wind, from WIND or estimated, and the air-relative
track it gives as the unicycle's heading), computes (v, omega) for every follower from its
own and its parent's telemetry only (Theorem 2 is distributed), flies the root from the
mission's profile (or integrates a virtual root), and sends what the autopilot accepts
(:mod:`guidance.guide.commands`, :mod:`guidance.dialects.arduplane`): a roll-only SET_ATTITUDE_TARGET
every tick, GUIDED_CHANGE_SPEED and GUIDED_CHANGE_ALTITUDE when they change.

Clock. A TIMESYNC with tc1 = 0 from the simulator's lockstep clock (LOCKSTEP_SYSTEM_ID,
LOCKSTEP_COMPONENT_ID) is a tick: the guidance answers TIMESYNC(tc1 = ts1 = tick) after
that tick's messages, handshake included, so a lockstep run repeats bit for bit. A
TIMESYNC from anything else (an autopilot's own request) is not a tick. An endpoint that
sends no ticks within a second of first contact is flown on the guidance's own clock, at
guidance_hz (times the mission's speed-up for a sped-up real-time simulator).
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from contract import LOCKSTEP_SPIN_S, Clock, LocalFrame, coordinated_turn_rate_rps, tick_count
from contract.wire import LOCKSTEP_COMPONENT_ID, LOCKSTEP_SYSTEM_ID, GuidanceEnd, batch_packets, framer, mavlink
from guidance.guide.autopilot import AutopilotSession, HandshakeError, Phase, Timing
from guidance.guide.commands import AircraftOutput, AirspeedRule
from guidance.guide.ending import AircraftEnd, EndOutcome, EndReason, EndResult
from guidance.guide.flown import FlownAircraft, GuideClock
from guidance.guide.latency import LatencyCompensation
from guidance.guide.links import ConnectPlan, FastUdpLink, PymavlinkLink, open_link, plan_connections, wait_any
from guidance.guide.recorder import GuideRecorder, GuideResult, tally
from guidance.guide.telemetry import OPTIONAL_STREAMS, STREAMS, WIND_FRESH_S, AircraftTelemetry
from guidance.guide.watch import FormationWatch
from guidance.law import FormationController, GuidanceCommand, Motion, RootHeadingHold, VirtualLeader
from guidance.mission import UNICYCLE, Mission
from guidance.motion import WindSource, mean_wind

__all__ = ["GUIDANCE_COMPONENT_ID", "GUIDANCE_SYSTEM_ID", "GuidanceClient", "GuideRecorder", "GuideResult"]

GUIDANCE_SYSTEM_ID = 250
GUIDANCE_COMPONENT_ID = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER
#: Wall seconds after first contact within which a lockstep tick must come, else the own clock runs.
LOCKSTEP_PROBE_S = 1.0
_TIMESYNC = framer("TIMESYNC")
_HEARTBEAT = framer("HEARTBEAT")
_ID_TIMESYNC = mavlink.MAVLINK_MSG_ID_TIMESYNC
_ID_STATUSTEXT = mavlink.MAVLINK_MSG_ID_STATUSTEXT
_ID_LOCAL = mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED
_ID_ORIGIN = mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN
#: What the guidance decodes; the rest of each datagram is stepped over undecoded.
_WANTED = frozenset((
    *STREAMS, *OPTIONAL_STREAMS, _ID_TIMESYNC, _ID_STATUSTEXT, mavlink.MAVLINK_MSG_ID_HEARTBEAT,
    mavlink.MAVLINK_MSG_ID_PARAM_VALUE, mavlink.MAVLINK_MSG_ID_COMMAND_ACK, _ID_ORIGIN,
))
_Link = FastUdpLink | PymavlinkLink | GuidanceEnd


class GuidanceClient:
    """Flies ``mission`` through the links ``connect`` names: a :class:`ConnectPlan`, one
    connection string for every aircraft, or ``--connect`` values (``NAME=URL`` for one).
    wind_source: where each aircraft's wind comes from (:class:`WindSource`). links: links
    already open, one per link of the plan, to fly through instead of opening the plan's
    (an in-process run's memory pipe, :mod:`contract.wire.memory`); closed by the client."""

    def __init__(
        self,
        mission: Mission,
        connect: ConnectPlan | str | Sequence[str],
        out_dir: Path | None = None,
        idle_timeout_s: float = 10.0,
        airspeed_rule: AirspeedRule | None = None,
        timing: Timing | None = None,
        wind_source: WindSource = WindSource.AUTO,
        links: Sequence[_Link] | None = None,
    ) -> None:
        self.mission = mission
        names = [v.name for v in mission.vehicles]
        if isinstance(connect, ConnectPlan):
            self.plan = connect
        else:
            self.plan = plan_connections([connect] if isinstance(connect, str) else list(connect), names)
        self._out_dir = out_dir
        self._idle_timeout_s = idle_timeout_s
        self._rule = airspeed_rule or AirspeedRule()
        timing = timing or Timing()
        self._mission_ticks = tick_count(mission.duration_s, mission.rates.guidance_hz)
        self._controller = FormationController(mission.formation)
        self._latency = LatencyCompensation()
        self._root = mission.tree.root.name
        self._root_hold = RootHeadingHold(mission.formation.profile, mission.formation.gains)
        self._leader = (VirtualLeader(mission.formation.profile, mission.virtual_root, mission.leader_frame)
                        if mission.virtual_root else None)
        self._mav = mavlink.MAVLink(None, srcSystem=GUIDANCE_SYSTEM_ID, srcComponent=GUIDANCE_COMPONENT_ID)
        rates = dict.fromkeys(STREAMS, mission.rates.telemetry_hz)
        optional = dict.fromkeys(OPTIONAL_STREAMS, mission.rates.telemetry_hz)
        fresh_s = max(WIND_FRESH_S, 3.0 / mission.rates.telemetry_hz)  # a few missed WINDs are not stale
        frame = LocalFrame(*mission.home)  # the one frame every aircraft is placed in
        self._aircraft = {
            name: FlownAircraft(name, self.plan.link_of[name],
                            AutopilotSession(name, mission.system_id(name), self._mav, rates, timing, optional),
                            AircraftTelemetry(source=wind_source, wind_fresh_s=fresh_s, frame=frame))
            for name in names
        }
        self._by_system = {(a.link, a.session.system_id): a for a in self._aircraft.values()}
        self._recorder = GuideRecorder(mission)
        self._watch = FormationWatch(mission)
        self.result = GuideResult()
        self._links: list[_Link] = list(links or ())
        for spec in () if links is not None else self.plan.links:
            try:
                self._links.append(open_link(spec, GUIDANCE_SYSTEM_ID, GUIDANCE_COMPONENT_ID))
            except BaseException:
                self.close()
                raise
        self._time_s = 0.0
        self._last_tick_s = -math.inf
        self._last_heartbeat_sim_s = -math.inf
        self._clock: GuideClock | None = None
        self._first_contact_wall: float | None = None
        self._strangers: dict[int, set[int]] = defaultdict(set)  # per link: autopilots heard that are not ours
        # per aircraft sent a setpoint last tick: the (v, omega) it is flying toward. An ideal
        # vehicle (a unicycle) has no inner loop: what it flies is what is measured, exactly.
        self._flying: dict[str, tuple[float, float]] = {}
        self._ideal = {v.name for v in mission.vehicles if v.aircraft == UNICYCLE}
        # Flown for turbulence (the gusts from the nose), the law's airspeed rate is the gusts',
        # not the orbit's: a slew one refresh ahead along it put circle_turbulence_c172p's
        # wingman 4.5 m RMS off instead of 2.6 m. Its airspeeds go out at once, as before slews.
        self._gusts = wind_source is WindSource.GUSTS
        self._stop_reason: str | None = None  # why the guidance was asked to stop (a signal's name)
        self._pending_tick: tuple[int, int] | None = None  # the lockstep tick the end starts with
        self._ends: dict[str, AircraftEnd] = {}  # per aircraft being switched to the end mode

    def request_stop(self, why: str) -> None:
        """Ask :meth:`run` to end the flight now (from a signal handler): every aircraft it
        holds is switched to the end mode first. ``why`` says what asked (e.g. SIGTERM)."""
        self._stop_reason = why

    @property
    def stop_requested(self) -> bool:
        """Whether :meth:`request_stop` has been called."""
        return self._stop_reason is not None
    @property
    def local_port(self) -> int | None:
        """The UDP port the first link receives on (None for a link that is not plain UDP)."""
        first = self._links[0] if self._links else None
        return first.local_port if isinstance(first, FastUdpLink) else None

    def close(self) -> None:
        """Close every link."""
        for link in self._links:
            link.close()

    # --- wire ------------------------------------------------------------------------------

    def _heartbeat(self) -> bytes:
        return _HEARTBEAT.frame(
            self._mav, 0, mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0,
            mavlink.MAV_STATE_ACTIVE, 3,
        )

    def _send(self, link: int, packets: list[bytes]) -> None:
        for datagram in batch_packets(packets):
            self._links[link].send(datagram)

    def _send_heartbeats(self) -> None:
        for link in range(len(self._links)):
            self._send(link, [self._heartbeat()])

    def _sim_heartbeat(self, time_s: float) -> list[bytes]:
        """A HEARTBEAT once a second of mission time, else nothing. In lockstep it goes with
        the ticks: it shares the commands' sequence numbers, so one on the wall clock would
        make the commands (and the tlogs) depend on the machine's speed."""
        if time_s - self._last_heartbeat_sim_s < 1.0 - 1e-9:
            return []
        self._last_heartbeat_sim_s = time_s
        return [self._heartbeat()]

    def _receive(self) -> tuple[int, int] | None:
        """Take in what every link has; returns (tick time ns, link) of a lockstep tick, if one came."""
        tick = None
        for index, link in enumerate(self._links):
            messages = link.receive(_WANTED)
            for message in messages:
                got = self._route(index, message)
                if got is not None:
                    tick = (got, index)
        self.result.datagrams_undecoded = sum(link.undecoded for link in self._links)
        self.result.note_signing_drops(self._links)
        return tick

    def _route(self, link: int, m: Any) -> int | None:
        """Hand one message to whoever reads it; returns the tick time (ns) of a lockstep tick."""
        msg_id = m.get_msgId()  # not m.id: STATUSTEXT has a field called id
        header = m._header
        if msg_id == _ID_TIMESYNC:
            if header.srcSystem == LOCKSTEP_SYSTEM_ID and header.srcComponent == LOCKSTEP_COMPONENT_ID:
                return int(m.ts1) if m.tc1 == 0 else None
            self.result.autopilot_timesync_requests += m.tc1 == 0  # an autopilot's own: never a tick
            return None
        aircraft = self._by_system.get((link, header.srcSystem))
        if aircraft is None:
            if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT and m.autopilot != mavlink.MAV_AUTOPILOT_INVALID:
                self._strangers[link].add(header.srcSystem)  # an autopilot no aircraft of ours is
            return None
        if self._first_contact_wall is None:
            self._first_contact_wall = time.perf_counter()
        if aircraft.telemetry.on_message(m, msg_id):
            self.result.telemetry_received += 1
            if msg_id == _ID_LOCAL:
                self._watch.heard(aircraft.name, m, self._time_s)
            if aircraft.session.phase is not Phase.CONFIGURE:
                return None
        if msg_id == _ID_STATUSTEXT and "mission end" in m.text:
            self.result.ended_by_bridge = True
        ack = aircraft.session.on_message(m, self._time_s)
        if msg_id == _ID_ORIGIN and aircraft.session.origin is not None:
            aircraft.telemetry.set_origin(aircraft.session.origin)
        if ack is not None and aircraft.output is not None:
            aircraft.output.on_ack(ack.command, ack.result == mavlink.MAV_RESULT_ACCEPTED)
        end = self._ends.get(aircraft.name)
        if end is not None:
            if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT and header.srcComponent == end.target.component:
                end.on_heartbeat(m.custom_mode, self._time_s)
            elif ack is not None and ack.result is not None and ack.command == mavlink.MAV_CMD_DO_SET_MODE:
                end.on_ack(ack.result, self._time_s)
        return None

    # --- guidance --------------------------------------------------------------------------

    def _step(self, time_s: float) -> dict[int, list[bytes]]:
        """Everything to send at ``time_s``, per link: the sessions' requests, then each
        commandable aircraft's setpoint. Raises HandshakeError for an aircraft that cannot fly."""
        self._time_s = time_s
        out: dict[int, list[bytes]] = defaultdict(list)
        for aircraft in self._aircraft.values():
            out[aircraft.link] += [p.data for p in self._session_step(aircraft, time_s)]
        motions: dict[str, Motion] = {}
        for name, aircraft in self._aircraft.items():
            motion = aircraft.telemetry.motion()
            if motion is not None:
                motions[name] = motion
        if self._leader is not None:
            wind = mean_wind(m.wind_ne_mps for m in motions.values())  # the flown aircraft's
            self._leader.advance_to(max(time_s, self._leader.time_s), wind)
            motions[self._root] = self._leader.motion()
        links = self._watch.step(time_s, {n: (a.session, a.telemetry) for n, a in self._aircraft.items()}, motions)
        motions = self._controller.given_motions(motions, self._flying, links)
        used = self._latency.motions_at_action(time_s, motions, self._controller, self._clock is GuideClock.LOCKSTEP,
                                               links)
        commands = self._controller.commands(time_s, used, links)
        self._watch.observe(commands, motions)
        root = self._aircraft.get(self._root)
        if root is not None and root.session.commandable and self._root in motions and self._root in commands \
                and commands[self._root].target is None:  # the root flying its profile, not following
            turn_rate = self._root_hold.turn_rate_rps(time_s, motions[self._root].heading_rad,
                                                       self._latency.ages.get(self._root, 0.0))
            commands[self._root] = replace(commands[self._root], turn_rate_rps=turn_rate)
        sent = self._send_commands(time_s, commands, out)
        observations = {name: a.telemetry.observation for name, a in self._aircraft.items() if name in motions}
        self._recorder.record(time_s, motions, commands, sent, self._leader, observations)
        self._recorder.record_links(time_s, links, self._watch.profile_leader, self._watch.reparenter.lost)
        self.result.ticks += 1
        self.result.sim_time_s = time_s
        self._last_tick_s = time_s
        return out

    def _send_commands(self, time_s: float, commands: dict[str, GuidanceCommand],
                       out: dict[int, list[bytes]]) -> dict[str, tuple[float, float, float]]:
        """Each commandable aircraft's setpoint into ``out``; returns per aircraft commanded
        the (bank rad, airspeed in force m/s, turn efficiency) sent. A lost one is not commanded."""
        sent: dict[str, tuple[float, float, float]] = {}
        self._flying = {}
        time_boot_ms = int(round(time_s * 1000))
        for name, command in commands.items():
            flown = self._aircraft.get(name)
            if flown is None or flown.output is None or not flown.session.commandable or self._watch.is_lost(name):
                continue
            sample = flown.telemetry.turn_sample()
            if sample is not None:
                flown.output.observe_turn(*sample)
            tick = flown.output.setpoint(time_s, command)
            held = flown.output.airspeed.target_mps(time_s)  # on its slew toward the last sent
            sent[name] = (tick.bank_rad, math.nan if held is None else held, flown.output.turn_efficiency.value)
            if name not in self._ideal:
                # it flies the airspeed in force and the turn of the bank sent (within the roll limit)
                flying_mps = command.airspeed_mps if held is None else held
                self._flying[name] = (flying_mps, flown.output.turn_efficiency.value
                                      * coordinated_turn_rate_rps(flying_mps, tick.bank_rad))
            session = flown.session
            assert session.dialect is not None
            packets = session.dialect.tick(self._mav, session.target, time_boot_ms, tick.setpoint)
            session.expect(packets, time_s)
            out[flown.link] += [p.data for p in packets]
        return sent

    def _session_step(self, aircraft: FlownAircraft, time_s: float) -> list[Any]:
        """One aircraft's handshake requests and expired acknowledgements at ``time_s``."""
        session = aircraft.session
        for lost in session.expire(time_s):
            if aircraft.output is not None:
                aircraft.output.on_ack(lost.command, False)
        try:
            packets = session.poll(time_s)
        except HandshakeError as err:
            heard = sorted(self._strangers[aircraft.link])
            if session.phase is Phase.HEARTBEAT and heard:
                raise HandshakeError(f"{err}; its link {self.plan.links[aircraft.link].shown} hears system(s) "
                                     f"{', '.join(map(str, heard))} instead (is SYSID_THISMAV "
                                     f"{session.system_id} on that aircraft?)") from None
            raise
        if session.commandable and aircraft.output is None:
            assert session.dialect is not None
            assert session.limits is not None
            # an ideal vehicle flies each airspeed at once: nothing to feed forward
            aircraft.output = AircraftOutput(session.dialect, session.limits, self._rule,
                                             slew=aircraft.name not in self._ideal and not self._gusts)
        if session.released is not None and aircraft.reported != session.released:
            aircraft.reported = session.released
            at_s, mode = session.released
            print(f"formation guide: {session.describe()} was switched to {mode} at {at_s:.2f} s by someone "
                  "else; not commanding it while it is out of the commanded mode", file=sys.stderr)
        return packets

    # --- the loop --------------------------------------------------------------------------

    def run(self) -> GuideResult:
        """Fly until the mission's duration, the bridge's end, a stop (:meth:`request_stop`,
        KeyboardInterrupt) or silence, then switch every aircraft it holds to the mission's
        end mode (:mod:`guidance.guide.ending`); raises HandshakeError (after the same end and
        writing guidance.json) for an aircraft that cannot be flown."""
        wall_start = time.perf_counter()
        try:
            try:
                reason = self._loop()
            except KeyboardInterrupt:
                self._stop_reason = self._stop_reason or "KeyboardInterrupt"
                reason = EndReason.SIGNAL
            except HandshakeError as err:
                self.result.error = str(err)
                self._finish(EndReason.ERROR)  # the others it holds are not left in GUIDED
                raise
            self._finish(reason)
        except Exception as err:
            self.result.error = self.result.error or str(err)
            raise
        finally:
            self.close()
            self.result.wall_time_s = time.perf_counter() - wall_start
            self._write()
        return self.result

    def _loop(self) -> EndReason:
        """The flight, until the reason it ends."""
        tick_s = 1.0 / self.mission.rates.guidance_hz
        scale = self.mission.speedup if self.mission.clock is Clock.REALTIME else 1.0
        last_heard = last_heartbeat = last_lockstep = -math.inf
        own_start = 0.0
        self._send_heartbeats()
        last_heartbeat = last_heard = time.perf_counter()
        while True:
            if self._stop_reason is not None:
                return EndReason.SIGNAL
            now = time.perf_counter()
            lockstep_live = now - last_lockstep < 1.0
            if not lockstep_live and now - last_heartbeat >= 1.0:
                self._send_heartbeats()  # while lockstep ticks come, heartbeats go with them
                last_heartbeat = now
            timeout = 0.1
            if self._clock is GuideClock.OWN:
                timeout = min(timeout, max(0.0, own_start + (self._own_index(now, own_start, scale) + 1) * tick_s
                                           / scale - now))
            wait_any(self._links, timeout, LOCKSTEP_SPIN_S if lockstep_live else 0.0)
            heard_before = self.result.telemetry_received
            tick = self._receive()
            now = time.perf_counter()
            if tick is not None or self.result.telemetry_received != heard_before:
                last_heard = now
            elif now - last_heard > self._idle_timeout_s:
                self.result.lost_contact = self._last_tick_s < self.mission.duration_s - tick_s
                return EndReason.LINK_LOST
            if tick is not None and self._clock is not GuideClock.OWN:
                if self._clock is None:
                    self._mav.seq = 0  # how many heartbeats went before the first tick is the machine's business
                self._clock, last_lockstep = GuideClock.LOCKSTEP, now
                if round(tick[0] * self.mission.rates.guidance_hz / 1e9) >= self._mission_ticks:
                    self._pending_tick = tick  # the simulator flies on past the mission for its end
                    return EndReason.MISSION
                self._lockstep_tick(*tick)
            elif self._clock is None and self._probe_over(now):
                self._clock, own_start = GuideClock.OWN, now
            if self._clock is GuideClock.OWN:
                index = self._own_index(now, own_start, scale)
                if index * tick_s > self._last_tick_s + 1e-9:
                    for link, packets in self._step(index * tick_s).items():
                        self._send(link, packets)
            if self.result.ended_by_bridge:
                return EndReason.BRIDGE
            if self._last_tick_s >= self.mission.duration_s - 0.5 * tick_s:
                return EndReason.MISSION

    def _own_index(self, now: float, own_start: float, scale: float) -> int:
        return int(math.floor((now - own_start) * scale * self.mission.rates.guidance_hz + 1e-9))

    def _probe_over(self, now: float) -> bool:
        return self._first_contact_wall is not None and now - self._first_contact_wall >= LOCKSTEP_PROBE_S

    def _lockstep_tick(self, tick_ns: int, tick_link: int) -> None:
        """Answer one lockstep tick: heartbeat, the step's messages, then the TIMESYNC answer."""
        time_s = tick_ns / 1e9
        heartbeat = self._sim_heartbeat(time_s)
        out = self._step(time_s)
        for link in range(len(self._links)):
            answer = [_TIMESYNC.frame(self._mav, tick_ns, tick_ns)] if link == tick_link else []
            packets = heartbeat + out.get(link, []) + answer
            if packets:
                self._send(link, packets)

    # --- the end ----------------------------------------------------------------------------

    def _finish(self, reason: EndReason) -> None:
        """Switch every aircraft the guidance holds to the mission's end mode, and record
        each one's outcome (:mod:`guidance.guide.ending`)."""
        mode = self.mission.end_mode
        self.result.end_reason = reason.value
        self.result.end_mode = mode
        self.result.stopped_by = self._stop_reason
        start_s = self._last_tick_s if self._pending_tick is None else self._pending_tick[0] / 1e9
        start_s = max(start_s, self._time_s, 0.0)
        for name, aircraft in self._aircraft.items():
            session = aircraft.session
            if mode is not None and session.dialect is not None and session.taken:
                session.end(start_s)
                self._ends[name] = AircraftEnd(session.dialect, session.target, mode, session.timing, start_s)
        if self._ends:
            self._time_s = start_s
            self._end_loop(reason, start_s)
        elif self._pending_tick is not None:  # nothing to switch: the tick is answered all the same
            self._end_tick(start_s, self._pending_tick)
        for name, aircraft in self._aircraft.items():
            session = aircraft.session
            end = self._ends.get(name)
            if end is not None:
                session.expire(math.inf)  # what is still unanswered at the end stays so
                outcome = end.outcome
            else:
                result = EndResult.LEFT if mode is None and session.taken else EndResult.NOT_OURS
                outcome = EndOutcome(None, result.value)
                if session.mode is not None and session.dialect is not None:
                    outcome.heartbeat_mode = session.dialect.mode_name(session.mode)
            self.result.end[name] = asdict(outcome)

    def _end_loop(self, reason: EndReason, start_s: float) -> None:
        """Send the end requests until every aircraft's end is settled: on the lockstep ticks
        while they come (answering each, so the simulator flies the end), else on the wall
        clock from the last one (times the speed-up of a sped-up real-time simulator)."""
        scale = self.mission.speedup if self.mission.clock is Clock.REALTIME else 1.0
        tick, self._pending_tick = self._pending_tick, None
        lockstep = self._clock is GuideClock.LOCKSTEP and reason not in (EndReason.LINK_LOST, EndReason.BRIDGE)
        last_tick_wall = wall_ref = time.perf_counter()
        time_ref = start_s
        last_heartbeat = -math.inf
        stepped = False
        while True:
            now = time.perf_counter()
            if tick is not None:
                time_s = max(tick[0] / 1e9, time_ref)
                self._end_tick(time_s, tick)
                last_tick_wall, wall_ref, time_ref = now, now, time_s
                stepped = True
            elif not (lockstep and now - last_tick_wall < 1.0):
                time_s = time_ref + (now - wall_ref) * scale
                if now - last_heartbeat >= 1.0:
                    self._send_heartbeats()
                    last_heartbeat = now
                for link, packets in self._end_step(time_s).items():
                    self._send(link, packets)
                stepped = True
            if all(end.settled for end in self._ends.values()):
                return
            if self.result.ended_by_bridge and stepped:  # nobody is left to answer
                for end in self._ends.values():
                    end.give_up(self._time_s)
                return
            wait_any(self._links, 0.05, LOCKSTEP_SPIN_S if lockstep else 0.0)
            tick = self._receive()
            if not lockstep:
                tick = None

    def _end_tick(self, time_s: float, tick: tuple[int, int]) -> None:
        """Answer one lockstep tick of the end: heartbeat, the end requests, the TIMESYNC answer."""
        tick_ns, tick_link = tick
        heartbeat = self._sim_heartbeat(time_s)
        out = self._end_step(time_s)
        for link in range(len(self._links)):
            answer = [_TIMESYNC.frame(self._mav, tick_ns, tick_ns)] if link == tick_link else []
            packets = heartbeat + out.get(link, []) + answer
            if packets:
                self._send(link, packets)

    def _end_step(self, time_s: float) -> dict[int, list[bytes]]:
        """The end requests due at ``time_s``, per link."""
        self._time_s = time_s
        out: dict[int, list[bytes]] = defaultdict(list)
        for name, end in self._ends.items():
            aircraft = self._aircraft[name]
            aircraft.session.expire(time_s)
            packets = end.step(self._mav, time_s)
            aircraft.session.expect(packets, time_s)
            out[aircraft.link] += [p.data for p in packets]
        return out

    def _record_final_links(self) -> None:
        """The record's last row, the state after the last tick (which no tick records), gets
        the links in force at the end, and the continued profile moved to that time."""
        end_s = float(self._recorder.time_s[-1])
        profile = self._watch.profile_leader
        if profile is not None and end_s > profile.time_s:
            profile.advance_to(end_s, profile.wind_ne_mps)
        self._recorder.record_links(end_s, self._watch.reparenter.links, profile, self._watch.reparenter.lost)

    def _write(self) -> None:
        """guidance.npz and guidance.json into the output folder, if there is one."""
        self.result.clock = "" if self._clock is None else self._clock.value
        tally(self.result, {name: (a.session, a.output) for name, a in self._aircraft.items()})
        self._latency.report(self.result, {name: a.telemetry for name, a in self._aircraft.items()})
        self.result.events = self._watch.event_records()
        self.result.final_parents = self._watch.final_parents()
        self._record_final_links()
        if self._out_dir is None:
            return
        self._out_dir.mkdir(parents=True, exist_ok=True)
        self._recorder.save(self._out_dir / "guidance.npz", self.result.final_parents)
        (self._out_dir / "guidance.json").write_text(json.dumps(asdict(self.result), indent=2))
