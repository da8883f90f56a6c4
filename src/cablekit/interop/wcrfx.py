"""WireX / WireCenter robot files (WCRFX, the "XML file format for cable robots" v0.32).

The format is specified in WireX's ``doc/XmlFormat.tex`` (A. Pott, version 0.32 of
27.04.2016) and written by WireX's reference implementation (``WireLib/RobotData.cpp``,
``CRobotData::setXmlNode`` and ``CCableParameter::setXmlNode``); cdpyr reads the same files.
The parts cablekit maps::

    <models version="0.32">
      <robot name=".." motionpattern="3R3T|3T|1R2T|2T" ...>
        <geometry>
          <chain id="1" [cable_type=".." | cable_id="1"] [winch_type=".."]>
            <base x= y= z= [a11..a33] [radius=]/>      exit point a_i (world frame), the
                                                        pulley frame's axes and radius
            <platform x= y= z= [a11..a33]/>             anchor b_i (platform frame)
          </chain> ...
        </geometry>
        <platform name= mass=>                          (the spec's <end_effector>)
          <inertiatensor Ixx= Iyy= Izz= Ixy= Ixz= Iyz=/>  (the spec's <inertia>)
          <centerofgravity x= y= z=/>                     (the spec's <centre_of_gravity>)
        </platform>
      </robot>
      <cable name= elasticity= radius= weight= damping= minimum_load= .../>
      <winch name=><cable f_max= max_velocity=/><drum r_drum=/></winch>
    </models>

``elasticity`` is read as WireX's reference implementation writes it, the Young modulus of
the cable (N/m^2, ``CCableParameter::E_wire``, default 1.1e11), so EA = E pi r^2 with the
cable ``radius``; the spec's table calls it a "specific elasticity [1/N]", which WireX's own
writer does not follow. cablekit also writes ``stiffness`` (EA in N) on ``<cable>``, an extra
attribute WireX ignores, so that a robot with no cable diameter keeps its stiffness. See
``docs/interop.md`` for the mapping table and what is lost.

Exit pulleys. WireX's pulley kinematics (``WireLib/Kinematics.cpp``,
``CKinematics::doInverseKinematicsPulleyEx``) gives each chain a frame K_Ai at the exit
point ``A_i``: its orientation ``R_base`` (the ``<base>`` attributes ``a11`` .. ``a33``,
``a_jk = R_base[j-1, k-1]``, all nine or the identity; ``getOrientationMatrixAttrib``) and
the pulley radius ``r`` (``<base radius>``, 0.1 m when absent: ``CRobotData::getXmlNode``).
With ``b = R_base^T (B - A)``, the wheel swivels about K_Ai's z-axis by
``gamma = atan2(b_y, b_x)``, its centre is ``A + R_base Rz(gamma) (r, 0, 0)``, and the cable
leaves it at ``C = A + R_base Rz(gamma) [(r, 0, 0) + Ry(beta) (-r, 0, 0)]``, so the cable
arrives at ``A`` along +z: the z-axis (third column of ``R_base``) is cablekit's swivel
axis ``u``, and the x-axis the zero of the swivel angle. cablekit writes
``R_base = [n0, u x n0, u]`` (``n0`` its reference direction,
:func:`cablekit.kernels.pulley.reference_directions`), so that WireX's gamma is cablekit's
swivel angle, and reads ``u`` from the third column (the first two only set gamma's zero).
Whether a file's chains go over pulleys is not in the format (WireX's
``robotKinematicsModel`` is an application setting): cablekit records it in
``<User-Data><kinematics model="pulley">``, and ``import_wcrfx(pulleys=True)`` reads any
file with WireX's pulley model.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from .. import __version__
from ..errors import InputFileError, RobotDefinitionError
from ..inputs import input_path, parse_xml, printable, read_xml
from ..kernels.pulley import exit_pulley_geometry, reference_directions
from ..model.io import parse_spec
from ..model.robot import Robot
from ..model.spec import RobotSpec
from ._xml import XmlProblem, attr_number, element_label

__all__ = ["WCRFX_VERSION", "import_wcrfx", "wcrfx_text", "MOTION_PATTERNS"]

WCRFX_VERSION = "0.32"

MOTION_PATTERNS = {
    "3R3T": ("spatial", None),
    "3T": ("point", None),
    "1R2T": ("planar", "xy"),
    "2T": ("planar-point", "xy"),
}

WIREX_DEFAULT_PULLEY_RADIUS = 0.1
"""The pulley radius WireX's reader assumes for a ``<base>`` without ``radius`` (m)."""

