"""The Rerun recording of a run: read back with rerun.chunk.RrdReader, it holds every
vehicle's series over the whole run, equal to the bridge's truth record (truth.npz) and
to the formation geometry recomputed here from that truth; the commands agree with the
guidance's own record; the map follows the frame conventions; a virtual root and the
events show up.

Storage sets the tolerances: Scalars are float64 like truth.npz (so truth's own columns
come back to the bit); map and 3-D positions and vectors are float32 (relative rounding
error at most 2**-24); sim_time is whole nanoseconds (rerun-sdk truncates t * 1e9)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from constructed import vehicle_state

from aircraft import VehicleCommand, VehicleState
from contract import FlownCommand
from guidance.mission import Mission
from sitl.mission import load_mission
from sitl.records import Truth, load_truth
from sitl.runs import run_mission
from sitl.viewer import RerunLogger, RerunOutput, read_recording

from helpers import MISSIONS, short_mission

pytestmark = pytest.mark.sitl

#: float64 machine epsilon, for round-off bounds of the geometry recomputed here.
EPS64 = np.finfo(np.float64).eps
#: Relative rounding error of a float32 (half an ulp): map and 3-D coordinates.
FLOAT32_RTOL = 2.0 ** -24
#: sim_time read back: truncated to whole ns (< 1e-9 s), plus the float64 rounding of
#: t * 1e9 and ns * 1e-9 (under 1e-13 s for runs shorter than 1000 s).
TIME_TOL_S = 1e-9 + 1e-13


@pytest.fixture(scope="module")
def circle_run(tmp_path_factory):
    """Three JSBSim c172p for 60 s through `formation run`'s code path, recorded by default."""
    tmp = tmp_path_factory.mktemp("circle")
    mission = load_mission(short_mission(tmp, "circle_c172p", 60.0))
    out = tmp / "run"
    run_mission(mission, out)
    return mission, out, read_recording(out / "run.rrd")


def truth_of(out: Path) -> Truth:
    return load_truth(out / "truth.npz")


# ---- the geometry, recomputed from truth.npz with plain numpy ----------------------

