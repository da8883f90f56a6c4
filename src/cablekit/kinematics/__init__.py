"""Inverse and forward kinematics, Jacobians (batched over poses).

Conventions (design reference sections 2, 4, 5):

- Branch vector ``l_i u_i = p + R b_i - a_i`` (from exit A_i to anchor B_i).
- Paid-out length ``rho_i = l_i + e_i r_p alpha`` (e = loop signs; 0 off the loop).
- Drum angle ``theta_i = (rho_i - rho_i(home)) / r_w``, positive when paying out.
- Motor angles read from the drums through the transmission's left inverse; the
  reachability residual is what the transmission cannot produce (m of cable).
- Exact Jacobian ``rho_dot = J t`` with ``t = [p_dot; omega; alpha_dot]`` and rows
  ``J_i = [u_i, (R b_i) x u_i, e_i r_p]``, shape (..., m, 7).
- Over a swivel pulley at the exit (``exit_pulley`` in the robot file; docs/cable-models.md)
  the branch length is the wrapped arc plus the free segment, ``l_i = r_i beta_i + L_i``,
  and ``u_i`` is the unit free segment from the tangent point T_i to B_i (the gradient of
  ``l_i``, by the envelope property): the branch vector is ``B_i - T_i``.

Degenerate input policy: a branch shorter than :data:`MIN_LENGTH` has no direction; its unit
vector is set to zero and the pose is flagged ``degenerate`` (never a NaN). A pose whose
numbers overflow (lengths of 1e200 m) has the status ``non-finite`` and is not reachable.
Geometry and tolerances come from the kinetostatic core (:mod:`cablekit.kernels`).

The functions live in submodules and are imported from here: :mod:`.branches` (branch
vectors and lengths, exit pulleys, paid-out lengths, drum and motor angles), :mod:`.inverse`
(inverse kinematics), :mod:`.jacobians` (the exact, coordinate and paper's Jacobians, the
generalised coordinates) and :mod:`.forward` (forward kinematics).
"""

from __future__ import annotations

from ..kernels.tolerances import MIN_LENGTH, REACHABILITY_ATOL
from .branches import (
    branch_lengths,
    branch_vectors,
    check_position,
    drum_angles_from_paid_out,
    exit_pulley_geometry,
    paid_out_from_drum_angles,
    paid_out_lengths,
    pose_rotation,
)
from .branches import paid_out_from_motor_angles as paid_out_from_motor_angles
from .forward import ForwardKinematicsResult, forward_kinematics
from .inverse import NUMBA_MIN_BATCH as NUMBA_MIN_BATCH
from .inverse import InverseKinematicsResult, inverse_kinematics
from .inverse import radius_for_reachability as radius_for_reachability
from .jacobians import (
    coordinate_jacobian,
    coordinates_from_pose,
    jacobian,
    paper_jacobians,
    pose_from_coordinates,
)

__all__ = [
    "MIN_LENGTH",
    "REACHABILITY_TOLERANCE",
    "InverseKinematicsResult",
    "ForwardKinematicsResult",
    "pose_rotation",
    "check_position",
    "branch_vectors",
    "branch_lengths",
    "exit_pulley_geometry",
    "paid_out_lengths",
    "drum_angles_from_paid_out",
    "paid_out_from_drum_angles",
    "inverse_kinematics",
    "jacobian",
    "coordinate_jacobian",
    "pose_from_coordinates",
    "coordinates_from_pose",
    "paper_jacobians",
    "forward_kinematics",
]

REACHABILITY_TOLERANCE = REACHABILITY_ATOL
"""Largest reachability residual (m of cable) for a pose of metre-size lengths to count as
reachable; for long cables the round-off term of
:func:`cablekit.kernels.tolerances.reachability_tolerance` is added."""