ROTATION_TOLERANCE = 1e-9
"""A ``<base>`` orientation read for a pulley must be orthonormal to this (max |R^T R - I|)."""

_ORIENTATION_KEYS = tuple(f"a{j}{k}" for j in (1, 2, 3) for k in (1, 2, 3))
"""WireX motion patterns and the cablekit motion (and plane) each is read as. ``3T`` with
anchors off the platform's origin is read as ``translational``."""

_PATTERN_OF = {
    "spatial": "3R3T",
    "translational": "3T",
    "point": "3T",
    "planar": "1R2T",
    "planar-point": "2T",
}


def _vec(el, where, err, keys=("x", "y", "z")) -> list[float]:
    return [attr_number(el, k, where, err, default=0.0) for k in keys]


def _resolve(chain, models, tag: str, where: str, err: XmlProblem):
    """The ``<cable>`` or ``<winch>`` of a chain: by ``cable_type``/``winch_type`` (its name,
    the spec), by ``cable_id``/``winch_id`` (1-based, cdpyr), else the first one."""
    items = models.findall(tag)
    if not items:
        return None
    name = chain.attrib.get(f"{tag}_type")
    if name is not None and tag == "winch" and name == "IPAnema-Winch" and len(items) == 1:
        return items[0]  # WireX writes this winch_type whatever the winch is called
    if name is not None:
        for it in items:
            if it.attrib.get("name") == name:
                return it
        names = [it.attrib.get("name", "") for it in items]
        raise err(where, f"{tag}_type {name!r} names no <{tag}>; the {tag}s are {names}")
    ident = chain.attrib.get(f"{tag}_id")
    if ident is not None:
        try:
            k = int(ident)
        except ValueError:
            raise err(where, f"{tag}_id: expected an integer, got {ident!r}") from None
        by_id = [it for it in items if it.attrib.get("id") == str(k)]
        if by_id:
            return by_id[0]
        if 1 <= k <= len(items):
            return items[k - 1]
        raise err(where, f"{tag}_id {k} references an undefined <{tag}> ({len(items)} defined)")
    return items[0]


