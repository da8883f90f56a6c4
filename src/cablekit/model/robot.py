"""The compiled robot: frozen, validated, stacked arrays built once from a :class:`RobotSpec`.

Everything numerical in cablekit takes a :class:`Robot`. It is never mutated; variants (a
perturbed geometry for an error study, another static model) are made with
:meth:`Robot.replace`, which re-derives the dependent arrays.

Index conventions
-----------------
- Branches ``0..m-1`` in file order (``cable_names``). A *branch* is one straight cable
  segment from its exit point ``A_i`` to its anchor ``B_i``; the two ends of a cable loop are
  two branches.
- Drums ``0..d-1`` in file order (``drum_names``); every drum winds exactly one branch
  (``branch_of_drum``), so ``d == m``.
- Motors ``0..k-1`` in file order (``motor_names``).
- Twist coordinates (the columns of the Jacobian, the rows of the full wrench):
  ``TWIST = ("x", "y", "z", "rx", "ry", "rz", "alpha")``: linear velocity of P, angular
  velocity of the platform (base frame) and pulley rate.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import InputError, ShapeError
from ..kernels.pulley import exit_pulley_geometry
from ..spatial import rotation_from_rpy
from ..transmission import left_inverse

TWIST = ("x", "y", "z", "rx", "ry", "rz", "alpha")
"""Names of the 7 components of the full twist / full wrench."""

MOTIONS = ("spatial", "translational", "planar", "planar-point", "point")
"""Platform motion types.

- ``spatial``: 6-DOF rigid body, coordinates x, y, z, roll, pitch, yaw.
- ``translational``: rigid body whose orientation is held at the identity by the mechanism
  (parallelograms), coordinates x, y, z (plus alpha with a loop). The CDSMG.
- ``planar``: rigid body in a coordinate plane (:data:`PLANES`, x-y by default), coordinates
  the two in-plane positions and the angle about the plane's normal (x, y, yaw in x-y;
  x, z, pitch in x-z; y, z, roll in y-z).
