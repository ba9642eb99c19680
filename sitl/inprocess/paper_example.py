"""The paper's numerical example (Sec. V-A), on ideal unicycles, in process.

Three vehicles in the tree 0 -> 1 -> 2, v0 = 0.06 m/s, omega0 = 0.05 rad/s,
g0 = (0, 0, 0), g1 = (-pi/4, 0, -0.2), g2 = (pi/4, 0, 0.2) as (theta, x, y),
k1 = k2 = 0.3, p_bar_01 = (-0.1, -0.1), p_bar_12 = (0, 0.2), sigma = tanh element-wise
(the paper's example saturation; no length scale, so L = 1 m). The paper gives no
integration step; 0.01 s is used, with exact unicycle integration between steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from aircraft import Unicycle
from guidance.law import (
    FormationSpec,
    FormationTree,
    LeaderProfile,
    Member,
    Offset,
    Pose,
    ProfileSample,
    Saturation,
    SaturationKind,
    TrackerGains,
    relative,
    steady_velocities,
)
from sitl.inprocess.loop import SimulationRecord, simulate

LEADER_SPEED_MPS = 0.06
LEADER_TURN_RATE_RPS = 0.05
STEP_S = 0.01
INITIAL_POSES = {
    "v0": Pose(0.0, 0.0, 0.0),
    "v1": Pose(-math.pi / 4, 0.0, -0.2),
    "v2": Pose(math.pi / 4, 0.0, 0.2),
}


def spec(saturation: Saturation | None = None) -> FormationSpec:
    """The example's tree, profile and gains (element-wise tanh unless told otherwise)."""
    tree = FormationTree(
        (
            Member("v0"),
            Member("v1", "v0", Offset(-0.1, -0.1)),
            Member("v2", "v1", Offset(0.0, 0.2)),
        )
    )
    gains = TrackerGains(
        k1_mps=0.3,
        k2_rps=0.3,
        position_saturation=saturation or Saturation(SaturationKind.TANH, 1.0),
    )
    return FormationSpec(tree, LeaderProfile.constant(LEADER_SPEED_MPS, LEADER_TURN_RATE_RPS), gains)


def vehicles() -> dict[str, Unicycle]:
    """Unicycles at the example's initial configurations."""
    return {
        name: Unicycle(name, pose.x_m, pose.y_m, pose.theta_rad, LEADER_SPEED_MPS, physics_dt_s=STEP_S)
        for name, pose in INITIAL_POSES.items()
    }


def run(duration_s: float = 400.0, saturation: Saturation | None = None) -> SimulationRecord:
    """Fly the example for ``duration_s`` at the 0.01 s step."""
    return simulate(spec(saturation), vehicles(), duration_s, STEP_S)


@dataclass(frozen=True)
class ExampleResult:
    """Final relative positions, speeds and what Prop 1 predicts for them."""

    relative_01_m: tuple[float, float]
    relative_12_m: tuple[float, float]
    speeds_mps: dict[str, float]
    predicted_speeds_mps: dict[str, float]
    min_airspeed_mps: float


def summarize(record: SimulationRecord) -> ExampleResult:
    """Read the steady state off the last tick."""
    k = len(record.time_s) - 1
    g = {name: record.pose(name, k) for name in record.names}
    r01, r12 = relative(g["v0"], g["v1"]), relative(g["v1"], g["v2"])
    predicted = steady_velocities(spec().tree, ProfileSample(LEADER_SPEED_MPS, LEADER_TURN_RATE_RPS))
    return ExampleResult(
        (r01.x_m, r01.y_m),
        (r12.x_m, r12.y_m),
        {name: float(record.airspeed_mps[k, record.column(name)]) for name in record.names},
        {name: v for name, (v, _) in predicted.items()},
        float(record.airspeed_mps.min()),
    )


def report(result: ExampleResult) -> str:
    """A short text table of the example's outcome."""
    lines = [
        "Paper example (Sec. V-A), 0 -> 1 -> 2 on unicycles",
        f"  p_01 in frame 0: ({result.relative_01_m[0]:+.6f}, {result.relative_01_m[1]:+.6f}) m   task (-0.1, -0.1)",
        f"  p_12 in frame 1: ({result.relative_12_m[0]:+.6f}, {result.relative_12_m[1]:+.6f}) m   task ( 0.0, +0.2)",
        "  vehicle   speed m/s   Prop 1 m/s",
    ]
    for name, v in result.speeds_mps.items():
        lines.append(f"  {name:<8} {v:10.6f}   {result.predicted_speeds_mps[name]:10.6f}")
    lines.append(f"  lowest speed over the run: {result.min_airspeed_mps:.6f} m/s (> 0: forward motion kept)")
    return "\n".join(lines)