def import_wcrfx(
    path,
    *,
    drum_radius: float | None = None,
    home=None,
    name: str | None = None,
    pulleys: bool | None = None,
) -> RobotSpec:
    """Read a WireX robot file (WCRFX) as a robot description.

    Parameters
    ----------
    path : path-like
    drum_radius : float, optional
        Radius of every drum (m) when the file's ``<winch>`` gives no ``<drum r_drum>``;
        without either the robot file has no drum radius.
    home : array_like, shape (3,), optional
        The home position (m); WCRFX has no home pose. Default: the centre of the exit
        points' bounding box.
    name : str, optional
        Default: the ``<robot name>``.
    pulleys : bool, optional
        True: WireX's pulley kinematics for every chain, each ``<base>``'s radius (0.1 m
        when absent, as WireX reads it; 0: a straight cable) and swivel axis (the z-axis
        of its orientation ``a11`` .. ``a33``) as the cable's ``exit_pulley``. False: fixed
        exit points. Default: what the file records (cablekit's
        ``<User-Data><kinematics model="pulley">``), else fixed exit points.

    Returns
    -------
    RobotSpec

    Raises
    ------
    InputFileError
        Malformed or unsafe XML, a motion pattern cablekit has no motion for, a chain that
        references an undefined cable or winch, a platform without mass, naming the element;
        with pulleys, a ``<base>`` orientation that is not a rotation (or gives only some
        of ``a11`` .. ``a33``) or a negative radius.
    RobotDefinitionError
        Missing tension limits or stiffness, or a robot cablekit refuses.
    """
    p = input_path(path, "WCRFX file")
    src = printable(p, 300)
    err = XmlProblem(src)
    root = read_xml(p, what="WCRFX file")
    if root.tag != "models":
        raise err(f"<{root.tag}>", "expected <models> at the top: not a WCRFX file")
    robots = root.findall("robot")
    if not robots:
        raise err("<models>", "no <robot>")
    robot = robots[0]
    rw = element_label(robot, "name")
    geometry = robot.find("geometry")
    if geometry is None:
        raise err(rw, "missing <geometry>")
    chains = geometry.findall("chain")
    if not chains:
        raise err(f"{rw}/<geometry>", "no <chain>: the robot has no cables")
    plat = robot.find("platform")
    if plat is None:
        plat = robot.find("end_effector")
    pattern = robot.attrib.get("motionpattern") or robot.attrib.get("motion_pattern")
    if plat is not None and not pattern:
        pattern = plat.attrib.get("motionpattern")
    pattern = (pattern or "3R3T").strip()
    if pattern not in MOTION_PATTERNS:
        raise err(
            rw,
            f"motion pattern {printable(pattern, 20)!r} has no cablekit motion; supported: "
            + ", ".join(f"{k} ({v[0]})" for k, v in MOTION_PATTERNS.items()),
        )
    motion, plane = MOTION_PATTERNS[pattern]
    user = _user_data(robot, err)
    use_pulleys = bool(user.get("pulleys", False)) if pulleys is None else bool(pulleys)

    cables, notes, defaulted = [], [], []
    for k, chain in enumerate(chains):
        cw = f"{rw}/<geometry>/{element_label(chain, 'id')}"
        base, tip = chain.find("base"), chain.find("platform")
        if base is None or tip is None:
            raise err(cw, f"missing <{'base' if base is None else 'platform'}>")
        entry = {
            # cablekit writes the cable's name on the chain (an attribute WireX ignores).
            "name": chain.attrib.get("name") or chain.attrib.get("id") or str(k + 1),
            "exit": _vec(base, f"{cw}/<base>", err),
            "anchor": _vec(tip, f"{cw}/<platform>", err),
        }
        if use_pulleys:
            ep = _exit_pulley(base, f"{cw}/<base>", err)
            if ep is None:
                pass
            elif ep == "default":
                defaulted.append(entry["name"])
                ep = _exit_pulley(base, f"{cw}/<base>", err, WIREX_DEFAULT_PULLEY_RADIUS)
            if ep is not None:
                entry["exit_pulley"] = ep
        else:
            r_pulley = attr_number(base, "radius", f"{cw}/<base>", err, default=0.0)
            if r_pulley > 0:
                notes.append(r_pulley)
        cab = _resolve(chain, root, "cable", cw, err)
        win = _resolve(chain, root, "winch", cw, err)
        tmin = 0.0
        tmax = None
        if cab is not None:
            aw = element_label(cab, "name", "id")
            radius = attr_number(cab, "radius", aw, err, default=0.0)
            if "stiffness" in cab.attrib:
                entry["stiffness"] = attr_number(cab, "stiffness", aw, err)
            elif "elasticity" in cab.attrib and radius > 0:
                e_mod = attr_number(cab, "elasticity", aw, err)
                entry["stiffness"] = e_mod * math.pi * radius * radius
            if radius > 0:
                entry["diameter"] = 2.0 * radius
            for key, field in (("weight", "linear_density"), ("damping", "damping")):
                v = attr_number(cab, key, aw, err, default=0.0)
                if v > 0:
                    entry[field] = v
            tmin = attr_number(cab, "minimum_load", aw, err, default=0.0)
        if win is not None:
            ww = element_label(win, "name", "id")
            wc = win.find("cable")
            if wc is not None:
                f_max = attr_number(wc, "f_max", f"{ww}/<cable>", err, default=0.0)
                tmax = f_max if f_max > 0 else None
                v_max = attr_number(wc, "max_velocity", f"{ww}/<cable>", err, default=0.0)
                if v_max > 0:
                    entry["max_speed"] = v_max
            dr = win.find("drum")
            if dr is not None:
                r = attr_number(dr, "r_drum", f"{ww}/<drum>", err, default=0.0)
                if r > 0:
                    entry["_drum_radius"] = r
        app = robot.find("application")
        if tmax is None and app is not None:
            v = attr_number(app, "max_cable_load", f"{rw}/<application>", err, default=0.0)
            tmax = v if v > 0 else None
            tmin = max(tmin, attr_number(app, "min_cable_load", f"{rw}/<application>", err, 0.0))
        if tmax is None:
            raise RobotDefinitionError(
                f"{src}: {cw}: no maximum cable force: give f_max in the winch's <cable> "
                "(or max_cable_load in <application>)"
            )
        entry["tension_limits"] = [tmin, tmax]
        cables.append(entry)

    # Drums: every cable on its own drum of the winch's radius (or the given one).
    radii = {c.pop("_drum_radius", None) for c in cables}
    if radii == {None}:
        # Without a radius the robot file has none: the analyses that need drum or motor
        # angles name the missing field.
        radius = None if drum_radius is None else float(drum_radius)
    elif len(radii) == 1:
        radius = radii.pop()
    else:
        radius = None
    exits = np.array([c["exit"] for c in cables])
    anchors = np.array([c["anchor"] for c in cables])
    platform: dict = {"motion": motion}
    if plane is not None:
        platform["plane"] = plane
    if plat is None:
        raise err(rw, "missing <platform> (the spec's <end_effector>): the platform's mass")
    pw = element_label(plat, "name")
    mass = attr_number(plat, "mass", pw, err)
    platform["mass"] = mass
    if motion == "point" and np.any(anchors):
        platform["motion"] = motion = "translational"
    cog = plat.find("centerofgravity")
    if cog is None:
        cog = plat.find("centre_of_gravity")
    com = [0.0, 0.0, 0.0] if cog is None else _vec(cog, f"{pw}/<{cog.tag}>", err)
    inert = plat.find("inertiatensor")
    if inert is None:
        inert = plat.find("inertia")
    if motion not in ("point", "planar-point"):
        platform["center_of_mass"] = com
        if inert is None:
            raise err(pw, f"missing <inertiatensor>: a {motion} platform needs its inertia")
        iw = f"{pw}/<{inert.tag}>"
        v = {
            k: attr_number(inert, k, iw, err, default=0.0)
            for k in ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
        }
        platform["inertia"] = [
            [v["Ixx"], v["Ixy"], v["Ixz"]],
            [v["Ixy"], v["Iyy"], v["Iyz"]],
            [v["Ixz"], v["Iyz"], v["Izz"]],
        ]
    if plane is not None and "plane" in user:
        plane = platform["plane"] = user["plane"]
    rpy = None
    if home is not None:
        home_pos = [float(x) for x in np.asarray(home, dtype=float).reshape(3)]
    elif "home" in user:
        home_pos, rpy = user["home"]
    else:
        home_pos = default_home(exits, plane)
    # WireX's gravity: -9.81 m/s^2 along -z (CRobotDocument's applied wrench); planar robots
    # of WireX move in the x-y plane, normal to it.
    gravity = [0.0, 0.0, 0.0] if plane == "xy" else [0.0, 0.0, -9.81]
    gravity = user.get("gravity", gravity)
    description = f"Imported from the WCRFX file {p.name} (motion pattern {pattern})."
    if notes:
        description += (
            f" Its exit pulleys (radius {min(notes):g} to {max(notes):g} m, WireX's pulley "
            "kinematics) are modelled as fixed exit points."
        )
    if use_pulleys:
        description += " Exit pulleys: WireX's pulley kinematics (the <base> frames' z-axes)."
    if defaulted:
        description += (
            f" The <base> of chain(s) {', '.join(defaulted[:5])} gives no radius: WireX's "
            f"{WIREX_DEFAULT_PULLEY_RADIUS:g} m."
        )
    data = {
        "name": name or robot.attrib.get("name") or p.stem,
        "description": description,
        "gravity": gravity,
        "platform": platform,
        "home": {"position": home_pos, **({"rpy": rpy} if rpy is not None else {})},
        "cable_defaults": {"drum_radius": radius} if radius is not None else {},
        "cables": cables,
    }
    if radius is None:
        raise RobotDefinitionError(f"{src}: winches of different drum radii are not supported")
    spec = parse_spec(data, src)
    Robot.from_spec(spec, source=src)
    return spec


