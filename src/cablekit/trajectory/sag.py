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

from dataclasses import dataclass, field

import numpy as np

from ..kinematics import paid_out_lengths
from ..results import Result, jsonable, new_axes
from ..sag import cable_model_of, cable_statics
from ..transmission import motor_angles_from_drum_angles
from .joint_space import JointSpaceProfile

__all__ = ["SagJointSpace", "sag_joint_space"]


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