def body_axes(heading_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(north, east) unit vectors of the body's forward and right axes; heading is from
    north toward east, so right is forward turned +90 degrees."""
    forward = np.stack([np.cos(heading_rad), np.sin(heading_rad)], axis=-1)
    right = np.stack([-np.sin(heading_rad), np.cos(heading_rad)], axis=-1)
    return forward, right


def air_track(truth: Truth) -> np.ndarray:
    """The truth's air-relative track angles (the unicycle headings the logger uses)."""
    return truth.track_rad


def follower_geometry(mission: Mission, truth: Truth, name: str) -> dict[str, np.ndarray]:
    """Follower ``name``'s target, distance to it, and position in its parent's frame,
    from the parent's true position, air-relative track angle psi_j (the unicycle's
    heading, not the yaw) and (v, omega) and the mission's offset (x_bar, y_bar):
    the adjoint orbit g_j g_bar_ji of the paper's eq. (19) puts the target at
    p_j + x_bar forward_j + y_bar right_j with heading psi_j + theta_bar, where
    theta_bar = atan2(omega_j x_bar, v_j - omega_j y_bar) is eq. (9).
    ``tol_m`` bounds the float64 round-off of these sums of O(|p|) terms."""
    member = mission.tree.member(name)
    j, i = truth.vehicle(member.parent), truth.vehicle(name)
    x_bar, y_bar = member.offset.forward_m, member.offset.right_m
    parent = np.stack([truth.north_m[:, j], truth.east_m[:, j]], axis=1)
    own = np.stack([truth.north_m[:, i], truth.east_m[:, i]], axis=1)
    heading = air_track(truth)[:, j]
    forward, right = body_axes(heading)
    target = parent + x_bar * forward + y_bar * right
    v, omega = truth.airspeed_mps[:, j], truth.turn_rate_rps[:, j]
    theta_bar = np.arctan2(omega * x_bar, v - omega * y_bar)
    delta = own - parent
    scale_m = np.abs(own).max() + np.abs(parent).max() + abs(x_bar) + abs(y_bar)
    return {
        "target_north_m": target[:, 0],
        "target_east_m": target[:, 1],
        "target_heading_rad": heading + theta_bar,
        "distance_m": np.linalg.norm(own - target, axis=1),
        "forward_m": np.einsum("kd,kd->k", delta, forward),
        "right_m": np.einsum("kd,kd->k", delta, right),
        "tol_m": 16 * EPS64 * scale_m,
    }


def convergence_s(time_s: np.ndarray, distance_m: np.ndarray, tolerance_m: float) -> float | None:
    """The first time from which the distance stays below the tolerance to the end; None
    if it is not below it at the last tick."""
    outside = np.flatnonzero(distance_m >= tolerance_m)
    if len(outside) == 0:
        return float(time_s[0])
    if outside[-1] == len(time_s) - 1:
        return None
    return float(time_s[outside[-1] + 1])


def wrap_rad(angle_rad: np.ndarray) -> np.ndarray:
    return (angle_rad + np.pi) % (2 * np.pi) - np.pi


# ---- a recorded run ----------------------------------------------------------------

def test_every_vehicles_airspeed_covers_the_run_and_equals_the_truth(circle_run):
    mission, out, recording = circle_run
    truth = truth_of(out)
    ticks = round(mission.duration_s * mission.rates.guidance_hz) + 1
    assert recording.application_ids == ("formation",)
    assert len(truth.time_s) == ticks
    for spec in mission.vehicles:
        n = truth.vehicle(spec.name)
        time_s, airspeed = recording.scalars(f"vehicles/{spec.name}/airspeed_mps/truth")
        assert len(time_s) == ticks  # every tick, none twice
        assert time_s[0] == 0.0 and time_s[-1] == pytest.approx(mission.duration_s)
        np.testing.assert_allclose(np.diff(time_s), 1 / mission.rates.guidance_hz, rtol=1e-6)
        np.testing.assert_allclose(time_s, truth.time_s, rtol=0, atol=TIME_TOL_S)
        np.testing.assert_array_equal(airspeed, truth.airspeed_mps[:, n])  # float64 both: to the bit
        _, stall = recording.scalars(f"vehicles/{spec.name}/airspeed_mps/stall")
        assert set(stall) == {spec.envelope.stall_airspeed_mps}
        _, margin = recording.scalars(f"vehicles/{spec.name}/stall_margin_mps")
        # one float64 subtraction, the same here as in the logger
        np.testing.assert_array_equal(margin, truth.airspeed_mps[:, n] - spec.envelope.stall_airspeed_mps)
        for series, column in (("turn_rate_rps/truth", truth.turn_rate_rps), ("altitude_m/truth", truth.altitude_m),
                               ("airspeed_mps/flown", truth.flown_airspeed_mps),
                               ("turn_rate_rps/flown", truth.flown_turn_rate_rps)):
            np.testing.assert_array_equal(recording.scalars(f"vehicles/{spec.name}/{series}")[1], column[:, n])


def test_commands_are_what_guidance_sent(circle_run):
    """The bridge reports each vehicle's requested command; the one seen at tick k + 1 is
    the one guidance computed at tick k (MAVLink carries it as float32). Before an aircraft
    is in GUIDED (commanded_bank_rad NaN: no bank sent yet) it flies its own LOITER, so
    only the ticks after a bank was sent are the guidance's. The airspeed asked for is the
    GUIDED_CHANGE_SPEED in force (sent_airspeed_mps), which follows the law's airspeed
    as a slew while the law's airspeed moves (guidance/guide/commands.py), not every tick's value."""
    _, out, recording = circle_run
    with np.load(out / "guidance.npz") as g:
        names, commanded = list(g["names"]), g["commanded_airspeed_mps"]
        commanded_turn, bank = g["commanded_turn_rate_rps"], g["commanded_bank_rad"]
        in_force, kappa = g["sent_airspeed_mps"], g["turn_efficiency"]
    for name in names:
        _, airspeed = recording.scalars(f"vehicles/{name}/airspeed_mps/command")
        _, turn = recording.scalars(f"vehicles/{name}/turn_rate_rps/command")
        k = names.index(name)
        sent = np.isfinite(bank[:len(turn) - 1, k])
        assert sent.sum() > 0.9 * len(sent), name  # all but the first ticks, before GUIDED
        np.testing.assert_allclose(airspeed[1:][sent], in_force[:len(airspeed) - 1, k][sent], rtol=1e-6)
        # once the V has formed (the second half: the law's airspeed steady on the circle, no
        # slew) the target in force is the law's within the deadband (AirspeedRule.deadband_fraction,
        # 0.05 % of the airspeed)
        formed = sent & (np.arange(len(sent)) >= len(sent) // 2)
        np.testing.assert_allclose(airspeed[1:][formed], commanded[:len(airspeed) - 1, k][formed], rtol=1e-3)
        # the turn rate asked for is the bank's coordinated turn g tan(phi) / v at the airspeed in
        # force: the bank is atan(v omega / (kappa g)) (guidance.motion.bank), so its v omega is the law's
        # over the turn efficiency kappa, omega within the deadband and kappa of it
        law_v, law_w = commanded[:len(turn) - 1, k][sent], commanded_turn[:len(turn) - 1, k][sent]
        efficiency = kappa[:len(turn) - 1, k][sent]
        np.testing.assert_allclose(turn[1:][sent] * airspeed[1:][sent] * efficiency, law_w * law_v, rtol=1e-5,
                                   atol=1e-7)
        # where the airspeed in force is the law's to 1e-3 (above), so is omega kappa, as
        # turn kappa = law_w law_v / v_in_force
        steady = formed[sent]
        np.testing.assert_allclose((turn[1:][sent] * efficiency)[steady], law_w[steady], rtol=1e-3, atol=1e-7)


def test_formation_series_are_the_truths_geometry(circle_run):
    """Relative positions, target distances, their end-of-run RMS and the convergence
    event, each against the geometry recomputed from truth.npz (float64 both ways, so
    only round-off, ``tol_m``, separates them)."""
    mission, out, recording = circle_run
    truth = truth_of(out)
    for spec in mission.vehicles:
        member = mission.tree.member(spec.name)
        if member.parent is None:
            assert not any(e.startswith(f"vehicles/{spec.name}/target_distance") for e in recording.entities)
            continue
        geometry = follower_geometry(mission, truth, spec.name)
        tol_m = geometry["tol_m"]
        _, forward = recording.scalars(f"vehicles/{spec.name}/relative_position_m/forward")
        _, right = recording.scalars(f"vehicles/{spec.name}/relative_position_m/right")
        np.testing.assert_allclose(forward, geometry["forward_m"], rtol=0, atol=tol_m)
        np.testing.assert_allclose(right, geometry["right_m"], rtol=0, atol=tol_m)
        _, forward_goal = recording.scalars(f"vehicles/{spec.name}/relative_position_m/forward_goal")
        _, right_goal = recording.scalars(f"vehicles/{spec.name}/relative_position_m/right_goal")
        assert set(forward_goal) == {member.offset.forward_m} and set(right_goal) == {member.offset.right_m}

        time_s, distance = recording.scalars(f"vehicles/{spec.name}/target_distance_m")
        np.testing.assert_allclose(distance, geometry["distance_m"], rtol=0, atol=tol_m)
        last_fifth = slice(math.floor(0.8 * (len(time_s) - 1)), None)
        rms = float(np.sqrt(np.mean(distance[last_fifth] ** 2)))
        # an RMS moves no more than its largest term
        assert rms == pytest.approx(float(np.sqrt(np.mean(geometry["distance_m"][last_fifth] ** 2))), abs=tol_m)

        # the convergence event says when the truth's distance entered the tolerance for good
        expected_s = convergence_s(truth.time_s, geometry["distance_m"], mission.tolerance_m)
        assert np.abs(geometry["distance_m"] - mission.tolerance_m).min() > tol_m  # no tick on the fence
        texts = [text for _, _, text in recording.texts(f"events/{spec.name}")]
        if expected_s is None:
            assert any("not within" in t for t in texts)
        else:
            assert any(f"from {expected_s:.2f} s on" in t for t in texts)


def test_map_targets_are_the_adjoint_orbits_of_the_truth(circle_run):
    """Each follower's map arrow sits at its target, eq. (19), and points along psi_j +
    theta_bar, eq. (9); the 3-D point is there at the follower's own altitude; poses
    and tree edges are at the truth's positions. float32 storage: each coordinate within
    2**-24 of its value, an arrow's direction within 2**-24 rad (components each off by
    at most that fraction turn a vector by at most as much)."""
    mission, out, recording = circle_run
    truth = truth_of(out)
    map_time_s, _ = recording.column("map/lead/pose", "Arrows2D:origins")
    rows = np.searchsorted(truth.time_s, map_time_s - TIME_TOL_S)
    np.testing.assert_allclose(truth.time_s[rows], map_time_s, rtol=0, atol=TIME_TOL_S)
    assert len(rows) == len(truth.time_s)  # 10 Hz guidance, 10 Hz map: every tick

    def close(actual, desired, atol=0.0):
        np.testing.assert_allclose(np.asarray(actual, dtype=float), desired, rtol=FLOAT32_RTOL, atol=atol)

    for member in mission.tree.followers:
        geometry = follower_geometry(mission, truth, member.name)
        tn, te = geometry["target_north_m"][rows], geometry["target_east_m"][rows]
        _, origins = recording.column(f"map/{member.name}/target", "Arrows2D:origins")
        close([o[0] for o in origins], np.stack([te, -tn], axis=1), atol=geometry["tol_m"])
        _, vectors = recording.column(f"map/{member.name}/target", "Arrows2D:vectors")
        vx, vy = np.array([v[0] for v in vectors], dtype=float).T
        heading_error = wrap_rad(np.arctan2(vx, -vy) - geometry["target_heading_rad"][rows])  # (east, -north)
        assert np.abs(heading_error).max() <= FLOAT32_RTOL + 1e-12
        _, points = recording.column(f"world/{member.name}/target", "Points3D:positions")
        own_alt = truth.altitude_m[rows, truth.vehicle(member.name)]
        close([p[0] for p in points], np.stack([te, tn, own_alt], axis=1), atol=geometry["tol_m"])
    for spec in mission.vehicles:
        n = truth.vehicle(spec.name)
        _, origins = recording.column(f"map/{spec.name}/pose", "Arrows2D:origins")
        close([o[0] for o in origins], np.stack([truth.east_m[rows, n], -truth.north_m[rows, n]], axis=1))
    _, edges = recording.column("map/edges", "LineStrips2D:strips")
    for k, member in enumerate(mission.tree.followers):
        j, i = truth.vehicle(member.parent), truth.vehicle(member.name)
        ends = np.array([row[k] for row in edges], dtype=float)  # (ticks, parent -> child, (east, -north))
        close(ends[:, 0], np.stack([truth.east_m[rows, j], -truth.north_m[rows, j]], axis=1))
        close(ends[:, 1], np.stack([truth.east_m[rows, i], -truth.north_m[rows, i]], axis=1))


def test_map_world_and_blueprint_are_there(circle_run):
    mission, out, recording = circle_run
    for spec in mission.vehicles:
        for space in ("map", "world"):
            assert f"{space}/{spec.name}/pose" in recording.entities
            assert f"{space}/{spec.name}/trail" in recording.entities
    for member in mission.tree.followers:
        assert f"map/{member.name}/target" in recording.entities
    assert {"map/edges", "world/edges", "events/bridge", "mission"} <= recording.entities
    assert recording.blueprints == 1
    # the bridge ends once every aircraft is in the end mode, end_s after the duration
    end_s = json.loads((out / "bridge.json").read_text())["end_s"]
    assert recording.texts("events/bridge")[-1][2] == f"bridge: mission end at {mission.duration_s + end_s:.3f} s"


# ---- the logger on its own: conventions, decimation, a virtual root ----------------

VIRTUAL_MISSION = """
[mission]
name = "virtual_pair"
duration_s = 20.0
tolerance_m = 0.01

[rates]
physics_hz = 100.0
guidance_hz = 20.0

[gains]
k1_mps = 0.3
k2_rps = 0.3
saturation = "tanh"

[leader]
name = "ghost"
virtual = true
heading_deg = 90.0

[[leader.segments]]
duration_s = 20.0
airspeed_mps = 1.0
turn_rate_rps = 0.0

[[vehicles]]
name = "wing"
aircraft = "unicycle"
parent = "ghost"
offset_m = [-1.0, 0.0]
heading_deg = 90.0
east_m = -1.0
airspeed_mps = 1.0
"""


def state(time_s: float, north_m: float, east_m: float, heading_rad: float, airspeed_mps: float) -> VehicleState:
    flown = FlownCommand(airspeed_mps, 0.0, 0.0)
    # calm air, no sideslip: yaw, course and air-relative track are one heading
    return vehicle_state(time_s=time_s, north_m=north_m, east_m=east_m, heading_rad=heading_rad,
                         airspeed_mps=airspeed_mps, ground_speed_mps=airspeed_mps, course_rad=heading_rad,
                         track_rad=heading_rad, flown=flown)


def test_virtual_root_map_conventions_and_events(tmp_path):
    """A wingman 1 m behind a virtual leader flying east at 1 m/s, in formation from the
    start: its target is where it is, the map draws east to the right and north up."""
    path = tmp_path / "virtual.toml"
    path.write_text(VIRTUAL_MISSION)
    mission = load_mission(path)
    logger = RerunLogger(mission, RerunOutput(rrd_path=tmp_path / "v.rrd"), flush_interval_s=0.25)
    hz = mission.rates.guidance_hz
    ticks = round(mission.duration_s * hz) + 1
    for k in range(ticks):
        t = k / hz
        logger.on_commands(t, [VehicleCommand(1.0 + 0.01 * k, 0.0, 0.0)])
        logger.on_tick(t, [state(t, 0.0, t - 1.0, math.pi / 2, 1.0)], [False])
        if k == 100:
            logger.on_event(t, "wing", "failsafe", "failsafe: no setpoint for 1 s, loitering")
    logger.close()
    recording = read_recording(tmp_path / "v.rrd")

    expected = {"map/ghost/pose", "map/ghost/trail", "world/ghost/pose", "map/wing/target", "map/edges"}
    assert expected <= recording.entities
    assert not any(e.startswith("vehicles/ghost") for e in recording.entities)  # no series for a virtual root
    time_s, distance = recording.scalars("vehicles/wing/target_distance_m")
    assert len(time_s) == ticks and distance.max() < 1e-9
    _, command = recording.scalars("vehicles/wing/airspeed_mps/command")
    np.testing.assert_allclose(command, 1.0 + 0.01 * np.arange(ticks))

    map_time_s, origins = recording.column("map/ghost/pose", "Arrows2D:origins")
    np.testing.assert_allclose(map_time_s, np.arange(0, ticks, 2) / hz)  # 20 Hz ticks, 10 Hz map
    _, vectors = recording.column("map/ghost/pose", "Arrows2D:vectors")
    origin, vector = np.array(origins[-1][0]), np.array(vectors[-1][0])
    assert origin == pytest.approx([20.0, 0.0], abs=1e-6)  # (east, -north): 20 m east of home
    assert vector[0] > 0 and vector[1] == pytest.approx(0.0, abs=1e-6)  # heading east points right
    _, trails = recording.column("map/wing/trail", "LineStrips2D:strips")
    last = np.array(trails[-1][0])
    assert last[-1] == pytest.approx([19.0, 0.0], abs=1e-6)  # the trail ends at the vehicle
    assert last[0] == pytest.approx([-1.0, 0.0], abs=1e-6)  # and starts at t = 0, less than 60 s ago

    events = recording.texts("events/wing")
    assert (5.0, "ERROR", "wing: failsafe: no setpoint for 1 s, loitering") in events
    assert any(level == "INFO" and "converged" in text and "from 0.00 s on" in text for _, level, text in events)


def test_the_map_is_decimated_but_series_are_not(tmp_path):
    mission = load_mission(MISSIONS / "paper_example.toml")
    logger = RerunLogger(mission, RerunOutput(rrd_path=tmp_path / "p.rrd"), map_rate_hz=5.0)
    for k in range(41):
        t = k / mission.rates.guidance_hz
        logger.on_tick(t, [state(t, 0.0, 0.06 * t + 0.1 * n, 0.0, 0.06) for n in range(3)], [False] * 3)
    logger.close()
    recording = read_recording(tmp_path / "p.rrd")
    map_time_s, _ = recording.column("map/v0/pose", "Arrows2D:origins")
    np.testing.assert_allclose(map_time_s, np.arange(0.0, 2.0 + 1e-9, 0.2))
    _, vectors = recording.column("map/v0/pose", "Arrows2D:vectors")
    north = np.array(vectors[0][0])
    assert north[0] == pytest.approx(0.0, abs=1e-9) and north[1] < 0  # heading north points up (2-D y is down)
    _, up = recording.column("world/v0/pose", "Arrows3D:vectors")
    assert np.array(up[0][0])[1] > 0  # 3-D: x east, y north, z up
    time_s, _ = recording.scalars("vehicles/v2/airspeed_mps/truth")
    assert len(time_s) == 41
    assert len(recording.scalars("vehicles/v2/airspeed_mps/command")[0]) == 0  # no on_commands, no commands


def test_no_output_is_refused():
    mission = load_mission(MISSIONS / "paper_example.toml")
    with pytest.raises(ValueError, match="needs an output"):
        RerunLogger(mission, RerunOutput())
    with pytest.raises(ValueError, match="expected a Rerun gRPC URL"):
        RerunOutput(connect_url="http://127.0.0.1:9876")


def test_an_rrd_path_given_as_text_becomes_a_path():
    assert RerunOutput.from_text("runs/a/run.rrd").rrd_path == Path("runs/a/run.rrd")
    assert RerunOutput.from_text(None, spawn=True) == RerunOutput(spawn=True)
    with pytest.raises(TypeError):
        RerunOutput(rrd_path="runs/a/run.rrd")  # a str here would fail only when the file is opened


def test_a_run_without_rerun_writes_no_recording(circle_run, tmp_path):
    mission, _, _ = circle_run
    out = tmp_path / "quiet"
    out.mkdir()
    (out / "run.rrd").write_bytes(b"stale")
    summary = run_mission(mission, out, rerun=False).summary
    assert not (out / "run.rrd").exists()
    assert json.loads((out / "summary.json").read_text())["vehicles"] == summary["vehicles"]