def _exit_pulley(base, where: str, err: XmlProblem, radius: float | None = None):
    """The ``exit_pulley`` of a chain's ``<base>`` under WireX's pulley kinematics: None
    for radius 0 (a straight cable), ``"default"`` when the radius is absent (and
    ``radius`` not given)."""
    if radius is None:
        if "radius" not in base.attrib:
            return "default"
        radius = attr_number(base, "radius", where, err)
    if radius < 0:
        raise err(where, f"attribute 'radius': expected a pulley radius >= 0 (m), got {radius!r}")
    if radius == 0:
        return None
    given = [k for k in _ORIENTATION_KEYS if k in base.attrib]
    R = np.eye(3)
    if given:
        missing = [k for k in _ORIENTATION_KEYS if k not in base.attrib]
        if missing:
            raise err(
                where,
                f"orientation: expected all of a11..a33 (WireX takes the identity unless all "
                f"nine are given), missing {', '.join(missing)}",
            )
        R = np.array([attr_number(base, k, where, err) for k in _ORIENTATION_KEYS]).reshape(3, 3)
        off = float(np.abs(R.T @ R - np.eye(3)).max())
        if not off <= ROTATION_TOLERANCE:
            raise err(
                where,
                "orientation a11..a33: expected a rotation (orthonormal columns: the pulley "
                f"frame's axes), got |R^T R - I| = {off:.3g}; cablekit's pulley has no "
                "counterpart of a sheared or scaled frame",
            )
    ep = {"radius": float(radius), "axis": [float(v) for v in R[:, 2]]}
    if "max_wrap" in base.attrib:  # cablekit's (WireX has no wrap range)
        ep["max_wrap"] = attr_number(base, "max_wrap", where, err)
    return ep


