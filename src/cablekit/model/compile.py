"""Cross-field validation and compilation of a :class:`RobotSpec` into a :class:`Robot`.

:func:`compile_spec` runs one small check-and-build step per part of the file (cables,
motion, loop, drums, motors and transmission, parallelograms, platform, home, statics,
bounds), each adding its problems, with their field paths, to one list; then, on the built
robot, the checks that need its geometry (branch lengths and the static model's rank at
the home pose). Every problem of a file is reported at once.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, RobotDefinitionError
from ..orientation import check_angles, quaternion_rotations
from ..spatial import (
    check_rotation,
    planar_angle,
    rotation_from_euler,
    rotation_from_rpy,
    rpy_from_rotation,
)
from ..statics import SINGULAR_TOLERANCE, wrench_matrix
from ..transmission import drum_matrix_from_parts
from .robot import ANGLE_ABOUT, PLANE_AXES, STATIC_MODELS, Parallelogram, Pulley, Robot
from .spec import RobotSpec

Problems = list[tuple[str, str]]

NO_LIMIT = np.inf
"""The value of a speed or torque limit that the file does not give."""

ZERO_LENGTH = 1e-9
"""A branch shorter than this at the home pose (m) has no direction: the file is refused."""

RIGID_MOTIONS = ("spatial", "translational", "planar")
PLANAR_MOTIONS = ("planar", "planar-point")
POINT_MOTIONS = ("point", "planar-point")


def _duplicate_problems(names, where: str, what: str) -> Problems:
    """One problem per repeated name, at the path of the repeat (``cables[1].name``)."""
    first: dict = {}
    out = []
    for i, n in enumerate(names):
        if n in first:
            out.append(
                (f"{where}[{i}].name", f"duplicate {what} name {n!r} (also {where}[{first[n]}])")
            )
        else:
            first[n] = i
    return out


def box_inertia(mass: float, size) -> np.ndarray:
    """Inertia (kg m^2) of a uniform box of edges ``size`` (m) about its centre."""
    a, b, c = (float(s) for s in size)
    return np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) * mass / 12.0


def parallelogram_residual(exit_points, anchors, side_a, side_b) -> float:
    """Design-condition residual ``|(a_j - a_i) - (b_j - b_i)|`` (m) of a parallelogram.

    Parameters
    ----------
    exit_points, anchors : ndarray, shape (m, 3)
    side_a, side_b : sequence of int
        Branch indices of each side; a side of several branches is their mean (cable 12).
    """
    ai = exit_points[list(side_a)].mean(axis=0)
    aj = exit_points[list(side_b)].mean(axis=0)
    bi = anchors[list(side_a)].mean(axis=0)
    bj = anchors[list(side_b)].mean(axis=0)
    return float(np.linalg.norm((aj - ai) - (bj - bi)))


def unit_vector(v) -> np.ndarray | None:
    """``v / |v|`` computed without overflow or underflow (scaled first); None for zero.

    ``[1e308, 1e308, 0]`` gives ``[0.7071, 0.7071, 0]``: its norm alone would overflow.
    """
    v = np.asarray(v, dtype=float)
    scale = np.max(np.abs(v))
    if not scale > 0 or not np.isfinite(scale):
        return None
    v = v / scale
    return v / np.linalg.norm(v)


# --------------------------------------------------------------------------- cables
@dataclass(frozen=True)
class _Cables:
    names: list
    exits: np.ndarray
    anchors: np.ndarray
    tension_limits: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    diameter: np.ndarray
    linear_density: np.ndarray
    max_speed: np.ndarray
    pulley_radius: np.ndarray
    pulley_axis: np.ndarray
    pulley_max_wrap: np.ndarray

    @property
    def index(self) -> dict:
        return {n: i for i, n in enumerate(self.names)}


def _inherited(spec: RobotSpec, attr: str, unit: str | None, problems: Problems) -> list:
    """Each cable's ``attr``, else ``cable_defaults.attr``; a problem where ``unit`` is given
    (the value is required) and neither has it. A missing value is None."""
    default = getattr(spec.cable_defaults, attr)
    out = []
    for i, c in enumerate(spec.cables):
        v = getattr(c, attr)
        v = default if v is None else v
        if v is None and unit is not None:
            problems.append(
                (
                    f"cables[{i}].{attr}",
                    f"missing ({unit}); give it here or in cable_defaults.{attr}",
                )
            )
        out.append(v)
    return out


def _cables(spec: RobotSpec, problems: Problems) -> _Cables:
    names = [c.name for c in spec.cables]
    problems.extend(_duplicate_problems(names, "cables", "cable"))
    limits = _inherited(spec, "tension_limits", "[tau_min, tau_max] N", problems)
    # Stiffness is needed only by the elastic analyses (simulation, stiffness, modes), which
    # ask for it by name (Robot.require); kinematics, statics and workspaces do without.
    stiffness = _inherited(spec, "stiffness", None, problems)
    speed = _inherited(spec, "max_speed", None, problems)
    radius, axis, max_wrap = _exit_pulleys(spec, problems)
    return _Cables(
        names=names,
        exits=np.array([c.exit for c in spec.cables], dtype=float),
        anchors=np.array([c.anchor for c in spec.cables], dtype=float),
        tension_limits=np.array([v or [np.nan, np.nan] for v in limits], dtype=float),
        stiffness=np.array([np.nan if v is None else v for v in stiffness], dtype=float),
        # damping, diameter and linear density have defaults in cable_defaults (0).
        damping=np.array(_inherited(spec, "damping", None, problems), dtype=float),
        diameter=np.array(_inherited(spec, "diameter", None, problems), dtype=float),
        linear_density=np.array(_inherited(spec, "linear_density", None, problems), dtype=float),
        max_speed=np.array([NO_LIMIT if v is None else v for v in speed], dtype=float),
        pulley_radius=radius,
        pulley_axis=axis,
        pulley_max_wrap=max_wrap,
    )


def _exit_pulleys(spec: RobotSpec, problems: Problems):
    """Radius (0: none), unit swivel axis and wrap range of each cable's exit pulley, from
    the cable's ``exit_pulley`` or else ``cable_defaults.exit_pulley``."""
    m = len(spec.cables)
    radius = np.zeros(m)
    axis = np.tile([0.0, 0.0, 1.0], (m, 1))
    max_wrap = np.full(m, np.pi)
    default = spec.cable_defaults.exit_pulley
    reported: set = set()
    normal = None
    if spec.platform.motion in PLANAR_MOTIONS:
        normal = PLANE_AXES[spec.platform.plane or "xy"][2]
    for i, c in enumerate(spec.cables):
        ep = c.exit_pulley if c.exit_pulley is not None else default
        if ep is None:
            continue
        own = c.exit_pulley is not None
        at = f"cables[{i}].exit_pulley" if own else "cable_defaults.exit_pulley"
        if at in reported:
            continue  # the defaults' problem, once for all cables
        u = unit_vector(ep.axis)
        problem = None
        if u is None:
            problem = (f"{at}.axis", f"expected a non-zero vector, got {ep.axis}")
        elif normal is not None and abs(u[normal]) > 1e-12:
            problem = (
                f"{at}.axis",
                f"a planar robot's swivel axis lies in its plane ({'xyz'[normal]} = 0), "
                f"got {ep.axis}",
            )
        elif ep.max_wrap > 2 * np.pi:
            problem = (f"{at}.max_wrap", f"expected at most 2 pi rad, got {ep.max_wrap}")
        if problem is not None:
            problems.append(problem)
            reported.add(at)
            continue
        radius[i], axis[i], max_wrap[i] = ep.radius, u, ep.max_wrap
    return radius, axis, max_wrap


