"""The joint space of a trajectory with stretching or sagging cables (docs/cable-models.md).

:func:`sag_joint_space` takes a straight-cable :class:`~cablekit.trajectory.JointSpaceProfile`
and gives, sample by sample, the paid-out lengths that the cable model needs: the
unstretched length ``L0`` of each cable at the static equilibrium of the pose
(:func:`cablekit.cable_statics`: gravity and the pulley moment ``gamma``; the d'Alembert
loads of a quasi-static profile are not included), plus the loop term ``e_i r_p alpha``.
Drum and motor angles count from the home pose's paid-out lengths under the same model,
as the straight profile's count from its own, so that both start at zero at home.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..kinematics import paid_out_lengths
from ..results import Result, jsonable, new_axes
from ..sag import cable_model_of, cable_statics
from ..transmission import motor_angles_from_drum_angles, torque_matrix
from . import limits as _limits
from .joint_space import JointSpaceProfile, check_limits

__all__ = ["SagJointSpace", "sag_joint_space", "sag_profile"]


@dataclass(frozen=True)
class SagJointSpace(Result):
    """Paid-out lengths, drum and motor angles of a trajectory under a cable model.

    Shapes: T samples, m branches, d drums, k motors; time first.

    Attributes
    ----------
    t : ndarray (T,)
        s.
    cable_model : str
    cable_lengths : ndarray (T, m)
        Paid-out lengths ``L0 + e_i r_p alpha`` (m).
    cable_speeds : ndarray (T, m)
        Their time derivatives by central differences (m/s; one-sided at the ends).
    length_change : ndarray (T, m)
        ``cable_lengths`` minus the straight profile's (m).
    drum_angles : ndarray (T, d)
        From the home pose under the same model (rad).
    motor_angles : ndarray (T, k)
        (rad).
    tensions, exit_tensions : ndarray (T, m)
        Tensions at the anchors and at the exits (N).
    status : ndarray (T,) of str
        :func:`cablekit.cable_statics`' per sample.
    message : str
    """

    t: np.ndarray
    cable_model: str
    cable_lengths: np.ndarray
    cable_speeds: np.ndarray
    length_change: np.ndarray
    drum_angles: np.ndarray
    motor_angles: np.ndarray
    tensions: np.ndarray
    exit_tensions: np.ndarray
    status: np.ndarray
    message: str = field(default="")

    @property
    def ok(self) -> np.ndarray:
        """``status == 'ok'`` per sample, shape (T,)."""
        return self.status == "ok"

    def to_dict(self) -> dict:
        """The attributes as nested lists (s, m, m/s, rad, N), with ``ok``."""
        return jsonable(
            {
                "t": self.t,
                "cable_model": self.cable_model,
                "cable_lengths": self.cable_lengths,
                "cable_speeds": self.cable_speeds,
                "length_change": self.length_change,
                "drum_angles": self.drum_angles,
                "motor_angles": self.motor_angles,
                "tensions": self.tensions,
                "exit_tensions": self.exit_tensions,
                "status": self.status,
                "ok": self.ok,
                "message": self.message,
            }
        )

    def plot(self, ax=None):
        """The length change against the straight profile, per cable, over time (mm).

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="SagJointSpace.plot")
        for i in range(self.length_change.shape[-1]):
            ax.plot(self.t, 1e3 * self.length_change[:, i], label=str(i + 1))
        ax.set_xlabel("t (s)")
        ax.set_ylabel("paid-out length - straight (mm)")
        ax.legend(fontsize="small", ncol=2)
        ax.set_title(f"{self.cable_model} cables: {self.message}")
        return ax