def pulley_frames(axis) -> np.ndarray:
    """WireX's base orientations ``R_base = [n0, u x n0, u]`` of swivel axes ``u``: the
    z-axis is the axis, the x-axis cablekit's zero of the swivel angle.

    Parameters
    ----------
    axis : array_like, shape (m, 3)
        Unit swivel axes in F0.

    Returns
    -------
    ndarray, shape (m, 3, 3)
    """
    u = np.asarray(axis, dtype=float)
    n0 = reference_directions(u)
    return np.stack([n0, np.cross(u, n0), u], axis=-1)


def default_home(exits: np.ndarray, plane: str | None) -> list[float]:
    """A home position for a file without one: the middle of the exit points' box, and for
    a robot whose exits all lie at one height (a suspended robot), half the box's width
    below them.

    Parameters
    ----------
    exits : ndarray, shape (m, 3)
        Exit points (m).
    plane : str or None
        The plane of a planar robot (its home lies in it).
    """
    lo, hi = exits.min(axis=0), exits.max(axis=0)
    home = (lo + hi) / 2
    if plane is None and hi[2] - lo[2] < 1e-9:
        home[2] = lo[2] - 0.5 * max(hi[0] - lo[0], hi[1] - lo[1])
    if plane == "xy":
        home[2] = 0.0
    return home.tolist()


def _user_data(robot, err) -> dict:
    """What cablekit writes in ``<User-Data>`` (the spec's tag for the data of one
    application): the home pose, gravity, the plane of a planar robot and whether the
    exits are pulleys."""
    ud = robot.find("User-Data")
    out: dict = {}
    if ud is None:
        return out
    w = f"{element_label(robot, 'name')}/<User-Data>"
    h = ud.find("home")
    if h is not None:
        out["home"] = (_vec(h, f"{w}/<home>", err),
                       _vec(h, f"{w}/<home>", err, keys=("roll", "pitch", "yaw")))  # fmt: skip
    g = ud.find("gravity")
    if g is not None:
        out["gravity"] = _vec(g, f"{w}/<gravity>", err)
    k = ud.find("kinematics")
    if k is not None:
        model = k.attrib.get("model")
        if model not in ("pulley", "fixed"):
            raise err(f"{w}/<kinematics>", f"model: expected pulley or fixed, got {model!r}")
        out["pulleys"] = model == "pulley"
    pl = ud.find("plane")
    if pl is not None:
        name = pl.attrib.get("name")
        if name not in ("xy", "xz", "yz"):
            raise err(f"{w}/<plane>", f"name: expected xy, xz or yz, got {name!r}")
        out["plane"] = name
    return out