def _plane(spec: RobotSpec, problems: Problems) -> str | None:
    """The plane of a planar robot (default x-y); None for the others."""
    motion, plane = spec.platform.motion, spec.platform.plane
    if motion in PLANAR_MOTIONS:
        return plane or "xy"
    if plane is not None:
        problems.append(
            (
                "platform.plane",
                f"only planar and planar-point robots have a plane; this one is {motion}",
            )
        )
    return None


def _check_motion(spec: RobotSpec, plane: str | None, problems: Problems) -> None:
    """Planar robots live in their plane; point masses have every anchor at P."""
    motion = spec.platform.motion
    if motion in PLANAR_MOTIONS:
        k = PLANE_AXES[plane][2]
        axis = "xyz"[k]
        where = f"the {plane[0]}-{plane[1]} plane"
        for i, c in enumerate(spec.cables):
            if c.exit[k] != 0.0 or c.anchor[k] != 0.0:
                problems.append(
                    (
                        f"cables[{i}]",
                        f"a {motion} robot lives in {where}: exit and anchor need "
                        f"{axis} = 0, got {c.exit[k]} and {c.anchor[k]}",
                    )
                )
        if spec.home.position[k] != 0.0:
            problems.append(("home.position", f"a planar robot in {where} needs {axis} = 0"))
        if spec.gravity[k] != 0.0:
            problems.append(("gravity", f"a planar robot needs gravity in {where} ({axis} = 0)"))
    if motion in POINT_MOTIONS:
        for i, c in enumerate(spec.cables):
            if any(c.anchor):
                problems.append(
                    (
                        f"cables[{i}].anchor",
                        f"a point-mass robot has all anchors at P (0, 0, 0), got {c.anchor}",
                    )
                )


