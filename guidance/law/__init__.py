"""The paper's control laws on SE(2), as pure functions on numpy: SE(2) helpers and
saturations (Sec. II-A), the forward-motion tracker (Theorem 1), adjoint orbits and
formation types (Props 1-4), tree formations (Prop 5, Theorem 2), the root's profile and
heading hold, the parents' rate estimates, re-parenting after a loss, and the controller
that holds one agent per follower. No I/O: imports only numpy and :mod:`contract`, the
bottom of ``guidance``.
"""

from guidance.law.adjoint import (
    Offset,
    SingularTaskError,
    adjoint_orbit,
    adjoint_orbit_parts,
    adjoint_velocity,
    adjoint_velocity_vector,
    is_singular,
    task_pose,
    theta_bar,
)
from guidance.law.air_demand import AirDemand, air_demand, ground_circle_demand
from guidance.law.controller import FormationController, FormationSpec, GuidanceCommand, LeaderFrame, VirtualLeader
from guidance.law.formation import (
    AirspeedBounds,
    Classification,
    FormationType,
    Motion,
    airspeed_bounds,
    classify,
    follower_command,
    follower_target,
    measured_motion,
    steady_velocities,
)
from guidance.law.profile import LeaderProfile, ProfileSample, Segment
from guidance.law.rates import RateEstimator
from guidance.law.reparent import (
    PROFILE,
    REJOIN_HOLD_S,
    Event,
    Reparenter,
    composed_offset,
    effective_links,
    slot_poses,
    successor_order,
)
from guidance.law.root import RootHeadingHold
from guidance.law.saturation import Saturation, SaturationKind
from guidance.law.se2 import (
    IDENTITY,
    Pose,
    adjoint,
    adjoint_matrix,
    compose,
    cos_sin,
    inverse,
    relative,
    relative_parts,
    rotation,
    se2_hat,
    se2_vee,
    so2_hat,
    so2_vee,
    unicycle_displacement,
    wrap_angle,
)
from guidance.law.tracker import Target, TrackerGains, TrackerOutput, lyapunov, track
from guidance.law.tree import FormationTree, Link, Member, TreeError, tree_problems

__all__ = [
    "IDENTITY",
    "PROFILE",
    "REJOIN_HOLD_S",
    "AirDemand",
    "AirspeedBounds",
    "Classification",
    "Event",
    "FormationController",
    "FormationSpec",
    "FormationTree",
    "FormationType",
    "GuidanceCommand",
    "LeaderFrame",
    "LeaderProfile",
    "Link",
    "Member",
    "Motion",
    "Offset",
    "Pose",
    "ProfileSample",
    "RateEstimator",
    "Reparenter",
    "RootHeadingHold",
    "Saturation",
    "SaturationKind",
    "Segment",
    "SingularTaskError",
    "Target",
    "TrackerGains",
    "TrackerOutput",
    "TreeError",
    "VirtualLeader",
    "adjoint",
    "adjoint_matrix",
    "adjoint_orbit",
    "adjoint_orbit_parts",
    "adjoint_velocity",
    "adjoint_velocity_vector",
    "air_demand",
    "airspeed_bounds",
    "classify",
    "compose",
    "composed_offset",
    "cos_sin",
    "effective_links",
    "follower_command",
    "follower_target",
    "ground_circle_demand",
    "inverse",
    "is_singular",
    "lyapunov",
    "measured_motion",
    "relative",
    "relative_parts",
    "rotation",
    "se2_hat",
    "se2_vee",
    "slot_poses",
    "so2_hat",
    "so2_vee",
    "steady_velocities",
    "successor_order",
    "task_pose",
    "theta_bar",
    "track",
    "tree_problems",
    "unicycle_displacement",
    "wrap_angle",
]
