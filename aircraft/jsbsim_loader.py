"""Quiet, file-clean creation of JSBSim models, with the formation autopilot attached;
and the property writes that configure and engage that autopilot and set the air
(turbulence, cosine gusts).

A model is either one this package ships (``aircraft/models/<model>/<model>.xml``, with
its ``Engines/`` folder: the skywalker) or one bundled with the installed ``jsbsim``
package (c172p, J3Cub); a shipped model of the same name wins. JSBSim's bundled aircraft
files are never changed or copied into this repository. To attach the autopilot systems
(``aircraft/systems/<model>_feedforward.xml`` and ``formation_autopilot.xml``) JSBSim
needs an aircraft file that names them (``FGFDMExec`` has no call to add a system to a
loaded model), so a derived copy of the model's file is written, once per process and
model, into a private temporary folder that is removed at exit; the other files of the
model folder (engines, systems) are linked next to it. The derived file also drops any
``<output>`` element, so nothing is ever written into the package folder or the working
directory.

JSBSim prints about 600 lines per load unless ``JSBSIM_DEBUG=0`` is in the environment
before the first ``FGFDMExec`` and the debug level is 0; this module does both. Messages
JSBSim still emits (trim failures) are caught by a temporary logger and returned.
"""

from __future__ import annotations

import atexit
import functools
import math
import os
import shutil
import tempfile
import threading
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

os.environ["JSBSIM_DEBUG"] = "0"

import jsbsim  # after the variable above is set

from aircraft.autopilot_tuning import AutopilotTuning, speed_climb_gain
from aircraft.autopilot_tuning import turbulence_margin_eas_mps as tuning_margin
from contract import FT_M, KT_FPS, Envelope, Gust, Turbulence

MAX_AUTOPILOT_BANK_RAD = math.radians(60.0)  # whatever the envelope allows (load factor 2)
MILSPEC_TURBULENCE = 3  # atmosphere/turb-type: MIL-F-8785C / MIL-HDBK-1797 Dryden (FGWinds' ttMilspec)
NO_TURBULENCE = 0  # ttNone
LOCAL_GUST_FRAME = 3  # atmosphere/cosine-gust/frame: local NED (FGWinds' gfLocal)
AUTOPILOT_SYSTEM = "formation_autopilot"
SPIN_UP_S = 0.5  # an electric motor's propeller, from rest, before a trim (start_engines)
SPIN_UP_THROTTLE = 0.1
# Read for every state, in the order JSBSimAircraft._read_state unpacks them.
STATE_PROPERTIES = (
    "position/ecef-x-ft",
    "position/ecef-y-ft",
    "position/ecef-z-ft",
    "velocities/ecef-x-fps",
    "velocities/ecef-y-fps",
    "velocities/ecef-z-fps",
    "position/lat-geod-rad",
    "position/long-gc-rad",
    "attitude/psi-rad",
    "position/h-sl-ft",
    "velocities/vtrue-fps",
    "ap/track-rate-rps",
    "velocities/h-dot-fps",
    "attitude/phi-rad",
    "aero/alpha-rad",
    "ap/air-north-fps",
    "ap/air-east-fps",
    # Total wind = steady + cosine gust + turbulence (FGWinds::Run); the state's wind is
    # the total less the turbulence.
    "atmosphere/total-wind-north-fps",
    "atmosphere/total-wind-east-fps",
    "atmosphere/total-wind-down-fps",
    "atmosphere/turb-north-fps",
    "atmosphere/turb-east-fps",
    "atmosphere/turb-down-fps",
    "fcs/throttle-cmd-norm",  # the autopilot's throttle demand
)

_lock = threading.Lock()
_derived: dict[str, Path] = {}


def jsbsim_root() -> Path:
    """The installed jsbsim package's data folder (aircraft/, engine/, systems/)."""
    return Path(jsbsim.get_default_root_dir())


def shipped_models_dir() -> Path:
    """The folder of the JSBSim models this package ships (``<model>/<model>.xml``)."""
    return Path(str(resources.files("aircraft").joinpath("models")))