# --------------------------------------------------------------------------- loop
def _loop(spec: RobotSpec, index: dict, problems: Problems) -> tuple[np.ndarray, Pulley | None]:
    """The loop signs e_i (0 off the loop) and the pulley (the spec allows one loop)."""
    loop_sign = np.zeros(len(spec.cables))
    pulley = None
    motion = spec.platform.motion
    for li, loop in enumerate(spec.loops):
        at = f"loops[{li}]"
        if motion not in RIGID_MOTIONS:
            problems.append((at, f"a {motion} platform cannot carry a pulley"))
        for k, b in enumerate(loop.branches):
            if b not in index:
                problems.append(
                    (f"{at}.branches[{k}]", f"unknown cable {b!r}; cables are {list(index)}")
                )
            else:
                loop_sign[index[b]] = loop.signs[k]
        if len(set(loop.branches)) != 2:
            problems.append((f"{at}.branches", "expected two different cables"))
        if loop.signs[0] == loop.signs[1]:
            problems.append(
                (f"{at}.signs", "the two branches must wind opposite ways: [-1, 1] or [1, -1]")
            )
        axis = unit_vector(loop.pulley.axis)
        if axis is None:
            problems.append((f"{at}.pulley.axis", "expected a non-zero vector"))
            axis = np.array([0.0, 0.0, 1.0])
        pulley = Pulley(
            center=np.array(loop.pulley.center, dtype=float),
            axis=axis,
            radius=loop.pulley.radius,
            inertia=loop.pulley.inertia,
            friction=loop.pulley.friction,
        )
    return loop_sign, pulley


# --------------------------------------------------------------------------- drums, motors
def _drums(spec: RobotSpec, problems: Problems) -> tuple[list, np.ndarray, np.ndarray]:
    """Drum names, radii (m) and the branch each winds. Without a ``drums`` list, one drum
    per cable, named after it, of radius ``cable_defaults.drum_radius`` (NaN when that is
    not given either)."""
    drum_of_cable = [c.drum if c.drum is not None else c.name for c in spec.cables]
    seen: set = set()
    reported: set = set()
    for n in drum_of_cable:
        if n in seen and n not in reported:
            reported.add(n)
            problems.append(
                (
                    "cables",
                    f"drum {n!r} is wound by more than one cable; give each "
                    "branch its own drum (drums on one shaft are separate drums)",
                )
            )
        seen.add(n)
    if spec.drums:
        drum_names = [dr.name for dr in spec.drums]
        problems.extend(_duplicate_problems(drum_names, "drums", "drum"))
        radius = {dr.name: dr.radius for dr in spec.drums}
        for i, n in enumerate(drum_of_cable):
            if n not in radius:
                problems.append(
                    (f"cables[{i}].drum", f"unknown drum {n!r}; drums are {drum_names}")
                )
        for j, n in enumerate(drum_names):
            if n not in seen:
                problems.append((f"drums[{j}]", f"drum {n!r} winds no cable"))
    else:
        drum_names = list(dict.fromkeys(drum_of_cable))
        # Without a radius the drums' radii are NaN (Robot.has_drum_radius is False): the
        # analyses that need drum or motor angles refuse through Robot.require.
        r = spec.cable_defaults.drum_radius
        radius = {n: r for n in drum_names}
    branch_of_drum = np.full(len(drum_names), -1, dtype=int)
    drum_index = {n: j for j, n in enumerate(drum_names)}
    for i, n in enumerate(drum_of_cable):
        if n in drum_index:
            branch_of_drum[drum_index[n]] = i
    radii = [radius.get(n) for n in drum_names]
    drum_radius = np.array([np.nan if v is None else v for v in radii], dtype=float)
    return drum_names, drum_radius, branch_of_drum


