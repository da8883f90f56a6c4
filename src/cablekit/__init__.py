"""cablekit: kinetostatics, workspace, motion and elastic simulation of cable-driven
parallel robots, with the Cable-Driven Schoenflies-Motion Generator (CDSMG) built in.

Data flows one way: robot file -> :class:`RobotSpec` -> compiled :class:`Robot` -> free
functions over batched arrays -> result objects. SI units, radians, batch axes first.
"""

from .errors import (
    BudgetError,
    CablekitError,
    InputError,
    MissingExtraError,
    OutputPathError,
    RobotDefinitionError,
    ShapeError,
)
from .kinematics import (
    ForwardKinematicsResult,
    InverseKinematicsResult,
    branch_lengths,
    branch_vectors,
    coordinate_jacobian,
    coordinates_from_pose,
    exit_pulley_geometry,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    paid_out_lengths,
    paper_jacobians,
    pose_from_coordinates,
)
from .model import Robot, RobotSpec, builtin_names, load_robot
from .sag import CableStaticsResult, cable_statics, sag_inverse_kinematics
from .sag_forward import SagForwardKinematicsResult, sag_forward_kinematics
from .spatial import (
    euler_from_rotation,
    planar_angle,
    quaternion_from_rotation,
    rotation_from_euler,
    rotation_from_quaternion,
    rotation_from_rpy,
    rpy_from_rotation,
    tilt_angle,
)
from .statics import (
    TensionOptions,
    TensionResult,
    external_wrench,
    motor_torques,
    solve_tensions,
    tension_violations,
    wrench_matrix,
)

__version__ = "0.1.0"

__all__ = [
    "BudgetError",
    "CableStaticsResult",
    "CablekitError",
    "ForwardKinematicsResult",
    "InputError",
    "InverseKinematicsResult",
    "MissingExtraError",
    "OutputPathError",
    "Robot",
    "RobotDefinitionError",
    "RobotSpec",
    "ShapeError",
    "TensionOptions",
    "TensionResult",
    "branch_lengths",
    "branch_vectors",
    "exit_pulley_geometry",
    "builtin_names",
    "cable_statics",
    "coordinate_jacobian",
    "coordinates_from_pose",
    "euler_from_rotation",
    "external_wrench",
    "forward_kinematics",
    "inverse_kinematics",
    "jacobian",
    "load_robot",
    "motor_torques",
    "paid_out_lengths",
    "paper_jacobians",
    "planar_angle",
    "pose_from_coordinates",
    "quaternion_from_rotation",
    "rotation_from_euler",
    "rotation_from_quaternion",
    "rotation_from_rpy",
    "rpy_from_rotation",
    "sag_inverse_kinematics",
    "sag_forward_kinematics",
    "SagForwardKinematicsResult",
    "solve_tensions",
    "tension_violations",
    "tilt_angle",
    "wrench_matrix",
]