def is_shipped_model(model: str) -> bool:
    """Whether ``model`` is one of this package's own JSBSim models."""
    return (shipped_models_dir() / model / f"{model}.xml").is_file()


def model_source_dir(model: str) -> Path:
    """The folder holding ``model``'s JSBSim aircraft file: this package's own, else jsbsim's."""
    if is_shipped_model(model):
        return shipped_models_dir() / model
    return jsbsim_root() / "aircraft" / model


@functools.cache  # one folder per process
def _private_dir() -> Path:
    work_dir = Path(tempfile.mkdtemp(prefix="formation-jsbsim-"))
    atexit.register(_remove_private_dir, work_dir, os.getpid())
    return work_dir


def _remove_private_dir(path: Path, owner_pid: int) -> None:
    # A forked child inherits the exit handler; only the creating process removes it.
    if os.getpid() == owner_pid:
        shutil.rmtree(path, ignore_errors=True)


def feedforward_system(model: str) -> str:
    """Name of the system file holding ``model``'s feed-forward tables."""
    return f"{model}_feedforward"


def _system_xml(name: str) -> bytes:
    return resources.files("aircraft").joinpath("systems", name + ".xml").read_bytes()


def derived_aircraft_path(model: str) -> Path:
    """The aircraft folder (holding ``<model>/<model>.xml``) of ``model`` with the autopilot
    attached; built on first use in this process."""
    with _lock:
        if model in _derived:
            return _derived[model]
        source_dir = model_source_dir(model)
        source_file = source_dir / f"{model}.xml"
        if not source_file.is_file():
            raise FileNotFoundError(
                f"JSBSim model {model!r} not found in {shipped_models_dir()} or {source_dir.parent}"
            )
        aircraft_path = _private_dir() / "aircraft"
        target_dir = aircraft_path / model
        target_dir.mkdir(parents=True, exist_ok=True)
        for entry in source_dir.iterdir():
            if entry.name == source_file.name:
                continue
            link = target_dir / entry.name
            try:
                link.symlink_to(entry, target_is_directory=entry.is_dir())
            except OSError:  # no symlinks on this file system: copy instead
                if entry.is_dir():
                    shutil.copytree(entry, link)
                else:
                    shutil.copyfile(entry, link)
        systems = (feedforward_system(model), AUTOPILOT_SYSTEM)
        for system in systems:
            try:
                text = _system_xml(system)
            except FileNotFoundError:
                raise FileNotFoundError(f"no autopilot system file {system}.xml for aircraft {model!r}") from None
            (target_dir / f"{system}.xml").write_bytes(text)
        tree = ET.parse(source_file)
        root = tree.getroot()
        for output in root.findall("output"):
            root.remove(output)
        # Systems run in load order and JSBSim loads every <system> before the
        # <flight_control>: put the autopilot first so the FCS sees this step's commands.
        children = list(root)
        index = next(
            (k for k, child in enumerate(children) if child.tag in ("system", "autopilot", "flight_control")),
            len(children),
        )
        for offset, system in enumerate(systems):
            root.insert(index + offset, ET.Element("system", {"file": system}))
        tree.write(target_dir / f"{model}.xml", encoding="utf-8", xml_declaration=True)
        _derived[model] = aircraft_path
        return aircraft_path


def new_fdm(model: str, dt_s: float, autopilot: bool = True) -> jsbsim.FGFDMExec:
    """A loaded, silent FGFDMExec for ``model`` stepping at ``dt_s`` seconds.

    ``autopilot=False`` loads the model as it ships (used to measure the bare cost of a
    step, and by the trim sweep). The time step is set before loading because JSBSim's
    filters and PID components take their step when they are built.
    """
    fdm = jsbsim.FGFDMExec(str(jsbsim_root()))
    fdm.set_debug_level(0)
    fdm.set_dt(dt_s)
    if autopilot:
        fdm.set_aircraft_path(str(derived_aircraft_path(model)))
    elif is_shipped_model(model):
        fdm.set_aircraft_path(str(shipped_models_dir()))
    loaded = fdm.load_model(model)
    if not loaded:
        raise RuntimeError(f"JSBSim could not load aircraft model {model!r}")
    return fdm