@dataclass(frozen=True)
class _Motors:
    names: list
    torque_limit: np.ndarray
    speed_limit: np.ndarray
    drum_from_motor: np.ndarray


def _motors(spec: RobotSpec, drum_names: list, problems: Problems) -> _Motors:
    """Motors and the drum-from-motor matrix. Without a ``motors`` list, one motor per drum,
    named after it, without limits; without a ``transmission``, each drum on its own motor."""
    if spec.motors:
        names = [mo.name for mo in spec.motors]
        problems.extend(_duplicate_problems(names, "motors", "motor"))
        torque = [mo.torque_limit for mo in spec.motors]
        speed = [mo.speed_limit for mo in spec.motors]
    else:
        names = list(drum_names)
        torque = speed = [None] * len(names)
    if spec.transmission:
        parts = [p.model_dump() for p in spec.transmission]
        T, tprob = drum_matrix_from_parts(parts, drum_names, names)
        problems.extend(tprob)
    elif len(names) == len(drum_names):
        T = np.eye(len(drum_names))
    else:
        problems.append(
            (
                "transmission",
                f"missing: {len(names)} motors for {len(drum_names)} drums need a "
                "transmission (direct, shaft, differential parts)",
            )
        )
        T = np.zeros((len(drum_names), len(names)))
    return _Motors(
        names=names,
        torque_limit=np.array([NO_LIMIT if v is None else v for v in torque], dtype=float),
        speed_limit=np.array([NO_LIMIT if v is None else v for v in speed], dtype=float),
        drum_from_motor=T,
    )


# --------------------------------------------------------------------------- parallelograms
def _parallelograms(spec: RobotSpec, cables: _Cables, problems: Problems) -> tuple:
    index = cables.index
    out = []
    for pi, pg in enumerate(spec.parallelograms):
        at = f"parallelograms[{pi}]"
        sides = []
        for si, side in enumerate(pg.sides):
            idx = []
            for k, b in enumerate(side):
                if b not in index:
                    problems.append(
                        (
                            f"{at}.sides[{si}][{k}]",
                            f"unknown cable {b!r}; cables are {cables.names}",
                        )
                    )
                else:
                    idx.append(index[b])
            sides.append(tuple(idx))
        name = pg.name or f"{'+'.join(pg.sides[0])}|{'+'.join(pg.sides[1])}"
        if not all(sides):
            continue
        if set(sides[0]) & set(sides[1]):
            problems.append((f"{at}.sides", "the two sides share a cable"))
        else:
            res = parallelogram_residual(cables.exits, cables.anchors, sides[0], sides[1])
            tol = spec.parallelogram_tolerance
            if not res <= tol:
                problems.append(
                    (
                        at,
                        f"{name} is not a parallelogram: (a_j - a_i) - (b_j - b_i) has norm "
                        f"{res * 1e3:.3f} mm > tolerance {tol * 1e3:g} mm",
                    )
                )
        out.append(Parallelogram(name=name, side_a=sides[0], side_b=sides[1]))
    return tuple(out)