def _fmt(v: float) -> str:
    return repr(float(v))


def wcrfx_text(robot: Robot) -> tuple[str, list[str]]:
    """A robot as a WCRFX document, and what the format cannot hold.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    text : str
        The XML document (WCRFX version :data:`WCRFX_VERSION`).
    lost : list of str
        What the file does not carry (the cable loop, the transmission, parallelograms,
        motor limits, the home pose, ...), one phrase each.
    """
    # The format has the cables' stiffness and the platform's inertia as numbers: a robot
    # file that leaves them out is refused by name rather than written with NaN.
    robot.require("a WireX file", "stiffness", "inertia", "drum_radius")
    lost = []
    if robot.has_loop:
        lost.append("the cable loop and its embedded pulley")
    if robot.n_motors != robot.n_cables or not np.allclose(
        robot.drum_from_motor, np.eye(robot.n_cables)
    ):
        lost.append(f"the transmission ({robot.n_motors} motors for {robot.n_drums} drums)")
    if robot.parallelograms:
        lost.append(f"{len(robot.parallelograms)} declared parallelograms")
    if len(set(np.round(robot.drum_radius, 15))) > 1:
        lost.append("different drum radii (the first winch's radius is written)")
    if np.any(np.isfinite(robot.motor_torque_limit)) or np.any(
        np.isfinite(robot.motor_speed_limit)
    ):
        lost.append("motor torque and speed limits")
    lost.append("the static model, frame and workspace bounds")
    if robot.motion == "translational":
        lost.append("that the orientation is held at R = I (WireX's 3T has no orientation)")
    pattern = _PATTERN_OF[robot.motion]
    pulleys = robot.has_exit_pulleys
    if pulleys:
        lost.extend(_pulley_notes(robot))
    frames = pulley_frames(robot.exit_pulley_axis)

    root = ET.Element("models", version=WCRFX_VERSION)
    rob = ET.SubElement(
        root,
        "robot",
        name=robot.name,
        id="",
        author="cablekit",
        description=robot.description,
        generator=f"cablekit {__version__}",
        motionpattern=pattern,
    )
    geo = ET.SubElement(rob, "geometry")
    # One <cable> element per distinct set of cable properties.
    props = []
    kinds: list[int] = []
    for i in range(robot.n_cables):
        key = (
            float(robot.stiffness[i]),
            float(robot.cable_diameter[i]),
            float(robot.linear_density[i]),
            float(robot.damping[i]),
            float(robot.tension_limits[i, 0]),
            float(robot.tension_limits[i, 1]),
            float(robot.max_cable_speed[i]),
        )
        if key not in props:
            props.append(key)
        kinds.append(props.index(key))
    r_drum = float(robot.drum_radius[robot.drum_of_branch[0]])
    for i, name in enumerate(robot.cable_names):
        ch = ET.SubElement(
            geo,
            "chain",
            id=str(i + 1),
            cable_type=f"cable-{kinds[i] + 1}",
            winch_type=f"winch-{kinds[i] + 1}",
        )
        if name != str(i + 1):
            ch.set("name", name)
        a, b = robot.exit_points[i], robot.anchors[i]
        base = ET.SubElement(ch, "base", x=_fmt(a[0]), y=_fmt(a[1]), z=_fmt(a[2]))
        r_i = float(robot.exit_pulley_radius[i])
        if pulleys and r_i > 0:
            for key, v in zip(_ORIENTATION_KEYS, frames[i].reshape(9), strict=True):
                base.set(key, _fmt(v))
            base.set("radius", _fmt(r_i))
            if robot.exit_pulley_max_wrap[i] != np.pi:
                base.set("max_wrap", _fmt(robot.exit_pulley_max_wrap[i]))
        elif pulleys:
            base.set("radius", "0.0")  # a straight cable under WireX's pulley kinematics
        ET.SubElement(ch, "platform", x=_fmt(b[0]), y=_fmt(b[1]), z=_fmt(b[2]))
    plat = ET.SubElement(rob, "platform", name=robot.name, mass=_fmt(robot.mass))
    I = robot.inertia
    ET.SubElement(
        plat,
        "inertiatensor",
        Ixx=_fmt(I[0, 0]), Iyy=_fmt(I[1, 1]), Izz=_fmt(I[2, 2]),
        Ixy=_fmt(I[0, 1]), Ixz=_fmt(I[0, 2]), Iyz=_fmt(I[1, 2]),
    )  # fmt: skip
    c = robot.center_of_mass
    ET.SubElement(plat, "centerofgravity", x=_fmt(c[0]), y=_fmt(c[1]), z=_fmt(c[2]))
    ud = ET.SubElement(rob, "User-Data", generator="cablekit")
    hp, hr = robot.home_position, robot.home_rpy
    ET.SubElement(
        ud, "home", x=_fmt(hp[0]), y=_fmt(hp[1]), z=_fmt(hp[2]),
        roll=_fmt(hr[0]), pitch=_fmt(hr[1]), yaw=_fmt(hr[2]),
    )  # fmt: skip
    g = robot.gravity
    ET.SubElement(ud, "gravity", x=_fmt(g[0]), y=_fmt(g[1]), z=_fmt(g[2]))
    if robot.plane is not None:
        # WireX's planar patterns move in x-y; the plane is cablekit's (User-Data).
        ET.SubElement(ud, "plane", name=robot.plane)
    if pulleys:
        # WireX's kinematic model is an application setting, not in the format.
        ET.SubElement(ud, "kinematics", model="pulley")
    for k, (ea, dia, rho, damp, tmin, _tmax, _vmax) in enumerate(props):
        attrs = {"id": str(k + 1), "name": f"cable-{k + 1}", "stiffness": _fmt(ea)}
        if dia > 0:
            r = dia / 2
            attrs.update(radius=_fmt(r), elasticity=_fmt(ea / (math.pi * r * r)))
        attrs.update(weight=_fmt(rho), damping=_fmt(damp), minimum_load=_fmt(tmin))
        ET.SubElement(root, "cable", attrs)
    for k, (_, _, _, _, _, tmax, vmax) in enumerate(props):
        w = ET.SubElement(root, "winch", id=str(k + 1), name=f"winch-{k + 1}")
        wc = {"nr_cables": "1", "f_max": _fmt(tmax)}
        if math.isfinite(vmax):
            wc["max_velocity"] = _fmt(vmax)
        ET.SubElement(w, "cable", wc)
        ET.SubElement(w, "drum", r_drum=_fmt(r_drum))
    ET.indent(root)
    text = '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode")
    return text + "\n", list(dict.fromkeys(lost))