def start_engines(fdm: jsbsim.FGFDMExec) -> None:
    """Start every engine before a trim, at the initial conditions already run.

    A piston engine's start turns its propeller (c172p, J3Cub: nothing else happens here).
    JSBSim's electric motor has no start: its propeller stays at rest, and from rest the
    trim's march of the propeller speed to a steady state (0.5 s steps) diverges. So a
    motor is marked running and its propeller spun up over SPIN_UP_S at SPIN_UP_THROTTLE,
    and the initial conditions are run again (the propeller keeps its speed)."""
    fdm["propulsion/set-running"] = -1
    if fdm["propulsion/engine/propeller-rpm"] > 0.0:
        return
    fdm["propulsion/engine/set-running"] = 1
    throttle = fdm["fcs/throttle-cmd-norm"]
    fdm["fcs/throttle-cmd-norm"] = SPIN_UP_THROTTLE
    for _ in range(round(SPIN_UP_S / fdm.get_delta_t())):
        fdm.run()
    fdm["fcs/throttle-cmd-norm"] = throttle
    fdm.run_ic()


def cut_engine(fdm: jsbsim.FGFDMExec, failed: bool) -> None:
    """Fail (True) or restore (False) the engine from the next step: a model that declares
    ``propulsion/cutoff_cmd`` (the skywalker's motor) is cut off by it, a piston engine
    has its magnetos switched off (3: both on again)."""
    if fdm.get_property_manager().get_node("propulsion/cutoff_cmd") is not None:
        fdm["propulsion/cutoff_cmd"] = 1.0 if failed else 0.0
    else:
        fdm["propulsion/magneto_cmd"] = 0.0 if failed else 3.0


class _CollectingLogger(jsbsim.FGLogger):
    """Keeps JSBSim's log records instead of printing them."""

    def __init__(self) -> None:
        super().__init__()
        self.records: list[str] = []
        self._parts: list[str] = []

    def set_level(self, level: jsbsim.LogLevel) -> None:
        self._parts = []

    def file_location(self, filename: str, line: int) -> None:
        pass

    def message(self, message: str) -> None:
        self._parts.append(message)

    def format(self, format: jsbsim.LogFormat) -> None:  # noqa: A002 (the name of jsbsim.FGLogger's parameter)
        pass

    def flush(self) -> None:
        text = "".join(self._parts).strip()
        if text:
            self.records.append(text)
        self._parts = []


def trim_quietly(fdm: jsbsim.FGFDMExec, mode: int = 1) -> tuple[bool, list[str]]:
    """Run JSBSim's trim (``mode`` 1: full longitudinal trim) with its messages captured.

    Returns (success, messages). The logger is per thread in JSBSim; the previous one is
    put back afterwards.
    """
    previous = jsbsim.get_logger()
    collector = _CollectingLogger()
    jsbsim.set_logger(collector)
    try:
        fdm["simulation/do_simple_trim"] = mode
        ok = True
    except jsbsim.TrimFailureError:
        ok = False
    finally:
        jsbsim.set_logger(previous)
    return ok, collector.records