def sag_joint_space(
    profile: JointSpaceProfile,
    *,
    cable_model: str | None = None,
    gamma=0.0,
    method: str = "auto",
) -> SagJointSpace:
    """Joint space of a straight-cable profile under a cable model.

    Parameters
    ----------
    profile : JointSpaceProfile
        From :func:`cablekit.trajectory.joint_space_profile` (its robot and samples).
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        Default: the robot's.
    gamma : array_like, shape (T,), optional
        Pulley moment at each sample (N m).
    method : str
        The tension distribution (:func:`cablekit.solve_tensions`).

    Returns
    -------
    SagJointSpace
    """
    robot = profile.robot
    cm = cable_model_of(robot, cable_model)
    s = profile.sample
    res = cable_statics(
        robot, s.position, rotation=s.rotation, gamma=gamma, cable_model=cm, method=method
    )
    home = cable_statics(
        robot, robot.home_position, rotation=robot.home_rotation, cable_model=cm, method=method
    )
    rho = paid_out_lengths(robot, res.unstretched_lengths, s.alpha)
    rho_home = paid_out_lengths(robot, home.unstretched_lengths, robot.home_alpha)
    b = robot.branch_of_drum
    robot.require("the joint space under a cable model (motor angles)", "drum_radius")
    theta = (rho[..., b] - rho_home[b]) / robot.drum_radius
    speeds = np.gradient(rho, s.t, axis=0) if len(s.t) > 1 else np.zeros_like(rho)
    ok = res.status == "ok"
    return SagJointSpace(
        t=np.array(s.t),
        cable_model=cm,
        cable_lengths=rho,
        cable_speeds=speeds,
        length_change=rho - profile.cable_lengths,
        drum_angles=theta,
        motor_angles=motor_angles_from_drum_angles(robot, theta),
        tensions=np.array(res.tensions),
        exit_tensions=np.array(res.exit_tensions),
        status=np.array(res.status),
        message=f"{int(ok.sum())} of {ok.size} samples in equilibrium within the limits "
        f"({cm} cables)",
    )


def sag_profile(
    profile: JointSpaceProfile,
    *,
    cable_model: str | None = None,
    gamma=0.0,
    method: str = "auto",
) -> JointSpaceProfile:
    """A straight-cable profile with its joint space under a cable model, for export.

    The paid-out lengths, their speeds, the drum and motor angles and rates come from
    :func:`sag_joint_space` (accelerations by central differences of the speeds); with
    ``static`` dynamics the tensions are the cable model's exit tensions (the winches'
    load), their statuses :func:`cablekit.cable_statics`' and the motor torques from them;
    a quasi-static profile keeps its own tensions and torques (the cable model's statics
    omit the d'Alembert loads). The limits are checked again on the new arrays, a sample
    whose catenary fixed point does not converge flagged ``equilibrium``. The export
    columns are the straight profile's.

    Parameters
    ----------
    profile : JointSpaceProfile
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        Default: the robot's. ``straight`` returns ``profile`` itself.
    gamma : array_like, shape (T,), optional
        Pulley moment at each sample (N m).
    method : str
        The tension distribution.

    Returns
    -------
    JointSpaceProfile
    """
    robot = profile.robot
    cm = cable_model_of(robot, cable_model)
    if cm == "straight":
        return profile
    sj = sag_joint_space(profile, cable_model=cm, gamma=gamma, method=method)
    t = sj.t
    acc = np.gradient(sj.cable_speeds, t, axis=0) if len(t) > 1 else np.zeros_like(sj.cable_speeds)
    b = robot.branch_of_drum
    drum_rates = sj.cable_speeds[:, b] / robot.drum_radius
    drum_acc = acc[:, b] / robot.drum_radius
    new = {
        "cable_lengths": sj.cable_lengths,
        "cable_speeds": sj.cable_speeds,
        "cable_accelerations": acc,
        "motor_angles": sj.motor_angles,
        "motor_rates": motor_angles_from_drum_angles(robot, drum_rates),
        "motor_accelerations": motor_angles_from_drum_angles(robot, drum_acc),
        "violations": (),
    }
    if profile.dynamics == "static" and profile.tensions is not None:
        new["tensions"] = sj.exit_tensions
        new["tension_status"] = sj.status
        if profile.motor_torques is not None:
            new["motor_torques"] = sj.exit_tensions @ torque_matrix(robot).T
    out = replace(profile, **new)
    # The drums count from the home pose under the same model (sag_joint_space).
    object.__setattr__(out, "drum_angles", sj.drum_angles)
    object.__setattr__(out, "drum_rates", drum_rates)
    object.__setattr__(out, "drum_accelerations", drum_acc)
    found = check_limits(out)
    found += _limits.flag("equilibrium", "", t, sj.status == "not-converged")
    found.sort(key=lambda v: (v["first_time"], v["quantity"], v["name"]))
    object.__setattr__(out, "violations", tuple(found))
    return out