def _pulley_notes(robot: Robot) -> list[str]:
    """What a WireX file of a pulley robot does not carry, and where WireX's pulley model
    differs at the home pose (docs/interop.md)."""
    notes = []
    if np.any(robot.exit_pulley_max_wrap[robot.exit_pulley_radius > 0] != np.pi):
        notes.append("the pulleys' wrap ranges (max_wrap: an attribute WireX ignores)")
    # At home: the anchors' distance from the swivel axis h and from the wheel's centre D.
    B = robot.home_position + robot.anchors @ robot.home_rotation.T
    g = exit_pulley_geometry(B, robot.exit_points, robot.exit_pulley_axis, robot.exit_pulley_radius)
    r = robot.exit_pulley_radius
    d = B - robot.exit_points
    u = robot.exit_pulley_axis
    h = np.linalg.norm(d - np.einsum("ij,ij->i", d, u)[:, None] * u, axis=-1)
    D = np.linalg.norm(B - g.centers, axis=-1)
    odd = (r > 0) & ((h <= r) | (D < 2 * r))
    if odd.any():
        names = ", ".join(robot.cable_names[i] for i in np.flatnonzero(odd)[:5])
        notes.append(
            f"at the home pose, cable(s) {names} reach within 2 r of the wheel's centre or "
            "nearer the swivel axis than r, where WireX's pulley model refuses the pose or "
            "differs from cablekit's"
        )
    return notes


def check_wcrfx_text(text: str) -> None:
    """Raise when ``text`` is not a WCRFX document (used on what cablekit writes)."""

    root = parse_xml(text, "WCRFX")
    if root.tag != "models":
        raise InputFileError("expected <models> at the top", "WCRFX")
