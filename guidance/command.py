"""``formation guide MISSION --connect [NAME=]URL``: the guidance process a real fleet runs,
against ArduPlane SITL, real aircraft or ``formation sitl``. It needs neither JSBSim nor
Rerun: nothing here imports the simulator. The options it shares with the simulator's
commands (the signing key, docs/security.md; the wind source, docs/mavlink.md) are here too."""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

from contract.wire import GuidanceEnd, KeyFileError, read_key_file, write_port_file
from guidance.guide import (
    COULD_NOT_FLY_EXIT_CODE,
    ConnectPlan,
    GuidanceClient,
    GuideResult,
    HandshakeError,
    LinkError,
    parse_link,
    plan_connections,
    split_named,
)
from guidance.mission import Mission, load_mission
from guidance.motion import WindSource

#: The exit code of a guidance that lost contact with its aircraft.
LOST_CONTACT_EXIT_CODE = 3
#: Wall seconds of hearing nothing from any aircraft after which the guidance ends the
#: flight (``--link-timeout``): five of ArduPlane's 1 Hz HEARTBEATs and a hundred 10 Hz
#: positions missed in a row; a single aircraft silent for the mission's parent_timeout_s
#: is lost to the formation, not the end of it (docs/leader-loss.md).
LINK_TIMEOUT_S = 10.0


def add_signing_flag(parser: argparse.ArgumentParser, default: str = "the mission's [sitl] signing_key_file") -> None:
    """``--signing-key FILE`` on ``parser``; ``default`` says what is used without it."""
    parser.add_argument("--signing-key", metavar="FILE", help="MAVLink 2 signing key file: a one-line "
                        f"passphrase, as MAVProxy's `signing key` takes it (default: {default}; docs/security.md)")


def signing_key(args: argparse.Namespace, mission: Mission, command: str) -> bytes | None:
    """The key ``--signing-key`` or the mission's ``[sitl] signing_key_file`` (relative to
    the mission file) names, None for neither; SystemExit(2) with the file named if bad."""
    if args.signing_key:
        path, named = Path(args.signing_key), "--signing-key"
    elif mission.sitl.signing_key_file:
        path, named = Path(mission.path).parent / mission.sitl.signing_key_file, "[sitl] signing_key_file"
    else:
        return None
    try:
        return read_key_file(path)
    except KeyFileError as err:
        print(f"formation {command}: {named}: {err}", file=sys.stderr)
        raise SystemExit(2) from None


def add_wind_source_flag(parser: argparse.ArgumentParser) -> None:
    """``--wind-source`` on ``parser``: one of :class:`~guidance.motion.wind.WindSource`."""
    parser.add_argument("--wind-source", choices=[s.value for s in WindSource], default=None,
                        help="each aircraft's wind: its WIND message while fresh, else an estimate from airspeed, "
                        "yaw and ground velocity (auto); only one of them; none (calm: the heading is the course "
                        "over ground); or gusts (auto, the gusts WIND lags filled in from the nose, for "
                        "turbulence). Default: the mission's [guidance] wind_source, else auto")


def _connect_url(text: str) -> str:
    """A ``--connect`` value: a pymavlink connection string, or NAME=URL."""
    try:
        parse_link(split_named(text)[1])
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def _positive_seconds(text: str) -> float:
    """A ``--link-timeout`` value: a positive finite number of seconds."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``formation guide``."""
    parser.add_argument("mission", help="mission TOML file")
    parser.add_argument("--connect", type=_connect_url, action="append", required=True, metavar="[NAME=]URL",
                        help="pymavlink connection string: udpout:HOST:PORT (send to the bridge or a SITL), "
                        "udpin:HOST:PORT or udp:HOST:PORT (listen), tcp:HOST:PORT, or a serial DEVICE,BAUD; "
                        "NAME=URL gives aircraft NAME its own link (repeatable)")
    parser.add_argument("--out", help="folder for guidance.npz and guidance.json")
    parser.add_argument("--link-timeout", type=_positive_seconds, default=LINK_TIMEOUT_S, metavar="S",
                        help="wall seconds of hearing nothing from any aircraft after which the flight is ended: "
                        "each aircraft still reachable is switched to the mission's [mission] on_end mode "
                        f"(default {LINK_TIMEOUT_S:g})")
    parser.add_argument("--port-file", help=argparse.SUPPRESS)
    add_wind_source_flag(parser)
    add_signing_flag(parser)