# --------------------------------------------------------------------------- platform, home
def _platform(spec: RobotSpec, problems: Problems) -> tuple[np.ndarray, np.ndarray]:
    """Box size (m) and inertia (kg m^2); the inertia defaults to the uniform box's."""
    platform = spec.platform
    size = np.array(platform.size, dtype=float)
    if np.any(size < 0):
        problems.append(("platform.size", f"expected edges >= 0, got {list(size)}"))
    if platform.inertia is None:
        inertia = box_inertia(platform.mass, size)
        if platform.motion in RIGID_MOTIONS and not size.any():
            # Needed only by the dynamic analyses (Robot.require names it there).
            inertia = np.full((3, 3), np.nan)
    else:
        inertia = np.array(platform.inertia, dtype=float)
        ev = np.linalg.eigvalsh(inertia)
        if ev.min() < -1e-12 * max(1.0, float(np.abs(ev).max())):
            problems.append(
                ("platform.inertia", f"expected positive semi-definite, eigenvalues {ev}")
            )
    return size, inertia


def _home_rpy(spec: RobotSpec, problems: Problems) -> list:
    """The home orientation as roll, pitch, yaw (rad), from whichever form the file gives
    (``rpy``, ``quaternion``, ``rotation``, ``euler``; docs/conventions.md)."""

    home = spec.home
    forms = [n for n in ("quaternion", "rotation", "euler") if getattr(home, n) is not None]
    if any(home.rpy):
        forms.insert(0, "rpy")
    if len(forms) > 1:
        problems.append(("home", f"give one orientation, not {' and '.join(forms)}"))
        return [0.0, 0.0, 0.0]
    try:
        if home.quaternion is not None:
            R = quaternion_rotations(home.quaternion, "home.quaternion")
        elif home.rotation is not None:
            R = check_rotation(home.rotation, "home.rotation")
        elif home.euler is not None:
            seq = home.euler.sequence
            ang = check_angles(home.euler.angles, "home.euler.angles", degrees=home.degrees)
            R = rotation_from_euler(ang, seq)
        else:
            rpy = check_angles(home.rpy, "home.rpy", degrees=home.degrees)
            return [float(x) for x in rpy]
    except InputError as exc:
        path, _, msg = str(exc).partition(": ")
        if not msg:
            path, msg = "home", path
        problems.append((path.replace("sequence", "home.euler.sequence"), msg))
        return [0.0, 0.0, 0.0]
    if spec.platform.motion == "planar":
        # The angle about the normal, in (-pi, pi] (not through pitch in [-pi/2, pi/2]);
        # a tilt off the plane is left in the angles for _check_home to refuse.
        k = PLANE_AXES[spec.platform.plane or "xy"][2]
        if np.abs(np.delete(R[:, k], k)).max() <= 1e-9:
            out = [0.0, 0.0, 0.0]
            out[k] = float(planar_angle(R, k))
            return out
    return [float(x) for x in rpy_from_rotation(R)]


def _check_home(spec: RobotSpec, plane: str | None, rpy: list, problems: Problems) -> None:
    motion = spec.platform.motion
    if motion == "planar":
        k = PLANE_AXES[plane][2]
        if any(rpy[a] for a in range(3) if a != k):
            problems.append(
                (
                    "home.rpy",
                    f"a planar robot in the {plane[0]}-{plane[1]} plane turns about "
                    f"{'xyz'[k]} only (give {ANGLE_ABOUT[k]} alone); got {rpy}",
                )
            )
    elif motion not in ("spatial", "planar") and any(rpy):
        problems.append(("home.rpy", f"a {motion} robot has a fixed orientation; got {rpy}"))


def _check_statics(spec: RobotSpec, problems: Problems) -> None:
    st = spec.statics
    if st.model not in st.models:
        problems.append(("statics.model", f"{st.model!r} is not in statics.models {st.models}"))
    if st.cable_model in ("elastic", "catenary"):
        # Sag and stretch need EA; the straight model does without (module docstring).
        for i, c in enumerate(spec.cables):
            if c.stiffness is None and spec.cable_defaults.stiffness is None:
                problems.append(
                    (
                        f"cables[{i}].stiffness",
                        f"statics.cable_model {st.cable_model!r} needs the axial stiffness EA "
                        "(N); give it here or in cable_defaults.stiffness",
                    )
                )


