"""Small helpers shared by the test modules."""

import re
from pathlib import Path

from contract.wire import mavlink

#: The repository: tests/support/ is two folders below it.
REPO_ROOT = Path(__file__).resolve().parents[2]
MISSIONS = REPO_ROOT / "missions"


def short_mission(tmp_path: Path, name: str, duration_s: float) -> Path:
    """A copy of a shipped mission that flies only ``duration_s``."""
    text = (MISSIONS / f"{name}.toml").read_text()
    text, count = re.subn(r"^duration_s = [0-9.]+", f"duration_s = {duration_s}", text, count=1, flags=re.MULTILINE)
    assert count == 1
    path = tmp_path / f"{name}_short.toml"
    path.write_text(text)
    return path


def quick_mission(tmp_path: Path, duration_s: float) -> Path:
    """The paper example cut to ``duration_s``, with a 1 m tolerance: its followers start
    within 0.3 m of their places, so the short run counts as converged and `formation run`
    exits 0. For tests about what a run records, not about convergence."""
    path = short_mission(tmp_path, "paper_example", duration_s)
    text, count = re.subn(r"^tolerance_m = [0-9.]+", "tolerance_m = 1.0", path.read_text(), count=1, flags=re.MULTILINE)
    assert count == 1
    path.write_text(text)
    return path


#: A MAVLink 2 signing timestamp, 10 us units since 2015: some day in 2016.
SIGNING_STAMP = 400_000_000_000


def pymavlink_receiver(key, timestamp=SIGNING_STAMP):
    """A pymavlink parser that checks signatures (what MAVProxy's ``signing setup`` makes)."""
    mav = mavlink.MAVLink(None)
    mav.signing.secret_key = key
    mav.signing.timestamp = timestamp
    return mav


def pymavlink_sender(key, timestamp=SIGNING_STAMP, link_id=2, system_id=255, component_id=190):
    """A pymavlink encoder that signs what it packs with ``key``."""
    mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.timestamp = timestamp
    mav.signing.link_id = link_id
    return mav


#: Two unicycles flying north at 2 m/s, the wingman 5 m behind the leader, starting in its
#: slot (a straight leader's adjoint orbit is the slot, eq. (19)), for ``{duration_s}``
#: seconds. k1 = 1.5 m/s closes a gap of tens of metres within a minute, and keeps
#: v0 - k1 > 0 (Theorem 1's condition).
UNICYCLE_PAIR = """\
[mission]
name = "pair"
duration_s = {duration_s}
tolerance_m = 0.5

[rates]
physics_hz = 100.0
guidance_hz = 10.0

[gains]
k1_mps = 1.5
k2_rps = 0.5
length_scale_m = 1.0

[leader]
name = "lead"

[[leader.segments]]
duration_s = {duration_s}
airspeed_mps = 2.0

[[vehicles]]
name = "lead"
aircraft = "unicycle"
north_m = 100.0
airspeed_mps = 2.0

[[vehicles]]
name = "wing"
aircraft = "unicycle"
parent = "lead"
offset_m = [-5.0, 0.0]
north_m = 95.0
airspeed_mps = 2.0
"""