def guidance_client(
    mission: Mission, plan: ConnectPlan, out_dir: Path | None, wind_source: str | None = None,
    links: Sequence[GuidanceEnd] | None = None, link_timeout_s: float = LINK_TIMEOUT_S,
) -> GuidanceClient:
    """The guidance client of ``mission`` over ``plan``'s links (or ``links``, already open),
    writing guidance.npz and guidance.json into ``out_dir``; wind_source: a
    :class:`WindSource` value (auto, message, estimate, none or gusts; None: the mission's);
    link_timeout_s: wall seconds of silence from every aircraft that end the flight."""
    source = mission.wind_source if wind_source is None else WindSource(wind_source)
    return GuidanceClient(mission, plan, out_dir, idle_timeout_s=link_timeout_s, wind_source=source, links=links)


@contextlib.contextmanager
def stopping_on_signals(client: GuidanceClient) -> Iterator[None]:
    """While in the block, SIGINT (Ctrl-C) and SIGTERM ask ``client`` to end the flight (its
    aircraft switched to the end mode first); a second one stops at once (KeyboardInterrupt)."""
    def handler(signum: int, frame: object) -> None:
        if client.stop_requested:
            raise KeyboardInterrupt
        client.request_stop(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def end_report(result: GuideResult) -> str:
    """One line on how each aircraft's end went, e.g. ``lead LOITER (confirmed), w1 ...``."""
    parts = []
    for name, end in result.end.items():
        if end["mode"] is None:
            shown = end["heartbeat_mode"] or "unknown mode"
            parts.append(f"{name} left in {shown} ({end['result']})")
        else:
            answer = f", {end['answer']}" if end["result"] == "refused" and end["answer"] else ""
            parts.append(f"{name} {end['mode']} ({end['result']}{answer})")
    return ", ".join(parts) or "no aircraft"


def exit_code(result: GuideResult) -> int:
    """``formation guide``'s exit code for a flight that ended: 128 + the signal's number when
    one stopped it (130 for SIGINT, 143 for SIGTERM), LOST_CONTACT_EXIT_CODE when it lost
    contact, else 0."""
    if result.stopped_by is not None:
        number = getattr(signal.Signals, result.stopped_by, signal.SIGINT)
        return 128 + int(number)
    return LOST_CONTACT_EXIT_CODE if result.lost_contact else 0


def run(args: argparse.Namespace) -> int:
    """Fly ``args.mission`` over the ``--connect`` links until it ends; the exit code."""
    mission = load_mission(args.mission)
    try:
        key = signing_key(args, mission, "guide")
        plan = plan_connections(args.connect, [v.name for v in mission.vehicles], key)
    except ValueError as err:
        print(f"formation guide: {err}", file=sys.stderr)
        return 2
    shown = ", ".join(spec.shown for spec in plan.links)
    client: GuidanceClient | None = None
    try:
        client = guidance_client(mission, plan, Path(args.out) if args.out else None, args.wind_source,
                                 link_timeout_s=args.link_timeout)
        if args.port_file and client.local_port is not None:
            write_port_file(Path(args.port_file), client.local_port)
        with stopping_on_signals(client):
            result = client.run()
    except (HandshakeError, LinkError) as err:
        # the error last: a caller reporting the guidance's last line reports why it could not fly
        if client is not None and client.result.end:
            print(f"formation guide: at the end: {end_report(client.result)}", file=sys.stderr)
        print(f"formation guide: {err}", file=sys.stderr)
        return COULD_NOT_FLY_EXIT_CODE
    except KeyboardInterrupt:
        print("formation guide: stopped at once by a second signal; aircraft may be left in GUIDED", file=sys.stderr)
        return 128 + int(signal.SIGINT)
    at = f"at {result.sim_time_s:.1f} s" if result.ticks else "before the first tick"
    if result.stopped_by is not None:
        print(f"formation guide: stopped by {result.stopped_by} {at}; {end_report(result)}", file=sys.stderr)
    elif result.lost_contact:
        print(f"formation guide: lost contact with {shown} {at} (nothing heard for {args.link_timeout:g} s); "
              f"{end_report(result)}", file=sys.stderr)
    else:
        print(f"formation guide: mission end {at}; {end_report(result)}", file=sys.stderr)
    return exit_code(result)