def _bounds(spec: RobotSpec, problems: Problems) -> tuple:
    """The frame and workspace boxes, (3, 2) [min, max] per axis (m), or None."""
    out = []
    for name in ("frame", "workspace"):
        b = getattr(spec, name)
        arr = None if b is None else np.array([b.x, b.y, b.z], dtype=float)
        if arr is not None and np.any(arr[:, 0] > arr[:, 1]):
            problems.append((name, f"expected [min, max] per axis, got {arr.tolist()}"))
        out.append(arr)
    return tuple(out)


# --------------------------------------------------------------------------- on the robot
def _zero_branch_problems(robot: Robot) -> Problems:
    zero = np.flatnonzero(robot.home_branch_lengths < ZERO_LENGTH)
    return [(f"cables[{i}]", "zero branch length at the home pose") for i in zero]


def _probe_poses(robot: Robot):
    """The home pose and three poses near it (a few % of the robot's size away), to tell a
    structural rank loss (every pose) from a singular home pose."""
    span = float(np.ptp(robot.exit_points, axis=0).max()) if robot.n_cables > 1 else 1.0
    step = 0.05 * max(span, 1e-3)
    offsets = step * np.array([[0, 0, 0], [1, 0.5, 0.25], [-0.5, 1, -0.75], [0.25, -0.75, 1]])
    turns = 0.05 * np.array([[0, 0, 0], [1, -0.5, 0.7], [-0.3, 0.8, -1], [0.6, 0.4, 0.5]])
    if robot.is_planar:
        offsets[:, robot.plane_normal] = 0.0
    if robot.motion == "planar":
        keep = turns[:, robot.plane_normal].copy()
        turns[:] = 0.0
        turns[:, robot.plane_normal] = keep
    elif robot.motion != "spatial":
        turns[:] = 0.0
    position = robot.home_position + offsets
    rotation = rotation_from_rpy(robot.home_rpy + turns)
    return position, rotation


def _ranks(robot: Robot, model: str) -> tuple[int, int]:
    """The rank of the model's wrench matrix at the home pose, and the largest over the
    probe poses.

    Rows are scaled to a common size first (forces in N and moments in N m), so the rank
    does not depend on the units or the size of the robot.
    """
    W = wrench_matrix(robot, *_probe_poses(robot), model=model)
    ranks = []
    for w in W:
        if not np.all(np.isfinite(w)):
            ranks.append(0)
            continue
        scale = np.abs(w).max(axis=1, keepdims=True)
        w = np.divide(w, scale, out=np.zeros_like(w), where=scale > 0)
        s = np.linalg.svd(w, compute_uv=False)
        ranks.append(int(np.sum(s > SINGULAR_TOLERANCE * s[0])) if s[0] > 0 else 0)
    return ranks[0], max(ranks)


def _static_model_problems(robot: Robot, spec: RobotSpec) -> Problems:
    """Each static model of ``statics.models`` must be balanced by the cables: at least as
    many branches as wrench rows (cables >= rows) and a wrench matrix of full row rank
    (at the home pose or near it: a singular home pose alone is a result of statics, a
    rank lost everywhere is a property of the robot)."""
    probe = dataclasses.replace(robot, static_models=STATIC_MODELS)
    m = robot.n_cables
    rows = {mo: probe.wrench_row_names(mo) for mo in STATIC_MODELS}
    ranks = {mo: _ranks(probe, mo) for mo in STATIC_MODELS}
    out = []
    given = "models" in spec.statics.model_fields_set
    path = "statics.models" if given else "statics"
    for model in robot.static_models:
        n = len(rows[model])
        if m >= n and ranks[model][1] == n:
            continue
        if m < n:
            why = (
                f"the {model} static model has {n} wrench rows ({', '.join(rows[model])}): "
                f"{m} cable branches cannot balance them (it needs cables >= rows)"
            )
        else:
            why = (
                f"the {model} static model's wrench matrix has rank {ranks[model][1]} < {n} "
                f"rows ({', '.join(rows[model])}) at and near the home pose: the cables "
                "cannot balance every wrench component"
            )
        if not given:
            why += f" (statics.models defaults to {list(STATIC_MODELS)})"
        # A model that balances the home pose itself is the one to suggest.
        ok = [mo for mo in STATIC_MODELS if ranks[mo][0] == len(rows[mo]) <= m]
        out.append((path, f"{why}; fix: {_static_fix(robot, ok)}"))
    return out