def configure_autopilot(fdm: jsbsim.FGFDMExec, tuning: AutopilotTuning, env: Envelope) -> None:
    """Write ``tuning``'s gains and ``env``'s limits into the autopilot's ``ap/`` properties
    (feet and ft/s where JSBSim wants them; docs/aircraft.md)."""
    max_bank_rad = env.max_bank_rad if env.max_bank_rad is not None else math.radians(60.0)
    max_climb_mps = env.max_climb_rate_mps if env.max_climb_rate_mps is not None else 10.0
    fdm["ap/limit/max-bank-rad"] = min(max_bank_rad + tuning.bank_margin_rad, MAX_AUTOPILOT_BANK_RAD)
    fdm["ap/limit/max-climb-fps"] = min(max_climb_mps, tuning.max_vertical_speed_mps) / FT_M
    fdm["ap/limit/ground-floor-ft"] = tuning.ground_floor_m / FT_M
    fdm["ap/gain/ground-descent-kp"] = tuning.ground_descent_gain
    write_stall_protection(fdm, tuning, 0.0)
    fdm["ap/limit/high-speed-fps"] = (env.max_airspeed_mps + tuning.high_speed_margin_mps) / FT_M
    fdm["ap/limit/alpha-protect-rad"] = tuning.alpha_protect_rad
    fdm["ap/limit/alpha-bank-span-rad"] = tuning.alpha_bank_span_rad
    fdm["ap/limit/gamma-full-bank-rad"] = tuning.gamma_full_bank_rad
    fdm["ap/limit/gamma-zero-bank-rad"] = tuning.gamma_zero_bank_rad
    fdm["ap/limit/sink-full-bank-fps"] = tuning.sink_full_bank_mps / FT_M
    fdm["ap/limit/sink-zero-bank-fps"] = tuning.sink_zero_bank_mps / FT_M
    fdm["ap/limit/max-pitch-rad"] = tuning.max_pitch_rad
    fdm["ap/limit/min-pitch-rad"] = tuning.min_pitch_rad
    fdm["ap/limit/roll-rate-band-rps"] = tuning.roll_rate_band_rps
    fdm["ap/limit/speed-rate-band-fps2"] = tuning.speed_rate_band_mps2 / FT_M
    fdm["ap/limit/climb-band-fps"] = tuning.climb_band_mps / FT_M
    fdm["ap/limit/pitch-band-rad"] = tuning.pitch_band_rad
    # Gains per metre become gains per foot.
    fdm["ap/gain/track-kp"] = tuning.track_kp
    fdm["ap/gain/track-ki"] = tuning.track_ki
    fdm["ap/gain/roll-kp"] = tuning.roll_kp
    fdm["ap/gain/roll-ki"] = tuning.roll_ki
    fdm["ap/gain/roll-kd"] = tuning.roll_kd
    fdm["ap/gain/beta-kp"] = tuning.beta_kp
    fdm["ap/gain/beta-ki"] = tuning.beta_ki
    fdm["ap/gain/yaw-rate-kp"] = tuning.yaw_rate_kp
    fdm["ap/gain/speed-kp"] = tuning.speed_kp * FT_M
    fdm["ap/gain/speed-ki"] = tuning.speed_ki * FT_M
    fdm["ap/gain/climb-throttle"] = tuning.climb_throttle * FT_M
    fdm["ap/gain/accel-throttle"] = tuning.accel_throttle * FT_M
    fdm["ap/limit/max-accel-fps2"] = tuning.max_accel_mps2 / FT_M
    fdm["ap/gain/altitude-kp"] = tuning.altitude_kp
    fdm["ap/gain/climb-kp"] = tuning.climb_kp * FT_M
    fdm["ap/gain/climb-ki"] = tuning.climb_ki * FT_M
    fdm["ap/gain/pitch-kp"] = tuning.pitch_kp
    fdm["ap/gain/pitch-ki"] = tuning.pitch_ki
    fdm["ap/gain/pitch-kd"] = tuning.pitch_kd
    fdm["ap/gain/speed-protect-kp"] = tuning.speed_protect_gain
    fdm["ap/gain/glide-speed-kp"] = tuning.glide_speed_gain
    fdm["ap/limit/glide-ratio"] = tuning.glide_ratio
    if tuning.calm_speed_climb_gain:  # else the system file's 0 stands, as before
        fdm["ap/gain/speed-climb-kp"] = speed_climb_gain(tuning, Turbulence.NONE)


def engage_autopilot(fdm: jsbsim.FGFDMExec, warmup_steps: int) -> None:
    """Hand a trimmed aircraft to the autopilot without a jump in its controls."""
    # A few steps with the trimmed controls warm the rate estimates and evaluate the
    # slower channels (feed-forward tables, limits); simulation time starts after.
    for _ in range(warmup_steps):
        fdm.run()
    # Preset the integrators with the trim's residual over the feed-forward, so the
    # loops take over without a jump, and hand the elevator trim to the autopilot.
    elevator_norm = fdm["fcs/elevator-cmd-norm"] + fdm["fcs/pitch-trim-cmd-norm"]
    pitch_ff_rad = fdm["ap/ff/alpha-rad"] * math.cos(fdm["attitude/phi-rad"])
    fdm["ap/elevator-correction-norm/initial-integrator-value"] = elevator_norm - fdm["ap/ff/elevator-norm"]
    fdm["ap/pitch-correction-rad/initial-integrator-value"] = fdm["attitude/theta-rad"] - pitch_ff_rad
    fdm["ap/throttle-correction-norm/initial-integrator-value"] = (
        fdm["fcs/throttle-cmd-norm"] - fdm["ap/ff/throttle-norm"]
    )
    fdm["fcs/pitch-trim-cmd-norm"] = 0.0
    fdm["ap/engaged"] = 1.0


