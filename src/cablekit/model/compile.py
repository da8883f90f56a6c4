"""Cross-field validation and compilation of a :class:`RobotSpec` into a :class:`Robot`."""

from __future__ import annotations

import numpy as np

from ..errors import RobotDefinitionError
from ..transmission import drum_matrix_from_parts
from .robot import Parallelogram, Pulley, Robot
from .spec import RobotSpec


def _duplicates(names):
    seen, dup = set(), []
    for n in names:
        if n in seen and n not in dup:
            dup.append(n)
        seen.add(n)
    return dup


def _duplicate_problems(names, where: str, what: str) -> list[tuple[str, str]]:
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


def compile_spec(spec: RobotSpec, source: str | None = None) -> Robot:
    """Check cross-references and geometry, then build the frozen :class:`Robot`.

    Raises
    ------
    RobotDefinitionError
        With every problem found, each with its field path.
    """
    problems: list[tuple[str, str]] = []
    d = spec.cable_defaults
    cables = spec.cables
    names = [c.name for c in cables]
    problems.extend(_duplicate_problems(names, "cables", "cable"))
    index = {n: i for i, n in enumerate(names)}
    m = len(cables)

    def per_cable(attr, default, required, unit):
        out = []
        for i, c in enumerate(cables):
            v = getattr(c, attr)
            if v is None:
                v = default
            if v is None:
                if required:
                    problems.append(
                        (
                            f"cables[{i}].{attr}",
                            f"missing ({unit}); give it here or in cable_defaults.{attr}",
                        )
                    )
                v = np.nan if not isinstance(default, list) else [np.nan, np.nan]
            out.append(v)
        return out

    limits = np.array(per_cable("tension_limits", d.tension_limits, True, "[tau_min, tau_max] N"))
    stiffness = np.array(per_cable("stiffness", d.stiffness, True, "EA in N"), dtype=float)
    damping = np.array(per_cable("damping", d.damping, False, "N s"), dtype=float)
    diameter = np.array(per_cable("diameter", d.diameter, False, "m"), dtype=float)
    density = np.array(per_cable("linear_density", d.linear_density, False, "kg/m"), dtype=float)
    speed = np.array(per_cable("max_speed", d.max_speed, False, "m/s"), dtype=float)
    speed = np.where(np.isnan(speed), np.inf, speed)
    exits = np.array([c.exit for c in cables], dtype=float)
    anchors = np.array([c.anchor for c in cables], dtype=float)

    # ---------------------------------------------------------------- motion and planarity
    motion = spec.platform.motion
    if motion in ("planar", "planar-point"):
        for i, c in enumerate(cables):
            if c.exit[2] != 0.0 or c.anchor[2] != 0.0:
                problems.append(
                    (
                        f"cables[{i}]",
                        f"a {motion} robot lives in the x-y plane: exit and "
                        f"anchor need z = 0, got {c.exit[2]} and {c.anchor[2]}",
                    )
                )
        if spec.home.position[2] != 0.0:
            problems.append(("home.position", "a planar robot needs z = 0"))
        if spec.gravity[2] != 0.0:
            problems.append(("gravity", "a planar robot needs gravity in the x-y plane (z = 0)"))
    if motion in ("point", "planar-point"):
        for i, c in enumerate(cables):
            if any(c.anchor):
                problems.append(
                    (
                        f"cables[{i}].anchor",
                        f"a point-mass robot has all anchors at P (0, 0, 0), got {c.anchor}",
                    )
                )

    # ---------------------------------------------------------------- loop
    loop_sign = np.zeros(m)
    pulley = None
    for li, loop in enumerate(spec.loops):
        if motion not in ("spatial", "translational", "planar"):
            problems.append((f"loops[{li}]", f"a {motion} platform cannot carry a pulley"))
        for k, b in enumerate(loop.branches):
            if b not in index:
                problems.append(
                    (f"loops[{li}].branches[{k}]", f"unknown cable {b!r}; cables are {names}")
                )
            else:
                loop_sign[index[b]] = loop.signs[k]
        if len(set(loop.branches)) != 2:
            problems.append((f"loops[{li}].branches", "expected two different cables"))
        if loop.signs[0] == loop.signs[1]:
            problems.append(
                (
                    f"loops[{li}].signs",
                    "the two branches must wind opposite ways: [-1, 1] or [1, -1]",
                )
            )
        axis = np.array(loop.pulley.axis, dtype=float)
        na = np.linalg.norm(axis)
        if na == 0:
            problems.append((f"loops[{li}].pulley.axis", "expected a non-zero vector"))
            na = 1.0
        pulley = Pulley(
            center=np.array(loop.pulley.center, dtype=float),
            axis=axis / na,
            radius=loop.pulley.radius,
            inertia=loop.pulley.inertia,
            friction=loop.pulley.friction,
        )

    # ---------------------------------------------------------------- drums
    drum_of_cable = [c.drum if c.drum is not None else c.name for c in cables]
    for n in _duplicates(drum_of_cable):
        problems.append(
            (
                "cables",
                f"drum {n!r} is wound by more than one cable; give each "
                "branch its own drum (drums on one shaft are separate drums)",
            )
        )
    if spec.drums:
        drum_names = [dr.name for dr in spec.drums]
        problems.extend(_duplicate_problems(drum_names, "drums", "drum"))
        radius = {dr.name: dr.radius for dr in spec.drums}
        for i, n in enumerate(drum_of_cable):
            if n not in radius:
                problems.append(
                    (f"cables[{i}].drum", f"unknown drum {n!r}; drums are {drum_names}")
                )
        wound = set(drum_of_cable)
        for j, n in enumerate(drum_names):
            if n not in wound:
                problems.append((f"drums[{j}]", f"drum {n!r} winds no cable"))
    else:
        drum_names = list(drum_of_cable)
        if d.drum_radius is None:
            problems.append(
                (
                    "drums",
                    "missing: list the drums with their radii, or give cable_defaults.drum_radius",
                )
            )
        radius = {n: (d.drum_radius or np.nan) for n in drum_names}
    drum_index = {n: j for j, n in enumerate(drum_names)}
    branch_of_drum = np.full(len(drum_names), -1, dtype=int)
    for i, n in enumerate(drum_of_cable):
        if n in drum_index:
            branch_of_drum[drum_index[n]] = i
    drum_radius = np.array([radius.get(n, np.nan) for n in drum_names], dtype=float)

    # ---------------------------------------------------------------- motors, transmission
    if spec.motors:
        motor_names = [mo.name for mo in spec.motors]
        problems.extend(_duplicate_problems(motor_names, "motors", "motor"))
        torque = np.array([mo.torque_limit or np.inf for mo in spec.motors], dtype=float)
        mspeed = np.array([mo.speed_limit or np.inf for mo in spec.motors], dtype=float)
    else:
        motor_names = list(drum_names)
        torque = np.full(len(motor_names), np.inf)
        mspeed = np.full(len(motor_names), np.inf)
    if spec.transmission:
        parts = [p.model_dump() for p in spec.transmission]
        T, tprob = drum_matrix_from_parts(parts, drum_names, motor_names)
        problems.extend(tprob)
    else:
        if len(motor_names) != len(drum_names):
            problems.append(
                (
                    "transmission",
                    f"missing: {len(motor_names)} motors for {len(drum_names)} "
                    "drums need a transmission (direct, shaft, differential parts)",
                )
            )
            T = np.zeros((len(drum_names), len(motor_names)))
        else:
            # No transmission: each drum on its own motor, in order.
            T = np.eye(len(drum_names))

    # ---------------------------------------------------------------- parallelograms
    pgrams = []
    for pi, pg in enumerate(spec.parallelograms):
        sides = []
        for si, side in enumerate(pg.sides):
            idx = []
            for k, b in enumerate(side):
                if b not in index:
                    problems.append(
                        (
                            f"parallelograms[{pi}].sides[{si}][{k}]",
                            f"unknown cable {b!r}; cables are {names}",
                        )
                    )
                else:
                    idx.append(index[b])
            sides.append(tuple(idx))
        name = pg.name or f"{'+'.join(pg.sides[0])}|{'+'.join(pg.sides[1])}"
        if all(sides) and len(sides) == 2:
            if set(sides[0]) & set(sides[1]):
                problems.append((f"parallelograms[{pi}].sides", "the two sides share a cable"))
            else:
                res = parallelogram_residual(exits, anchors, sides[0], sides[1])
                if not res <= spec.parallelogram_tolerance:
                    problems.append(
                        (
                            f"parallelograms[{pi}]",
                            f"{name} is not a parallelogram: (a_j - a_i) - (b_j - b_i) has norm "
                            f"{res * 1e3:.3f} mm > tolerance "
                            f"{spec.parallelogram_tolerance * 1e3:g} mm",
                        )
                    )
            pgrams.append(Parallelogram(name=name, side_a=sides[0], side_b=sides[1]))

    # ---------------------------------------------------------------- platform, home
    size = np.array(spec.platform.size, dtype=float)
    if any(s < 0 for s in size):
        problems.append(("platform.size", f"expected edges >= 0, got {list(size)}"))
    if spec.platform.inertia is not None:
        inertia = np.array(spec.platform.inertia, dtype=float)
        ev = np.linalg.eigvalsh(inertia)
        if ev.min() < -1e-12:
            problems.append(
                ("platform.inertia", f"expected positive semi-definite, eigenvalues {ev}")
            )
    else:
        inertia = box_inertia(spec.platform.mass, size)
    if (
        motion in ("spatial", "translational", "planar")
        and spec.platform.inertia is None
        and not size.any()
    ):
        problems.append(("platform", "a rigid-body platform needs `inertia` or a box `size`"))
    rpy = spec.home.rpy
    if motion == "planar" and (rpy[0] or rpy[1]):
        problems.append(("home.rpy", f"a planar robot turns about z only; got {rpy}"))
    elif motion not in ("spatial", "planar") and any(rpy):
        problems.append(("home.rpy", f"a {motion} robot has a fixed orientation; got {rpy}"))

    if spec.statics.model not in spec.statics.models:
        problems.append(
            (
                "statics.model",
                f"{spec.statics.model!r} is not in statics.models {spec.statics.models}",
            )
        )

    def bounds(b):
        if b is None:
            return None
        arr = np.array([b.x, b.y, b.z], dtype=float)
        return arr

    frame = bounds(spec.frame)
    ws = bounds(spec.workspace)
    for nm, arr in (("frame", frame), ("workspace", ws)):
        if arr is not None and np.any(arr[:, 0] > arr[:, 1]):
            problems.append((nm, f"expected [min, max] per axis, got {arr.tolist()}"))

    if problems:
        raise RobotDefinitionError(problems, source=source)

    robot = Robot(
        name=spec.name,
        description=spec.description,
        motion=motion,
        cable_names=tuple(names),
        exit_points=exits,
        anchors=anchors,
        tension_limits=limits.astype(float),
        stiffness=stiffness,
        damping=damping,
        cable_diameter=diameter,
        linear_density=density,
        max_cable_speed=speed,
        loop_sign=loop_sign,
        pulley=pulley,
        drum_names=tuple(drum_names),
        drum_radius=drum_radius,
        branch_of_drum=branch_of_drum,
        motor_names=tuple(motor_names),
        motor_torque_limit=torque,
        motor_speed_limit=mspeed,
        drum_from_motor=T,
        parallelograms=tuple(pgrams),
        parallelogram_tolerance=spec.parallelogram_tolerance,
        mass=spec.platform.mass,
        center_of_mass=np.array(spec.platform.center_of_mass, dtype=float),
        inertia=inertia,
        box_size=size,
        gravity=np.array(spec.gravity, dtype=float),
        static_model=spec.statics.model,
        pulley_load=spec.statics.pulley_load,
        static_models=tuple(spec.statics.models),
        home_position=np.array(spec.home.position, dtype=float),
        home_alpha=float(spec.home.alpha),
        home_rpy=np.array(spec.home.rpy, dtype=float),
        frame_bounds=frame,
        workspace_bounds=ws,
        source=source,
    )
    zero = np.flatnonzero(robot.home_branch_lengths < 1e-9)
    if zero.size:
        raise RobotDefinitionError(
            [(f"cables[{i}]", "zero branch length at the home pose") for i in zero], source
        )
    return robot