def _static_fix(robot: Robot, ok: list) -> str:
    fixes = []
    if robot.motion not in PLANAR_MOTIONS:
        for plane, (_, _, k) in PLANE_AXES.items():
            in_plane = (
                not np.any(robot.exit_points[:, k])
                and not np.any(robot.anchors[:, k])
                and not robot.home_position[k]
                and not robot.gravity[k]
            )
            if in_plane:
                more = "" if plane == "xy" else f", plane: {plane}"
                fixes.append(
                    f"give platform.motion: planar{more} (the robot lies in the "
                    f"{plane[0]}-{plane[1]} plane)"
                )
                break
    if ok:
        fixes.append(f"give statics: {{model: {ok[0]}, models: [{', '.join(ok)}]}}")
    fixes.append("add cables")
    return ", or ".join(fixes)


# --------------------------------------------------------------------------- compile
def compile_spec(spec: RobotSpec, source: str | None = None) -> Robot:
    """Check cross-references and geometry, then build the frozen :class:`Robot`.

    Raises
    ------
    RobotDefinitionError
        With every problem found, each with its field path.
    """
    problems: Problems = []
    cables = _cables(spec, problems)
    plane = _plane(spec, problems)
    _check_motion(spec, plane, problems)
    loop_sign, pulley = _loop(spec, cables.index, problems)
    drum_names, drum_radius, branch_of_drum = _drums(spec, problems)
    motors = _motors(spec, drum_names, problems)
    parallelograms = _parallelograms(spec, cables, problems)
    size, inertia = _platform(spec, problems)
    home_rpy = _home_rpy(spec, problems)
    _check_home(spec, plane, home_rpy, problems)
    _check_statics(spec, problems)
    frame, workspace = _bounds(spec, problems)
    if problems:
        raise RobotDefinitionError(problems, source=source)
    robot = Robot(
        name=spec.name,
        description=spec.description,
        motion=spec.platform.motion,
        cable_names=tuple(cables.names),
        exit_points=cables.exits,
        anchors=cables.anchors,
        tension_limits=cables.tension_limits,
        stiffness=cables.stiffness,
        damping=cables.damping,
        cable_diameter=cables.diameter,
        linear_density=cables.linear_density,
        max_cable_speed=cables.max_speed,
        loop_sign=loop_sign,
        pulley=pulley,
        drum_names=tuple(drum_names),
        drum_radius=drum_radius,
        branch_of_drum=branch_of_drum,
        motor_names=tuple(motors.names),
        motor_torque_limit=motors.torque_limit,
        motor_speed_limit=motors.speed_limit,
        drum_from_motor=motors.drum_from_motor,
        parallelograms=parallelograms,
        parallelogram_tolerance=spec.parallelogram_tolerance,
        mass=spec.platform.mass,
        center_of_mass=np.array(spec.platform.center_of_mass, dtype=float),
        inertia=inertia,
        box_size=size,
        gravity=np.array(spec.gravity, dtype=float),
        static_model=spec.statics.model,
        pulley_load=spec.statics.pulley_load,
        cable_model=spec.statics.cable_model,
        static_models=tuple(spec.statics.models),
        home_position=np.array(spec.home.position, dtype=float),
        home_alpha=float(spec.home.alpha),
        home_rpy=np.array(home_rpy, dtype=float),
        plane=plane,
        exit_pulley_radius=cables.pulley_radius,
        exit_pulley_axis=cables.pulley_axis,
        exit_pulley_max_wrap=cables.pulley_max_wrap,
        frame_bounds=frame,
        workspace_bounds=workspace,
        source=source,
    )
    problems = _zero_branch_problems(robot)
    if not problems:  # the wrench matrix needs a direction for every branch
        problems = _static_model_problems(robot, spec)
    if problems:
        raise RobotDefinitionError(problems, source)
    return robot