def write_turbulence(fdm: jsbsim.FGFDMExec, level: Turbulence, seed: int) -> None:
    """Switch JSBSim's MIL-F-8785C turbulence to ``level`` (NONE: off), its random stream
    restarted from ``seed`` (FGWinds::SetRandomSeed gives the turbulence its own generator)."""
    if level is Turbulence.NONE:
        fdm["atmosphere/turb-type"] = NO_TURBULENCE
        fdm["atmosphere/turbulence/milspec/severity"] = 0
        return
    fdm["atmosphere/randomseed"] = seed
    fdm["atmosphere/turb-type"] = MILSPEC_TURBULENCE
    fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = level.wind_at_20ft_kt * KT_FPS
    fdm["atmosphere/turbulence/milspec/severity"] = level.exceedance_index


def start_cosine_gust(fdm: jsbsim.FGFDMExec, gust: Gust) -> None:
    """Start ``gust`` now as JSBSim's 1-cosine gust in the local NED frame: rise and fall
    over its ramp, hold between, the peak as magnitude (JSBSim normalises the direction)."""
    fdm["atmosphere/cosine-gust/startup-duration-sec"] = gust.ramp_s
    fdm["atmosphere/cosine-gust/steady-duration-sec"] = gust.hold_s
    fdm["atmosphere/cosine-gust/end-duration-sec"] = gust.ramp_s
    fdm["atmosphere/cosine-gust/magnitude-ft_sec"] = gust.peak_mps / FT_M
    fdm["atmosphere/cosine-gust/frame"] = LOCAL_GUST_FRAME
    fdm["atmosphere/cosine-gust/X-velocity-ft_sec"] = gust.north_mps / FT_M
    fdm["atmosphere/cosine-gust/Y-velocity-ft_sec"] = gust.east_mps / FT_M
    fdm["atmosphere/cosine-gust/Z-velocity-ft_sec"] = gust.down_mps / FT_M
    fdm["atmosphere/cosine-gust/start"] = 1


def write_stall_protection(fdm: jsbsim.FGFDMExec, tuning: AutopilotTuning, margin_eas_mps: float) -> None:
    """The equivalent airspeeds of the bank reference, the airspeed floor and the low-speed
    protection: the tuning's multiples of the stall speed, the last two plus
    ``margin_eas_mps``, m/s. The bank reference limits the bank by the airspeed flown at
    each instant, so a gust's dip already takes the bank down with it; raising it by the
    turbulence margin as well kept a c172p at 37-41 m/s in moderate turbulence from
    holding an 18 deg turn an eighth of the time."""
    stall_eas_mps = tuning.stall_equivalent_airspeed_mps
    # the bank reference is not raised: it already acts on the airspeed as it dips
    fdm["ap/limit/bank-reference-fps"] = tuning.bank_stall_margin * stall_eas_mps / FT_M
    fdm["ap/limit/floor-eas-fps"] = (tuning.floor_stall_margin * stall_eas_mps + margin_eas_mps) / FT_M
    fdm["ap/limit/low-speed-eas-fps"] = (tuning.protect_stall_margin * stall_eas_mps + margin_eas_mps) / FT_M


def turbulence_margin_eas_mps(fdm: jsbsim.FGFDMExec, level: Turbulence, tuning: AutopilotTuning) -> float:
    """:func:`aircraft.autopilot_tuning.turbulence_margin_eas_mps` at the aircraft's own
    altitude and density, m/s."""
    return tuning_margin(tuning, level, fdm["position/h-sl-ft"] * FT_M, fdm["atmosphere/sigma"])
