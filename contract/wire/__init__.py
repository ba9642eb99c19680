"""MAVLink on the wire, as both ends speak it: the ardupilotmega dialect imported one way,
ArduPlane's mode numbers, roll-only attitude target and parameter names per version, fast
framing and decoding, MAVLink 2 signing, UDP links and an in-memory datagram pipe. Knows
nothing of vehicles or of the law.
"""

from contract.wire.arduplane import (
    FLOWN_BASE_MODE,
    GUIDED_TIMEOUT_S,
    ROLL_ONLY_TYPE_MASK,
    Mode,
    mode_name,
    mode_named,
    refusal,
)
from contract.wire.arduplane_parameters import (
    DEFAULT_ROLL_LIMIT_DEG,
    LATEST_STABLE,
    MAX_STREAM_RATE_HZ,
    STREAM_GROUPS,
    VERSIONS,
    ArduPlaneVersion,
    arduplane_version,
)
from contract.wire.dialect import (
    AUTOPILOT_COMPONENT,
    LOCKSTEP_COMPONENT_ID,
    LOCKSTEP_SYSTEM_ID,
    addressed,
    encoder,
    mavlink,
    system_id_of,
)
from contract.wire.framing import Framer, decode_datagram, decode_or_parse, framer, pack
from contract.wire.memory import GUIDANCE_ADDRESS, GuidanceEnd, MemoryPipe, PipeClosedError
from contract.wire.signing import (
    NEW_STREAM_WINDOW,
    KeyFileError,
    Signer,
    Verifier,
    check_exposure,
    key_from_passphrase,
    read_key_file,
    unsigned,
    wall_stamp,
)
from contract.wire.udp import (
    MAX_DATAGRAM_BYTES,
    Address,
    Peer,
    UdpLink,
    batch_packets,
    wait_readable,
    write_port_file,
)

__all__ = [
    "AUTOPILOT_COMPONENT",
    "DEFAULT_ROLL_LIMIT_DEG",
    "FLOWN_BASE_MODE",
    "GUIDANCE_ADDRESS",
    "GUIDED_TIMEOUT_S",
    "LATEST_STABLE",
    "LOCKSTEP_COMPONENT_ID",
    "LOCKSTEP_SYSTEM_ID",
    "MAX_DATAGRAM_BYTES",
    "MAX_STREAM_RATE_HZ",
    "NEW_STREAM_WINDOW",
    "ROLL_ONLY_TYPE_MASK",
    "STREAM_GROUPS",
    "VERSIONS",
    "Address",
    "ArduPlaneVersion",
    "Framer",
    "GuidanceEnd",
    "KeyFileError",
    "MemoryPipe",
    "Mode",
    "Peer",
    "PipeClosedError",
    "Signer",
    "UdpLink",
    "Verifier",
    "addressed",
    "arduplane_version",
    "batch_packets",
    "check_exposure",
    "decode_datagram",
    "decode_or_parse",
    "encoder",
    "framer",
    "key_from_passphrase",
    "mavlink",
    "mode_name",
    "mode_named",
    "pack",
    "read_key_file",
    "refusal",
    "system_id_of",
    "unsigned",
    "wait_readable",
    "wall_stamp",
    "write_port_file",
]