- ``planar-point``: point mass in a coordinate plane, coordinates the two in-plane positions.
- ``point``: point mass in space, coordinates x, y, z.
"""

PLANES = ("xy", "xz", "yz")
"""The coordinate planes a planar robot may live in (through the origin of F0: the normal
coordinate of every exit point, anchor and pose is 0)."""

PLANE_AXES = {"xy": (0, 1, 2), "xz": (0, 2, 1), "yz": (1, 2, 0)}
"""Per plane: the two in-plane axes and the normal axis (indices into x, y, z)."""

ANGLE_ABOUT = ("roll", "pitch", "yaw")
"""The name of the angle about x, y, z: a planar body in the x-z plane turns by ``pitch``
about +y (``R = Ry(pitch)``), in the y-z plane by ``roll`` about +x, in the x-y plane by
``yaw`` about +z."""

# Coordinates of each motion type (without the pulley angle).
MOTION_COORDINATES = {
    "spatial": ("x", "y", "z", "roll", "pitch", "yaw"),
    "translational": ("x", "y", "z"),
    "planar": ("x", "y", "yaw"),
    "planar-point": ("x", "y"),
    "point": ("x", "y", "z"),
}

# Rows of the full 7-wrench [f; m; pulley] kept by each static model, per motion type
# (the pulley row is added when the robot has a loop).
_FULL_ROWS = {
    "spatial": (0, 1, 2, 3, 4, 5),
    "translational": (0, 1, 2, 3, 4, 5),
    "planar": (0, 1, 5),
    "planar-point": (0, 1),
    "point": (0, 1, 2),
}
_TRANSLATIONAL_ROWS = {
    "spatial": (0, 1, 2),
    "translational": (0, 1, 2),
    "planar": (0, 1),
    "planar-point": (0, 1),
    "point": (0, 1, 2),
}


def motion_coordinates(motion: str, plane: str | None = None) -> tuple[str, ...]:
    """The generalised coordinates of a motion type (without the pulley angle), in the
    given plane for the planar motions (default x-y)."""
    if motion not in ("planar", "planar-point"):
        return MOTION_COORDINATES[motion]
    i, j, k = PLANE_AXES[plane or "xy"]
    c = ("xyz"[i], "xyz"[j])
    return c + (ANGLE_ABOUT[k],) if motion == "planar" else c


def motion_rows(motion: str, plane: str | None, model: str) -> tuple[int, ...]:
    """Rows of the full 7-wrench [f; m; pulley] kept by a static model (``full`` or
    ``translational``) of a motion type, without the pulley row."""
    if motion not in ("planar", "planar-point"):
        return (_FULL_ROWS if model == "full" else _TRANSLATIONAL_ROWS)[motion]
    i, j, k = PLANE_AXES[plane or "xy"]
    if motion == "planar" and model == "full":
        return (i, j, 3 + k)
    return (i, j)


STATIC_MODELS = ("full", "translational")
PULLEY_LOADS = ("platform", "environment")


def _frozen(a, dtype=float) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Pulley:
    """The pulley embedded in the platform, turned by a cable loop.

    Attributes
    ----------
    center : ndarray, shape (3,)
        Centre in the platform frame F1 (m).
    axis : ndarray, shape (3,)
        Unit rotation axis in F1; alpha is positive counter-clockwise about it.
    radius : float
        r_p (m).
    inertia : float
        Moment of inertia about the axis (kg m^2).
    friction : float
        Viscous friction coefficient of the bearing (N m s / rad).
    """

    center: np.ndarray
    axis: np.ndarray
    radius: float
    inertia: float
    friction: float = 0.0


@dataclass(frozen=True)
class Parallelogram:
    """A declared parallelogram: two sides, each the mean of one or more branches.

    The design condition is ``a_j - a_i == b_j - b_i`` with side i, j exit and anchor points
    averaged over the side's branches (cable 12 is the mean of branches 1 and 2).
    """

    name: str
    side_a: tuple[int, ...]
    side_b: tuple[int, ...]


@dataclass(frozen=True, eq=False)
class Robot:
    """A compiled cable robot. Build it with :func:`cablekit.load_robot` or
    :meth:`Robot.from_spec`; never by hand.

    Attributes (shapes: m branches, d = m drums, k motors)
    -------------------------------------------------------
    name, description : str
    motion : str
        One of :data:`MOTIONS`.
    cable_names : tuple of str, length m
    exit_points : ndarray (m, 3)
        a_i in F0 (m).
    anchors : ndarray (m, 3)
        b_i in F1 (m).
    tension_limits : ndarray (m, 2)
        [tau_min, tau_max] (N).
    stiffness : ndarray (m,)
        Axial stiffness EA (N).
    damping : ndarray (m,)
        Kelvin-Voigt damping coefficient times length, c_i * L_i (N s); the branch damping
        is ``damping / L``.
    cable_diameter : ndarray (m,)
        For interference checks (m).
    linear_density : ndarray (m,)
        Mass per length (kg/m), used only for reporting cable sag.
    max_cable_speed : ndarray (m,)
        Paid-out speed limit (m/s); inf when not given.
    loop_sign : ndarray (m,)
        e_i: paid-out length is ``rho_i = l_i + e_i r_p alpha``; 0 for ordinary branches.
    pulley : Pulley or None
    drum_names : tuple of str, length d
    drum_radius : ndarray (d,)
        r_w (m); NaN when the robot file gives none (``has_drum_radius`` is False).
    branch_of_drum : ndarray (d,) of int
    drum_of_branch : ndarray (m,) of int
    motor_names : tuple of str, length k
    motor_torque_limit, motor_speed_limit : ndarray (k,)
        inf when not given (N m, rad/s).
    drum_from_motor : ndarray (d, k)
        theta_drum = drum_from_motor @ theta_motor (the composed J_DD*).
    motor_from_drum : ndarray (k, d)
        A left inverse of ``drum_from_motor`` that reads each motor from a drum it drives
        directly (the encoder reading), or the pseudo-inverse where no such drum exists.
    parallelograms : tuple of Parallelogram
    parallelogram_tolerance : float
        Allowed residual of the design condition (m).
    mass : float
        Platform mass (kg).
    center_of_mass : ndarray (3,)
        c in F1 (m).
    inertia : ndarray (3, 3)
        Platform inertia about the centre of mass, in F1 (kg m^2).
    box_size : ndarray (3,)
        Platform box edges along x1, y1, z1 (m), centred on P.
    gravity : ndarray (3,)
        g in F0 (m/s^2).
    static_model : str
        The default static model, ``full`` or ``translational``.
    static_models : tuple of str
        The static models that are meaningful for this robot (``cdsmg-a``: translational).
    pulley_load : str
        ``platform`` or ``environment``.
    home_position : ndarray (3,)
    home_alpha : float
    home_rpy : ndarray (3,)
    frame_bounds : ndarray (3, 2) or None
        The frame's box [min, max] per axis (m), for views and default grids.
    workspace_bounds : ndarray (3, 2) or None
        Default workspace grid bounds (m).
    plane : {'xy', 'xz', 'yz'} or None
        The plane of a planar robot (``planar``, ``planar-point``); None for the others.
    exit_pulley_radius : ndarray (m,)
        Radius r_i of the swivel pulley at each exit point (m); 0: no pulley, a straight
        branch from A_i (docs/cable-models.md).
    exit_pulley_axis : ndarray (m, 3)
        Unit swivel axis of each pulley in F0, the way the cable travels from its winch into
        the wheel; ``[0, 0, 1]`` where there is no pulley (unused there).
    exit_pulley_max_wrap : ndarray (m,)
        Largest wrap angle each pulley allows (rad); pi where there is no pulley.
    cable_model : str
        The default cable model of the sag-aware analyses (:mod:`cablekit.sag`):
        ``straight``, ``elastic`` or ``catenary`` (``statics.cable_model``).
    """

    name: str
    description: str
    motion: str
    cable_names: tuple[str, ...]
    exit_points: np.ndarray
    anchors: np.ndarray
    tension_limits: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    cable_diameter: np.ndarray
    linear_density: np.ndarray
    max_cable_speed: np.ndarray
    loop_sign: np.ndarray
    pulley: Pulley | None
    drum_names: tuple[str, ...]
    drum_radius: np.ndarray
    branch_of_drum: np.ndarray
    motor_names: tuple[str, ...]
    motor_torque_limit: np.ndarray
    motor_speed_limit: np.ndarray
    drum_from_motor: np.ndarray
    parallelograms: tuple[Parallelogram, ...]
    parallelogram_tolerance: float
    mass: float
    center_of_mass: np.ndarray
    inertia: np.ndarray
    box_size: np.ndarray
    gravity: np.ndarray
    static_model: str
    pulley_load: str
    static_models: tuple[str, ...]
    home_position: np.ndarray
    home_alpha: float
    home_rpy: np.ndarray
    frame_bounds: np.ndarray | None = None
    workspace_bounds: np.ndarray | None = None
    plane: str | None = None
    exit_pulley_radius: np.ndarray | None = None
    exit_pulley_axis: np.ndarray | None = None
    exit_pulley_max_wrap: np.ndarray | None = None
    cable_model: str = "straight"
    source: str | None = field(default=None, compare=False)

    def __post_init__(self):
        # No exit pulleys unless given: the straight branches of every robot built so far.
        m = len(self.cable_names)
        if self.exit_pulley_radius is None:
            object.__setattr__(self, "exit_pulley_radius", np.zeros(m))
        if self.exit_pulley_axis is None:
            object.__setattr__(self, "exit_pulley_axis", np.tile([0.0, 0.0, 1.0], (m, 1)))
        if self.exit_pulley_max_wrap is None:
            object.__setattr__(self, "exit_pulley_max_wrap", np.full(m, np.pi))
        # Freeze every array so a compiled robot can be shared between threads and cached.
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray) and v.flags.writeable:
                v = v.copy()
                v.setflags(write=False)
                object.__setattr__(self, f.name, v)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_spec(cls, spec, source: str | None = None) -> Robot:
        """Compile a validated :class:`cablekit.model.spec.RobotSpec`."""
        # model.compile and model.io build Robots, so they import this module at their top.
        from .compile import compile_spec

        return compile_spec(spec, source=source)

    @classmethod
    def from_file(cls, path) -> Robot:
        """Load a YAML/JSON robot file (or a built-in robot name)."""
        # model.io imports this module at its top.
        from .io import load_robot

        return load_robot(path)

    def replace(self, **changes) -> Robot:
        """A copy with some attributes changed (derived arrays are re-derived).

        For variants of a compiled robot (perturbed geometry, other limits). The changed
        arrays are checked against the robot's sizes (m branches, d drums, k motors) and
        for finite values; a change that alters the sizes must change every array of that
        size together.

        Raises
        ------
        ShapeError
            An array of the wrong shape.
        InputError
            An unknown attribute, or an array holding a NaN (or an inf outside the limits).
        """

        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise InputError(
                f"Robot.replace: unknown attribute(s) {unknown}; attributes are {sorted(names)}"
            )
        new = dataclasses.replace(self, **changes)
        new._check_shapes(sorted(changes))
        return new

    def _check_shapes(self, fields) -> None:

        m, d, k = self.n_cables, self.n_drums, self.n_motors
        expected = {
            "exit_points": (m, 3),
            "anchors": (m, 3),
            "tension_limits": (m, 2),
            "stiffness": (m,),
            "damping": (m,),
            "cable_diameter": (m,),
            "linear_density": (m,),
            "max_cable_speed": (m,),
            "loop_sign": (m,),
            "exit_pulley_radius": (m,),
            "exit_pulley_axis": (m, 3),
            "exit_pulley_max_wrap": (m,),
            "drum_radius": (d,),
            "branch_of_drum": (d,),
            "motor_torque_limit": (k,),
            "motor_speed_limit": (k,),
            "drum_from_motor": (d, k),
            "center_of_mass": (3,),
            "inertia": (3, 3),
            "box_size": (3,),
            "gravity": (3,),
            "home_position": (3,),
            "home_rpy": (3,),
        }
        # Limits may be inf (no limit); every other changed array must be finite.
        may_be_inf = ("max_cable_speed", "motor_torque_limit", "motor_speed_limit")
        for name in fields:
            if name not in expected:
                continue
            a = getattr(self, name)
            if a.shape != expected[name]:
                raise ShapeError(
                    f"Robot.replace: {name}: expected shape {expected[name]}, got {a.shape}"
                )
            bad = np.isnan(a) if name in may_be_inf else ~np.isfinite(a)
            if np.any(bad):
                raise InputError(f"Robot.replace: {name}: expected finite numbers, got {a}")

    # ------------------------------------------------------------------ optional fields
    def require(self, analysis: str, *fields: str) -> None:
        """Refuse an analysis that needs a field the robot file does not give.

        Stiffness (``cable_defaults.stiffness`` or per cable) and the platform's inertia
        (``platform.inertia`` or a box ``size``) are needed only by the analyses that use
        them (simulation, stiffness, modes, equilibrium on elastic cables); the drum radius
        (``drums`` or ``cable_defaults.drum_radius``) only by those that turn cable lengths
        into drum and motor angles or tensions into motor torques (forward kinematics from
        motor angles, a trajectory's motor columns and export, reconstruction, calibration,
        motor limits). Kinematics, statics and workspaces do without any of them.

        Parameters
        ----------
        analysis : str
            Named in the error (``simulation``, ``stiffness matrix``, ...).
        fields : {'stiffness', 'inertia', 'drum_radius'}

        Raises
        ------
        InputError
        """

        for f in fields:
            if f == "stiffness":
                missing = np.flatnonzero(np.isnan(self.stiffness))
                if missing.size:
                    names = ", ".join(self.cable_names[i] for i in missing[:5])
                    raise InputError(
                        f"{self.name}: {analysis} needs the cables' stiffness EA (N), which the "
                        f"robot file does not give for cable(s) {names}: add "
                        "cable_defaults.stiffness (or stiffness per cable)"
                    )
            elif f == "inertia":
                if np.isnan(self.inertia).any():
                    raise InputError(
                        f"{self.name}: {analysis} needs the platform's inertia (kg m^2), which "
                        "the robot file does not give: add platform.inertia or a box "
                        "platform.size"
                    )
            elif f == "drum_radius":
                if not self.has_drum_radius:
                    raise InputError(
                        f"{self.name}: {analysis} needs the drum radius r_w (m), which the "
                        "robot file does not give: add cable_defaults.drum_radius (or a drums "
                        "list with their radii)"
                    )
            else:
                raise ValueError(f"require: unknown field {f!r}")

    def refuse_exit_pulleys(self, analysis: str) -> None:
        """Refuse an analysis that does not model swivel pulleys at the exits yet, for a robot
        that has some (docs/cable-models.md lists the analyses that do).

        Raises
        ------
        InputError
        """
        if self.has_exit_pulleys:
            names = ", ".join(
                self.cable_names[i] for i in np.flatnonzero(self.exit_pulley_radius > 0)[:5]
            )
            raise InputError(
                f"{self.name}: {analysis} does not model exit pulleys yet (cable(s) {names} "
                "have exit_pulley): kinematics, statics, workspaces, trajectories, the "
                "elastic model and the view do (docs/cable-models.md); remove exit_pulley "
                "for straight cables"
            )

    # ------------------------------------------------------------------ sizes
    @property
    def n_cables(self) -> int:
        """Number of branches m."""
        return len(self.cable_names)

    @property
    def n_drums(self) -> int:
        return len(self.drum_names)

    @property
    def n_motors(self) -> int:
        return len(self.motor_names)

    @property
    def has_exit_pulleys(self) -> bool:
        """True when some branch leaves its exit over a swivel pulley (radius > 0)."""
        return bool(np.any(self.exit_pulley_radius > 0))

    @property
    def has_drum_radius(self) -> bool:
        """True when the robot file gives the drums' radii (``drums`` or
        ``cable_defaults.drum_radius``): drum and motor angles, and motor torques, can be
        computed."""
        return bool(np.all(np.isfinite(self.drum_radius)))

    @property
    def has_loop(self) -> bool:
        return self.pulley is not None

    @property
    def is_rigid_body(self) -> bool:
        """True when the platform carries moments (not a point mass)."""
        return self.motion in ("spatial", "translational", "planar")

    @property
    def is_planar(self) -> bool:
        return self.motion in ("planar", "planar-point")

    @property
    def plane_axes(self) -> tuple[int, ...]:
        """The axes a position moves along (indices into x, y, z): the two in-plane axes of a
        planar robot, all three for the others."""
        if not self.is_planar:
            return (0, 1, 2)
        return PLANE_AXES[self.plane or "xy"][:2]

    @property
    def plane_normal(self) -> int | None:
        """The normal axis of a planar robot's plane (0, 1, 2 for x, y, z), None otherwise."""
        return PLANE_AXES[self.plane or "xy"][2] if self.is_planar else None

    @property
    def orientation_locked(self) -> bool:
        """True when the kinematic model holds R = I (motion ``translational``)."""
        return self.motion == "translational"

    @property
    def coordinates(self) -> tuple[str, ...]:
        """Names of the generalised coordinates q used by forward kinematics."""
        c = motion_coordinates(self.motion, self.plane)
        return c + ("alpha",) if self.has_loop else c

    @property
    def pulley_radius(self) -> float:
        return 0.0 if self.pulley is None else float(self.pulley.radius)

    @cached_property
    def drum_of_branch(self) -> np.ndarray:
        out = np.empty(self.n_cables, dtype=int)
        out[self.branch_of_drum] = np.arange(self.n_drums)
        return _frozen(out, int)

    @cached_property
    def motor_from_drum(self) -> np.ndarray:

        return _frozen(left_inverse(self.drum_from_motor))

    @cached_property
    def home_rotation(self) -> np.ndarray:

        return _frozen(rotation_from_rpy(self.home_rpy))

    @cached_property
    def home_branch_lengths(self) -> np.ndarray:
        """l_i at the home pose, shape (m,) (m): over the exit pulleys where there are."""
        v = self.home_position + self.anchors @ self.home_rotation.T - self.exit_points
        if self.has_exit_pulleys:
            g = exit_pulley_geometry(
                v + self.exit_points,
                self.exit_points,
                self.exit_pulley_axis,
                self.exit_pulley_radius,
                self.exit_pulley_max_wrap,
            )
            return _frozen(g.lengths)
        return _frozen(np.linalg.norm(v, axis=-1))

    @cached_property
    def home_paid_out(self) -> np.ndarray:
        """rho_i at the home pose, shape (m,) (m)."""
        return _frozen(
            self.home_branch_lengths + self.loop_sign * self.pulley_radius * self.home_alpha
        )

    @cached_property
    def branch_drum_radius(self) -> np.ndarray:
        """Radius of the drum each branch winds on, shape (m,) (m)."""
        return _frozen(self.drum_radius[self.drum_of_branch])

    # ------------------------------------------------------------------ statics layout
    def wrench_rows(self, model: str | None = None) -> tuple[int, ...]:
        """Rows of the full 7-wrench kept by a static model.

        Parameters
        ----------
        model : {'full', 'translational'}, optional
            Defaults to the robot's ``static_model``.
        """
        model = self.static_model if model is None else model
        if model not in self.static_models:
            raise InputError(
                f"model: expected one of {list(self.static_models)} for {self.name}, got {model!r}"
            )
        rows = motion_rows(self.motion, self.plane, model)
        return rows + ((6,) if self.has_loop else ())

    def wrench_row_names(self, model: str | None = None) -> tuple[str, ...]:
        names = ("fx", "fy", "fz", "mx", "my", "mz", "pulley")
        return tuple(names[i] for i in self.wrench_rows(model))

    def __repr__(self) -> str:
        return (
            f"Robot(name={self.name!r}, motion={self.motion!r}, cables={self.n_cables}, "
            f"motors={self.n_motors}, loop={self.has_loop}, static_model={self.static_model!r})"
        )
